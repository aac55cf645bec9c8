// Sort-by-cell neighbour search (grid.h + host_grid.h) equals brute force on random points,
// including empty cells, points exactly on cell borders and points at or beyond the grid's edge.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <vector>

#include "core/host_grid.h"
#include "core/setup.h"
#include "core/shallow_water.h"
#include "swsph/solver.hpp"
#include "test_util.h"

using namespace swsph;

namespace {
template <class P>
std::vector<P> reorder(const std::vector<P>& p, const std::vector<int>& order) {
  std::vector<P> out(p.size());
  for (size_t k = 0; k < order.size(); ++k) out[k] = p[size_t(order[k])];
  return out;
}
}  // namespace

TEST(NeighborSearch, TwoDEqualsBruteForce) {
  std::mt19937 rng(7);
  const GridGeom2D g = make_grid_2d({-1.0f, -2.0f}, 0.25f, 12, 10, 1 << 21);  // covers [-1, 2] x [-2, 0.5]
  std::uniform_real_distribution<float> ux(-1.0f, 1.0f), uz(-2.0f, -0.5f);  // some cells empty
  std::vector<Vec2> p;
  for (int i = 0; i < 1500; ++i) p.push_back({ux(rng), uz(rng)});
  for (int i = 0; i <= 8; ++i) p.push_back({-1.0f + 0.25f * i, -2.0f + 0.25f * i});  // on borders
  p.push_back({-1.0f, -2.0f});   // grid corner
  p.push_back({2.0f, 0.5f});     // far edge (clamped into the last cell)
  p.push_back({-1.05f, -2.1f});  // just outside (clamped into the first cell)
  HostGrid grid;
  grid.build(g, p.data(), int(p.size()));
  const std::vector<Vec2> sorted = reorder(p, grid.order);
  // every cell range holds exactly the particles of that cell
  for (int c = 0; c < g.num_buckets(); ++c)
    for (int k = grid.cell_start[size_t(c)]; k < grid.cell_end[size_t(c)]; ++k)
      ASSERT_EQ(g.bucket_of(sorted[size_t(k)]), c);
  int empty = 0;
  for (int c = 0; c < g.num_buckets(); ++c) empty += grid.cell_start[size_t(c)] == grid.cell_end[size_t(c)];
  EXPECT_GT(empty, 10);  // the upper part of the grid holds no point

  const GridView2D view{g, grid.cell_start.data(), grid.cell_end.data()};
  const float R = 0.25f;
  for (size_t i = 0; i < sorted.size(); ++i) {
    std::set<int> found, expected;
    for_each_neighbor(view, sorted.data(), sorted[i], R, [&](int j, Vec2 d, float r2) {
      EXPECT_FLOAT_EQ(r2, length2(d));
      EXPECT_TRUE(found.insert(j).second) << "neighbour reported twice";
    });
    for (size_t j = 0; j < sorted.size(); ++j)
      if (length2(sorted[i] - sorted[j]) < R * R) expected.insert(int(j));
    ASSERT_EQ(found, expected) << "particle " << i;
  }
}

TEST(NeighborSearch, ThreeDEqualsBruteForce) {
  std::mt19937 rng(11);
  const GridGeom3D g = make_grid_3d({0.0f, 0.0f, 0.0f}, 0.1f, 8, 6, 7, 1 << 21);
  std::uniform_real_distribution<float> u(0.0f, 0.8f), uy(0.0f, 0.3f);
  std::vector<Vec3> p;
  for (int i = 0; i < 2000; ++i) p.push_back({u(rng), uy(rng), u(rng) * 0.875f});
  for (int i = 0; i <= 6; ++i) p.push_back({0.1f * i, 0.1f * i, 0.1f * i});  // on cell corners
  p.push_back({0.8f, 0.6f, 0.7f});     // far corner of the grid
  p.push_back({-0.01f, 0.65f, 0.3f});  // outside, clamped
  HostGrid grid;
  grid.build(g, p.data(), int(p.size()));
  const std::vector<Vec3> sorted = reorder(p, grid.order);
  // stable: within a cell, the original order is kept
  for (int c = 0; c < g.num_buckets(); ++c)
    for (int k = grid.cell_start[size_t(c)] + 1; k < grid.cell_end[size_t(c)]; ++k)
      ASSERT_LT(grid.order[size_t(k - 1)], grid.order[size_t(k)]);
  const GridView3D view{g, grid.cell_start.data(), grid.cell_end.data()};
  const float R = 0.1f;
  for (size_t i = 0; i < sorted.size(); ++i) {
    std::set<int> found, expected;
    for_each_neighbor(view, sorted.data(), sorted[i], R,
                      [&](int j, Vec3, float) { EXPECT_TRUE(found.insert(j).second); });
    for (size_t j = 0; j < sorted.size(); ++j)
      if (length2(sorted[i] - sorted[j]) < R * R) expected.insert(int(j));
    ASSERT_EQ(found, expected) << "particle " << i;
  }
}

