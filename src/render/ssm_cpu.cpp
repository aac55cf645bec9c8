// CPU Screen Space Mesher: loops (OpenMP over grid rows) over the shared math of ssm_math.h,
// in the same steps and the same vertex / triangle order as the CUDA mesher (ssm_cuda.cu).
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "ssm_internal.h"

namespace swsph {
namespace ssm {
namespace {

class CpuMesher final : public Mesher {
 public:
  std::string name() const override { return "cpu"; }
  DepthGrid depth_grid() const override { return last_; }
  MeshStats stats() const override { return stats_; }

  using Mesher::mesh;
  void mesh(const MeshPoints& pts, const Camera& cam, const MeshParams& mp, Mesh* out) override {
    const auto t0 = std::chrono::steady_clock::now();
    const Setup su = prepare(pts, cam, mp);
    const View& view = su.view;
    const Grid& g = su.grid;
    const float zmax = su.zmax;
    const CellCase* table = cell_case_table();
    const int nn = num_nodes(g), ne = num_edges(g), ncell = num_cells(g);
    const long np = long(pts.size());
    stats_ = MeshStats{};
    stats_.nx = g.nx;
    stats_.ny = g.ny;

    // 1. splats: nearest front depth per node, then the coverage of edges by surface splats
    depth_.assign(size_t(nn), kEmpty);
    splats_.clear();
    splat_tag_.clear();
    const bool tagged = std::any_of(pts.tag.begin(), pts.tag.end(), [](float t) { return t != 0; });
    for (long p = 0; p < np; ++p) {
      Splat s;
      const Vec3 c{pts.xyz[3 * p], pts.xyz[3 * p + 1], pts.xyz[3 * p + 2]};
      if (!make_splat(view, g, c, pts.radius[size_t(p)], &s)) continue;
      splats_.push_back(s);
      if (tagged) splat_tag_.push_back(pts.tag[size_t(p)]);
    }
    stats_.points = long(splats_.size());
    node_tag_.assign(size_t(nn), 0.0f);  // the tag of the splat seen at each node
    cov_.assign(2 * size_t(ne), 0.0f);
    // Threads own bands of grid rows (and the edges starting in them), so no two write the same
    // node or edge; each walks all splats and visits only its rows.
    const int nbands = std::max(1, std::min(g.ny, 4 * omp_get_max_threads()));
#pragma omp parallel for schedule(dynamic, 1)
    for (int band = 0; band < nbands; ++band) {
      const int r0 = int(long(g.ny) * band / nbands), r1 = int(long(g.ny) * (band + 1) / nbands) - 1;
      for (const Splat& s : splats_)
        for_splat_nodes(s, g, [&](int n, float d) {
          if (d < depth_[size_t(n)]) depth_[size_t(n)] = d;
        }, r0, r1);
      for (size_t k = 0; k < splat_tag_.size(); ++k) {
        const float t = splat_tag_[k];
        if (t == 0.0f) continue;
        for_splat_nodes(splats_[k], g, [&](int n, float d) {
          if (splat_seen(d, depth_[size_t(n)]) && t > node_tag_[size_t(n)]) node_tag_[size_t(n)] = t;
        }, r0, r1);
      }
    }
    // the edge cover reads the depth of rows next to the band: after every band's depth
#pragma omp parallel for schedule(dynamic, 1)
    for (int band = 0; band < nbands; ++band) {
      const int r0 = int(long(g.ny) * band / nbands), r1 = int(long(g.ny) * (band + 1) / nbands) - 1;
      for (const Splat& s : splats_)
        for_splat_edge_cover(s, g, depth_.data(), zmax, [&](int slot, float c) {
          if (c > cov_[size_t(slot)]) cov_[size_t(slot)] = c;
        }, r0, r1);
    }

    // 2. separable binomial filter that skips jumps
    tmp_.resize(size_t(nn));
    const FilterKernel fk = make_filter_kernel(mp.filter_radius);
    for (int pass = 0; pass < mp.filter_passes && mp.filter_radius > 0; ++pass) {
#pragma omp parallel for schedule(static)
      for (int j = 0; j < g.ny; ++j)
        for (int i = 0; i < g.nx; ++i)
          tmp_[size_t(j * g.nx + i)] =
              filter_tap(&depth_[size_t(j * g.nx)], 1, i, g.nx, fk, zmax);
#pragma omp parallel for schedule(static)
      for (int j = 0; j < g.ny; ++j)
        for (int i = 0; i < g.nx; ++i)
          depth_[size_t(j * g.nx + i)] =
              filter_tap(&tmp_[size_t(i)], g.nx, j, g.ny, fk, zmax);
    }

    // 3. vertices: one per covered node, 1 or 2 per silhouette / jump edge (scan in element order)
    vid_.resize(size_t(nn + ne));
#pragma omp parallel for schedule(static)
    for (int k = 0; k < nn + ne; ++k) vid_[size_t(k)] = element_vertex_count(g, k, depth_.data(), zmax);
    int nv = 0;
    for (int k = 0; k < nn + ne; ++k) {
      const int c = vid_[size_t(k)];
      vid_[size_t(k)] = c > 0 ? nv : -1;
      nv += c;
      if (k == nn - 1) stats_.node_vertices = nv;
      stats_.silhouette_edges += k >= nn && c == 1;
      stats_.jump_edges += k >= nn && c == 2;
    }
    stats_.edge_vertices = nv - stats_.node_vertices;
    const int* node_vid = vid_.data();
    const int* edge_vid = vid_.data() + nn;
    uv_.assign(2 * size_t(ne), 0.0f);
#pragma omp parallel for schedule(static)
    for (int e = 0; e < ne; ++e)
      if (edge_vid[e] >= 0) init_edge_uv(g, e, depth_.data(), cov_.data(), uv_.data());

    // 4. marching squares
    codes_.resize(size_t(ncell));
    tri_start_.resize(size_t(ncell) + 1);
#pragma omp parallel for schedule(static)
    for (int j = 0; j < g.ny - 1; ++j)
      for (int i = 0; i < g.nx - 1; ++i)
        codes_[size_t(j * (g.nx - 1) + i)] = uint8_t(cell_code_at(g, i, j, depth_.data(), zmax));
    tri_start_[0] = 0;
    for (int c = 0; c < ncell; ++c) tri_start_[size_t(c) + 1] = tri_start_[size_t(c)] + table[codes_[size_t(c)]].ntri;
    Mesh& m = *out;
    m.indices.resize(3 * size_t(tri_start_[size_t(ncell)]));
#pragma omp parallel for schedule(static)
    for (int j = 0; j < g.ny - 1; ++j)
      for (int i = 0; i < g.nx - 1; ++i) {
        const int c = j * (g.nx - 1) + i;
        emit_cell_triangles(g, i, j, table[codes_[size_t(c)]], node_vid, edge_vid, depth_.data(),
                            zmax, m.indices.data() + 3 * size_t(tri_start_[size_t(c)]));
      }

    // 5. silhouette smoothing (screen positions of edge vertices)
    uv2_ = uv_;
    for (int pass = 0; pass < mp.silhouette_passes; ++pass) {
#pragma omp parallel for schedule(static)
      for (int e = 0; e < ne; ++e)
        if (edge_vid[e] >= 0) smooth_edge_vertex(g, e, codes_.data(), table, uv_.data(), uv2_.data());
      uv_.swap(uv2_);
    }

    // 6. back projection and normals
    m.positions.resize(3 * size_t(nv));
    m.normals.resize(3 * size_t(nv));
    m.tags.resize(size_t(nv));
    auto put = [&](int v, Vec3 p) {
      m.positions[3 * size_t(v)] = p.x;
      m.positions[3 * size_t(v) + 1] = p.y;
      m.positions[3 * size_t(v) + 2] = p.z;
    };
#pragma omp parallel for schedule(static)
    for (int n = 0; n < nn; ++n)
      if (node_vid[n] >= 0) {
        put(node_vid[n], node_vertex_position(view, g, n, depth_.data()));
        m.tags[size_t(node_vid[n])] = node_tag_[size_t(n)];
      }
#pragma omp parallel for schedule(static)
    for (int e = 0; e < ne; ++e) {
      if (edge_vid[e] < 0) continue;
      int a, b;
      edge_nodes(g, e, &a, &b);
      const int cnt = edge_vertex_count(depth_[size_t(a)], depth_[size_t(b)], zmax);
      for (int k = 0; k < cnt; ++k) {
        put(edge_vid[e] + k, edge_vertex_position(view, g, e, k, uv_.data(), depth_.data()));
        m.tags[size_t(edge_vid[e] + k)] = edge_vertex_tag(g, e, k, depth_.data(), node_tag_.data());
      }
    }
    compute_normals(m, view);

    last_.nx = g.nx;
    last_.ny = g.ny;
    last_.spacing_px = g.h;
    last_.depth.resize(size_t(nn));
    for (int n = 0; n < nn; ++n)
      last_.depth[size_t(n)] =
          covered(depth_[size_t(n)]) ? depth_[size_t(n)] : std::numeric_limits<float>::infinity();
    stats_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }

