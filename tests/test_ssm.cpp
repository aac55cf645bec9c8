// Screen Space Meshes (docs/paper.md §5, docs/references.md section 8): the case table, a sphere, a flat sheet, ghosts
// reducing holes in a fast-moving sheet, mesh files, the default camera and a render smoke test.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <string>

#include "core/coupling.h"
#include "render/mesh_diagnostics.h"
#include "render/ssm_internal.h"
#include "ssm_test_scenes.h"
#include "swsph/error.hpp"
#include "swsph/mesh.hpp"

using namespace swsph;

namespace {

Camera make_camera(std::array<float, 3> pos, std::array<float, 3> target, int w = 1280,
                   int h = 720, float fov = 45.0f) {
  Camera c;
  c.position = pos;
  c.target = target;
  c.width = w;
  c.height = h;
  c.fov_deg = fov;
  c.given = true;
  return c;
}

// World size of one grid spacing at view depth z.
float grid_world(const Camera& cam, const MeshParams& mp, float z) {
  return mp.grid_px * z / camera_frame(cam).focal_px;
}

std::array<float, 3> vtx(const Mesh& m, size_t v) {
  return {m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]};
}

// Mesh edges used by exactly one triangle.
std::vector<std::pair<uint32_t, uint32_t>> boundary_edges(const Mesh& m) {
  std::map<std::pair<uint32_t, uint32_t>, int> count;
  for (size_t t = 0; t < m.triangle_count(); ++t)
    for (int k = 0; k < 3; ++k) {
      uint32_t a = m.indices[3 * t + size_t(k)], b = m.indices[3 * t + size_t((k + 1) % 3)];
      if (a > b) std::swap(a, b);
      ++count[{a, b}];
    }
  std::vector<std::pair<uint32_t, uint32_t>> out;
  for (const auto& [e, c] : count)
    if (c == 1) out.push_back(e);
  return out;
}

MeshPoints lattice_sheet(float half, float s, float y, float r, float y_offset) {
  MeshPoints p;
  const int n = int(std::lround(2 * half / s));
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) p.add(-half + s * float(i), y + y_offset, -half + s * float(j), r);
  return p;
}

}  // namespace

TEST(SsmCaseTable, EveryCaseIsConsistent) {
  using namespace swsph::ssm;
  for (int code = 0; code < kNumCellCases; ++code) {
    CellCase c;
    build_cell_case(code, &c);
    EXPECT_LE(c.ntri, kMaxCellTris);
    EXPECT_LE(c.nseg, kMaxCellSegs);
    for (int t = 0; t < c.ntri; ++t)
      for (int k = 0; k < 3; ++k) {
        const int slot = c.tri[t][k];
        ASSERT_LT(slot, 12);
        EXPECT_TRUE((code >> slot_corner(slot)) & 1) << "slot of an uncovered corner, case " << code;
      }
  }
  CellCase full, corner, none;
  build_cell_case(0xff, &full);  // all covered, all connected: two triangles, no silhouette
  EXPECT_EQ(full.ntri, 2);
  EXPECT_EQ(full.nseg, 0);
  build_cell_case(0x01, &corner);  // one corner: one triangle cut by one silhouette segment
  EXPECT_EQ(corner.ntri, 1);
  EXPECT_EQ(corner.nseg, 1);
  build_cell_case(0x00, &none);
  EXPECT_EQ(none.ntri, 0);
  // two covered halves with a depth jump between them (corners 0,1 near; 2,3 far): two quads
  CellCase step;
  build_cell_case(0x0f | (1 << 4) | (1 << 6), &step);
  EXPECT_EQ(step.ntri, 4);
  EXPECT_EQ(step.nseg, 2);
}