// ---- tables smaller than the domain ----
// The neighbour grids' tables (grid.h, grid.cpp): their size follows the particles, not the
// domain. Far cells share buckets, and the walks still find exactly the brute-force neighbours on
// sparse, clustered and far-apart particles, positions far outside the grid included. A domain
// that the old dense grid refused for its cell count runs, and moves as the same water in a small
// domain does.

namespace {

// Neighbours of every point by the grid walk equal the brute-force ones (each found once), and
// the number of buckets that hold particles of more than one cell (so the test exercises the
// sharing of buckets).
template <class Geom, class View, class P>
int expect_walk_equals_brute_force(const Geom& g, const std::vector<P>& p, float R) {
  HostGrid grid;
  grid.build(g, p.data(), int(p.size()));
  const std::vector<P> sorted = reorder(p, grid.order);
  const View view{g, grid.cell_start.data(), grid.cell_end.data()};
  for (size_t i = 0; i < sorted.size(); ++i) {
    std::set<int> found, expected;
    for_each_neighbor(view, sorted.data(), sorted[i], R, [&](int j, auto, float) {
      EXPECT_TRUE(found.insert(j).second) << "neighbour reported twice";
    });
    for (size_t j = 0; j < sorted.size(); ++j)
      if (length2(sorted[i] - sorted[j]) < R * R) expected.insert(int(j));
    EXPECT_EQ(found, expected) << "point " << i;
    if (found != expected) break;
  }
  std::map<int, std::set<long long>> cells_of_bucket;
  for (const P& q : p) {
    long long cell;
    if constexpr (sizeof(P) == sizeof(Vec3))
      cell = (long long)(g.cz(q.z) * (long long)g.ny + g.cy(q.y)) * g.nx + g.cx(q.x);
    else
      cell = (long long)g.cz(q.z) * g.nx + g.cx(q.x);
    cells_of_bucket[g.bucket_of(q)].insert(cell);
  }
  int shared = 0;
  for (const auto& kv : cells_of_bucket) shared += kv.second.size() > 1;
  return shared;
}

}  // namespace

TEST(GridTable, DenseWhereTheDomainFits) {
  const GridGeom3D g = make_grid_3d({0, 0, 0}, 0.1f, 8, 6, 7, 1 << 21);
  EXPECT_EQ(g.tx, 8);
  EXPECT_EQ(g.ty, 6);
  EXPECT_EQ(g.tz, 7);
  EXPECT_EQ(g.num_buckets(), 8 * 6 * 7);
  for (int z = 0; z < 7; ++z)
    for (int y = 0; y < 6; ++y)
      for (int x = 0; x < 8; ++x) ASSERT_EQ(g.bucket(x, y, z), (z * 6 + y) * 8 + x);
  const GridGeom2D g2 = make_grid_2d({0, 0}, 0.1f, 12, 10, 1 << 21);
  EXPECT_EQ(g2.num_buckets(), 120);
}