 private:
  static void compute_normals(Mesh& m, const View& view) {
    const size_t nv = m.vertex_count();
    std::fill(m.normals.begin(), m.normals.end(), 0.0f);
    auto P = [&](uint32_t v) {
      return Vec3{m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]};
    };
    for (size_t t = 0; t < m.triangle_count(); ++t) {
      const uint32_t a = m.indices[3 * t], b = m.indices[3 * t + 1], c = m.indices[3 * t + 2];
      const Vec3 n = face_normal(P(a), P(b), P(c));
      for (uint32_t v : {a, b, c}) {
        m.normals[3 * v] += n.x;
        m.normals[3 * v + 1] += n.y;
        m.normals[3 * v + 2] += n.z;
      }
    }
    for (size_t v = 0; v < nv; ++v) {
      Vec3 n{m.normals[3 * v], m.normals[3 * v + 1], m.normals[3 * v + 2]};
      const float l = length(n);
      n = l > 0 ? (1.0f / l) * n : -view.fwd;
      m.normals[3 * v] = n.x;
      m.normals[3 * v + 1] = n.y;
      m.normals[3 * v + 2] = n.z;
    }
  }

  std::vector<Splat> splats_;
  std::vector<float> splat_tag_, node_tag_;
  std::vector<float> depth_, tmp_, cov_, uv_, uv2_;
  std::vector<int> vid_, tri_start_;
  std::vector<uint8_t> codes_;
  DepthGrid last_;
  MeshStats stats_;
};

}  // namespace

std::unique_ptr<Mesher> make_cpu_mesher() { return std::make_unique<CpuMesher>(); }

}  // namespace ssm
}  // namespace swsph