TEST(SsmMath, SplatDepthAndBackProjection) {
  using namespace swsph::ssm;
  const Camera cam = make_camera({0, 0, 4}, {0, 0, 0});
  MeshParams mp;
  const View v = make_view(cam, mp);
  float u, w, z;
  ASSERT_TRUE(to_screen(v, Vec3{0.3f, -0.2f, 0.5f}, &u, &w, &z));
  EXPECT_NEAR(z, 3.5f, 1e-5f);
  const Vec3 p = back_project(v, u, w, z);
  EXPECT_NEAR(p.x, 0.3f, 1e-5f);
  EXPECT_NEAR(p.y, -0.2f, 1e-5f);
  EXPECT_NEAR(p.z, 0.5f, 1e-5f);
  const Grid g = make_grid(cam, mp);
  Splat s;
  ASSERT_TRUE(make_splat(v, g, Vec3{0, 0, 0}, 0.5f, &s));
  EXPECT_NEAR(splat_depth(s, 320, 180), 3.5f, 1e-5f);  // node at the image centre
  EXPECT_FALSE(covered(splat_depth(s, 320 + 100, 180)));
  float lo, hi;  // the centre row's chord is symmetric about the centre
  ASSERT_TRUE(splat_chord(s, true, 180, &lo, &hi));
  EXPECT_NEAR(0.5f * (lo + hi), 320.0f, 1e-3f);
  const float rs = 360.0f / std::tan(22.5f * 3.14159265f / 180.0f) * 0.5f /
                   std::sqrt(4.0f * 4.0f - 0.25f) / 2.0f;  // exact angular radius, grid units
  EXPECT_NEAR(0.5f * (hi - lo), rs, 0.01f * rs);
}

// The camera's matrices (OpenGL convention) reproduce project_point for points in front of the
// camera: pixel from the NDC of P V p, depth from the view space z, and near/far map to -1/+1.
TEST(SsmMath, CameraMatricesReproduceProjectPoint) {
  const Camera cam = make_camera({2.0f, 3.0f, 5.0f}, {0.5f, 0.2f, -0.3f}, 800, 600, 50.0f);
  const std::array<float, 16> V = view_matrix(cam), P = projection_matrix(cam, 0.5f, 40.0f);
  auto mul = [](const std::array<float, 16>& m, const std::array<float, 4>& x) {
    std::array<float, 4> y{};
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) y[size_t(r)] += m[size_t(4 * c + r)] * x[size_t(c)];  // column-major
    return y;
  };
  int checked = 0;
  for (float x = -2.0f; x <= 2.0f; x += 0.8f)
    for (float y = -1.0f; y <= 2.0f; y += 0.6f)
      for (float z = -3.0f; z <= 1.0f; z += 0.8f) {
        float u, v, depth;
        if (!project_point(cam, {x, y, z}, &u, &v, &depth)) continue;
        const std::array<float, 4> e = mul(V, {x, y, z, 1.0f});
        const std::array<float, 4> c = mul(P, e);
        EXPECT_NEAR(-e[2], depth, 1e-4f * depth);
        EXPECT_NEAR((c[0] / c[3] + 1.0f) * 0.5f * 800.0f, u, 2e-3f);
        EXPECT_NEAR((1.0f - c[1] / c[3]) * 0.5f * 600.0f, v, 2e-3f);
        ++checked;
      }
  EXPECT_GT(checked, 100);
  // depth range: the near plane maps to NDC z = -1, the far plane to +1
  const CameraFrame f = camera_frame(cam);
  for (float d : {0.5f, 40.0f}) {
    const std::array<float, 3> p = {f.eye[0] + d * f.forward[0], f.eye[1] + d * f.forward[1],
                                    f.eye[2] + d * f.forward[2]};
    const std::array<float, 4> c = mul(P, mul(V, {p[0], p[1], p[2], 1.0f}));
    EXPECT_NEAR(c[2] / c[3], d < 1.0f ? -1.0f : 1.0f, 1e-4f);
  }
  EXPECT_THROW(projection_matrix(cam, 0.0f, 1.0f), Error);
  EXPECT_THROW(projection_matrix(cam, 2.0f, 1.0f), Error);
}

