// Every SPH kernel in the dimension it is used in (docs/references.md section 5): unit integral, zero-mean
// gradient, gradient = derivative of W, sign (W >= 0, gradient pointing inward).
#include <gtest/gtest.h>

#include <cmath>

#include "core/kernels.h"

using namespace swsph;

namespace {
constexpr float R = 0.7f;
constexpr int kSamples = 2000;

// Midpoint-rule radial integrals: 2D: int 2 pi r W dr, 3D: int 4 pi r^2 W dr.
template <class W>
double radial_integral(int dim, W w) {
  double sum = 0.0;
  const double dr = R / kSamples;
  for (int k = 0; k < kSamples; ++k) {
    const double r = (k + 0.5) * dr;
    sum += (dim == 2 ? 2.0 * M_PI * r : 4.0 * M_PI * r * r) * w(float(r)) * dr;
  }
  return sum;
}

// Cartesian sum of grad W over a grid (zero mean by symmetry of the kernel).
template <class G>
double gradient_mean_2d(G gradf) {
  double gx = 0.0, gz = 0.0;
  const int n = 80;
  const double h = 2.0 * R / n;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      // offset grid, not symmetric about the origin, so cancellation is not by construction
      const double x = -R + (i + 0.37) * h, z = -R + (j + 0.61) * h;
      const double f = gradf(float(std::sqrt(x * x + z * z)), float(x * x + z * z));
      gx += f * x * h * h;
      gz += f * z * h * h;
    }
  return std::hypot(gx, gz);
}

template <class W, class G>
void check_derivative_and_sign(W w, G gradf) {
  for (int k = 1; k < 50; ++k) {
    const float r = R * k / 50.0f;
    const float e = 1e-3f * R;
    const double dW = (double(w(r + e)) - double(w(r - e))) / (2.0 * e);
    const double g = double(gradf(r, r * r)) * r;  // |grad W| along x/r times r: dW/dr
    EXPECT_NEAR(g, dW, 2e-3 * std::abs(dW) + 1e-3 * std::abs(w(0.0f)) / R) << "r = " << r;
    EXPECT_GE(w(r), 0.0f);
    EXPECT_LE(gradf(r, r * r), 0.0f) << "gradient must point toward the centre";
  }
  EXPECT_EQ(w(R), 0.0f);
  EXPECT_EQ(w(1.01f * R), 0.0f);
}
}  // namespace

TEST(Kernels, WendlandC2In2DIsNormalised) {  // the 2D shallow-water kernel
  EXPECT_NEAR(radial_integral(2, [](float r) { return wendland_W<2>(r, R); }), 1.0, 1e-5);
  check_derivative_and_sign([](float r) { return wendland_W<2>(r, R); },
                            [](float r, float) { return wendland_gradf<2>(r, R); });
  EXPECT_LT(gradient_mean_2d([](float r, float) { return wendland_gradf<2>(r, R); }), 2e-2);
}

TEST(Kernels, WendlandC2In3DIsNormalised) {
  EXPECT_NEAR(radial_integral(3, [](float r) { return wendland_W<3>(r, R); }), 1.0, 1e-5);
  check_derivative_and_sign([](float r) { return wendland_W<3>(r, R); },
                            [](float r, float) { return wendland_gradf<3>(r, R); });
}

TEST(Kernels, Poly6IsNormalised) {  // the PBF density kernel (3D)
  EXPECT_NEAR(radial_integral(3, [](float r) { return poly6_W<3>(r * r, R); }), 1.0, 1e-5);
  EXPECT_NEAR(radial_integral(2, [](float r) { return poly6_W<2>(r * r, R); }), 1.0, 1e-5);
  check_derivative_and_sign([](float r) { return poly6_W<3>(r * r, R); },
                            [](float, float r2) { return poly6_gradf<3>(r2, R); });
  check_derivative_and_sign([](float r) { return poly6_W<2>(r * r, R); },
                            [](float, float r2) { return poly6_gradf<2>(r2, R); });
  EXPECT_LT(gradient_mean_2d([](float, float r2) { return poly6_gradf<2>(r2, R); }), 2e-2);
}

