// Sources, sinks and emitters (src/core/sources.h): the water they add and remove, counted; the
// emitter's lattice, rate and velocity; capacity; bad calls refused with nothing changed; saved
// and restored bit for bit; mass accounted in the conserving mode with coupling.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <set>
#include <string>

#include "swsph/solver.hpp"
#include "test_util.h"

using namespace swsph;
using swsph_test::expect_error;
using swsph_test::total_mass;

namespace {

// A 2 m x 2 m pool of still water 0.2 m deep (spacing 0.05), flat floor, 3D domain 1 m high.
Scene pool(float depth = 0.2f) {
  Scene s;
  s.name = "sources_pool";
  s.domain_min = {0.0f, 0.0f, 0.0f};
  s.domain_max = {2.0f, 1.0f, 2.0f};
  s.terrain.type = TerrainDesc::Type::Flat;
  s.terrain.height = 0.0f;
  s.params.spacing_2d = 0.05f;
  s.params.spacing_3d = 0.025f;
  s.params.mass_mode = MassMode::Conserve;
  s.water_2d.push_back(swsph_test::water_rectangle(0.0f, 0.0f, 2.0f, 2.0f, depth));
  return s;
}

double mass_2d(const Solver& sv) {
  double m = 0.0;
  for (float v : sv.snapshot().mass2) m += v;
  return m;
}

}  // namespace

// A source over wet water adds rho0 q per second, within the lattice's count of the disc; the
// layer's mass grows by exactly what the counter says.
TEST(Sources, SourceFillsThePoolAtItsRate) {
  Scene s = pool();
  s.params.max_particles_3d = 0;  // 2D only
  Solver sv(s, "cpu");
  const double m0 = mass_2d(sv);
  Source2D q;
  q.center_x = q.center_z = 1.0f;
  q.radius = 0.3f;
  q.rate = 0.01f;  // m^3/s
  EXPECT_EQ(sv.add_source_2d(q), 0);
  sv.run(200);  // 1 s
  const Counters c = sv.counters();
  const double expected = 1000.0 * 0.01 * 1.0;  // kg
  std::printf("source: added %.4f kg (nominal %.4f), layer gained %.4f kg\n", c.mass_added_2d,
              expected, mass_2d(sv) - m0);
  EXPECT_NEAR(c.mass_added_2d, expected, 0.05 * expected);
  EXPECT_NEAR(mass_2d(sv) - m0, c.mass_added_2d, 1e-5 * m0);
  EXPECT_EQ(c.mass_removed_2d, 0.0);
  // turned off: nothing more
  q.enabled = false;
  sv.set_source_2d(0, q);
  sv.run(20);
  EXPECT_EQ(sv.counters().mass_added_2d, c.mass_added_2d);
}

// A sink drains its disc down to the floor of 1 mm and stops there; the layer loses what the
// counter says.
TEST(Sources, SinkDrainsToTheFloorAndCountsIt) {
  Scene s = pool(0.02f);
  s.params.max_particles_3d = 0;
  Solver sv(s, "cpu");
  const double m0 = mass_2d(sv);
  Source2D q;
  q.center_x = q.center_z = 1.0f;
  q.radius = 0.4f;
  q.rate = -0.05f;
  sv.add_source_2d(q);
  sv.run(400);
  const Counters c = sv.counters();
  const Snapshot snap = sv.snapshot();
  const float floor = 1e-3f * 1000.0f * 0.05f * 0.05f;  // about: 1 mm over a lattice cell
  float least = 1e30f;
  for (size_t i = 0; i < snap.mass2.size(); ++i) least = std::min(least, snap.mass2[i]);
  std::printf("sink: removed %.4f kg of %.4f, least particle mass %.3g kg\n", c.mass_removed_2d,
              m0, least);
  EXPECT_GT(c.mass_removed_2d, 0.1 * m0);
  EXPECT_GT(least, 0.5f * floor);
  EXPECT_NEAR(m0 - mass_2d(sv), c.mass_removed_2d, 1e-5 * m0);
}