// One sphere: every vertex on the sphere's visible surface within a tolerance tied to the grid
// spacing (node vertices much tighter: only the depth filter moves them).
TEST(Ssm, SphereVerticesLieOnTheVisibleSurface) {
  const float R = 0.5f;
  const Camera cam = make_camera({0.3f, 0.4f, 4.0f}, {0, 0, 0});
  MeshParams mp;
  MeshPoints pts;
  pts.add(0, 0, 0, R);
  auto mesher = create_mesher("cpu");
  const Mesh m = mesher->mesh(pts, cam, mp);
  const MeshStats st = mesher->stats();
  ASSERT_GT(m.vertex_count(), 1000u);
  ASSERT_EQ(m.normals.size(), m.positions.size());
  const CameraFrame f = camera_frame(cam);
  const float dist = std::sqrt(0.3f * 0.3f + 0.4f * 0.4f + 16.0f);
  const float w = grid_world(cam, mp, dist);
  double max_node = 0, max_all = 0, sum = 0;
  long hidden = 0;
  for (size_t v = 0; v < m.vertex_count(); ++v) {
    const auto p = vtx(m, v);
    const float r = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    const double err = std::fabs(r - R);
    if (long(v) < st.node_vertices) max_node = std::max(max_node, err);
    max_all = std::max(max_all, err);
    sum += err;
    // visible side: (p - c) . (eye - c) >= R^2 at the horizon circle
    const float side = p[0] * f.eye[0] + p[1] * f.eye[1] + p[2] * f.eye[2];
    if (side < R * R - 2 * w * dist) ++hidden;
    // normals point out of the sphere, towards the camera
    const float nd = (m.normals[3 * v] * p[0] + m.normals[3 * v + 1] * p[1] + m.normals[3 * v + 2] * p[2]) / r;
    if (long(v) < st.node_vertices) EXPECT_GT(nd, 0.5f) << "vertex " << v;
  }
  std::printf("[sphere] %zu vertices (%ld node, %ld edge), %zu triangles, grid spacing %.4f m "
              "at the sphere; |r - R|: node max %.5f (%.2f spacings), all max %.5f (%.2f "
              "spacings), mean %.5f\n",
              m.vertex_count(), st.node_vertices, st.edge_vertices, m.triangle_count(), w,
              max_node, max_node / w, max_all, max_all / w, sum / double(m.vertex_count()));
  EXPECT_LT(max_node, 1.0 * w);  // the largest where the filter meets the rim
  EXPECT_LT(max_all, 2.0 * w);
  EXPECT_LT(sum / double(m.vertex_count()), 0.1 * w);
  EXPECT_EQ(hidden, 0);
  // the covered area matches the disc the sphere projects to
  const float rs = f.focal_px * R / std::sqrt(dist * dist - R * R) / mp.grid_px;
  EXPECT_NEAR(double(st.node_vertices), 3.14159 * rs * rs, 0.03 * 3.14159 * rs * rs);
  // a closed disc: the only boundary is the silhouette loop, made of edge vertices
  for (const auto& e : boundary_edges(m)) {
    EXPECT_GE(long(e.first), st.node_vertices);
    EXPECT_GE(long(e.second), st.node_vertices);
  }
}

// A ball of particles: the mesh lies on the ball's outer surface (union of splats).
TEST(Ssm, BallOfParticlesMeshesItsSurface) {
  const float R = 0.4f, s = 0.04f, r = 0.04f;
  MeshPoints pts;
  for (float x = -R; x <= R + 1e-4f; x += s)
    for (float y = -R; y <= R + 1e-4f; y += s)
      for (float z = -R; z <= R + 1e-4f; z += s)
        if (x * x + y * y + z * z <= R * R) pts.add(x, y, z, r);
  const Camera cam = make_camera({0, 1.0f, 3.5f}, {0, 0, 0});
  MeshParams mp;
  auto mesher = create_mesher("cpu");
  const Mesh m = mesher->mesh(pts, cam, mp);
  ASSERT_GT(m.vertex_count(), 1000u);
  const float w = grid_world(cam, mp, 3.6f);
  double lo = 1e9, hi = 0;
  for (size_t v = 0; v < m.vertex_count(); ++v) {
    const auto p = vtx(m, v);
    const double d = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    lo = std::min(lo, d);
    hi = std::max(hi, d);
  }
  std::printf("[ball] %zu particles, %zu vertices: distance from centre in [%.4f, %.4f], "
              "outer surface %.4f, lattice %.3f, grid spacing %.4f\n",
              pts.size(), m.vertex_count(), lo, hi, R + r, s, w);
  EXPECT_GT(lo, R + r - s - 2 * w);
  EXPECT_LT(hi, R + r + 2 * w);
  EXPECT_EQ(count_holes(mesher->depth_grid()).hole_nodes, 0);
}