// block_cell's q-th cell is for_each_cell's q-th, for blocks inside the grid, clamped at its
// corners and edges, and in a table that wraps (shared buckets).
TEST(GridTable, BlockCellFollowsForEachCellsOrder) {
  for (const long long buckets : {1LL << 21, 64LL}) {
    const GridGeom3D g = make_grid_3d({0, 0, 0}, 0.1f, 9, 5, 7, buckets);
    for (const Vec3 p : {Vec3{0.45f, 0.25f, 0.35f}, Vec3{0.0f, 0.0f, 0.0f},
                         Vec3{0.89f, 0.49f, 0.69f}, Vec3{0.05f, 0.3f, 0.69f}}) {
      const CellBlock3D b = neighbor_block(g, p);
      std::vector<int> walked;
      for_each_cell(g, b, [&](int c) { walked.push_back(c); });
      ASSERT_EQ(int(walked.size()), block_cells(b));
      for (int q = 0; q < block_cells(b); ++q)
        EXPECT_EQ(block_cell(g, b, q), walked[size_t(q)]) << "cell " << q << ", " << buckets;
    }
  }
}

// A wide, shallow domain keeps its whole depth and wraps along x and z only; the table holds at
// most the budget, with the largest cap that fits; no axis has fewer than 3 buckets.
TEST(GridTable, WideShallowDomainWrapsAlongItsLongAxes) {
  const long long budget = 1 << 21;
  const GridGeom3D g = make_grid_3d({0, 0, 0}, 0.1f, 10000, 100, 10000, budget);
  EXPECT_EQ(g.ty, 100);
  EXPECT_EQ(g.tx, g.tz);
  EXPECT_LE((long long)g.num_buckets(), budget);
  EXPECT_GT(100ll * (g.tx + 1) * (g.tx + 1), budget);
  const GridGeom3D tiny = make_grid_3d({0, 0, 0}, 0.1f, 1000, 2, 1000, 10);
  EXPECT_EQ(tiny.tx, 3);
  EXPECT_EQ(tiny.ty, 2);  // an axis of fewer than 3 cells keeps them all
  EXPECT_EQ(tiny.tz, 3);
  const GridGeom2D g2 = make_grid_2d({0, 0}, 1.0f, 100000, 50, 4096);
  EXPECT_EQ(g2.tz, 50);
  EXPECT_EQ(g2.tx, 81);  // 81 * 50 = 4050 <= 4096 < 82 * 50
}

// Clusters far apart in a domain of 10^10 cells (a kilometre square, 5 m deep, at 0.1 m), a
// sparse spray between them, and points far outside the domain, over a table of 4096 buckets.
TEST(GridTable, ThreeDWalkEqualsBruteForceOnClustersFarApart) {
  const GridGeom3D g = make_grid_3d({-500.0f, 0.0f, -500.0f}, 0.1f, 10000, 50, 10000, 4096);
  ASSERT_LT(g.tx, g.nx);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> wide(-500.0f, 500.0f), deep(0.0f, 5.0f), local(-0.25f, 0.25f);
  std::vector<Vec3> p;
  for (int k = 0; k < 12; ++k) {
    const Vec3 c{wide(rng), 1.0f + 3.0f * deep(rng) / 5.0f, wide(rng)};
    for (int i = 0; i < 150; ++i) p.push_back({c.x + local(rng), c.y + local(rng), c.z + local(rng)});
  }
  // two clusters whose cells fall in the same buckets: the second is the first moved by one
  // table period along x and z
  const Vec3 c0{12.34f, 2.0f, -56.7f};
  for (int i = 0; i < 150; ++i) {
    const Vec3 d{local(rng), local(rng), local(rng)};
    p.push_back(c0 + d);
    p.push_back(c0 + d + Vec3{0.1f * float(g.tx), 0.0f, 0.1f * float(g.tz)});
  }
  for (int i = 0; i < 400; ++i) p.push_back({wide(rng), deep(rng), wide(rng)});
  const float big = 1e30f, inf = std::numeric_limits<float>::infinity();
  p.push_back({big, big, big});  // far outside: two at the same place are neighbours
  p.push_back({big, big, big});
  p.push_back({-1e9f, 2.0f, 3e9f});
  p.push_back({-inf, 0.0f, inf});
  p.push_back({std::nanf(""), 1.0f, 1.0f});
  EXPECT_GT((expect_walk_equals_brute_force<GridGeom3D, GridView3D>(g, p, 0.1f)), 10);
}

