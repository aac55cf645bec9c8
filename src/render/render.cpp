// Pictures: a small z-buffer software rasterizer (perspective-correct, supersampled) for the
// terrain, the obstacles and the water mesh, and PNG output through libpng.
#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "../core/output_file.h"
#include "ssm_internal.h"
#include "swsph/error.hpp"
#include "swsph/mesh.hpp"

namespace swsph {

namespace {

Vec3 normalize3(Vec3 v) {
  const float l = length(v);
  return l > 0 ? (1.0f / l) * v : v;
}
Vec3 mix3(Vec3 a, Vec3 b, float t) { return a + t * (b - a); }
Vec3 mul3(Vec3 a, Vec3 b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }

const Vec3 kSun = normalize3({-0.35f, 0.75f, -0.55f});  // high, behind the usual views
const Vec3 kDeepWater{0.015f, 0.11f, 0.17f};
const Vec3 kShallowTint{0.10f, 0.42f, 0.48f};

Vec3 sky(Vec3 dir) {
  const float t = clampf(dir.y, -1.0f, 1.0f);
  if (t < 0) return mix3(Vec3{0.62f, 0.68f, 0.74f}, Vec3{0.45f, 0.5f, 0.55f}, -t);
  const Vec3 c = mix3(Vec3{0.80f, 0.87f, 0.95f}, Vec3{0.28f, 0.48f, 0.82f}, std::sqrt(t));
  const float s = std::pow(std::max(0.0f, dot(dir, kSun)), 400.0f);
  return c + 4.0f * s * Vec3{1.0f, 0.95f, 0.85f};
}

struct Vertex {
  Vec3 p;      // world
  Vec3 n;      // world normal
  Vec3 color;  // albedo
};

// Render target at the supersampled resolution.
struct Target {
  int w, h;
  std::vector<float> zbuf;   // opaque depth
  std::vector<Vec3> color;   // opaque shaded colour (sky where nothing)
  std::vector<uint8_t> kind;
  std::vector<float> wz;     // nearest water depth
  std::vector<Vec3> wn;      // its interpolated normal
  std::vector<float> wt;     // its interpolated tag (1: a splash, 3D particles)
};

struct ScreenVertex {
  float u, v, z;
};

// Rasterizes one triangle; frag(index, b0, b1, b2 perspective-correct weights, depth).
template <class F>
void raster(const Target& t, const ScreenVertex s[3], F&& frag) {
  const float area = (s[1].u - s[0].u) * (s[2].v - s[0].v) - (s[2].u - s[0].u) * (s[1].v - s[0].v);
  if (std::fabs(area) < 1e-12f) return;
  const float minu = std::min({s[0].u, s[1].u, s[2].u}), maxu = std::max({s[0].u, s[1].u, s[2].u});
  const float minv = std::min({s[0].v, s[1].v, s[2].v}), maxv = std::max({s[0].v, s[1].v, s[2].v});
  const int x0 = std::max(0, int(std::floor(minu))), x1 = std::min(t.w - 1, int(std::ceil(maxu)));
  const int y0 = std::max(0, int(std::floor(minv))), y1 = std::min(t.h - 1, int(std::ceil(maxv)));
  if (x0 > x1 || y0 > y1) return;
  const float inv_area = 1.0f / area;
  const float iz0 = 1.0f / s[0].z, iz1 = 1.0f / s[1].z, iz2 = 1.0f / s[2].z;
  for (int y = y0; y <= y1; ++y) {
    const float py = float(y) + 0.5f;
    for (int x = x0; x <= x1; ++x) {
      const float px = float(x) + 0.5f;
      float w0 = ((s[1].u - px) * (s[2].v - py) - (s[2].u - px) * (s[1].v - py)) * inv_area;
      float w1 = ((s[2].u - px) * (s[0].v - py) - (s[0].u - px) * (s[2].v - py)) * inv_area;
      float w2 = 1.0f - w0 - w1;
      if (w0 < 0 || w1 < 0 || w2 < 0) continue;
      const float iz = w0 * iz0 + w1 * iz1 + w2 * iz2;
      const float z = 1.0f / iz;
      w0 *= iz0 * z;
      w1 *= iz1 * z;
      w2 = 1.0f - w0 - w1;
      frag(size_t(y) * size_t(t.w) + size_t(x), w0, w1, w2, z);
    }
  }
}

class Scene3D {
 public:
  explicit Scene3D(const Camera& cam) : cam_(cam) {
    MeshParams mp;
    mp.near_depth = 1e-4f;
    view_ = ssm::make_view(cam, mp);
  }
  bool to_screen(Vec3 p, ScreenVertex* s) const {
    return ssm::to_screen(view_, p, &s->u, &s->v, &s->z);
  }
  Vec3 ray(float px, float py) const {
    return normalize3(ssm::back_project(view_, px, py, 1.0f) - view_.eye);
  }
  Vec3 eye() const { return view_.eye; }
  Vec3 forward() const { return view_.fwd; }