// Nothing in view (no points, or a ball behind the camera) meshes to an empty mesh.
TEST(Ssm, NothingInViewGivesAnEmptyMesh) {
  auto mesher = create_mesher("cpu");
  const Camera cam = make_camera({0, 1.0f, 3.5f}, {0, 0, 0});
  const Mesh none = mesher->mesh(MeshPoints{}, cam, MeshParams{});
  EXPECT_EQ(none.vertex_count(), 0u);
  EXPECT_TRUE(none.indices.empty());
  MeshPoints behind;
  for (int k = 0; k < 50; ++k) behind.add(0.01f * k, 1.0f, 6.0f, 0.05f);
  const Mesh away = mesher->mesh(behind, cam, MeshParams{});
  EXPECT_EQ(away.vertex_count(), 0u);
  EXPECT_TRUE(away.indices.empty());
}

// A flat sheet of 2D surface points: flat mesh, no holes, normals up.
TEST(Ssm, FlatSheetIsFlatClosedAndFacesUp) {
  Params prm;
  prm.spacing_2d = 0.05f;
  const float r = splat_radius_2d(prm), half = 1.0f;
  const MeshPoints pts = lattice_sheet(half, prm.spacing_2d, 0.0f, r, -r);
  const Camera cam = make_camera({0.2f, 2.0f, 2.6f}, {0, 0, 0});
  const MeshParams mp = MeshParams::from_params(prm);
  auto mesher = create_mesher("cpu");
  const Mesh m = mesher->mesh(pts, cam, mp);
  double ms = 1e30;  // a warm mesher's time for the 1280 x 720 view (buffers allocated)
  Mesh again;
  for (int rep = 0; rep < 4; ++rep) {
    mesher->mesh(pts, cam, mp, &again);
    ms = std::min(ms, 1e3 * mesher->stats().seconds);
  }
  const MeshStats st = mesher->stats();
  ASSERT_GT(m.vertex_count(), 10000u);
  // Interior node vertices: the splats' tops (between the centres' height y - r and the surface
  // y = 0). All vertices, rim included: down to the rim splats' sides (y - 2 r).
  double ymin = 1e9, ymax = -1e9, nymin = 1, amin = 1e9, amax = -1e9;
  for (size_t v = 0; v < m.vertex_count(); ++v) {
    const auto p = vtx(m, v);
    amin = std::min<double>(amin, p[1]);
    amax = std::max<double>(amax, p[1]);
    if (long(v) < st.node_vertices && std::fabs(p[0]) < half - 2 * r && std::fabs(p[2]) < half - 2 * r) {
      nymin = std::min<double>(nymin, m.normals[3 * v + 1]);
      ymin = std::min<double>(ymin, p[1]);
      ymax = std::max<double>(ymax, p[1]);
    }
  }
  const float w = grid_world(cam, mp, 3.3f);
  const HoleStats holes = count_holes(mesher->depth_grid());
  std::printf("[sheet] %zu points, %zu vertices, %zu triangles in %.1f ms (cpu, %dx%d grid); "
              "interior y in [%.4f, %.4f], all y in [%.4f, %.4f] (surface 0, splat radius %.3f); "
              "min normal y inside %.4f; holes %ld\n",
              pts.size(), m.vertex_count(), m.triangle_count(), ms, st.nx, st.ny, ymin, ymax,
              amin, amax, r, nymin, holes.hole_nodes);
  EXPECT_EQ(holes.hole_nodes, 0);
  EXPECT_GT(ymin, -r);
  EXPECT_LT(ymax, 1e-4);
  EXPECT_GT(amin, -2 * r - w);
  EXPECT_LT(amax, 2 * w);
  EXPECT_LT(ymax - ymin, 0.6 * r);  // the dimples between splats, smoothed
  EXPECT_GT(nymin, 0.9);
  // no holes in the mesh: every boundary edge joins two silhouette vertices on the sheet's rim
  for (const auto& e : boundary_edges(m)) {
    ASSERT_GE(long(e.first), st.node_vertices);
    ASSERT_GE(long(e.second), st.node_vertices);
    for (uint32_t v : {e.first, e.second}) {
      const auto p = vtx(m, v);
      EXPECT_GT(std::max(std::fabs(p[0]), std::fabs(p[2])), half - 0.5f * r) << "interior boundary";
    }
  }
}