TEST(GridTable, TwoDWalkEqualsBruteForceOnClustersFarApart) {
  const GridGeom2D g = make_grid_2d({-500.0f, -500.0f}, 0.4f, 2500, 2500, 2048);
  ASSERT_LT(g.tx, g.nx);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> wide(-500.0f, 500.0f), local(-1.0f, 1.0f);
  std::vector<Vec2> p;
  for (int k = 0; k < 10; ++k) {
    const Vec2 c{wide(rng), wide(rng)};
    for (int i = 0; i < 200; ++i) p.push_back({c.x + local(rng), c.z + local(rng)});
  }
  for (int i = 0; i < 500; ++i) p.push_back({wide(rng), wide(rng)});
  p.push_back({3e9f, -3e9f});
  p.push_back({3e9f, -3e9f});
  p.push_back({std::nanf(""), 0.0f});
  EXPECT_GT((expect_walk_equals_brute_force<GridGeom2D, GridView2D>(g, p, 0.4f)), 10);
}

namespace {
Scene drop_scene(float half_width) {
  Scene s;
  s.name = "grid_table_drop";
  s.domain_min = {-half_width, 0.0f, -half_width};
  s.domain_max = {half_width, 2.0f, half_width};
  s.terrain.type = TerrainDesc::Type::Flat;
  s.terrain.height = 0.0f;
  s.params.spacing_2d = 1.0f;  // no 2D water
  s.params.spacing_3d = 0.05f;
  Water3D w;
  w.shape = Water3D::Shape::Block;
  w.min = {-0.2f, 0.3f, -0.2f};
  w.max = {0.2f, 0.7f, 0.2f};
  w.velocity = {0.5f, 0.0f, -0.25f};
  s.water_3d.push_back(w);
  return s;
}

// The largest |a_f - b_f| over the fields f, particles matched by id.
using Fields = std::initializer_list<std::pair<const std::vector<float>*, const std::vector<float>*>>;
double largest_difference(const std::vector<int>& ida, const std::vector<int>& idb, Fields fields) {
  EXPECT_EQ(ida.size(), idb.size());
  std::map<int, size_t> at;
  for (size_t i = 0; i < idb.size(); ++i) at[idb[i]] = i;
  double worst = 0.0;
  for (size_t i = 0; i < ida.size(); ++i) {
    const size_t k = at.at(ida[i]);
    for (const auto& f : fields) worst = std::max(worst, std::fabs(double((*f.first)[i]) - (*f.second)[k]));
  }
  return worst;
}
}  // namespace

// A block of 3D water falling in a kilometre-wide domain: 10^4 x 40 x 10^4 = 4e9 cells of 0.05 m,
// refused before ("at most 2e8"), now a table of 2^21 buckets. It moves as the same block in a
// 4 m domain does (the walls are out of reach for these steps): the grids differ only in the
// order of the sums.
TEST(GridTable, KilometreDomainRefusedForItsCellsNowRunsAsASmallOne) {
  Solver big(drop_scene(500.0f), "cpu"), small(drop_scene(2.0f), "cpu");
  ASSERT_EQ(big.counters().n3d, 512);
  big.run(60);
  small.run(60);
  const Snapshot a = big.snapshot(), b = small.snapshot();
  const double worst = largest_difference(a.id3, b.id3, {{&a.x3, &b.x3}, {&a.y3, &b.y3}, {&a.z3, &b.z3}});
  double ymin = 1e9, ymean = 0.0, xmean = 0.0;
  for (size_t i = 0; i < a.id3.size(); ++i) {
    ymin = std::min(ymin, double(a.y3[i]));
    ymean += a.y3[i] / double(a.y3.size());
    xmean += a.x3[i] / double(a.x3.size());
  }
  std::printf("kilometre vs 4 m domain after 60 steps: largest position difference %.3g m\n", worst);
  EXPECT_LT(worst, 1e-3);
  EXPECT_GE(ymin, 0.0);
  EXPECT_LT(ymean, 0.5) << "the block did not fall";
  EXPECT_GT(xmean, 0.0) << "the block lost its drift along x";
}

