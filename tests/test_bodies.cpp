// Bodies (src/core/bodies.h): a floating box settles at its Archimedes draft and its heave rings
// down at the period of its draft; a grounded box moving through the layer pushes water ahead and
// takes a drag; 3D water does not enter a body, and a lid carries the weight of the 3D water on
// it; a box pushed faster than the long waves leaves a wedge at the Mach angle; bad calls change
// nothing; saved with the state.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "swsph/solver.hpp"
#include "lid_tank.h"
#include "test_util.h"

using namespace swsph;
using swsph_test::expect_error;

namespace {

Scene pool(float size, float depth, float spacing) {
  Scene s;
  s.name = "bodies_pool";
  s.domain_min = {0.0f, 0.0f, 0.0f};
  s.domain_max = {size, 2.0f, size};
  s.terrain.type = TerrainDesc::Type::Flat;
  s.terrain.height = 0.0f;
  s.params.spacing_2d = spacing;
  s.params.max_particles_3d = 0;
  s.water_2d.push_back(swsph_test::water_rectangle(0.0f, 0.0f, size, size, depth));
  return s;
}

Body box(float x, float y, float z, float hx, float hy, float hz) {
  Body b;
  b.half_extents[0] = hx;
  b.half_extents[1] = hy;
  b.half_extents[2] = hz;
  b.position[0] = x;
  b.position[1] = y;
  b.position[2] = z;
  return b;
}

}  // namespace

// A box 0.6 x 0.2 x 0.6 m of density 500 kg/m^3 let go with its bottom at the surface of a pool
// 0.4 m deep, the defaults: the engine integrates its heave from the water's force (no damping
// but the water's). It settles with half its height under the far surface (within 3%), and rings
// down (the waves it sends out come back from the walls of this 3 m pool, so slowly) at about
// 2 pi sqrt(d / g), d its draft.
//
// Measured (CPU): draft 0.1023 m (+2.3%), period 0.772 s, amplitude 0.093 -> 0.049 m. The
// buoyancy takes the Shepard mean of the total head S + d (docs/equations.md, "Bodies"): with
// the particle's own S + d, the border row's surface blends in the water outside and the draft
// was 0.0921 m (-7.9%); and the shock term leaves the water under the body alone (it had damped
// the heave to two up-crossings in 4 s).
TEST(Bodies, FloatingBoxSettlesAtHalfItsHeight) {
  const float size = 3.0f, depth = 0.4f;
  Scene scene = pool(size, depth, 0.04f);
  Solver sv(scene, "cpu");
  const float hy = 0.1f, mass = 500.0f * 0.6f * 2.0f * hy * 0.6f;
  Body b = box(1.5f, depth + hy, 1.5f, 0.3f, hy, 0.3f);
  const int k = sv.add_body(b);
  const float dt = sv.params().dt, g = sv.params().gravity;
  std::vector<double> t, y;
  for (int n = 0; n < 800; ++n) {
    sv.step();
    const BodyForce f = sv.body_force(k);
    b.velocity[1] += dt * (f.force[1] / mass - g);
    b.position[1] += dt * b.velocity[1];
    sv.set_body(k, b);
    t.push_back(sv.time());
    y.push_back(b.position[1]);
  }
  WaterSample far;
  const float corner[2] = {0.3f, 0.3f};
  sv.sample_water(corner, 1, &far);
  // the settled draft: over the last second, below the far surface
  double mean = 0.0;
  int m = 0;
  for (size_t n = y.size() - 200; n < y.size(); ++n, ++m) mean += y[n];
  mean /= m;
  const double draft = far.surface - (mean - hy);
  std::printf("floating box: draft %.4f m (Archimedes %.4f), far surface %.4f m\n", draft,
              double(hy), far.surface);
  EXPECT_NEAR(draft, hy, 0.03 * hy);
  // heave: the period from the first zero crossings of y - y_settled, and the ring-down
  std::vector<double> up;
  for (size_t n = 1; n < y.size(); ++n)
    if (y[n - 1] < mean && y[n] >= mean) up.push_back(t[n]);
  ASSERT_GE(up.size(), 3u);
  const double period = (up[2] - up[0]) / 2.0;
  const double expected = 2.0 * 3.14159265358979 * std::sqrt(hy / g);
  double first = 0.0, last = 0.0;
  for (size_t n = 0; n < 100; ++n) first = std::max(first, std::fabs(y[n] - mean));
  for (size_t n = y.size() - 100; n < y.size(); ++n) last = std::max(last, std::fabs(y[n] - mean));
  std::printf("heave: period %.3f s (2 pi sqrt(d/g) = %.3f s), amplitude %.4f -> %.4f m\n", period,
              expected, first, last);
  EXPECT_NEAR(period, expected, 0.25 * expected);
  EXPECT_LT(last, 0.75 * first) << "the heave should ring down";
}