// A nozzle sends one layer of its disc's lattice per spacing travelled: 13 points for a radius of
// two spacings, 40 layers a second at 1 m/s and 0.025 m; each at the nozzle velocity, new ids.
TEST(Sources, EmitterSendsItsLatticeAtItsRate) {
  Scene s = pool();
  s.params.max_particles_3d = 20000;
  Solver sv(s, "cpu");
  Emitter3D e;
  e.position[0] = 0.3f;
  e.position[1] = 0.6f;
  e.position[2] = 1.0f;
  e.direction[0] = 2.0f;  // any length
  e.direction[1] = 0.0f;
  e.direction[2] = 0.0f;
  e.speed = 1.0f;
  e.radius = 0.05f;
  EXPECT_EQ(sv.add_emitter(e), 0);
  sv.run(100);  // 0.5 s: 20 layers
  const Counters c = sv.counters();
  EXPECT_EQ(c.emitted, 20 * 13);
  EXPECT_EQ(c.n3d + c.deleted - c.spawned, 20 * 13);  // the first layers have landed in the pool
  EXPECT_EQ(c.refused_emissions, 0);
  const double volume = double(c.emitted) * 0.025 * 0.025 * 0.025;
  const double nominal = 3.14159265358979 * 0.05 * 0.05 * 1.0 * 0.5;
  EXPECT_NEAR(volume, nominal, 0.1 * nominal);
  const Snapshot snap = sv.snapshot();
  std::set<int> ids(snap.id3.begin(), snap.id3.end());
  EXPECT_EQ(ids.size(), snap.id3.size());
  // the newest layer has just left the nozzle at its velocity (gravity has acted one step)
  int fresh = 0;
  for (size_t i = 0; i < snap.x3.size(); ++i)
    if (snap.x3[i] < 0.3f + 0.015f) {  // one step (5 mm) out; the layer before is 25 mm further
      ++fresh;
      EXPECT_NEAR(snap.vx3[i], 1.0f, 1e-3f);
      EXPECT_NEAR(snap.vy3[i], -9.81f * 0.005f, 0.005f);
    }
  EXPECT_EQ(fresh, 13);
}

// Beyond the capacity the layers are refused and counted; turned off, the emitter sends nothing.
TEST(Sources, EmitterBeyondCapacityIsCounted) {
  Scene s = pool();
  s.params.max_particles_3d = 100;
  Solver sv(s, "cpu");
  Emitter3D e;
  e.position[0] = e.position[2] = 1.0f;
  e.position[1] = 0.5f;
  e.direction[1] = 1.0f;  // up: nothing lands in these steps
  e.speed = 2.0f;
  e.radius = 0.05f;
  sv.add_emitter(e);
  sv.run(40);  // 0.2 s at 80 layers/s: 16 layers of 13, 100 fit
  Counters c = sv.counters();
  EXPECT_EQ(c.n3d, 100);
  EXPECT_EQ(c.emitted, 100);
  EXPECT_EQ(c.refused_emissions, 16 * 13 - 100);
  e.enabled = false;
  sv.set_emitter(0, e);
  sv.run(10);
  EXPECT_EQ(sv.counters().emitted + sv.counters().refused_emissions, 16 * 13);
}

// Bad calls name the problem and change nothing.
TEST(Sources, BadCallsAreRefusedAndChangeNothing) {
  Scene s = pool();
  s.params.max_particles_3d = 50;
  Solver sv(s, "cpu");
  Source2D q;
  q.center_x = q.center_z = 1.0f;
  q.radius = 0.2f;
  q.rate = 0.01f;
  Source2D bad = q;
  bad.rate = std::nanf("");
  expect_error([&] { sv.add_source_2d(bad); }, "must be finite");
  bad = q;
  bad.radius = 0.0f;
  expect_error([&] { sv.add_source_2d(bad); }, "radius must be > 0");
  bad = q;
  bad.center_x = 5.0f;
  expect_error([&] { sv.add_source_2d(bad); }, "outside the domain");
  expect_error([&] { sv.set_source_2d(0, q); }, "no 2D source 0");
  for (int k = 0; k < 16; ++k) sv.add_source_2d(q);
  expect_error([&] { sv.add_source_2d(q); }, "at most 16 2D sources");
  EXPECT_EQ(sv.sources_2d().size(), 16u);

  Emitter3D e;
  e.position[0] = e.position[2] = 1.0f;
  e.position[1] = 0.5f;
  Emitter3D eb = e;
  eb.direction[0] = eb.direction[1] = eb.direction[2] = 0.0f;
  expect_error([&] { sv.add_emitter(eb); }, "direction must not be zero");
  eb = e;
  eb.position[1] = 3.0f;
  expect_error([&] { sv.add_emitter(eb); }, "outside the domain");
  eb = e;
  eb.speed = -1.0f;
  expect_error([&] { sv.add_emitter(eb); }, "speed must be in");
  eb = e;
  eb.radius = 0.2f;  // 197 points a layer, capacity 50
  expect_error([&] { sv.add_emitter(eb); }, "more than max_particles_3d = 50");
  EXPECT_TRUE(sv.emitters().empty());
}