// Ghosts (docs/paper.md §5, eq. 15) fill holes a fast-moving sheet leaves: a lattice sheet spreads
// radially by 70 % in one step (neighbours pull apart to 1.7 spacings, so a hole opens in the
// middle of every lattice cell); ghosts from the shared rule (core/coupling.h) close most.
TEST(Ssm, GhostsReduceHolesInAFastMovingSheet) {
  Params prm;
  prm.spacing_2d = 0.04f;
  const float s = prm.spacing_2d, r2d = prm.radius_2d();
  const float r = splat_radius_2d(prm);
  SimConst c{};
  c.params.k_ghost = prm.k_ghost;
  c.gamma_ghost = prm.gamma_ghost_ratio * r2d;
  c.ghost_spacing = r2d;
  MeshPoints no_ghosts, with_ghosts;
  const int n = 30;
  long ghosts = 0;
  for (int j = -n / 2; j <= n / 2; ++j)
    for (int i = -n / 2; i <= n / 2; ++i) {
      const Vec3 prev{s * float(i), 0.0f, s * float(j)};
      const Vec3 now = 1.7f * prev;
      no_ghosts.add(now.x, now.y - r, now.z, r);
      with_ghosts.add(now.x, now.y - r, now.z, r);
      const int k = ghost_count(c, now, prev);
      for (int m = 1; m <= k; ++m) {
        const Vec3 gp = ghost_position(c, now, prev, m);
        with_ghosts.add(gp.x, gp.y - r, gp.z, r);
        ++ghosts;
      }
    }
  const Camera cam = make_camera({0.0f, 1.6f, 0.9f}, {0, 0, 0});
  const MeshParams mp = MeshParams::from_params(prm);
  auto mesher = create_mesher("cpu");
  mesher->mesh(no_ghosts, cam, mp);
  const HoleStats a = count_holes(mesher->depth_grid());
  mesher->mesh(with_ghosts, cam, mp);
  const HoleStats b = count_holes(mesher->depth_grid());
  std::printf("[ghosts] %zu 2D points, %ld ghosts; holes without ghosts: %ld nodes in %ld regions "
              "(%ld covered); with ghosts: %ld nodes in %ld regions (%ld covered)\n",
              no_ghosts.size(), ghosts, a.hole_nodes, a.regions, a.covered_nodes, b.hole_nodes,
              b.regions, b.covered_nodes);
  EXPECT_GT(a.regions, 200);  // the spread sheet is full of holes
  EXPECT_LT(b.hole_nodes, a.hole_nodes / 4);
  EXPECT_LT(b.regions, a.regions / 4);
}