// A box standing on the floor, moved at 0.5 m/s along x through still water 0.1 m deep: no 2D
// particle is inside it, the water ahead rises above the water behind, the water's force on it
// opposes the motion, and the layer keeps its mass.
TEST(Bodies, GroundedBoxIsAMovingWall) {
  Scene s = pool(3.0f, 0.1f, 0.03f);
  s.domain_max[2] = 1.2f;
  s.water_2d[0].max_z = 1.2f;
  Solver sv(s, "cpu");
  const double m0 = swsph_test::total_mass(sv);
  Body b = box(0.6f, 0.15f, 0.6f, 0.15f, 0.2f, 0.15f);
  b.velocity[0] = 0.5f;
  const int k = sv.add_body(b);
  const float dt = sv.params().dt;
  double drag = 0.0;
  for (int n = 0; n < 300; ++n) {
    sv.step();
    drag += sv.body_force(k).force[0];
    b.position[0] += dt * b.velocity[0];
    sv.set_body(k, b);
  }
  drag /= 300.0;
  const Snapshot snap = sv.snapshot();
  int inside = 0;
  for (size_t i = 0; i < snap.x2.size(); ++i)
    inside += std::fabs(snap.x2[i] - b.position[0]) < 0.15f - 0.01f &&
              std::fabs(snap.z2[i] - b.position[2]) < 0.15f - 0.01f;
  WaterSample ahead, behind;
  const float pa[2] = {b.position[0] + 0.25f, 0.6f}, pb[2] = {b.position[0] - 0.25f, 0.6f};
  sv.sample_water(pa, 1, &ahead);
  sv.sample_water(pb, 1, &behind);
  std::printf("moving wall: depth ahead %.4f, behind %.4f m, mean drag %.3f N, %d inside\n",
              ahead.depth, behind.depth, drag, inside);
  EXPECT_EQ(inside, 0);
  EXPECT_GT(ahead.depth, behind.depth + 0.01f);
  EXPECT_LT(drag, 0.0);
  EXPECT_NEAR(swsph_test::total_mass(sv), m0, 1e-6 * m0);
}

// A block of 3D water dropped on a box: no particle inside the solid; some rest on its top.
TEST(Bodies, ThreeDWaterDoesNotEnterABody) {
  Scene s;
  s.name = "bodies_drop";
  s.domain_min = {0.0f, 0.0f, 0.0f};
  s.domain_max = {1.0f, 1.0f, 1.0f};
  s.params.spacing_2d = 0.1f;
  s.params.spacing_3d = 0.03f;
  Water3D w;
  w.shape = Water3D::Shape::Block;
  w.min = {0.35f, 0.6f, 0.35f};
  w.max = {0.65f, 0.8f, 0.65f};
  s.water_3d.push_back(w);
  Solver sv(s, "cpu");
  sv.add_body(box(0.5f, 0.2f, 0.5f, 0.2f, 0.2f, 0.2f));  // top at 0.4
  sv.run(200);
  const Snapshot snap = sv.snapshot();
  int inside = 0, on_top = 0;
  for (size_t i = 0; i < snap.x3.size(); ++i) {
    const bool over = std::fabs(snap.x3[i] - 0.5f) < 0.2f && std::fabs(snap.z3[i] - 0.5f) < 0.2f;
    inside += over && snap.y3[i] < 0.4f;
    on_top += over && snap.y3[i] < 0.4f + 0.05f;
  }
  std::printf("3D drop on a box: %d inside, %d on its top of %zu\n", inside, on_top, snap.x3.size());
  EXPECT_EQ(inside, 0);
  EXPECT_GT(on_top, 20);
}