 private:
  Camera cam_;
  ssm::View view_;
};

void draw_opaque(Target& t, const Scene3D& sc, const Vertex v[3]) {
  ScreenVertex s[3] = {};
  for (int k = 0; k < 3; ++k)
    if (!sc.to_screen(v[k].p, &s[k])) return;
  raster(t, s, [&](size_t idx, float b0, float b1, float b2, float z) {
    if (z >= t.zbuf[idx]) return;
    t.zbuf[idx] = z;
    Vec3 n = normalize3(b0 * v[0].n + b1 * v[1].n + b2 * v[2].n);
    const Vec3 p = b0 * v[0].p + b1 * v[1].p + b2 * v[2].p;
    if (dot(n, sc.eye() - p) < 0) n = -n;
    const Vec3 albedo = b0 * v[0].color + b1 * v[1].color + b2 * v[2].color;
    const float diffuse = std::max(0.0f, dot(n, kSun));
    const float sky_light = 0.5f + 0.5f * n.y;
    t.color[idx] = mul3(albedo, (0.25f * sky_light + 0.85f * diffuse) * Vec3{1.0f, 0.98f, 0.94f} +
                                    0.12f * Vec3{0.6f, 0.7f, 0.9f});
    t.kind[idx] = 1;
  });
}

void quad(Target& t, const Scene3D& sc, Vec3 a, Vec3 b, Vec3 c, Vec3 d, Vec3 n, Vec3 col) {
  const Vertex t1[3] = {{a, n, col}, {b, n, col}, {c, n, col}};
  const Vertex t2[3] = {{a, n, col}, {c, n, col}, {d, n, col}};
  draw_opaque(t, sc, t1);
  draw_opaque(t, sc, t2);
}

void draw_terrain(Target& t, const Scene3D& sc, const Scene& s) {
  const float x0 = s.domain_min[0], x1 = s.domain_max[0];
  const float z0 = s.domain_min[2], z1 = s.domain_max[2];
  const float ext = std::max(x1 - x0, z1 - z0);
  const int nx = std::max(4, int(std::ceil(200.0f * (x1 - x0) / ext)));
  const int nz = std::max(4, int(std::ceil(200.0f * (z1 - z0) / ext)));
  const float dx = (x1 - x0) / float(nx), dz = (z1 - z0) / float(nz);
  const float tile = std::pow(10.0f, std::floor(std::log10(ext / 4.0f))) * 0.5f;
  auto H = [&](float x, float z) { return terrain_height(s.terrain, x, z); };
  auto vert = [&](int i, int j) {
    const float x = x0 + dx * float(i), z = z0 + dz * float(j);
    const float e = 0.5f * std::min(dx, dz);
    const Vec3 n = normalize3({-(H(x + e, z) - H(x - e, z)) / (2 * e), 1.0f,
                               -(H(x, z + e) - H(x, z - e)) / (2 * e)});
    const int checker = (int(std::floor(x / tile)) + int(std::floor(z / tile))) & 1;
    const Vec3 col = checker ? Vec3{0.78f, 0.72f, 0.58f} : Vec3{0.70f, 0.64f, 0.50f};
    return Vertex{{x, H(x, z), z}, n, col};
  };
  std::vector<Vertex> row0(size_t(nx) + 1), row1(size_t(nx) + 1);
  for (int i = 0; i <= nx; ++i) row0[size_t(i)] = vert(i, 0);
  for (int j = 0; j < nz; ++j) {
    for (int i = 0; i <= nx; ++i) row1[size_t(i)] = vert(i, j + 1);
    for (int i = 0; i < nx; ++i) {
      const Vertex a[3] = {row0[size_t(i)], row0[size_t(i) + 1], row1[size_t(i) + 1]};
      const Vertex b[3] = {row0[size_t(i)], row1[size_t(i) + 1], row1[size_t(i)]};
      draw_opaque(t, sc, a);
      draw_opaque(t, sc, b);
    }
    row0.swap(row1);
  }
  // A floor round the domain, a little below its lowest terrain.
  {
    float hmin = std::numeric_limits<float>::max();
    for (int j = 0; j <= 8; ++j)
      for (int i = 0; i <= 8; ++i) hmin = std::min(hmin, H(x0 + (x1 - x0) * i / 8.0f, z0 + (z1 - z0) * j / 8.0f));
    const float y = hmin - 0.01f * ext, m = 4.0f * ext;
    const Vec3 fc{0.50f, 0.53f, 0.50f}, up{0, 1, 0};
    const int n = 40;  // tiles, so those behind the camera drop out one by one
    const float fx0 = x0 - m, fz0 = z0 - m, tx = (x1 - x0 + 2 * m) / n, tz = (z1 - z0 + 2 * m) / n;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const float a = fx0 + tx * i, b = a + tx, c = fz0 + tz * j, d = c + tz;
        if (a >= x0 && b <= x1 && c >= z0 && d <= z1) continue;  // under the domain
        quad(t, sc, {a, y, c}, {b, y, c}, {b, y, d}, {a, y, d}, up, fc);
      }
  }
  // Low walls along the domain's border, so the basin reads as a basin.
  const float wall_h = 0.03f * ext, wall_t = 0.01f * ext;
  const Vec3 wall_col{0.55f, 0.55f, 0.58f};
  const int nw = 64;
  for (int side = 0; side < 4; ++side)
    for (int k = 0; k < nw; ++k) {
      const float a0 = float(k) / nw, a1 = float(k + 1) / nw;
      Vec3 p0, p1, out;
      if (side < 2) {
        const float z = side == 0 ? z0 : z1;
        p0 = {x0 + (x1 - x0) * a0, 0, z};
        p1 = {x0 + (x1 - x0) * a1, 0, z};
        out = {0, 0, side == 0 ? -1.0f : 1.0f};
      } else {
        const float x = side == 2 ? x0 : x1;
        p0 = {x, 0, z0 + (z1 - z0) * a0};
        p1 = {x, 0, z0 + (z1 - z0) * a1};
        out = {side == 2 ? -1.0f : 1.0f, 0, 0};
      }
      const float h0 = H(p0.x, p0.z), h1 = H(p1.x, p1.z);
      const Vec3 q0{p0.x, h0 + wall_h, p0.z}, q1{p1.x, h1 + wall_h, p1.z};
      const Vec3 o = wall_t * out;
      quad(t, sc, q0, q1, q1 + o, q0 + o, {0, 1, 0}, wall_col);
      quad(t, sc, Vec3{p0.x, h0, p0.z} + o, Vec3{p1.x, h1, p1.z} + o, q1 + o, q0 + o, out, wall_col);
      quad(t, sc, Vec3{p0.x, h0, p0.z}, Vec3{p1.x, h1, p1.z}, q1, q0, -out, wall_col);
    }
}

void draw_obstacles(Target& t, const Scene3D& sc, const Scene& s) {
  float ylo = std::numeric_limits<float>::max();
  for (int j = 0; j <= 8; ++j)
    for (int i = 0; i <= 8; ++i)
      ylo = std::min(ylo, terrain_height(s.terrain,
                                         s.domain_min[0] + (s.domain_max[0] - s.domain_min[0]) * i / 8.0f,
                                         s.domain_min[2] + (s.domain_max[2] - s.domain_min[2]) * j / 8.0f));
  ylo -= 0.1f;
  const Vec3 col{0.62f, 0.60f, 0.58f};
  for (const Obstacle& o : s.obstacles) {
    if (o.type == Obstacle::Type::Box) {
      const float a = o.min_x, b = o.max_x, c = o.min_z, d = o.max_z, y = o.top;
      quad(t, sc, {a, y, c}, {b, y, c}, {b, y, d}, {a, y, d}, {0, 1, 0}, col);
      quad(t, sc, {a, ylo, c}, {b, ylo, c}, {b, y, c}, {a, y, c}, {0, 0, -1}, col);
      quad(t, sc, {a, ylo, d}, {b, ylo, d}, {b, y, d}, {a, y, d}, {0, 0, 1}, col);
      quad(t, sc, {a, ylo, c}, {a, ylo, d}, {a, y, d}, {a, y, c}, {-1, 0, 0}, col);
      quad(t, sc, {b, ylo, c}, {b, ylo, d}, {b, y, d}, {b, y, c}, {1, 0, 0}, col);
    } else {
      const int n = 48;
      for (int k = 0; k < n; ++k) {
        const float a0 = 2 * 3.14159265f * k / n, a1 = 2 * 3.14159265f * (k + 1) / n;
        const Vec3 d0{std::cos(a0), 0, std::sin(a0)}, d1{std::cos(a1), 0, std::sin(a1)};
        const Vec3 c0{o.cx, ylo, o.cz}, top{o.cx, o.top, o.cz};
        const Vec3 b0 = c0 + o.radius * d0, b1 = c0 + o.radius * d1;
        const Vec3 t0 = b0 + Vec3{0, o.top - ylo, 0}, t1 = b1 + Vec3{0, o.top - ylo, 0};
        const Vertex side1[3] = {{b0, d0, col}, {b1, d1, col}, {t1, d1, col}};
        const Vertex side2[3] = {{b0, d0, col}, {t1, d1, col}, {t0, d0, col}};
        const Vertex cap[3] = {{top, {0, 1, 0}, col}, {t0, {0, 1, 0}, col}, {t1, {0, 1, 0}, col}};
        draw_opaque(t, sc, side1);
        draw_opaque(t, sc, side2);
        draw_opaque(t, sc, cap);
      }
    }
  }
}

// Vertex normals averaged with their neighbours along the mesh's triangles, `passes` times.
std::vector<float> smoothed_normals(const Mesh& m, int passes) {
  std::vector<float> n = m.normals, acc(n.size());
  for (int p = 0; p < passes; ++p) {
    acc = n;
    for (size_t t = 0; t < m.triangle_count(); ++t)
      for (int k = 0; k < 3; ++k) {
        const size_t a = m.indices[3 * t + size_t(k)], b = m.indices[3 * t + size_t((k + 1) % 3)];
        for (int c = 0; c < 3; ++c) {  // each triangle edge joins a and b (both ways)
          acc[3 * a + size_t(c)] += n[3 * b + size_t(c)];
          acc[3 * b + size_t(c)] += n[3 * a + size_t(c)];
        }
      }
    for (size_t v = 0; v < m.vertex_count(); ++v) {
      const Vec3 q = normalize3({acc[3 * v], acc[3 * v + 1], acc[3 * v + 2]});
      n[3 * v] = q.x;
      n[3 * v + 1] = q.y;
      n[3 * v + 2] = q.z;
    }
  }
  return n;
}

void draw_water(Target& t, const Scene3D& sc, const Mesh& m, int normal_passes) {
  const size_t nt = m.triangle_count();
  const bool has_n = m.normals.size() == m.positions.size();
  const std::vector<float> nrm = has_n ? smoothed_normals(m, normal_passes) : std::vector<float>{};
  const bool has_t = m.tags.size() == m.vertex_count();
  for (size_t k = 0; k < nt; ++k) {
    Vec3 p[3], n[3];
    float tg[3] = {0, 0, 0};
    ScreenVertex s[3] = {};
    bool ok = true;
    for (int c = 0; c < 3; ++c) {
      const uint32_t v = m.indices[3 * k + size_t(c)];
      p[c] = {m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]};
      n[c] = has_n ? Vec3{nrm[3 * v], nrm[3 * v + 1], nrm[3 * v + 2]} : Vec3{0, 1, 0};
      if (has_t) tg[c] = m.tags[v];
      ok = ok && sc.to_screen(p[c], &s[c]);
    }
    if (!ok) continue;
    if (!has_n) n[0] = n[1] = n[2] = normalize3(cross(p[1] - p[0], p[2] - p[0]));
    raster(t, s, [&](size_t idx, float b0, float b1, float b2, float z) {
      if (z >= t.wz[idx] || z >= t.zbuf[idx]) return;
      t.wz[idx] = z;
      t.wn[idx] = b0 * n[0] + b1 * n[1] + b2 * n[2];
      t.wt[idx] = b0 * tg[0] + b1 * tg[1] + b2 * tg[2];
    });
  }
}

