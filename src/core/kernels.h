// SPH smoothing kernels, templated on the dimension they are normalised in.
// Normalisations: docs/references.md section 5 (support radius R, r = |x|).
//   poly6        W = C (R^2 - r^2)^3,        C = 4/(pi R^8) in 2D, 315/(64 pi R^9) in 3D
//   spiky        W = C (R - r)^3,            C = 10/(pi R^5) in 2D, 15/(pi R^6) in 3D
//   cubic spline W = C f(q), q = r/R,        C = 40/(7 pi R^2) in 2D, 8/(pi R^3) in 3D,
//                f = 6q^3 - 6q^2 + 1 (q <= 1/2), 2(1-q)^3 (q <= 1)
//   Wendland C2  W = C (1-q)^4 (1+4q),       C = 7/(pi R^2) in 2D, 21/(2 pi R^3) in 3D
//                (Wendland 1995; free of the pairing instability at large support/spacing)
// Gradients are returned as the scalar g such that grad W(x) = g * x (x the offset vector),
// so one function serves Vec2 and Vec3.
#pragma once
#include "hd.h"

namespace swsph {

constexpr float kPi = 3.14159265358979323846f;

template <int D>
struct Poly6;
template <>
struct Poly6<2> {
  SWSPH_HD static float norm(float R) { return 4.0f / (kPi * R * R * R * R * R * R * R * R); }
};
template <>
struct Poly6<3> {
  SWSPH_HD static float norm(float R) {
    return 315.0f / (64.0f * kPi * R * R * R * R * R * R * R * R * R);
  }
};

// poly6 value from the squared distance (no square root needed).
template <int D>
SWSPH_HD float poly6_W(float r2, float R) {
  const float d = R * R - r2;
  return d > 0.0f ? Poly6<D>::norm(R) * d * d * d : 0.0f;
}
// poly6 gradient factor: grad W = poly6_gradf * x.
template <int D>
SWSPH_HD float poly6_gradf(float r2, float R) {
  const float d = R * R - r2;
  return d > 0.0f ? -6.0f * Poly6<D>::norm(R) * d * d : 0.0f;
}

template <int D>
struct Spiky;
template <>
struct Spiky<2> {
  SWSPH_HD static float norm(float R) { return 10.0f / (kPi * R * R * R * R * R); }
};
template <>
struct Spiky<3> {
  SWSPH_HD static float norm(float R) { return 15.0f / (kPi * R * R * R * R * R * R); }
};

template <int D>
SWSPH_HD float spiky_W(float r, float R) {
  const float d = R - r;
  return (r < R) ? Spiky<D>::norm(R) * d * d * d : 0.0f;
}
// spiky gradient factor: grad W = spiky_gradf * x (zero at r = 0, where the direction is undefined).
template <int D>
SWSPH_HD float spiky_gradf(float r, float R) {
  if (r >= R || r <= 0.0f) return 0.0f;
  const float d = R - r;
  return -3.0f * Spiky<D>::norm(R) * d * d / r;
}

template <int D>
struct CubicSpline;
template <>
struct CubicSpline<2> {
  SWSPH_HD static float norm(float R) { return 40.0f / (7.0f * kPi * R * R); }
};
template <>
struct CubicSpline<3> {
  SWSPH_HD static float norm(float R) { return 8.0f / (kPi * R * R * R); }
};

template <int D>
SWSPH_HD float cubic_W(float r, float R) {
  const float q = r / R;
  if (q >= 1.0f) return 0.0f;
  const float c = CubicSpline<D>::norm(R);
  if (q <= 0.5f) return c * (6.0f * q * q * q - 6.0f * q * q + 1.0f);
  const float a = 1.0f - q;
  return c * 2.0f * a * a * a;
}
// cubic spline gradient factor: grad W = cubic_gradf * x.
template <int D>
SWSPH_HD float cubic_gradf(float r, float R) {
  const float q = r / R;
  if (q >= 1.0f || r <= 0.0f) return 0.0f;
  const float c = CubicSpline<D>::norm(R);
  float dWdq;
  if (q <= 0.5f) {
    dWdq = c * (18.0f * q * q - 12.0f * q);
  } else {
    const float a = 1.0f - q;
    dWdq = -6.0f * c * a * a;
  }
  return dWdq / (R * r);  // dW/dr * x/r, dq/dr = 1/R
}

template <int D>
struct WendlandC2;
template <>
struct WendlandC2<2> {
  SWSPH_HD static float norm(float R) { return 7.0f / (kPi * R * R); }
};
template <>
struct WendlandC2<3> {
  SWSPH_HD static float norm(float R) { return 21.0f / (2.0f * kPi * R * R * R); }
};

// Wendland C2 with its constants computed once per neighbour loop (a loop that called
// wendland_W per pair would recompute norm(R), a division, for every pair: the compiler cannot
// hoist it past the loop's stores). The per-pair arithmetic is the same to the bit.
template <int D>
struct WendlandKernel {
  float inv_R, norm, grad_norm;
  SWSPH_HD explicit WendlandKernel(float R)
      : inv_R(1.0f / R),
        norm(WendlandC2<D>::norm(R)),
        grad_norm(-20.0f * WendlandC2<D>::norm(R) * (1.0f / (R * R))) {}
  // (the compiler drops the unused dW/dR: the 2D kernels' sm_90 PTX is the same instructions)
  SWSPH_HD float W(float r) const { return W_and_dW_dR(r).W; }
  // dW/dq = -20 C q (1-q)^3, so grad W = -20 C (1-q)^3 / R^2 * x.
  SWSPH_HD float gradf(float r) const;
  // W = C (1-q)^4 (1 + 4q), and dW/dR at fixed r (the variable smoothing length's Newton step
  // and grad-h factor): W = C(R) w(q) with C ~ R^-D, so dW/dR = -(D W + C q w'(q)) / R,
  // w'(q) = -20 q (1-q)^3, from W's products C (1-q)^3 and W (the density pass takes both at
  // every pair: a third of its arithmetic a pair fewer than two separate evaluations).
  struct ValueAndRadiusDerivative {
    float W, dW_dR;
  };
  SWSPH_HD ValueAndRadiusDerivative W_and_dW_dR(float r) const {
    const float q = r * inv_R;
    if (q >= 1.0f) return {0.0f, 0.0f};
    const float a = 1.0f - q, c_a3 = norm * a * a * a;
    const float w = c_a3 * a * (1.0f + 4.0f * q);
    return {w, -(float(D) * w - 20.0f * q * q * c_a3) * inv_R};
  }
  SWSPH_HD float dW_dR(float r) const { return W_and_dW_dR(r).dW_dR; }
};
// grad W's factor scale (1 - q)^3, q = r inv_R, for a support R = 1 / inv_R whose scale,
// grad_norm(R) times any factor, is known (0 beyond R): the gradient of another particle's
// support without building its kernel, and the kernel's own (scale = grad_norm).
SWSPH_HD float wendland_gradf_scaled(float r, float inv_R, float scale) {
  const float q = r * inv_R;
  if (q >= 1.0f) return 0.0f;
  const float a = 1.0f - q;
  return scale * (a * a * a);
}
template <int D>
SWSPH_HD float WendlandKernel<D>::gradf(float r) const {
  return wendland_gradf_scaled(r, inv_R, grad_norm);
}
template <int D>
SWSPH_HD float wendland_W(float r, float R) {
  return WendlandKernel<D>(R).W(r);
}
// Wendland C2 gradient factor (grad W = gradf * x).
template <int D>
SWSPH_HD float wendland_gradf(float r, float R) {
  return WendlandKernel<D>(R).gradf(r);
}

}  // namespace swsph