// 3D water dropped onto a lid (tests/lid_tank.h: a box reaching past the walls of a 0.5 m square
// tank, its centre off the tank's centre) comes to rest on it; the lid takes the reaction of
// every projection (-m dv / dt, bodies.h). Momentum: over the run the lid's impulse is the
// water's weight times the time less the momentum it keeps; at rest the lid carries the water's
// weight, and the torque about its centre is that of the weight at the tank's centre.
TEST(Bodies, ThreeDWaterRestsItsWeightOnALid) {
  Solver sv(swsph_test::lid_tank(), "cpu");
  const Body lid = swsph_test::lid_body();
  sv.add_body(lid);
  const float dt = sv.params().dt, g = sv.params().gravity;
  const double weight = double(sv.counters().n3d) * sv.params().mass_3d() * g;
  const int steps = 300, last = 100;  // 1.5 s; the last 0.5 s at rest
  double impulse = 0.0, fy = 0.0, tx = 0.0, tz = 0.0, fxz = 0.0;
  for (int n = 0; n < steps; ++n) {
    sv.step();
    const BodyForce f = sv.body_force(0);
    impulse += double(f.force[1]) * dt;
    if (n >= steps - last) {
      fy += f.force[1] / double(last);
      tx += f.torque[0] / double(last);
      tz += f.torque[2] / double(last);
      fxz = std::max(fxz, double(std::hypot(f.force[0], f.force[2])));
    }
  }
  const Snapshot snap = sv.snapshot();
  double py = 0.0;  // the water's vertical momentum at the end
  for (float v : snap.vy3) py += double(v) * sv.params().mass_3d();
  const double expected_impulse = -(weight * sv.time() + py);
  // the weight acts at the tank's centre (0.25, 0.25): r = centre - lid centre
  const double rx = 0.25 - lid.position[0], rz = 0.25 - lid.position[2];
  std::printf("3D water on a lid: impulse %.3f N s (weight x time less the momentum kept %.3f), "
              "force at rest %.2f N (weight %.2f), torque x %.3f (%.3f), z %.3f (%.3f) N m, "
              "sideways at most %.2f N\n",
              impulse, expected_impulse, fy, weight, tx, -rz * -weight, tz, rx * -weight, fxz);
  EXPECT_EQ(snap.x3.size(), size_t(sv.counters().n3d));
  EXPECT_NEAR(impulse, expected_impulse, 0.01 * std::fabs(expected_impulse));
  EXPECT_NEAR(fy, -weight, 0.02 * weight);
  EXPECT_NEAR(tx, -rz * -weight, 0.03 * std::fabs(rz * weight));
  EXPECT_NEAR(tz, rx * -weight, 0.03 * std::fabs(rx * weight));
}