// The paper's screen (1280 x 720) with about 40k splats (the CUDA test's timing input): a warm
// CPU mesher's time, printed for the record.
// The paper's screen, 1280 x 720, over a splash that hides parts of the sheet: every splat is
// seen and depth jumps appear. (Its meshing time is measured by benchmarks/bench_ssm.cpp.)
TEST(Ssm, SplashViewAt1280x720) {
  const MeshPoints pts = ssm_test::splash_scene(true);
  const Camera cam = ssm_test::splash_camera();
  auto mesher = create_mesher("cpu");
  Mesh m;
  mesher->mesh(pts, cam, MeshParams{}, &m);
  const MeshStats st = mesher->stats();
  std::printf("%zu splats (%ld in view), 1280x720, grid %dx%d: %zu vertices, %zu triangles, "
              "%ld silhouette and %ld jump edges\n",
              pts.size(), st.points, st.nx, st.ny, m.vertex_count(), m.triangle_count(),
              st.silhouette_edges, st.jump_edges);
  EXPECT_EQ(st.points, long(pts.size()));
  EXPECT_EQ(st.nx, 641);
  EXPECT_EQ(st.ny, 361);
  EXPECT_GT(st.jump_edges, 0);  // the splash hides parts of the sheet
  EXPECT_GT(m.triangle_count(), 0u);
}

// Where the 2D layer spreads and thins, its particles move apart; the 2D splats grow with the
// particle's footprint sqrt(m / (rho0 h)) and keep the sheet closed. A layer stretched 2.14
// times along x (its depth divided by as much), seen from above.
TEST(Ssm, TwoDSplatsGrowWithTheFootprintOfSpreadWater) {
  Params prm;
  prm.spacing_2d = 0.05f;
  const float s0 = prm.spacing_2d, h0 = 0.4f;
  const float dx = 1.5f / 14.0f, k = dx / s0;  // 15 columns over 1.5 m: 2.14 spacings apart
  Snapshot snap;
  for (int j = 0; j <= 30; ++j)
    for (int i = 0; i <= 14; ++i) {
      snap.x2.push_back(-0.75f + dx * float(i));
      snap.z2.push_back(-0.75f + s0 * float(j));
      snap.y2.push_back(h0 / k);
      snap.depth2.push_back(h0 / k);  // the same water over k times the area
      snap.mass2.push_back(prm.rest_density * h0 * s0 * s0);
    }
  const float r_fp = splat_radius_2d(prm, snap.mass2[0], snap.depth2[0]);
  EXPECT_NEAR(r_fp, s0 * std::sqrt(k), 1e-4f);
  EXPECT_EQ(splat_radius_2d(prm, 1.0f, 0.0f), kMaxFootprintRatio * splat_radius_2d(prm));  // dry
  const Camera cam = make_camera({0.0f, 3.0f, 0.001f}, {0, 0, 0});
  // uncovered nodes inside the sheet's projection (shrunk by a spacing)
  auto uncovered_inside = [&](const MeshPoints& pts) {
    auto mesher = create_mesher("cpu");
    mesher->mesh(pts, cam, MeshParams::from_params(prm));
    const DepthGrid g = mesher->depth_grid();
    float u0, v0, u1, v1, d;
    project_point(cam, {-0.7f, h0 / k, -0.7f}, &u0, &v0, &d);
    project_point(cam, {0.7f, h0 / k, 0.7f}, &u1, &v1, &d);
    long n = 0;
    for (int j = 0; j < g.ny; ++j)
      for (int i = 0; i < g.nx; ++i) {
        const float u = float(i) * g.spacing_px, v = float(j) * g.spacing_px;
        if (u > std::min(u0, u1) && u < std::max(u0, u1) && v > std::min(v0, v1) &&
            v < std::max(v0, v1) && !g.covered(i, j))
          ++n;
      }
    return n;
  };
  const MeshPoints grown = snapshot_points(snap, prm);
  Snapshot plain = snap;
  plain.mass2.clear();  // no masses: the lattice radius only
  plain.depth2.clear();
  const MeshPoints fixed = snapshot_points(plain, prm);
  ASSERT_EQ(grown.size(), snap.x2.size());
  const long a = uncovered_inside(fixed), b = uncovered_inside(grown);
  std::printf("[footprint] columns %.3f m apart: uncovered nodes inside the sheet %ld with the "
              "lattice radius %.3f, %ld with the footprint radius %.3f\n",
              dx, a, splat_radius_2d(prm), b, r_fp);
  EXPECT_GT(a, 1000);
  EXPECT_EQ(b, 0);
}