// N steps equal M steps, a save, a restore into a new solver and N - M more, to the bit, with a
// source and an emitter half way through a layer; a conserving run accounts for every kilogram
// (2D and 3D mass = start + added - removed + emitted).
TEST(Sources, SaveRestoreAndMassAccounting) {
  Scene s = pool();
  s.params.max_particles_3d = 5000;
  auto setup = [](Solver& sv) {
    Source2D q;
    q.center_x = 0.5f;
    q.center_z = 0.5f;
    q.radius = 0.25f;
    q.rate = 0.004f;
    sv.add_source_2d(q);
    q.center_x = 1.5f;
    q.rate = -0.002f;
    sv.add_source_2d(q);
    Emitter3D e;
    e.position[0] = 1.0f;
    e.position[1] = 0.6f;
    e.position[2] = 1.0f;
    e.direction[0] = 0.3f;
    e.direction[1] = -1.0f;
    e.direction[2] = 0.0f;
    e.speed = 1.3f;
    e.radius = 0.04f;
    sv.add_emitter(e);
  };
  Solver a(s, "cpu");
  setup(a);
  const double m0 = total_mass(a);
  a.run(150);
  const std::string path = ::testing::TempDir() + "/sources_state.bin";
  Solver b(s, "cpu");
  setup(b);
  b.run(77);
  b.save(path);
  Solver r(s, "cpu");  // no sources of its own: they come from the file
  r.restore(path);
  EXPECT_EQ(r.sources_2d().size(), 2u);
  EXPECT_EQ(r.emitters().size(), 1u);
  r.run(73);
  swsph_test::expect_same_particles(a.snapshot(), r.snapshot());
  const Counters ca = a.counters(), cr = r.counters();
  EXPECT_EQ(ca.emitted, cr.emitted);
  EXPECT_EQ(ca.mass_added_2d, cr.mass_added_2d);
  EXPECT_GT(ca.emitted, 0);
  EXPECT_GT(ca.deleted, 0) << "the spray should land in the pool";
  const double m3 = s.params.mass_3d();
  const double expected = m0 + ca.mass_added_2d - ca.mass_removed_2d + double(ca.emitted) * m3;
  std::printf("mass: start %.4f, now %.4f, accounted %.4f kg (added %.4f, removed %.4f, "
              "emitted %ld x %.3g)\n", m0, total_mass(a), expected, ca.mass_added_2d,
              ca.mass_removed_2d, ca.emitted, m3);
  EXPECT_NEAR(total_mass(a), expected, 1e-5 * m0);
}

// Scene files declare them: "sources_2d" and "emitters" (scenes/fountain.json); a bad one is
// refused naming its place.
TEST(Sources, SceneFileDeclaresThem) {
  const Scene s = load_scene(swsph_test::scene_path("fountain.json"));
  ASSERT_EQ(s.sources_2d.size(), 2u);
  ASSERT_EQ(s.emitters.size(), 1u);
  EXPECT_FLOAT_EQ(s.sources_2d[1].rate, -0.03f);
  EXPECT_FLOAT_EQ(s.emitters[0].speed, 3.0f);
  Solver sv(s, "cpu");
  EXPECT_EQ(sv.sources_2d().size(), 2u);
  sv.run(20);
  EXPECT_GT(sv.counters().emitted, 0);
  EXPECT_GT(sv.counters().mass_removed_2d, 0.0);
  const std::string base =
      R"({"domain": {"min": [0, 0, 0], "max": [2, 1, 2]},
          "water_2d": [{"shape": "rectangle", "min": [0, 0], "max": [2, 2], "depth": 0.1}],)";
  expect_error([&] { parse_scene(base + R"("emitters": [{"position": [1, 0.5, 1], "speed": 1}]})", "t.json"); },
               "emitters[0].direction");
  expect_error([&] { parse_scene(base + R"("sources_2d": [{"center": [1, 1], "radius": 0.2, "rate": 1, "on": true}]})", "t.json"); },
               "sources_2d[0]");
  const Scene outside = parse_scene(
      base + R"("emitters": [{"position": [5, 0.5, 1], "direction": [0, 1, 0], "speed": 1, "radius": 0.05}]})",
      "t.json");
  expect_error([&] { Solver bad(outside, "cpu"); }, "emitters[0]: the emitter's position is outside the domain");
  // a scene of an emitter alone is water enough
  const Scene only = parse_scene(
      R"({"domain": {"min": [0, 0, 0], "max": [1, 1, 1]}, "params": {"spacing_3d": 0.05},
          "emitters": [{"position": [0.5, 0.8, 0.5], "direction": [0, -1, 0], "speed": 1, "radius": 0.05}]})",
      "t.json");
  Solver e(only, "cpu");
  e.run(10);
  EXPECT_GT(e.counters().n3d, 0);
}