namespace {

// The wave front of a wedge in one cross-section: e[k] is the surface at z = k dz (outward from
// the body's track) minus its level there before the body came. The front is the centroid of
// the outermost crest: the samples around the outermost rise above `thr` where e exceeds a fifth
// of that crest's top, weighted by the excess. (Not the point where e first passes a fixed
// fraction: viscosity widens the crest as it travels, so such a point drifts outwards; the
// centroid stays on the crest's ray.) NaN where nothing rises above thr; *top gets the crest.
double wedge_front(const std::vector<double>& e, double dz, double thr, double* top) {
  int k = int(e.size()) - 1;
  while (k >= 0 && e[size_t(k)] < thr) --k;
  if (k < 0) return std::nan("");
  int peak = k;
  for (int j = k; j >= 0 && e[size_t(j)] >= thr; --j)
    if (e[size_t(j)] > e[size_t(peak)]) peak = j;
  const double cut = 0.2 * e[size_t(peak)];
  int lo = peak, hi = peak;
  while (lo > 0 && e[size_t(lo) - 1] > cut) --lo;
  while (hi + 1 < int(e.size()) && e[size_t(hi) + 1] > cut) ++hi;
  double w = 0.0, wz = 0.0;
  for (int j = lo; j <= hi; ++j) {
    w += e[size_t(j)] - cut;
    wz += (e[size_t(j)] - cut) * j * dz;
  }
  *top = e[size_t(peak)];
  return wz / w;
}

struct Wake {
  double angle_deg;       // atan of the fitted slope of the front
  double worst_residual;  // m, of the front positions about the fitted line
  double top_near, top_far;  // the crest's height at the first and the last cross-section (m)
  long particles;
  double seconds;          // simulated
};

// A small box (0.4 m long, 0.2 m wide, 3 mm draft) pushed at Froude number fr along x through
// still water 0.1 m deep. Only the half z >= 0 is simulated: the box's track runs along the
// slip wall z = 0, which mirrors the other half. Cross-sections every 0.25 m from 0.5 m to 3 m
// behind the box's centre; the box has travelled far enough that their fronts were sent out at
// least 1.4 m after its start (the front at s behind it left the box s / (1 - 1/Fr^2) back),
// and the side wall is beyond where the fronts reach.
Wake supercritical_wake(float fr) {
  const float depth = 0.1f, draft = 0.003f, spacing = 0.05f;
  const float c = std::sqrt(9.81f * depth), U = fr * c;
  const float s_last = 3.0f, start = 1.0f;
  const float travel = s_last / (1.0f - 1.0f / (fr * fr)) + 1.4f;
  // whole lattice rows (a partial row next to a wall would first settle, sending out a wave)
  const auto rows = [&](float l) { return spacing * std::ceil(l / spacing); };
  const float width = rows(1.0f + s_last * std::tan(std::asin(1.0f / fr)) + 0.5f);
  Scene s = pool(1.0f, depth, spacing);
  s.name = "bodies_wake";
  s.domain_max[0] = rows(start + travel + 1.0f);
  s.domain_max[2] = width;
  s.water_2d[0].max_x = s.domain_max[0];
  s.water_2d[0].max_z = width;
  Solver sv(s, "cpu");
  const float dt = sv.params().dt;
  const int steps = int(std::ceil(travel / (U * dt)));
  const float x_end = start + float(steps) * dt * U;
  // the cross-sections where the box will have left them, sampled before it comes
  const float dz = 0.25f * spacing;
  const int nz = int(width / dz), ns = 11;
  std::vector<float> xz;
  for (int q = 0; q < ns; ++q)
    for (int k = 0; k < nz; ++k) {
      xz.push_back(x_end - (0.5f + 0.25f * float(q)));
      xz.push_back(float(k) * dz);
    }
  std::vector<WaterSample> before(xz.size() / 2), after(xz.size() / 2);
  sv.sample_water(xz.data(), before.size(), before.data());
  const float hy = 0.1f;
  Body b = box(start, depth - draft + hy, 0.0f, 0.2f, hy, 0.1f);
  b.velocity[0] = U;
  sv.add_body(b);
  for (int n = 0; n < steps; ++n) {
    sv.step();
    b.position[0] = start + float(n + 1) * dt * U;
    sv.set_body(0, b);
  }
  sv.sample_water(xz.data(), after.size(), after.data());
  std::vector<double> sd, zf;
  Wake w{0.0, 0.0, 0.0, 0.0, sv.counters().n2d, sv.time()};
  for (int q = 0; q < ns; ++q) {
    std::vector<double> e(static_cast<size_t>(nz));
    for (int k = 0; k < nz; ++k) {
      const size_t i = size_t(q * nz + k);
      e[size_t(k)] = double(after[i].surface) - double(before[i].surface);
    }
    double top = 0.0;
    const double z = wedge_front(e, dz, 2e-4, &top);
    if (!std::isfinite(z)) continue;
    sd.push_back(0.5 + 0.25 * q);
    zf.push_back(z);
    if (q == 0) w.top_near = top;
    if (q == ns - 1) w.top_far = top;
  }
  EXPECT_EQ(sd.size(), size_t(ns)) << "a cross-section without a front at Fr " << fr;
  double mx = 0, mz = 0, sxx = 0, sxz = 0;
  for (size_t i = 0; i < sd.size(); ++i) mx += sd[i] / double(sd.size()), mz += zf[i] / double(sd.size());
  for (size_t i = 0; i < sd.size(); ++i) {
    sxx += (sd[i] - mx) * (sd[i] - mx);
    sxz += (sd[i] - mx) * (zf[i] - mz);
  }
  const double slope = sxz / sxx;
  for (size_t i = 0; i < sd.size(); ++i)
    w.worst_residual = std::max(w.worst_residual, std::fabs(zf[i] - (mz + slope * (sd[i] - mx))));
  w.angle_deg = std::atan(slope) * 180.0 / 3.14159265358979;
  return w;
}

}  // namespace