void shade_water(Target& t, const Scene3D& sc, float splash_white) {
  for (int y = 0; y < t.h; ++y)
    for (int x = 0; x < t.w; ++x) {
      const size_t idx = size_t(y) * size_t(t.w) + size_t(x);
      if (!(t.wz[idx] < std::numeric_limits<float>::max())) continue;
      const Vec3 d = sc.ray(float(x) + 0.5f, float(y) + 0.5f);
      const Vec3 v = -d;
      Vec3 n = normalize3(t.wn[idx]);
      if (dot(n, v) < 0) n = -n;
      const float cos_t = clampf(dot(n, v), 0.0f, 1.0f);
      const float fresnel = 0.02f + 0.98f * std::pow(1.0f - cos_t, 5.0f);
      const Vec3 r = d - 2.0f * dot(d, n) * n;
      // Refracted part: what lies behind the water, absorbed with the view distance through it.
      float thickness = 1.0f;
      Vec3 behind = kDeepWater;
      if (t.kind[idx] == 1) {
        // both depths are view depths; the distance along the ray is their difference / cos
        thickness = (t.zbuf[idx] - t.wz[idx]) / std::max(dot(d, sc.forward()), 1e-3f);
        behind = t.color[idx];
      }
      const float absorb = 1.0f - std::exp(-6.0f * thickness);
      const Vec3 refr = mix3(mul3(behind, kShallowTint + Vec3{0.4f, 0.4f, 0.4f}), kDeepWater,
                             clampf(absorb, 0.25f, 0.92f));
      const Vec3 h = normalize3(kSun + v);
      const float spec = std::pow(std::max(0.0f, dot(n, h)), 120.0f);
      Vec3 c = (1.0f - fresnel) * refr + fresnel * sky(r);
      // splashes (tag 1) towards a lit foam white
      const Vec3 foam = (0.55f + 0.45f * std::max(0.0f, dot(n, kSun))) * Vec3{0.86f, 0.91f, 0.94f};
      c = mix3(c, foam, clampf(splash_white * t.wt[idx], 0.0f, 1.0f));
      t.color[idx] = c + 1.2f * spec * Vec3{1, 0.97f, 0.9f};
      t.kind[idx] = 2;
    }
}

}  // namespace

