// Camera helpers, mesher factory, splat points of a step, hole counting and mesh files.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <limits>

#include <Eigen/Dense>

#include "../core/output_file.h"
#include "mesh_diagnostics.h"
#include "ssm_internal.h"
#include "swsph/error.hpp"
#include "swsph/mesh.hpp"

namespace swsph {

namespace {
Vec3 v3(const std::array<float, 3>& a) { return {a[0], a[1], a[2]}; }
std::array<float, 3> arr(Vec3 v) { return {v.x, v.y, v.z}; }
}  // namespace

// The camera's orthonormal frame (Eigen, host side): forward towards the target, right
// horizontal (world up is +y), up completing the right-handed frame.
CameraFrame camera_frame(const Camera& cam) {
  using Eigen::Vector3f;
  const Vector3f eye = Eigen::Map<const Vector3f>(cam.position.data());
  Vector3f fwd = (Eigen::Map<const Vector3f>(cam.target.data()) - eye).normalized();
  if (fwd.norm() == 0) fwd = -Vector3f::UnitZ();
  Vector3f right = fwd.cross(Vector3f::UnitY());
  if (right.norm() < 1e-6f) right = fwd.cross(-Vector3f::UnitZ());  // looking straight up/down
  right.normalize();
  const Vector3f up = right.cross(fwd);
  CameraFrame f;
  Vector3f::Map(f.eye.data()) = eye;
  Vector3f::Map(f.right.data()) = right;
  Vector3f::Map(f.up.data()) = up;
  Vector3f::Map(f.forward.data()) = fwd;
  const float half = 0.5f * cam.fov_deg * 3.14159265358979f / 180.0f;
  f.focal_px = 0.5f * float(cam.height) / std::tan(half);
  f.cx = 0.5f * float(cam.width);
  f.cy = 0.5f * float(cam.height);
  f.width = cam.width;
  f.height = cam.height;
  return f;
}

std::array<float, 16> view_matrix(const Camera& cam) {
  const CameraFrame f = camera_frame(cam);
  using Eigen::Vector3f;
  Eigen::Matrix4f m = Eigen::Matrix4f::Identity();  // rows: right, up, -forward (view looks down -z)
  m.block<1, 3>(0, 0) = Vector3f::Map(f.right.data()).transpose();
  m.block<1, 3>(1, 0) = Vector3f::Map(f.up.data()).transpose();
  m.block<1, 3>(2, 0) = -Vector3f::Map(f.forward.data()).transpose();
  m.block<3, 1>(0, 3) = -m.block<3, 3>(0, 0) * Vector3f::Map(f.eye.data());
  std::array<float, 16> out;
  Eigen::Matrix4f::Map(out.data()) = m;  // column-major
  return out;
}

std::array<float, 16> projection_matrix(const Camera& cam, float near_depth, float far_depth) {
  if (!(near_depth > 0) || !(far_depth > near_depth) || !std::isfinite(far_depth))
    throw Error("projection_matrix: need 0 < near < far < infinity (got " + std::to_string(near_depth) + ", " +
                std::to_string(far_depth) + ")");
  const CameraFrame f = camera_frame(cam);
  Eigen::Matrix4f p = Eigen::Matrix4f::Zero();
  p(0, 0) = 2.0f * f.focal_px / float(f.width);   // the pinhole of project_point, in NDC
  p(1, 1) = 2.0f * f.focal_px / float(f.height);
  p(2, 2) = -(far_depth + near_depth) / (far_depth - near_depth);
  p(2, 3) = -2.0f * far_depth * near_depth / (far_depth - near_depth);
  p(3, 2) = -1.0f;
  std::array<float, 16> out;
  Eigen::Matrix4f::Map(out.data()) = p;
  return out;
}

namespace ssm {
View make_view(const Camera& cam, const MeshParams& mp) {
  const CameraFrame f = camera_frame(cam);
  View v;
  v.eye = v3(f.eye);
  v.right = v3(f.right);
  v.up = v3(f.up);
  v.fwd = v3(f.forward);
  v.f = f.focal_px;
  v.cx = f.cx;
  v.cy = f.cy;
  v.near_z = mp.near_depth;
  return v;
}

Grid make_grid(const Camera& cam, const MeshParams& mp) {
  Grid g;
  g.h = mp.grid_px;
  g.nx = int(std::ceil(float(cam.width) / mp.grid_px)) + 1;
  g.ny = int(std::ceil(float(cam.height) / mp.grid_px)) + 1;
  return g;
}

float zmax_of(const MeshPoints& pts, const MeshParams& mp) {
  float r = 0;
  for (float x : pts.radius) r = std::max(r, x);
  return mp.zmax_ratio * r;
}

void check_inputs(const MeshPoints& pts, const Camera& cam, const MeshParams& mp) {
  if (pts.xyz.size() != 3 * pts.radius.size())
    throw Error("mesh: points: " + std::to_string(pts.xyz.size()) + " coordinates for " +
                std::to_string(pts.radius.size()) + " radii (need 3 per point)");
  if (!pts.tag.empty() && pts.tag.size() != pts.radius.size())
    throw Error("mesh: points: " + std::to_string(pts.tag.size()) + " tags for " +
                std::to_string(pts.radius.size()) + " points (need none or one per point)");
  if (cam.width < 2 || cam.height < 2) throw Error("mesh: camera image smaller than 2 x 2 px");
  if (!(mp.grid_px >= 0.5f && mp.grid_px <= 64.0f))
    throw Error("mesh: grid_px " + std::to_string(mp.grid_px) + " outside [0.5, 64]");
  if (mp.filter_radius < 0 || mp.filter_radius > kMaxFilterRadius)
    throw Error("mesh: filter_radius outside [0, " + std::to_string(kMaxFilterRadius) + "]");
  if (mp.filter_passes < 0 || mp.silhouette_passes < 0 || !(mp.zmax_ratio > 0))
    throw Error("mesh: filter_passes, silhouette_passes must be >= 0 and zmax_ratio > 0");
}

Setup prepare(const MeshPoints& pts, const Camera& cam, const MeshParams& mp) {
  check_inputs(pts, cam, mp);
  return Setup{make_view(cam, mp), make_grid(cam, mp), zmax_of(pts, mp)};
}

const CellCase* cell_case_table() {
  static const std::vector<CellCase> table = [] {
    std::vector<CellCase> t(kNumCellCases);
    for (int c = 0; c < kNumCellCases; ++c) build_cell_case(c, &t[size_t(c)]);
    return t;
  }();
  return table.data();
}
}  // namespace ssm

bool project_point(const Camera& cam, const std::array<float, 3>& p, float* u, float* v,
                   float* depth) {
  MeshParams mp;
  mp.near_depth = 0.0f;
  return ssm::to_screen(ssm::make_view(cam, mp), v3(p), u, v, depth);
}

std::array<float, 3> unproject_pixel(const Camera& cam, float u, float v, float depth) {
  return arr(ssm::back_project(ssm::make_view(cam, MeshParams{}), u, v, depth));
}

Camera default_camera(const Scene& s) {
  // The box to frame: the domain's xz extent, from the lowest terrain to the highest of terrain,
  // obstacle tops and initial water (plus a margin for splashes, within the domain's y range).
  const float x0 = s.domain_min[0], x1 = s.domain_max[0];
  const float z0 = s.domain_min[2], z1 = s.domain_max[2];
  float ylo = std::numeric_limits<float>::max(), yhi = -ylo;
  for (int j = 0; j <= 16; ++j)
    for (int i = 0; i <= 16; ++i) {
      const float h = terrain_height(s.terrain, x0 + (x1 - x0) * float(i) / 16,
                                     z0 + (z1 - z0) * float(j) / 16);
      ylo = std::min(ylo, h);
      yhi = std::max(yhi, h);
    }
  for (const auto& o : s.obstacles) yhi = std::max(yhi, o.top);
  for (const auto& w : s.water_2d) yhi = std::max(yhi, w.has_surface ? w.surface : ylo + w.depth);
  for (const auto& w : s.water_3d)
    yhi = std::max(yhi, w.shape == Water3D::Shape::Block ? w.max[1] : w.center[1] + w.radius);
  const float extent = std::max(x1 - x0, z1 - z0);
  yhi = std::min(std::max(yhi + 0.1f * extent, ylo + 0.05f * extent), std::max(s.domain_max[1], ylo));

  Camera cam;
  cam.width = s.camera.width;
  cam.height = s.camera.height;
  cam.fov_deg = s.camera.fov_deg;
  cam.given = false;
  const Vec3 target{0.5f * (x0 + x1), ylo + 0.3f * (yhi - ylo), 0.5f * (z0 + z1)};
  cam.target = arr(target);
  // Elevated three-quarter view: 30 degrees round from +z towards -x, 35 degrees up.
  const float az = 30.0f * 3.14159265f / 180.0f, el = 35.0f * 3.14159265f / 180.0f;
  const Vec3 dir{-std::sin(az) * std::cos(el), std::sin(el), std::cos(az) * std::cos(el)};
  const Vec3 corners[8] = {{x0, ylo, z0}, {x1, ylo, z0}, {x0, ylo, z1}, {x1, ylo, z1},
                           {x0, yhi, z0}, {x1, yhi, z0}, {x0, yhi, z1}, {x1, yhi, z1}};
  auto inside = [&]() {  // every corner in the image, with a margin
    for (const Vec3& c : corners) {
      float u, v, z;
      if (!project_point(cam, arr(c), &u, &v, &z)) return false;
      const float mx = 0.04f * float(cam.width), my = 0.04f * float(cam.height);
      if (u < mx || u > float(cam.width) - mx || v < my || v > float(cam.height) - my) return false;
    }
    return true;
  };
  Vec3 tgt = target;
  float dist = 0.5f * extent;
  for (int round = 0; round < 4; ++round) {
    // the nearest distance at which the box fits ...
    float lo = 0.01f * extent, hi = 0.5f * extent;
    cam.target = arr(tgt);
    auto fits_at = [&](float d) {
      cam.position = arr(tgt + d * dir);
      return inside();
    };
    while (!fits_at(hi) && hi < 1e4f * extent) hi *= 2;
    for (int it = 0; it < 40; ++it) {
      const float mid = 0.5f * (lo + hi);
      (fits_at(mid) ? hi : lo) = mid;
    }
    dist = hi;
    cam.position = arr(tgt + dist * dir);
    // ... then centre the box's projection in the image and fit again
    float umin = 1e30f, umax = -1e30f, vmin = 1e30f, vmax = -1e30f;
    for (const Vec3& c : corners) {
      float u, v, z;
      project_point(cam, arr(c), &u, &v, &z);
      umin = std::min(umin, u);
      umax = std::max(umax, u);
      vmin = std::min(vmin, v);
      vmax = std::max(vmax, v);
    }
    const CameraFrame f = camera_frame(cam);
    const float du = 0.5f * (umin + umax) - f.cx, dv = 0.5f * (vmin + vmax) - f.cy;
    const float s = dist / f.focal_px;
    tgt = tgt + (du * s) * v3(f.right) - (dv * s) * v3(f.up);
  }
  cam.target = arr(tgt);
  cam.position = arr(tgt + dist * dir);
  return cam;
}

Camera scene_camera(const Scene& s) { return s.camera.given ? s.camera : default_camera(s); }

MeshParams MeshParams::from_params(const Params& p) {
  MeshParams m;
  m.grid_px = p.ssm_grid_px;
  m.zmax_ratio = p.ssm_zmax_ratio;
  m.filter_passes = p.ssm_filter_passes;
  m.silhouette_passes = p.ssm_silhouette_passes;
  return m;
}

void MeshPoints::add(float x, float y, float z, float r, float t) {
  xyz.push_back(x);
  xyz.push_back(y);
  xyz.push_back(z);
  radius.push_back(r);
  if (t != 0.0f && tag.size() < radius.size() - 1) tag.resize(radius.size() - 1, 0.0f);
  if (!tag.empty() || t != 0.0f) tag.push_back(t);
}

void MeshPoints::add_group(const float* x, const float* y, const float* z, size_t n, float r,
                           float y_offset, float t) {
  xyz.reserve(xyz.size() + 3 * n);
  radius.reserve(radius.size() + n);
  for (size_t i = 0; i < n; ++i) add(x[i], y[i] + y_offset, z[i], r, t);
}

float splat_radius_2d(const Params& p) {
  return p.ssm_radius_ratio * std::max(p.radius_2d(), p.spacing_2d);
}
float splat_radius_3d(const Params& p) { return p.ssm_radius_ratio * 0.5f * p.spacing_3d; }

float splat_radius_2d(const Params& p, float mass, float depth) {
  const float r = splat_radius_2d(p);
  if (!(mass > 0.0f) || !(depth > 0.0f)) return kMaxFootprintRatio * r;
  const float footprint = p.ssm_radius_ratio * std::sqrt(mass / (p.rest_density * depth));
  return std::min(std::max(r, footprint), kMaxFootprintRatio * r);
}

MeshPoints snapshot_points(const Snapshot& s, const Params& p, bool with_ghosts) {
  MeshPoints m;
  const float r2 = splat_radius_2d(p), r3 = splat_radius_3d(p);
  const size_t n2 = s.x2.size();
  const bool footprints = s.mass2.size() == n2 && s.depth2.size() == n2;
  m.xyz.reserve(3 * (n2 + s.x3.size() + (with_ghosts ? s.xg.size() : 0)));
  for (size_t i = 0; i < n2; ++i) {
    const float r = footprints ? splat_radius_2d(p, s.mass2[i], s.depth2[i]) : r2;
    m.add(s.x2[i], s.y2[i] - r, s.z2[i], r);
  }
  m.add_group(s.x3.data(), s.y3.data(), s.z3.data(), s.x3.size(), r3, 0.0f, 1.0f);
  if (with_ghosts) m.add_group(s.xg.data(), s.yg.data(), s.zg.data(), s.xg.size(), r2, -r2);
  return m;
}

bool DepthGrid::covered(int i, int j) const {
  return std::isfinite(depth[size_t(j) * size_t(nx) + size_t(i)]);
}

HoleStats count_holes(const DepthGrid& g) {
  HoleStats h;
  const int nx = g.nx, ny = g.ny;
  if (nx <= 0 || ny <= 0) return h;
  // 0 uncovered, 1 covered, 2 uncovered reached from the border, 3 uncovered hole (counted)
  std::vector<uint8_t> st(size_t(nx) * size_t(ny));
  for (size_t k = 0; k < st.size(); ++k) {
    st[k] = std::isfinite(g.depth[k]) ? 1 : 0;
    h.covered_nodes += st[k];
  }
  std::deque<size_t> q;
  auto flood = [&](size_t start, uint8_t mark) {
    long n = 0;
    st[start] = mark;
    q.push_back(start);
    while (!q.empty()) {
      const size_t k = q.front();
      q.pop_front();
      ++n;
      const int j = int(k / size_t(nx)), i = int(k % size_t(nx));
      const int di[4] = {1, -1, 0, 0}, dj[4] = {0, 0, 1, -1};
      for (int d = 0; d < 4; ++d) {
        const int a = i + di[d], b = j + dj[d];
        if (a < 0 || b < 0 || a >= nx || b >= ny) continue;
        const size_t kk = size_t(b) * size_t(nx) + size_t(a);
        if (st[kk] == 0) {
          st[kk] = mark;
          q.push_back(kk);
        }
      }
    }
    return n;
  };
  for (int i = 0; i < nx; ++i) {
    for (int j : {0, ny - 1}) {
      const size_t k = size_t(j) * size_t(nx) + size_t(i);
      if (st[k] == 0) flood(k, 2);
    }
  }
  for (int j = 0; j < ny; ++j) {
    for (int i : {0, nx - 1}) {
      const size_t k = size_t(j) * size_t(nx) + size_t(i);
      if (st[k] == 0) flood(k, 2);
    }
  }
  for (size_t k = 0; k < st.size(); ++k)
    if (st[k] == 0) {
      h.hole_nodes += flood(k, 3);
      ++h.regions;
    }
  return h;
}

std::unique_ptr<Mesher> create_mesher(const std::string& backend) {
  if (backend == "cpu") return ssm::make_cpu_mesher();
  if (backend == "cuda") {
#if defined(SWSPH_WITH_CUDA)
    return ssm::make_cuda_mesher();
#else
    throw Error("mesher 'cuda' is not available: this build has no CUDA");
#endif
  }
  if (backend == "auto") {
    if (cuda_mesher_unavailable_reason().empty()) return create_mesher("cuda");
    return ssm::make_cpu_mesher();
  }
  throw Error("mesher: '" + backend + "' is not one of cpu, cuda, auto");
}

std::string cuda_mesher_unavailable_reason() {
#if defined(SWSPH_WITH_CUDA)
  return ssm::cuda_mesher_reason();
#else
  return "this build has no CUDA";
#endif
}

void write_mesh_obj(const std::string& path, const Mesh& m) {
  OutputFile out(path);
  FILE* f = out.open("w");
  std::fprintf(f, "# swsph screen space mesh: %zu vertices, %zu triangles\n", m.vertex_count(),
               m.triangle_count());
  for (size_t i = 0; i < m.vertex_count(); ++i)
    std::fprintf(f, "v %.6g %.6g %.6g\n", m.positions[3 * i], m.positions[3 * i + 1],
                 m.positions[3 * i + 2]);
  const bool has_n = m.normals.size() == m.positions.size();
  if (has_n)
    for (size_t i = 0; i < m.vertex_count(); ++i)
      std::fprintf(f, "vn %.4f %.4f %.4f\n", m.normals[3 * i], m.normals[3 * i + 1],
                   m.normals[3 * i + 2]);
  for (size_t t = 0; t < m.triangle_count(); ++t) {
    const uint32_t a = m.indices[3 * t] + 1, b = m.indices[3 * t + 1] + 1,
                   c = m.indices[3 * t + 2] + 1;
    if (has_n)
      std::fprintf(f, "f %u//%u %u//%u %u//%u\n", a, a, b, b, c, c);
    else
      std::fprintf(f, "f %u %u %u\n", a, b, c);
  }
  out.commit();
}

void write_mesh_ply(const std::string& path, const Mesh& m) {
  OutputFile out(path);
  FILE* f = out.open("wb");
  const bool has_n = m.normals.size() == m.positions.size();
  std::fprintf(f,
               "ply\nformat binary_little_endian 1.0\ncomment swsph screen space mesh\n"
               "element vertex %zu\nproperty float x\nproperty float y\nproperty float z\n%s"
               "element face %zu\nproperty list uchar uint vertex_indices\nend_header\n",
               m.vertex_count(),
               has_n ? "property float nx\nproperty float ny\nproperty float nz\n" : "",
               m.triangle_count());
  std::vector<float> rec;
  rec.reserve(m.vertex_count() * 6);
  for (size_t i = 0; i < m.vertex_count(); ++i) {
    for (int k = 0; k < 3; ++k) rec.push_back(m.positions[3 * i + size_t(k)]);
    if (has_n)
      for (int k = 0; k < 3; ++k) rec.push_back(m.normals[3 * i + size_t(k)]);
  }
  bool ok = rec.empty() || std::fwrite(rec.data(), sizeof(float), rec.size(), f) == rec.size();
  std::vector<uint8_t> faces(m.triangle_count() * 13);
  for (size_t t = 0; t < m.triangle_count(); ++t) {
    faces[13 * t] = 3;
    std::memcpy(&faces[13 * t + 1], &m.indices[3 * t], 12);
  }
  ok = ok && (faces.empty() || std::fwrite(faces.data(), 1, faces.size(), f) == faces.size());
  if (!ok) throw Error(path + ": write failed (disk full?)");
  out.commit();
  if (!ok) throw Error(path + ": write failed (disk full?)");
}

}  // namespace swsph