// A small floating box pushed through still water faster than the long waves leaves a wedge of
// waves whose half-angle is the Mach angle asin(1 / Fr), Fr = U / sqrt(g h) (linear shallow water:
// the disturbance spreads at sqrt(g h) while the box moves on at U). At Fr = 1.5 and 2 the front
// behind it is straight and within 10% of that angle. (The box is shallow, 3 mm in 0.1 m of water,
// so that the wave is weak: a deep one pushes a bow jump whose shock stands steeper;
// docs/equations.md, "Bodies".)
TEST(Bodies, SupercriticalWakeHasTheMachAngle) {
  for (const float fr : {1.5f, 2.0f}) {
    const Wake w = supercritical_wake(fr);
    const double mach = std::asin(1.0 / fr) * 180.0 / 3.14159265358979;
    std::printf("Fr %.1f: wedge half-angle %.2f deg (asin(1/Fr) = %.2f), front off its line by at "
                "most %.3f m, crest %.2f -> %.2f mm; %ld particles, %.2f s\n",
                fr, w.angle_deg, mach, w.worst_residual, 1e3 * w.top_near, 1e3 * w.top_far,
                w.particles, w.seconds);
    EXPECT_NEAR(w.angle_deg, mach, 0.1 * mach) << "Fr " << fr;
    EXPECT_LT(w.worst_residual, 0.05) << "the front should be a straight line, Fr " << fr;
    EXPECT_GT(w.top_far, 5e-4) << "the wave should be well above the threshold, Fr " << fr;
    EXPECT_LT(w.top_near, 0.05 * 0.1) << "the wave should be weak (linear), Fr " << fr;
  }
}

// Bad calls are refused naming why and change nothing; a saved state carries its bodies and
// continues bit for bit.
TEST(Bodies, BadCallsAndSavedStates) {
  Scene s = pool(2.0f, 0.2f, 0.05f);
  Solver sv(s, "cpu");
  Body b = box(1.0f, 0.25f, 1.0f, 0.2f, 0.1f, 0.2f);
  Body bad = b;
  bad.position[0] = std::nanf("");
  expect_error([&] { sv.add_body(bad); }, "must be finite");
  bad = b;
  bad.half_extents[1] = 0.0f;
  expect_error([&] { sv.add_body(bad); }, "must be > 0");
  bad = b;
  bad.position[2] = 7.0f;
  expect_error([&] { sv.add_body(bad); }, "outside the domain");
  expect_error([&] { sv.set_body(0, b); }, "no body 0");
  expect_error([&] { (void)sv.body_force(0); }, "no body 0");
  EXPECT_TRUE(sv.bodies().empty());

  b.velocity[2] = 0.3f;
  b.yaw = 0.4f;
  b.yaw_rate = 0.5f;
  Solver a(s, "cpu"), c(s, "cpu");
  a.add_body(b);
  c.add_body(b);
  a.run(60);
  c.run(30);
  const std::string path = ::testing::TempDir() + "/bodies_state.bin";
  c.save(path);
  Solver r(s, "cpu");
  r.restore(path);
  ASSERT_EQ(r.bodies().size(), 1u);
  EXPECT_FLOAT_EQ(r.bodies()[0].yaw, 0.4f);
  r.run(30);
  swsph_test::expect_same_particles(a.snapshot(), r.snapshot());
  EXPECT_EQ(a.body_force(0).force[1], r.body_force(0).force[1]);
  EXPECT_GT(a.body_force(0).displaced_volume, 0.0f);
}


// A run-time parameter changed while bodies float keeps the body stage: the box stays held up,
// its force follows the water step by step.
TEST(Bodies, RunTimeParametersKeepTheBodyStage) {
  Solver sv(pool(2.0f, 0.3f, 0.05f), "cpu");
  sv.add_body(box(1.0f, 0.35f, 1.0f, 0.3f, 0.1f, 0.3f));  // 5 cm under water
  sv.run(5);
  const float before = sv.body_force(0).force[1];
  sv.set_param("body_stiffness", 8.0);
  sv.set_param("viscosity_2d", 0.02);
  sv.run(5);
  const float after = sv.body_force(0).force[1];
  sv.step();
  EXPECT_GT(after, 0.5f * before);
  EXPECT_NE(sv.body_force(0).force[1], after) << "the force must follow the water each step";
}