Image render_image(const Mesh& water, const Scene& scene, const Camera& cam_in,
                   const RenderOptions& opt) {
  const int ss = std::max(1, std::min(opt.supersample, 4));
  Camera cam = cam_in;
  cam.width *= ss;
  cam.height *= ss;
  const Scene3D sc(cam);
  Target t;
  t.w = cam.width;
  t.h = cam.height;
  const size_t n = size_t(t.w) * size_t(t.h);
  t.zbuf.assign(n, std::numeric_limits<float>::max());
  t.wz.assign(n, std::numeric_limits<float>::max());
  t.wn.assign(n, Vec3{0, 1, 0});
  t.wt.assign(n, 0.0f);
  t.kind.assign(n, 0);
  t.color.resize(n);
  for (int y = 0; y < t.h; ++y)
    for (int x = 0; x < t.w; ++x)
      t.color[size_t(y) * size_t(t.w) + size_t(x)] = sky(sc.ray(float(x) + 0.5f, float(y) + 0.5f));
  draw_terrain(t, sc, scene);
  draw_obstacles(t, sc, scene);
  if (opt.draw_water) {
    draw_water(t, sc, water, std::max(0, opt.normal_passes));
    shade_water(t, sc, opt.splash_white);
  }
  Image img;
  img.width = cam_in.width;
  img.height = cam_in.height;
  img.rgb.resize(size_t(img.width) * size_t(img.height) * 3);
  img.mask.resize(size_t(img.width) * size_t(img.height));
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      Vec3 c{0, 0, 0};
      for (int b = 0; b < ss; ++b)
        for (int a = 0; a < ss; ++a)
          c += t.color[size_t(y * ss + b) * size_t(t.w) + size_t(x * ss + a)];
      c = (1.0f / float(ss * ss)) * c;
      const size_t o = size_t(y) * size_t(img.width) + size_t(x);
      const float g[3] = {c.x, c.y, c.z};
      for (int k = 0; k < 3; ++k)
        img.rgb[3 * o + size_t(k)] =
            uint8_t(std::lround(255.0f * std::pow(clampf(g[k], 0.0f, 1.0f), 1.0f / 2.2f)));
      img.mask[o] = t.kind[size_t(y * ss + ss / 2) * size_t(t.w) + size_t(x * ss + ss / 2)];
    }
  return img;
}

void write_png(const std::string& path, const Image& img) {
  OutputFile out(path);
  FILE* f = out.open("wb");
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    throw Error(path + ": PNG write failed");
  }
  png_init_io(png, f);
  png_set_IHDR(png, info, png_uint_32(img.width), png_uint_32(img.height), 8, PNG_COLOR_TYPE_RGB,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, 3);
  png_write_info(png, info);
  for (int y = 0; y < img.height; ++y)
    png_write_row(png, const_cast<png_bytep>(&img.rgb[size_t(y) * size_t(img.width) * 3]));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  out.commit();
}

void render_png(const std::string& path, const Mesh& water, const Scene& scene, const Camera& cam,
                const RenderOptions& opt) {
  write_png(path, render_image(water, scene, cam, opt));
}

}  // namespace swsph
