// PBF stages of the CPU backend (docs/paper.md §2): OpenMP loops over the per-particle functions of
// src/core/pbf.h. Every loop is a gather (each particle writes only its own entries), so the
// result does not depend on the thread count.
#include <algorithm>

#include "../core/pbf.h"
#include "cpu_backend.h"

namespace swsph {

namespace {
// Below this many particles the loops run on one thread: a fork-join costs more than the work,
// and far more on a shared, busy machine. Results do not depend on it.
constexpr int kParallelMin = 8192;
// Loops with a neighbour search or neighbour sums per particle pay for a fork-join from far
// fewer particles.
constexpr int kParallelMinNeighbors = 1024;

// The bodies' projections of 3D particles, added to one thread's sums (bodies.h: the body takes
// the opposite of the particle's change of momentum).
struct ImpactSums {
  const BodySet& bodies;
  float m, dt;
  BodyShare* sums;  // the thread's, one a body
  void operator()(int k, Vec3 dp, Vec3 q) const {
    sums[k] += body_impact_share(bodies, k, m, dt, q, dp);
  }
};

// a[k] = a[order[k]] for k < n, through a scratch array
template <class T>
void gather_3d(std::vector<T>& a, const int* order, int n) {
  static thread_local std::vector<T> scratch;
  if (scratch.size() < size_t(n)) scratch.resize(size_t(n));
  T* s = scratch.data();
  T* d = a.data();
#pragma omp parallel if (n >= kParallelMin)
  {
#pragma omp for schedule(static)
    for (int k = 0; k < n; ++k) s[k] = d[order[k]];
#pragma omp for schedule(static)
    for (int k = 0; k < n; ++k) d[k] = s[k];
  }
}
}  // namespace

void CpuBackend::pbf_predict() {
  const Fluid3D f = fluid3d();
  const int n = f.n;
  const Vec3 a = pbf_external_accel(c_);
  const float dt = c_.params.dt;
  clear_body_sums();
#pragma omp parallel if (n >= kParallelMin)
  {
    const ImpactSums hits{bodies_, c_.mass_3d, dt, body_sums_[size_t(thread_index())].data()};
#pragma omp for schedule(static)
    for (int i = 0; i < n; ++i) {
      f.v[i] += dt * a;
      f.p[i] = pbf_collide(c_, f.x[i] + dt * f.v[i], f.x[i], nullptr, 0.0f, hits);
    }
  }
  add_body_sums();
}

void CpuBackend::build_grid_3d() {
  const int n = counters_.n3;
  grid3_.build(c_.grid3d, f3_.p.data(), n);
  const int* o = grid3_.order.data();
  visit_fields_3d(
      [&](FieldInfo fi, auto& a) {
        if (fi.role == kState) gather_3d(a, o, n);
      },
      f3_);
  build_neighbors_3d();
}

void CpuBackend::build_neighbors_3d() {
  const int n = counters_.n3;
  const GridView3D gv = grid3d_view();
  const Vec3* p = f3_.p.data();
  if (nb_count3_.size() < size_t(n)) nb_count3_.resize(size_t(n));
  if (nb_start3_.size() < size_t(n) + 1) nb_start3_.resize(size_t(n) + 1);
  int* count = nb_count3_.data();
  int* start = nb_start3_.data();
  // One search pass into fixed-stride rows; a particle with more neighbours than the stride
  // (never at PBF densities) makes the stride grow and the pass run again.
  for (;;) {
    const size_t stride = size_t(nb_stride3_);
    if (nb_rows3_.size() < size_t(n) * stride) nb_rows3_.resize(size_t(n) * stride);
    int* rows = nb_rows3_.data();
    int most = 0;
#pragma omp parallel for schedule(static) reduction(max : most) if (n >= kParallelMinNeighbors)
    for (int i = 0; i < n; ++i) {
      int* l = rows + size_t(i) * stride;
      const int k = pbf_list_walk(gv, p, i, c_.support_3d, [&](int j, int rank) {
        if (size_t(rank) < stride) l[rank] = j;
      });
      count[i] = k;
      most = std::max(most, k);
    }
    if (size_t(most) <= stride) break;
    nb_stride3_ = (most + 15) / 16 * 16;
  }
  // Compress the rows: the iterations read the lists ten times a step, holes cost bandwidth.
  start[0] = 0;
  for (int i = 0; i < n; ++i) start[i + 1] = start[i] + count[i];
  if (nb_index3_.size() < size_t(start[n])) nb_index3_.resize(size_t(start[n]));
  if (nb_gfac3_.size() < size_t(start[n])) nb_gfac3_.resize(size_t(start[n]));
  int* index = nb_index3_.data();
  const int* rows = nb_rows3_.data();
  const size_t stride = size_t(nb_stride3_);
#pragma omp parallel for schedule(static) if (n >= kParallelMin)
  for (int i = 0; i < n; ++i)
    std::copy(rows + size_t(i) * stride, rows + size_t(i) * stride + count[i], index + start[i]);
}

void CpuBackend::pbf_iterate() {
  const Fluid3D f = fluid3d();
  const int n = f.n;
  const PbfNeighborList nb{nb_start3_.data(), nb_index3_.data()};
  if (bgrad3_.size() < size_t(n)) bgrad3_.resize(size_t(cap3_));
  const Vec3* x = f.x;
  Vec3* p = f.p;
  Vec3* dp = f.dp;
  Vec3* bgrad = bgrad3_.data();
  float* lambda = f.lambda;
  float* rho = f.rho;
  float* gfac = nb_gfac3_.data();
  const int* start = nb_start3_.data();
  clear_body_sums();
#pragma omp parallel if (n >= kParallelMinNeighbors)
  {
#pragma omp for schedule(static)
    for (int i = 0; i < n; ++i) {
      const PbfDensityLambda r = pbf_density_lambda(c_, p, i, nb, gfac + start[i], BackendSum{});
      rho[i] = r.rho;
      lambda[i] = r.lambda;
      bgrad[i] = r.bgrad;
    }
#pragma omp for schedule(static)
    for (int i = 0; i < n; ++i)
      dp[i] = pbf_correction(c_, p, lambda, bgrad[i], i, nb, gfac + start[i], BackendSum{});
    const ImpactSums hits{bodies_, c_.mass_3d, c_.params.dt, body_sums_[size_t(thread_index())].data()};
#pragma omp for schedule(static)
    for (int i = 0; i < n; ++i) p[i] = pbf_collide(c_, p[i] + dp[i], x[i], nullptr, 0.0f, hits);
  }
  add_body_sums();
}

void CpuBackend::pbf_finalize() {
  const Fluid3D f = fluid3d();
  const int n = f.n;
  const PbfNeighborList nb{nb_start3_.data(), nb_index3_.data()};
  Vec3* x = f.x;
  Vec3* v = f.v;
  const Vec3* p = f.p;
  Vec3* dv = f.dp;
  Vec3* omega = f.omega;
  const bool vort = c_.params.vorticity_eps > 0.0f;
  const float dt = c_.params.dt;
  float* gfac = nb_gfac3_.data();
  const float* wlen = f.rho;  // |omega| (store_vorticity_xsph)
  const int* start = nb_start3_.data();
#pragma omp parallel if (n >= kParallelMinNeighbors)
  {
#pragma omp for schedule(static)
    for (int i = 0; i < n; ++i) v[i] = pbf_velocity(c_, x[i], p[i], v[i]);
#pragma omp for schedule(static)
    for (int i = 0; i < n; ++i)
      store_vorticity_xsph(c_, f, i,
                           pbf_vorticity_xsph(c_, p, v, i, nb, gfac + start[i], BackendSum{}));
#pragma omp for schedule(static)
    for (int i = 0; i < n; ++i) {
      Vec3 d = dv[i];
      if (vort)
        d += dt * pbf_vorticity_accel(c_, p, omega, i, nb, wlen, gfac + start[i], BackendSum{});
      v[i] += d;
      x[i] = p[i];
    }
  }
}

}  // namespace swsph
