// The summation order both backends share (src/core/reduce.h): the CPU's LaneSum must give
// exactly what the GPU's eight threads give (partial sums by rank mod 8, then a shuffle
// butterfly that leaves the same bits on every lane), and it may differ from a plain
// sequential sum only by rounding.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "core/pbf.h"
#include "core/reduce.h"
#include "core/setup.h"
#include "swsph/scene.hpp"

namespace swsph {
namespace {

struct Three {
  float a, b, c;
};

bool same_bits(const Three& x, const Three& y) { return std::memcmp(&x, &y, sizeof x) == 0; }

// What the GPU does: lane l adds the terms of rank l, l + 8, ... in order, then every lane runs
// the xor butterfly (offsets 4, 2, 1: s_l += s_(l xor off), all lanes at once).
std::vector<Three> gpu_lanes(const std::vector<Three>& terms) {
  constexpr int G = kSumLanes;
  std::vector<Three> s(G, Three{0, 0, 0});
  for (size_t k = 0; k < terms.size(); ++k) add_floats(s[k % G], terms[k]);
  for (int off = G / 2; off > 0; off /= 2) {
    std::vector<Three> t(G);
    for (int l = 0; l < G; ++l) {
      t[size_t(l)] = s[size_t(l)];
      add_floats(t[size_t(l)], s[size_t(l ^ off)]);
    }
    s = t;
  }
  return s;
}

template <class Sum>
Three policy_sum(const Sum& sum, const std::vector<Three>& terms) {
  auto acc = sum.start(Three{0, 0, 0});
  for (size_t k = 0; k < terms.size(); ++k) add_floats(acc.at(int(k)), terms[k]);
  return acc.total();
}

std::vector<Three> random_terms(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> mant(-1.0f, 1.0f);
  std::uniform_int_distribution<int> expo(-8, 8);
  std::vector<Three> t(static_cast<size_t>(n));
  for (Three& x : t)
    x = {std::ldexp(mant(rng), expo(rng)), std::ldexp(mant(rng), expo(rng)),
         std::ldexp(mant(rng), expo(rng))};
  return t;
}

TEST(SummationOrder, LaneSumIsTheGpuButterflyBitForBit) {
  for (int n : {0, 1, 3, 8, 9, 17, 40, 64, 129}) {
    const std::vector<Three> terms = random_terms(n, 1234u + unsigned(n));
    const std::vector<Three> lanes = gpu_lanes(terms);
    for (int l = 1; l < kSumLanes; ++l)
      EXPECT_TRUE(same_bits(lanes[0], lanes[size_t(l)])) << "n = " << n << ", lane " << l;
    EXPECT_TRUE(same_bits(policy_sum(BackendSum{}, terms), lanes[0])) << "n = " << n;
  }
}

TEST(SummationOrder, DiffersFromTheSequentialSumOnlyByRounding) {
  int differ = 0;
  for (int n : {5, 40, 129}) {
    const std::vector<Three> terms = random_terms(n, 99u + unsigned(n));
    const Three lane = policy_sum(BackendSum{}, terms);
    const Three serial = policy_sum(SerialSum{}, terms);
    double scale = 0.0;
    for (const Three& t : terms) scale += std::fabs(t.a);
    EXPECT_NEAR(lane.a, serial.a, 1e-6 * scale) << "n = " << n;
    differ += !same_bits(lane, serial);
    // one lane is the sequential sum
    EXPECT_TRUE(same_bits(policy_sum(LaneSum<1>{}, terms), serial)) << "n = " << n;
  }
  EXPECT_GT(differ, 0) << "the orders differ, so some sums differ in the last bits";
}

// The PBF density and lambda of a jittered lattice: the same physics under either policy.
TEST(SummationOrder, PbfDensityAgreesAcrossPolicies) {
  Scene sc;
  sc.domain_min = {-1, -1, -1};
  sc.domain_max = {1, 1, 1};
  sc.params.spacing_2d = 0.1f;
  sc.params.spacing_3d = 0.05f;
  Water3D w;
  w.shape = Water3D::Shape::Block;
  w.min = {0, 0, 0};
  w.max = {0.05f, 0.05f, 0.05f};
  sc.water_3d.push_back(w);
  const SimConst c = make_sim_const(sc);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> jitter(-0.1f, 0.1f);
  std::vector<Vec3> p;
  const float s = 0.9f * c.params.spacing_3d;  // compressed, so lambda is active
  for (int a = -3; a <= 3; ++a)
    for (int b = -3; b <= 3; ++b)
      for (int e = -3; e <= 3; ++e)
        p.push_back({(a + jitter(rng)) * s, (b + jitter(rng)) * s, (e + jitter(rng)) * s});
  const int n = int(p.size());
  auto all = [n](int i, auto&& f) {
    for (int j = 0; j < n; ++j)
      if (j != i) f(j);
  };
  const PbfDensityLambda a = pbf_density_lambda(c, p.data(), n / 2, all, nullptr, BackendSum{});
  const PbfDensityLambda b = pbf_density_lambda(c, p.data(), n / 2, all, nullptr, SerialSum{});
  EXPECT_LT(a.lambda, 0.0f);
  EXPECT_NEAR(a.rho, b.rho, 1e-6f * b.rho);
  EXPECT_NEAR(a.lambda, b.lambda, 1e-5f * std::fabs(b.lambda));
}

}  // namespace
}  // namespace swsph