// Each vertex carries the tag of the splat seen there: a tagged ball above an untagged sheet.
TEST(Ssm, VertexTagsFollowTheVisibleSplat) {
  MeshPoints pts = lattice_sheet(1.0f, 0.05f, 0.0f, 0.05f, -0.05f);
  for (float x = -0.2f; x <= 0.2f; x += 0.04f)
    for (float y = 0.3f; y <= 0.6f; y += 0.04f)
      for (float z = -0.2f; z <= 0.2f; z += 0.04f) pts.add(x, y, z, 0.03f, 1.0f);
  ASSERT_EQ(pts.tag.size(), pts.size());
  const Mesh m = create_mesher("cpu")->mesh(pts, make_camera({0.0f, 2.5f, 1.5f}, {0, 0, 0}), MeshParams{});
  ASSERT_EQ(m.tags.size(), m.vertex_count());
  long ball = 0, sheet = 0, wrong = 0;
  for (size_t v = 0; v < m.vertex_count(); ++v) {
    const float y = m.positions[3 * v + 1];
    if (y > 0.2f) { ++ball; wrong += m.tags[v] != 1.0f; }
    if (y < 0.01f) { ++sheet; wrong += m.tags[v] != 0.0f; }
  }
  std::printf("[tags] %ld ball vertices, %ld sheet vertices, %ld with the wrong tag\n", ball, sheet, wrong);
  EXPECT_GT(ball, 1000);
  EXPECT_GT(sheet, 10000);
  EXPECT_EQ(wrong, 0);
  MeshPoints bad = pts;
  bad.tag.pop_back();
  EXPECT_THROW(create_mesher("cpu")->mesh(bad, make_camera({0.0f, 2.5f, 1.5f}, {0, 0, 0}), MeshParams{}), Error);
}

TEST(Ssm, MeshFiles) {
  MeshPoints pts;
  pts.add(0, 0, 0, 0.5f);
  const Mesh m = create_mesher("cpu")->mesh(pts, make_camera({0, 0, 4}, {0, 0, 0}, 160, 90), MeshParams{});
  ASSERT_GT(m.triangle_count(), 10u);
  const std::string dir = ::testing::TempDir();
  write_mesh_obj(dir + "/ssm_test.obj", m);
  write_mesh_ply(dir + "/ssm_test.ply", m);
  std::ifstream obj(dir + "/ssm_test.obj");
  std::string line;
  size_t nv = 0, nvn = 0, nf = 0;
  while (std::getline(obj, line)) {
    if (line.rfind("v ", 0) == 0) ++nv;
    if (line.rfind("vn ", 0) == 0) ++nvn;
    if (line.rfind("f ", 0) == 0) ++nf;
  }
  EXPECT_EQ(nv, m.vertex_count());
  EXPECT_EQ(nvn, m.vertex_count());
  EXPECT_EQ(nf, m.triangle_count());
  std::ifstream ply(dir + "/ssm_test.ply", std::ios::binary);
  std::string head, l;
  while (std::getline(ply, l) && l != "end_header") head += l + "\n";
  EXPECT_NE(head.find("element vertex " + std::to_string(m.vertex_count())), std::string::npos);
  EXPECT_NE(head.find("element face " + std::to_string(m.triangle_count())), std::string::npos);
  const auto body_start = ply.tellg();
  ply.seekg(0, std::ios::end);
  EXPECT_EQ(size_t(ply.tellg() - body_start), m.vertex_count() * 24 + m.triangle_count() * 13);
}

TEST(Ssm, UnknownOrUnavailableMesherIsAnError) {
  EXPECT_THROW(create_mesher("gpu"), Error);
  if (!cuda_mesher_unavailable_reason().empty()) EXPECT_THROW(create_mesher("cuda"), Error);
  EXPECT_NO_THROW(create_mesher("auto"));
}

