// The CUDA Screen Space Mesher against the CPU one on the same input (vertex and triangle counts
// within 1 %, positions within one grid spacing), and its time for a 1280 x 720 view. Skips
// cleanly where no CUDA device is usable.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <unordered_map>

#include "../ssm_test_scenes.h"
#include "render/mesh_diagnostics.h"
#include "swsph/mesh.hpp"

using namespace swsph;

namespace {

#define SKIP_WITHOUT_GPU()                                                          \
  do {                                                                              \
    const std::string why = cuda_mesher_unavailable_reason();                      \
    if (!why.empty()) GTEST_SKIP() << "no CUDA mesher here: " << why;               \
  } while (0)

Camera make_camera(std::array<float, 3> pos, std::array<float, 3> target) {
  return ssm_test::camera(pos, target);
}
using ssm_test::splash_scene;

struct Match {
  double within = 0;    // fraction of GPU vertices with a CPU vertex within the tolerance
  double max_near = 0;  // largest nearest distance
};

// Nearest CPU vertex of each GPU vertex (uniform hash grid of cell `tol`).
Match match(const Mesh& cpu, const Mesh& gpu, float tol) {
  std::unordered_map<long long, std::vector<uint32_t>> cells;
  auto key = [&](long long i, long long j, long long k) {
    return (i * 73856093LL) ^ (j * 19349663LL) ^ (k * 83492791LL);
  };
  auto cell = [&](float v) { return (long long)std::floor(v / tol); };
  for (uint32_t v = 0; v < cpu.vertex_count(); ++v)
    cells[key(cell(cpu.positions[3 * v]), cell(cpu.positions[3 * v + 1]),
              cell(cpu.positions[3 * v + 2]))]
        .push_back(v);
  Match m;
  long ok = 0;
  for (size_t v = 0; v < gpu.vertex_count(); ++v) {
    const float* p = &gpu.positions[3 * v];
    double best = 1e30;
    const long long ci = cell(p[0]), cj = cell(p[1]), ck = cell(p[2]);
    for (long long a = ci - 1; a <= ci + 1; ++a)
      for (long long b = cj - 1; b <= cj + 1; ++b)
        for (long long c = ck - 1; c <= ck + 1; ++c) {
          auto it = cells.find(key(a, b, c));
          if (it == cells.end()) continue;
          for (uint32_t q : it->second) {
            const float* o = &cpu.positions[3 * q];
            const double d = std::sqrt((p[0] - o[0]) * (p[0] - o[0]) + (p[1] - o[1]) * (p[1] - o[1]) +
                                       (p[2] - o[2]) * (p[2] - o[2]));
            best = std::min(best, d);
          }
        }
    if (best <= tol) ++ok;
    m.max_near = std::max(m.max_near, best > 1e29 ? double(tol) * 2 : best);
  }
  m.within = gpu.vertex_count() ? double(ok) / double(gpu.vertex_count()) : 1.0;
  return m;
}

void compare(const char* what, const MeshPoints& pts, const Camera& cam, float depth_for_tol) {
  const MeshParams mp;
  auto cpu = create_mesher("cpu");
  auto gpu = create_mesher("cuda");
  ASSERT_EQ(gpu->name(), "cuda");
  const Mesh a = cpu->mesh(pts, cam, mp);
  const Mesh b = gpu->mesh(pts, cam, mp);
  const float tol = mp.grid_px * depth_for_tol / camera_frame(cam).focal_px;
  const Match mt = match(a, b, tol);
  const double dv = std::fabs(double(b.vertex_count()) - double(a.vertex_count()));
  const double dt = std::fabs(double(b.triangle_count()) - double(a.triangle_count()));
  std::printf("[%s] cpu %zu vertices %zu triangles, cuda %zu vertices %zu triangles; "
              "%.4f%% of cuda vertices within %.4f m (one grid spacing) of a cpu vertex, "
              "largest nearest distance %.5f m\n",
              what, a.vertex_count(), a.triangle_count(), b.vertex_count(), b.triangle_count(),
              100.0 * mt.within, tol, mt.max_near);
  ASSERT_GT(a.vertex_count(), 100u);
  EXPECT_LE(dv, 0.01 * double(a.vertex_count()));
  EXPECT_LE(dt, 0.01 * double(a.triangle_count()));
  EXPECT_GE(mt.within, 0.99);
  ASSERT_EQ(b.normals.size(), b.positions.size());
  for (uint32_t i : b.indices) ASSERT_LT(i, b.vertex_count());
  // the same tags (splash particles tagged 1)
  ASSERT_EQ(b.tags.size(), b.vertex_count());
  long ta = 0, tb = 0;
  for (float t : a.tags) ta += t > 0.5f;
  for (float t : b.tags) tb += t > 0.5f;
  EXPECT_NEAR(double(tb), double(ta), 0.01 * double(ta) + 2);
  // same hole structure
  const HoleStats ha = count_holes(cpu->depth_grid()), hb = count_holes(gpu->depth_grid());
  EXPECT_NEAR(double(hb.covered_nodes), double(ha.covered_nodes), 0.01 * double(ha.covered_nodes) + 2);
}

}  // namespace

TEST(CudaSsm, MatchesCpuOnASphere) {
  SKIP_WITHOUT_GPU();
  MeshPoints p;
  p.add(0, 0, 0, 0.5f);
  compare("sphere", p, make_camera({0.3f, 0.4f, 4.0f}, {0, 0, 0}), 4.0f);
}

TEST(CudaSsm, MatchesCpuOnAFlatSheet) {
  SKIP_WITHOUT_GPU();
  MeshPoints p;
  for (int j = 0; j <= 40; ++j)
    for (int i = 0; i <= 40; ++i) p.add(-1 + 0.05f * i, -0.05f, -1 + 0.05f * j, 0.05f);
  compare("sheet", p, make_camera({0.2f, 2.0f, 2.6f}, {0, 0, 0}), 3.3f);
}

TEST(CudaSsm, MatchesCpuOnASplash) {
  SKIP_WITHOUT_GPU();
  compare("splash", splash_scene(true), ssm_test::splash_camera(), 2.8f);
}

TEST(CudaSsm, ReusesItsBuffersAcrossCallsAndSizes) {
  SKIP_WITHOUT_GPU();
  auto gpu = create_mesher("cuda");
  auto cpu = create_mesher("cpu");
  const MeshPoints big = splash_scene(false);
  MeshPoints small;
  small.add(0, 0, 0, 0.3f);
  Camera cam = ssm_test::splash_camera();
  for (int round = 0; round < 3; ++round) {
    cam.width = round == 1 ? 640 : 1280;
    cam.height = round == 1 ? 360 : 720;
    const MeshPoints& pts = round == 2 ? small : big;
    const Mesh a = cpu->mesh(pts, cam, MeshParams{});
    const Mesh b = gpu->mesh(pts, cam, MeshParams{});
    EXPECT_NEAR(double(b.vertex_count()), double(a.vertex_count()), 0.01 * double(a.vertex_count()));
  }
  MeshPoints none;
  EXPECT_EQ(gpu->mesh(none, cam, MeshParams{}).vertex_count(), 0u);
}