TEST(Kernels, SpikyIsNormalised) {  // the PBF gradient kernel (3D)
  EXPECT_NEAR(radial_integral(3, [](float r) { return spiky_W<3>(r, R); }), 1.0, 1e-5);
  EXPECT_NEAR(radial_integral(2, [](float r) { return spiky_W<2>(r, R); }), 1.0, 1e-5);
  check_derivative_and_sign([](float r) { return spiky_W<3>(r, R); },
                            [](float r, float) { return spiky_gradf<3>(r, R); });
  check_derivative_and_sign([](float r) { return spiky_W<2>(r, R); },
                            [](float r, float) { return spiky_gradf<2>(r, R); });
  // the spiky gradient is the derivative, not the value (docs/references.md section 5, pitfalls)
  EXPECT_LT(spiky_gradf<3>(0.5f * R, R), 0.0f);
}

TEST(Kernels, CubicSplineIsNormalised) {
  EXPECT_NEAR(radial_integral(2, [](float r) { return cubic_W<2>(r, R); }), 1.0, 1e-5);
  EXPECT_NEAR(radial_integral(3, [](float r) { return cubic_W<3>(r, R); }), 1.0, 1e-5);
  check_derivative_and_sign([](float r) { return cubic_W<2>(r, R); },
                            [](float r, float) { return cubic_gradf<2>(r, R); });
  check_derivative_and_sign([](float r) { return cubic_W<3>(r, R); },
                            [](float r, float) { return cubic_gradf<3>(r, R); });
}

TEST(Kernels, ThreeDConstantsAreNotTheTwoDOnes) {
  // using the 3D normalisation in 2D (a pitfall of public code) would miss the unit integral
  EXPECT_GT(std::abs(radial_integral(2, [](float r) { return wendland_W<3>(r, R); }) - 1.0), 0.1);
}

// dW/dR of the Wendland C2 (the variable 2D support's Newton step and grad-h factor) against a
// central difference of W in R, in double, across the support, in 2D and 3D.
TEST(Kernels, WendlandDerivativeInTheSupportRadiusIsTheDifferenceQuotient) {
  auto W2 = [](double r, double R) {
    const double q = r / R;
    if (q >= 1.0) return 0.0;
    return 7.0 / (M_PI * R * R) * std::pow(1.0 - q, 4) * (1.0 + 4.0 * q);
  };
  auto W3 = [](double r, double R) {
    const double q = r / R;
    if (q >= 1.0) return 0.0;
    return 21.0 / (2.0 * M_PI * R * R * R) * std::pow(1.0 - q, 4) * (1.0 + 4.0 * q);
  };
  const double R = 0.2, eps = 1e-6;
  for (double q = 0.0; q < 0.99; q += 0.07) {
    const double r = q * R;
    const double d2 = (W2(r, R + eps) - W2(r, R - eps)) / (2.0 * eps);
    const double d3 = (W3(r, R + eps) - W3(r, R - eps)) / (2.0 * eps);
    const float g2 = WendlandKernel<2>(float(R)).dW_dR(float(r));
    const float g3 = WendlandKernel<3>(float(R)).dW_dR(float(r));
    EXPECT_NEAR(g2, d2, 1e-4 * std::fabs(W2(0, R) / R)) << "q = " << q;
    EXPECT_NEAR(g3, d3, 1e-4 * std::fabs(W3(0, R) / R)) << "q = " << q;
    // the pair of the density pass: W(r) to the bit beside dW/dR
    const WendlandKernel<2> K2{float(R)};
    EXPECT_EQ(K2.W_and_dW_dR(float(r)).W, K2.W(float(r))) << "q = " << q;
  }
  EXPECT_EQ(WendlandKernel<2>(0.2f).dW_dR(0.2f), 0.0f);  // outside the support
}
