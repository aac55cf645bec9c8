// Sort-by-cell neighbour search (grid.h + host_grid.h) equals brute force on random points,
// including empty cells, points exactly on cell borders and points at or beyond the grid's edge.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>
#include <vector>

#include "core/host_grid.h"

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
  const GridGeom2D g{{-1.0f, -2.0f}, 0.25f, 12, 10};  // covers [-1, 2] x [-2, 0.5]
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
  for (int c = 0; c < g.num_cells(); ++c)
    for (int k = grid.cell_start[size_t(c)]; k < grid.cell_end[size_t(c)]; ++k)
      ASSERT_EQ(g.cell_of(sorted[size_t(k)]), c);
  int empty = 0;
  for (int c = 0; c < g.num_cells(); ++c) empty += grid.cell_start[size_t(c)] == grid.cell_end[size_t(c)];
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
  const GridGeom3D g{{0.0f, 0.0f, 0.0f}, 0.1f, 8, 6, 7};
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
  for (int c = 0; c < g.num_cells(); ++c)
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
