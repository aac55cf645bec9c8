// VDB frames (built where OpenVDB is found): the level set written for a still pool and for a ball
// of 3D water, read back with OpenVDB itself, has its zero crossing where the water's surface is.
#include <gtest/gtest.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>

#include <cmath>
#include <string>

#include "swsph/swsph.hpp"
#include "test_util.h"

using namespace swsph;

namespace {
openvdb::FloatGrid::Ptr read_surface(const std::string& path) {
  openvdb::initialize();
  openvdb::io::File f(path);
  f.open();
  openvdb::GridBase::Ptr base = f.readGrid("surface");
  f.close();
  return openvdb::gridPtrCast<openvdb::FloatGrid>(base);
}

// The first y (or x) along a line from a (inside) to b where the signed distance turns positive,
// refined to 1/20 of a voxel.
double crossing(const openvdb::FloatGrid& g, openvdb::Vec3R a, openvdb::Vec3R b) {
  openvdb::tools::GridSampler<openvdb::FloatGrid, openvdb::tools::BoxSampler> s(g);
  const int n = 2000;
  for (int k = 0; k <= n; ++k) {
    const openvdb::Vec3R p = a + (b - a) * (double(k) / n);
    if (s.wsSample(p) > 0) return (p - a).length();
  }
  return -1;
}

Scene box_scene() {
  Scene s;
  s.name = "vdb test";
  s.domain_min = {0, -0.5f, 0};
  s.domain_max = {1, 1, 1};
  s.params.spacing_2d = 0.05f;
  s.params.spacing_3d = 0.04f;
  return s;
}
}  // namespace

TEST(VdbFrames, StillPoolSurfaceIsAtTheWaterHeight) {
  Scene s = box_scene();
  s.water_2d.push_back(swsph_test::water_rectangle(0, 0, 1, 1, 0.3f));
  s.params.max_particles_3d = 0;
  Solver solver(s, "cpu");
  const Snapshot snap = solver.snapshot();
  const std::string path = testing::TempDir() + "/pool.vdb";
  write_vdb(path, snap, s.params);
  const openvdb::FloatGrid::Ptr g = read_surface(path);
  ASSERT_TRUE(g);
  EXPECT_EQ(g->getGridClass(), openvdb::GRID_LEVEL_SET);
  const double voxel = vdb_voxel_size(s.params);
  EXPECT_NEAR(g->voxelSize()[0], voxel, 1e-9);
  EXPECT_EQ(g->metaValue<int64_t>("step"), 0);
  // the surface height of the particles in the middle of the pool (flat terrain at 0)
  double surface = 0;
  int n = 0;
  for (size_t i = 0; i < snap.x2.size(); ++i)
    if (std::abs(snap.x2[i] - 0.5f) < 0.2f && std::abs(snap.z2[i] - 0.5f) < 0.2f) {
      surface += snap.y2[i];
      ++n;
    }
  ASSERT_GT(n, 10);
  surface /= n;
  for (double x : {0.3, 0.5, 0.7}) {
    const double up = crossing(*g, {x, 0.05, 0.5}, {x, 0.8, 0.5});
    EXPECT_NEAR(0.05 + up, surface, 1.5 * voxel) << "x = " << x;
  }
}

TEST(VdbFrames, BallOf3DWaterHasItsRadius) {
  Scene s = box_scene();
  Water3D b;
  b.shape = Water3D::Shape::Sphere;
  b.center = {0.5f, 0.5f, 0.5f};
  b.radius = 0.2f;
  s.water_3d.push_back(b);
  Solver solver(s, "cpu");
  const Snapshot snap = solver.snapshot();
  ASSERT_GT(snap.x3.size(), 400u);
  const std::string path = testing::TempDir() + "/ball.vdb";
  write_vdb(path, snap, s.params);
  const openvdb::FloatGrid::Ptr g = read_surface(path);
  const double voxel = vdb_voxel_size(s.params);
  // the outermost centres lie within half a spacing inside R; their spheres reach one spacing out
  for (const openvdb::Vec3R dir : {openvdb::Vec3R(1, 0, 0), openvdb::Vec3R(0, 1, 0), openvdb::Vec3R(0, 0, -1)}) {
    const openvdb::Vec3R c(0.5, 0.5, 0.5);
    const double r = crossing(*g, c, c + 0.45 * dir);
    EXPECT_GT(r, 0.2 - 0.5 * s.params.spacing_3d) << dir;
    EXPECT_LT(r, 0.2 + s.params.spacing_3d + voxel) << dir;
  }
}

TEST(VdbFrames, RunWritesVdbFramesListedInTheManifest) {
  const Scene s = load_scene(std::string(SWSPH_SOURCE_DIR) + "/scenes/paper_scene3.json");
  Solver solver(s, "cpu");
  const std::string dir = testing::TempDir() + "/vdb_series";
  FrameSeries frames(dir, s, {"vdb"}, false);
  frames.write(0, solver.snapshot(), solver.counters());
  solver.run(5);
  frames.write(5, solver.snapshot(), solver.counters());
  EXPECT_EQ(frames.frames_written(), 2);
  const openvdb::FloatGrid::Ptr g = read_surface(dir + "/frame_000005.vdb");
  EXPECT_GT(g->activeVoxelCount(), 1000u);
  EXPECT_EQ(g->metaValue<int64_t>("step"), 5);
}