// Domain limits are named: an axis of more than 2^30 cells, and float positions too coarse for
// the spacing far from the origin.
TEST(GridTable, DomainLimitsAreNamed) {
  Scene s = drop_scene(1.0f);
  s.domain_min = {1.0e6f, 0.0f, 0.0f};
  s.domain_max = {1.0e6f + 2.0f, 2.0f, 2.0f};
  s.water_3d[0].min = {1.0e6f + 0.5f, 0.3f, 0.5f};
  s.water_3d[0].max = {1.0e6f + 0.9f, 0.7f, 0.9f};
  swsph_test::expect_error([&] { Solver bad(s, "cpu"); }, "more than a thousandth of spacing");
  Scene w = drop_scene(1.0f);
  w.domain_min = {-3.0e7f, 0.0f, -1.0f};
  w.domain_max = {3.0e7f, 2.0f, 1.0f};
  w.params.spacing_3d = 0.02f;
  w.params.spacing_2d = 100.0f;
  swsph_test::expect_error([&] { Solver bad(w, "cpu"); }, "grid cells along one axis (at most 2^30)");
}

// The dam break of scenes/dam_break_2d.json with tables of 64 buckets (the 2D grid's 8 x 8 instead
// of one bucket a cell) follows the dense grid: every particle's position and depth within 1 mm
// (2% of the spacing) after 200 steps of the dam break's bore.
TEST(GridTable, SharedBucketsFollowTheDenseGrid) {
  Scene dense = load_scene(swsph_test::scene_path("dam_break_2d.json"));
  // Without splitting: whether a particle splits is a threshold on its support, which the
  // tables' different summation orders move by rounding, and a split particle has no partner.
  dense.params.split_ratio_2d = 0.0f;
  Scene shared = dense;
  shared.params.grid_buckets = 64;
  Solver a(dense, "cpu"), b(shared, "cpu");
  a.run(200);
  b.run(200);
  const Snapshot sa = a.snapshot(), sb = b.snapshot();
  const double worst = largest_difference(sa.id2, sb.id2,
                                          {{&sa.x2, &sb.x2}, {&sa.z2, &sb.z2}, {&sa.depth2, &sb.depth2}});
  double moved = 0.0, mass_a = 0.0, mass_b = 0.0;
  for (size_t i = 0; i < sa.id2.size(); ++i) {
    moved = std::max(moved, std::fabs(double(sa.vx2[i])));
    mass_a += sa.mass2[i];
    mass_b += sb.mass2[i];
  }
  std::printf("dam break, 64-bucket tables vs dense, 200 steps: largest difference %.3g m\n", worst);
  EXPECT_GT(moved, 0.5) << "the dam did not break";
  EXPECT_LT(worst, 1e-3);  // measured 1.9e-4: the order of the sums differs, the flow does not
  EXPECT_EQ(mass_a, mass_b);
}

// ---- 2D cells finer than the support, walked row by row ----
// A 2D grid of cells R / k (cells_per_support_2d = k) walks max_rings = k rings. Its walks take
// a row of cells as one range (grid.h, for_each_row_run, over the contiguous ranges of a 2D table)
// and trim each row's ends to the cells that can hold a hit. Whatever k, on a dense table and on
// one that wraps, they find exactly the brute-force neighbours, and in the order of a walk of
// every cell of the block (for_each_cell, z then x, ascending index): the order the sums of
// reduce.h rank.