namespace {
Scene test_scene() {
  Scene s;
  s.name = "render_test";
  s.domain_min = {-1, -0.5f, -1};
  s.domain_max = {1, 1, 1};
  s.terrain.type = TerrainDesc::Type::Bumps;
  s.terrain.bumps.push_back({0.5f, -0.5f, 0.3f, 0.25f});
  Obstacle o;
  o.type = Obstacle::Type::Box;
  o.min_x = -0.7f; o.max_x = -0.4f; o.min_z = -0.6f; o.max_z = -0.3f; o.top = 0.4f;
  s.obstacles.push_back(o);
  Obstacle cyl;
  cyl.type = Obstacle::Type::Cylinder;
  cyl.cx = 0.5f; cyl.cz = 0.5f; cyl.radius = 0.15f; cyl.top = 0.3f;
  s.obstacles.push_back(cyl);
  return s;
}
}  // namespace

TEST(Ssm, DefaultCameraFramesTheDomain) {
  const Scene s = test_scene();
  const Camera cam = default_camera(s);
  EXPECT_FALSE(cam.given);
  EXPECT_GT(cam.position[1], 0.5f);  // elevated
  for (float x : {-1.0f, 1.0f})
    for (float z : {-1.0f, 1.0f}) {
      float u, v, d;
      ASSERT_TRUE(project_point(cam, {x, 0.0f, z}, &u, &v, &d));
      EXPECT_GT(u, 0);
      EXPECT_LT(u, cam.width);
      EXPECT_GT(v, 0);
      EXPECT_LT(v, cam.height);
    }
  EXPECT_EQ(scene_camera(s).position, cam.position);
}

// The picture shows water (bluish, Fresnel-shaded) over shaded terrain and obstacles.
TEST(Ssm, RenderShowsWaterOverShadedTerrain) {
  const Scene s = test_scene();
  Camera cam = default_camera(s);
  cam.width = 320;
  cam.height = 180;
  Params prm;
  prm.spacing_2d = 0.04f;
  const float r = splat_radius_2d(prm);
  MeshPoints pts;
  for (float z = -0.2f; z <= 1.0f; z += prm.spacing_2d)  // a pool in the front half
    for (float x = -1.0f; x <= 1.0f; x += prm.spacing_2d)
      pts.add(x, 0.1f + 0.03f * std::sin(6 * x) - r, z, r);
  for (int k = 0; k < 40; ++k)  // a few splash drops
    pts.add(-0.3f + 0.02f * float(k), 0.3f + 0.1f * std::sin(float(k)), 0.2f, 0.02f);
  const Mesh m = create_mesher("cpu")->mesh(pts, cam, MeshParams::from_params(prm));
  const Image img = render_image(m, s, cam);
  ASSERT_EQ(img.rgb.size(), size_t(320 * 180 * 3));
  long nw = 0, nt = 0;
  double wr = 0, wb = 0, tl = 0, tl2 = 0;
  for (size_t p = 0; p < img.mask.size(); ++p) {
    const double R = img.rgb[3 * p], G = img.rgb[3 * p + 1], B = img.rgb[3 * p + 2];
    if (img.mask[p] == 2) { ++nw; wr += R; wb += B; }
    if (img.mask[p] == 1) {
      ++nt;
      const double lum = 0.3 * R + 0.6 * G + 0.1 * B;
      tl += lum;
      tl2 += lum * lum;
    }
  }
  ASSERT_GT(nw, 320 * 180 / 10);
  ASSERT_GT(nt, 320 * 180 / 20);
  const double tmean = tl / double(nt), tsd = std::sqrt(std::max(0.0, tl2 / double(nt) - tmean * tmean));
  std::printf("[render] water %ld px (mean R %.0f, B %.0f), terrain %ld px (luminance %.0f +- %.0f)\n",
              nw, wr / double(nw), wb / double(nw), nt, tmean, tsd);
  EXPECT_GT(wb / double(nw), wr / double(nw) + 10);  // water looks like water
  EXPECT_GT(tsd, 5.0);                               // terrain is shaded, not flat colour
  EXPECT_GT(tmean, 40.0);
  const std::string path = ::testing::TempDir() + "/ssm_render_test.png";
  render_png(path, m, s, cam);
  std::ifstream f(path, std::ios::binary);
  char sig[8] = {};
  f.read(sig, 8);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG");
}
