// PBF stages of the CPU backend (SPEC 2): OpenMP loops over the per-particle functions of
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
}  // namespace

void CpuBackend::pbf_predict() {
  const int n = n3_;
  const Vec3 a = pbf_external_accel(c_);
  const float dt = c_.dt;
  Vec3* x = x3_.data();
  Vec3* v = v3_.data();
  Vec3* p = p3_.data();
#pragma omp parallel for schedule(static) if (n >= kParallelMin)
  for (int i = 0; i < n; ++i) {
    v[i] += dt * a;
    p[i] = pbf_collide(c_, x[i] + dt * v[i], x[i]);
  }
}

void CpuBackend::build_grid_3d() {
  const int n = n3_;
  grid3_.build(c_.grid3d, p3_.data(), n);
  const int* o = grid3_.order.data();
  // Reorder x, v, p, id by cell in one parallel region, through scratch arrays that are free
  // here (dp, omega, the boundary gradients; the iterations and finalize overwrite them).
  if (bgrad3_.size() < x3_.size()) bgrad3_.resize(x3_.size());
  if (sort_scratch_id3_.size() < size_t(n)) sort_scratch_id3_.resize(size_t(n));
  Vec3 *x = x3_.data(), *v = v3_.data(), *p = p3_.data();
  Vec3 *sx = dp3_.data(), *sv = omega3_.data(), *sp = bgrad3_.data();
  int *id = id3_.data(), *sid = sort_scratch_id3_.data();
#pragma omp parallel if (n >= kParallelMin)
  {
#pragma omp for schedule(static)
    for (int k = 0; k < n; ++k) {
      const int j = o[k];
      sx[k] = x[j];
      sv[k] = v[j];
      sp[k] = p[j];
      sid[k] = id[j];
    }
#pragma omp for schedule(static)
    for (int k = 0; k < n; ++k) {
      x[k] = sx[k];
      v[k] = sv[k];
      p[k] = sp[k];
      id[k] = sid[k];
    }
  }
  build_neighbors_3d();
}

namespace {
// Neighbour search over the sorted grid: the three x-adjacent cells of a (y, z) row are one
// contiguous index range, so 9 ranges cover the 27 cells. Calls f(j) for j != i within R.
template <class F>
void grid_rows(const GridView3D& gv, const Vec3* p, int i, float R2, F&& f) {
  const GridGeom3D& g = gv.g;
  const Vec3 pi = p[i];
  const int cx = g.cx(pi.x), cy = g.cy(pi.y), cz = g.cz(pi.z);
  const int x0 = std::max(cx - 1, 0), x1 = std::min(cx + 1, g.nx - 1);
  for (int z = std::max(cz - 1, 0); z <= std::min(cz + 1, g.nz - 1); ++z)
    for (int y = std::max(cy - 1, 0); y <= std::min(cy + 1, g.ny - 1); ++y) {
      const int row = (z * g.ny + y) * g.nx;
      const int e = gv.cell_end[row + x1];
      for (int j = gv.cell_start[row + x0]; j < e; ++j) {
        if (j == i) continue;
        if (length2(pi - p[j]) < R2) f(j);
      }
    }
}
}  // namespace

void CpuBackend::build_neighbors_3d() {
  const int n = n3_;
  const GridView3D gv = grid3d_view();
  const Vec3* p = p3_.data();
  const float R2 = c_.R3d * c_.R3d;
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
#pragma omp parallel for schedule(static) reduction(max : most) if (n >= kParallelMin)
    for (int i = 0; i < n; ++i) {
      int* l = rows + size_t(i) * stride;
      int k = 0;
      grid_rows(gv, p, i, R2, [&](int j) {
        if (size_t(k) < stride) l[k] = j;
        ++k;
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
  const int n = n3_;
  const PbfNeighborList nb{nb_start3_.data(), nb_index3_.data()};
  if (bgrad3_.size() < size_t(n)) bgrad3_.resize(x3_.size());
  const Vec3* x = x3_.data();
  Vec3* p = p3_.data();
  Vec3* dp = dp3_.data();
  Vec3* bgrad = bgrad3_.data();
  float* lambda = lambda3_.data();
  float* rho = rho3_.data();
  float* gfac = nb_gfac3_.data();
  const int* start = nb_start3_.data();
#pragma omp parallel if (n >= kParallelMin)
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
#pragma omp for schedule(static)
    for (int i = 0; i < n; ++i) p[i] = pbf_collide(c_, p[i] + dp[i], x[i]);
  }
}

void CpuBackend::pbf_finalize() {
  const int n = n3_;
  const PbfNeighborList nb{nb_start3_.data(), nb_index3_.data()};
  Vec3* x = x3_.data();
  Vec3* v = v3_.data();
  const Vec3* p = p3_.data();
  Vec3* dv = dp3_.data();
  Vec3* omega = omega3_.data();
  const bool vort = c_.vort_eps > 0.0f;
  const float xc = c_.xsph_c, dt = c_.dt;
  float* gfac = nb_gfac3_.data();
  float* wlen = rho3_.data();  // |omega|; the densities are not needed after the iterations
  const int* start = nb_start3_.data();
#pragma omp parallel if (n >= kParallelMin)
  {
#pragma omp for schedule(static)
    for (int i = 0; i < n; ++i) v[i] = pbf_velocity(c_, x[i], p[i], v[i]);
#pragma omp for schedule(static)
    for (int i = 0; i < n; ++i) {
      const PbfVortXsph r = pbf_vorticity_xsph(c_, p, v, i, nb, gfac + start[i], BackendSum{});
      omega[i] = r.omega;
      wlen[i] = length(r.omega);
      dv[i] = xc * r.xsph;
    }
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