namespace {
// The hits of a walk of every cell of the block within Rs of p, in its order: within Rs and
// passing hit(j, r^2).
template <class Hit>
std::vector<int> cell_by_cell(const GridView2D& v, const std::vector<Vec2>& x, Vec2 p, float Rs,
                              Hit&& hit) {
  std::vector<int> out;
  for_each_cell(v.g, neighbor_block_within(v.g, p, Rs), [&](int c) {
    for (int j = v.cell_start[c]; j < v.cell_end[c]; ++j) {
      const float r2 = length2(p - x[size_t(j)]);
      if (r2 < Rs * Rs && hit(j, r2)) out.push_back(j);
    }
  });
  return out;
}

void expect_fine_walks_equal_brute_force(const GridGeom2D& g, const std::vector<Vec2>& p, float R,
                                         const char* what) {
  SCOPED_TRACE(what);
  HostGrid grid;
  grid.build(g, p.data(), int(p.size()));
  const std::vector<Vec2> x = reorder(p, grid.order);
  const int nc = g.num_buckets(), n = int(x.size());
  // contiguous ranges: every bucket's, the empty ones where the next one starts
  ASSERT_EQ(grid.cell_start[0], 0);
  for (int b = 0; b + 1 < nc; ++b)
    ASSERT_EQ(grid.cell_end[size_t(b)], grid.cell_start[size_t(b + 1)]);
  ASSERT_EQ(grid.cell_end[size_t(nc - 1)], n);
  // supports between R / 2 and R, and each bucket's largest (the GPU's reach)
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> share(0.5f, 1.0f);
  std::vector<float> support(static_cast<size_t>(n)), reach(static_cast<size_t>(nc), 0.0f);
  for (int j = 0; j < n; ++j) support[size_t(j)] = R * share(rng);
  GridView2D v{g, grid.cell_start.data(), grid.cell_end.data()};
  for (int b = 0; b < nc; ++b) reach[size_t(b)] = bucket_reach(v, support.data(), b);
  int pairs = 0;
  for (int i = 0; i < n; ++i) {
    const Vec2 q = x[size_t(i)];
    std::vector<int> fixed, near;
    for_each_neighbor(v, x.data(), q, R, [&](int j, Vec2, float) { fixed.push_back(j); });
    std::vector<int> brute;
    for (int j = 0; j < n; ++j)
      if (length2(q - x[size_t(j)]) < R * R) brute.push_back(j);
    std::vector<int> as_set = fixed;
    std::sort(as_set.begin(), as_set.end());
    ASSERT_EQ(as_set, brute) << "point " << i;
    ASSERT_EQ(fixed, cell_by_cell(v, x, q, R, [](int, float) { return true; })) << "point " << i;
    // the variable support's pairs, r < max(R_i, R_j), with the reach trim
    const float Ri = support[size_t(i)];
    auto pair = [&](int j, float r2) {
      return r2 < Ri * Ri || r2 < support[size_t(j)] * support[size_t(j)];
    };
    GridView2D vr = v;
    vr.reach = reach.data();
    for_each_neighbor_near(vr, x.data(), q, R, Ri, pair,
                           [&](int j, Vec2, float) { near.push_back(j); });
    std::vector<int> brute_pairs;
    for (int j = 0; j < n; ++j)
      if (pair(j, length2(q - x[size_t(j)]))) brute_pairs.push_back(j);
    as_set = near;
    std::sort(as_set.begin(), as_set.end());
    ASSERT_EQ(as_set, brute_pairs) << "point " << i;
    ASSERT_EQ(near, cell_by_cell(v, x, q, R, pair)) << "point " << i;
    pairs += int(fixed.size());
  }
  EXPECT_GT(pairs, 4 * n);  // the points have neighbours
}

std::vector<Vec2> clusters_and_spray(float half, int clusters, int per_cluster, float spread,
                                     unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> wide(-half, half), local(-spread, spread);
  std::vector<Vec2> p;
  for (int k = 0; k < clusters; ++k) {
    const Vec2 c{wide(rng), wide(rng)};
    for (int i = 0; i < per_cluster; ++i) p.push_back({c.x + local(rng), c.z + local(rng)});
  }
  for (int i = 0; i < 200; ++i) p.push_back({wide(rng), wide(rng)});
  return p;
}
}  // namespace

TEST(NeighborSearch, FinerCellsWalkedByRowsEqualBruteForceInTheCellOrder) {
  const float R = 0.4f;
  for (int k = 1; k <= 4; ++k) {
    const float cell = R / float(k);
    // dense: a 6 m square, points on and beyond its edges and on cell borders
    const int n_dense = int(std::ceil(6.0f / cell));
    const GridGeom2D dense = make_grid_2d({-3.0f, -3.0f}, cell, n_dense, n_dense, 1 << 21, k);
    ASSERT_EQ(dense.tx, dense.nx);
    std::vector<Vec2> p = clusters_and_spray(2.5f, 6, 150, 0.6f, 40u + unsigned(k));
    for (int i = 0; i <= 12; ++i) p.push_back({-3.0f + cell * float(i), -3.0f + cell * float(i)});
    p.push_back({-3.2f, 0.0f});
    p.push_back({3.5f, 3.5f});
    expect_fine_walks_equal_brute_force(dense, p, R, ("dense, k = " + std::to_string(k)).c_str());
    // wrapped: a kilometre square over a table of 4096 buckets; rows cross the table's edge
    const int n_wide = int(1000.0f / cell);
    const GridGeom2D wrapped = make_grid_2d({-500.0f, -500.0f}, cell, n_wide, n_wide, 4096, k);
    ASSERT_LT(wrapped.tx, wrapped.nx);
    ASSERT_GE(wrapped.tx, 2 * k + 1);
    std::vector<Vec2> q = clusters_and_spray(500.0f, 8, 120, 0.8f, 60u + unsigned(k));
    // a cluster on the table's seam along x (cells tx - 1 and tx, buckets tx - 1 and 0)
    const float seam = -500.0f + cell * float(wrapped.tx);
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> local(-0.8f, 0.8f);
    for (int i = 0; i < 150; ++i) q.push_back({seam + local(rng), 10.0f + local(rng)});
    expect_fine_walks_equal_brute_force(wrapped, q, R,
                                        ("wrapped, k = " + std::to_string(k)).c_str());
  }
}

// The dam break on cells of R0 / 2, R0 / 3 and R0 / 4 moves as on cells of R0: only the order of
// the neighbour sums differs (the measured differences are printed).
TEST(NeighborSearch, FinerTwoDCellsRunTheSameFlow) {
  Scene base = load_scene(swsph_test::scene_path("dam_break_2d.json"));
  base.params.split_ratio_2d = 0.0f;  // (a split is a threshold on the support: see above)
  Solver a(base, "cpu");
  a.run(200);
  const Snapshot sa = a.snapshot();
  for (int k = 2; k <= 4; ++k) {
    Scene fine = base;
    fine.params.cells_per_support_2d = k;
    Solver b(fine, "cpu");
    b.run(200);
    const Snapshot sb = b.snapshot();
    const double worst = largest_difference(
        sa.id2, sb.id2, {{&sa.x2, &sb.x2}, {&sa.z2, &sb.z2}, {&sa.depth2, &sb.depth2}});
    std::printf("dam break, cells of R0 / %d vs R0, 200 steps: largest difference %.3g m\n", k,
                worst);
    EXPECT_LT(worst, 1e-3) << "k = " << k;
  }
}

// The rings a 2D walk may take cover the largest support on every cell, a bound a hair above a
// whole number of cells included (taken as that number: setup.cpp).
TEST(NeighborSearch, RingsCoverTheLargestSupportOnEveryCell) {
  Scene s = load_scene(swsph_test::scene_path("dam_break_2d.json"));
  s.params.split_ratio_2d = 0.0f;  // (it must lie below smoothing_max_2d)
  for (int k = 1; k <= 4; ++k)
    for (float smax : {1.0f, 1.25f, 1.50003f, 1.99999f, 2.0f, 2.00004f, 3.3f}) {
      s.params.cells_per_support_2d = k;
      s.params.smoothing_max_2d = smax;
      const SimConst c = make_sim_const(s);
      EXPECT_GE(float(c.grid2d.max_rings) * c.grid2d.cell * (1.0f + 1e-6f), c.support_max_2d)
          << "cells of R0 / " << k << ", smoothing_max_2d " << smax;
      EXPECT_LE(c.support_max_2d, smax * c.support_2d * (1.0f + 1e-6f));
      EXPECT_GE(c.support_max_2d, (smax - 1e-4f) * c.support_2d);
    }
}
