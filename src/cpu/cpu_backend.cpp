#include "cpu_backend.h"

#include <algorithm>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <unistd.h>
#ifdef __SSE2__
#include <emmintrin.h>
#endif

#include <memory>

#include "../core/bookkeeping.h"
#include "swsph/error.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace swsph {

std::string cpu_model_name() {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("model name", 0) == 0) {
      const auto p = line.find(':');
      if (p != std::string::npos) return line.substr(p + 2);
    }
  }
  return "unknown CPU";
}

std::string CpuBackend::device_name() const {
  int threads = 1;
#ifdef _OPENMP
  threads = omp_get_max_threads();
#endif
  return cpu_model_name() + " (" + std::to_string(threads) + " threads)";
}

namespace {
// Below this many particles a loop of cheap per-particle work runs on one thread: a fork-join
// costs more than the work, and far more on a shared, busy machine. Results do not depend on it.
constexpr int kParallelMin = 8192;

// a[k] = a[order[k]] for the first n entries (O(n), not O(capacity)).
template <class T>
void permute(std::vector<T>& a, const std::vector<int>& order, size_t n, bool parallel) {
  static thread_local std::vector<T> scratch;  // the calling thread's (taken before the loop)
  if (scratch.size() < n) scratch.resize(n);
  T* s = scratch.data();
  T* d = a.data();
  const int* o = order.data();
  const int nn = int(n);
#pragma omp parallel for schedule(static) if (parallel && nn >= kParallelMin)
  for (int k = 0; k < nn; ++k) s[k] = d[o[k]];
  std::copy(s, s + nn, d);
}

// The arrays are allocated at their capacities up front; a capacity the machine cannot hold is
// refused here rather than by the allocator (or the kernel's OOM killer).
void check_host_memory(size_t cap3, size_t cap_ghosts) {
  const double need = double(cap3) * double(field_bytes_3d()) + double(cap_ghosts) * sizeof(Vec3);
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
  if (pages <= 0 || page <= 0) return;
  const double have = double(pages) * double(page);
  if (need > 0.5 * have) {
    std::ostringstream m;
    m << std::setprecision(3) << "params: max_particles_3d = " << cap3 << " and max_ghosts = " << cap_ghosts
      << " need " << need / 1e9 << " GB up front, more than half of this machine's "
      << have / 1e9 << " GB; lower them";
    throw Error(m.str());
  }
}
}  // namespace

std::unique_ptr<Backend> make_cpu_backend(const SolverOptions&) {
  return std::make_unique<CpuBackend>();
}
std::string cpu_unavailable_reason(const SolverOptions&) { return ""; }

void CpuBackend::upload(const InitialState& s, const SimConst& c) {
  c_ = c;
  height_map_ = s.height_map;
  c_.terrain.map = height_map_.empty() ? nullptr : height_map_.data();
  c_.bodies = &bodies_;

  n2_ = int(s.x2.size());
  cap2_ = s.capacity_2d;
  grow2_ = cap2_ > n2_;
  f2_.resize(size_t(cap2_));
  xb_ = s.boundary;
  mb_.assign(xb_.size(), 0.0f);
  cs_b_ = s.boundary_cell_start;
  ce_b_ = s.boundary_cell_end;

  cap3_ = c_.params.max_particles_3d;
  const size_t cap = size_t(cap3_);
  check_host_memory(cap, size_t(c_.params.max_ghosts));
  f3_.resize(cap);
  delete_flag_.assign(cap, 0);
  spawn_flag_.assign(size_t(cap2_), 0);
  spawn_slot_.assign(size_t(cap2_), 0);
  ghosts_.assign(size_t(c_.params.max_ghosts), Vec3{0, 0, 0});
  write_state(initial_particle_state(s));
}

void CpuBackend::set_constants(const SimConst& c) {
  const float* map = c_.terrain.map;
  c_ = c;
  c_.terrain.map = map;
  c_.bodies = &bodies_;
}

void CpuBackend::set_bodies(const BodySet& b) { bodies_ = b; }

void CpuBackend::body_forces(BodyShare* out, int count) const {
  for (int k = 0; k < count; ++k)
    out[k] = size_t(k) < body_totals_.size() ? body_totals_[size_t(k)] : BodyShare{};
}

void CpuBackend::read_state(ParticleState& o, const StateParts& parts) const {
  const int n2 = counters_.n2, n3 = counters_.n3;
  o.resize(n2, n3, parts.fields_2d, parts.fields_3d);
  o.n2_step = n2_;
  visit_fields_2d(
      [&](FieldInfo fi, auto& to, const auto& from) {
        if (parts.fields_2d & field_bit(fi.index))
          std::copy(from.begin(), from.begin() + n2, to.begin());
      },
      o.f2, f2_);
  visit_fields_3d(
      [&](FieldInfo fi, auto& to, const auto& from) {
        if (parts.fields_3d & field_bit(fi.index))
          std::copy(from.begin(), from.begin() + n3, to.begin());
      },
      o.f3, f3_);
  o.boundary_mass = parts.boundary ? mb_ : std::vector<float>();
  if (parts.ghosts)
    o.ghosts.assign(ghosts_.begin(), ghosts_.begin() + counters_.n_ghosts);
  else
    o.ghosts.clear();
  o.counters = counters_;
}

void CpuBackend::write_state(const ParticleState& s) {
  check_state_fits(s, {cap2_, long(xb_.size()), cap3_, long(ghosts_.size()), !grow2_});
  body_totals_.clear();  // a restored state has no body stage of its own yet
  visit_fields_2d([&](FieldInfo, auto& to, const auto& from) {
    std::copy(from.begin(), from.end(), to.begin());
  }, f2_, s.f2);
  visit_fields_3d([&](FieldInfo, auto& to, const auto& from) {
    std::copy(from.begin(), from.end(), to.begin());
  }, f3_, s.f3);
  mb_ = s.boundary_mass;
  std::copy(s.ghosts.begin(), s.ghosts.end(), ghosts_.begin());
  counters_ = s.counters;
  n2_ = s.step_count_2d();
}

namespace {
template <class T>
size_t bytes_of(const std::vector<T>& v) {
  return v.capacity() * sizeof(T);
}
template <class... V>
size_t bytes_of(const V&... v) {
  return (bytes_of(v) + ...);
}
}  // namespace

// The host arrays as they stand (capacities; the scratch grows to its largest use).
MemoryUse CpuBackend::memory_use() const {
  size_t b2 = bytes_of(grid2_.order, grid2_.keys, grid2_.keys_tmp, grid2_.order_tmp, nb_thread_,
                       nb_begin_, nb_count_, spawn_flag_, spawn_slot_, spawn_x_, spawn_v_,
                       gain_, ghost_count_, ghost_offset_);
  visit_fields_2d([&](FieldInfo, const auto& a) { b2 += bytes_of(a); }, f2_);
  for (const std::vector<int>& l : nb_lists_) b2 += bytes_of(l);
  size_t b3 = bytes_of(grid3_.order, grid3_.keys, grid3_.keys_tmp, grid3_.order_tmp, nb_start3_,
                       nb_index3_, nb_rows3_, nb_count3_, nb_gfac3_, bgrad3_, delete_flag_);
  visit_fields_3d([&](FieldInfo, const auto& a) { b3 += bytes_of(a); }, f3_);
  const size_t grids = bytes_of(grid2_.cell_start, grid2_.cell_end, grid2_.filled, cs_b_, ce_b_,
                                grid3_.cell_start, grid3_.cell_end, grid3_.filled);
  const size_t other = bytes_of(xb_, mb_, ghosts_, height_map_);
  return memory_use_of(b2, cap2_, b3, cap3_, grids, other);
}

GridView2D CpuBackend::grid2d_view() const {
  return {c_.grid2d, grid2_.cell_start.data(), grid2_.cell_end.data()};
}
GridView2D CpuBackend::boundary_grid_view() const { return {c_.grid2d, cs_b_.data(), ce_b_.data()}; }
GridView3D CpuBackend::grid3d_view() const {
  return {c_.grid3d, grid3_.cell_start.data(), grid3_.cell_end.data()};
}

// ---- 2D shallow-water stages (docs/paper.md §1) ----

void CpuBackend::build_grid_2d() {
  n2_ = counters_.n2;  // the 2D particles of this step (dry landings append after its 2D stages)
  grid2_.build(c_.grid2d, f2_.x.data(), n2_);
  visit_fields_2d(
      [&](FieldInfo fi, auto& a) {
        if (fi.role == kState) permute(a, grid2_.order, size_t(n2_), false);
      },
      f2_);
}

namespace {
// The CPU's 2D grid walk: the rows of cells in grid.h's order (for_each_row_run), each row's
// candidates tested four at a time with SSE2. The test computes exactly length2(p - x_j) (the
// same float subtractions, products and sum, no contraction), so the hits, their order and their
// (d, r^2) are those of for_each_neighbor, to the bit: only the rejection of non-neighbours is
// faster. The walk over the rows within R for the points within R that pass hit(j, r2) (grid.h's
// for_each_neighbor with a pair test).
template <class Hit, class F>
void for_each_neighbor_sse(const GridView2D& grid, const Vec2* pos, Vec2 p, float R, Hit&& hit,
                           F&& f) {
  const float R2 = R * R;
#ifdef __SSE2__
  static_assert(sizeof(Vec2) == 2 * sizeof(float), "Vec2 is two packed floats");
  const __m128 px = _mm_set1_ps(p.x), pz = _mm_set1_ps(p.z), rr = _mm_set1_ps(R2);
#endif
  for_each_row_run(grid.g, neighbor_block_within(grid.g, p, R), p, FixedReach{R},
                   [&](int b0, int b1) {
    int j = grid.cell_start[b0];
    const int end = grid.cell_end[b1];
#ifdef __SSE2__
    for (; j + 4 <= end; j += 4) {
      const __m128 a = _mm_loadu_ps(&pos[j].x), b = _mm_loadu_ps(&pos[j + 2].x);
      const __m128 dx = _mm_sub_ps(px, _mm_shuffle_ps(a, b, _MM_SHUFFLE(2, 0, 2, 0)));
      const __m128 dz = _mm_sub_ps(pz, _mm_shuffle_ps(a, b, _MM_SHUFFLE(3, 1, 3, 1)));
      const __m128 r2 = _mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dz, dz));
      int hits = _mm_movemask_ps(_mm_cmplt_ps(r2, rr));
      if (!hits) continue;
      alignas(16) float ax[4], az[4], ar[4];
      _mm_store_ps(ax, dx);
      _mm_store_ps(az, dz);
      _mm_store_ps(ar, r2);
      while (hits) {
        const int t = __builtin_ctz(unsigned(hits));
        hits &= hits - 1;
        if (hit(j + t, ar[t])) f(j + t, Vec2{ax[t], az[t]}, ar[t]);
      }
    }
#endif
    for (; j < end; ++j) {
      const Vec2 d = p - pos[j];
      const float r2 = length2(d);
      if (r2 < R2 && hit(j, r2)) f(j, d, r2);
    }
  });
}
// The 2D neighbour visitor of the CPU stages (shallow_water.h's GridNeighbors2D, faster).
struct CpuNeighbors2D {
  GridView2D grid;
  const Vec2* x;
  float R;
  template <class F>
  void operator()(Vec2 p, F&& f) const {
    for_each_neighbor_sse(grid, x, p, R, AnyPair{}, f);
  }
  template <class Hit, class F>
  void within(Vec2 p, float Rs, Hit&& hit, F&& f) const {
    for_each_neighbor_sse(grid, x, p, Rs, hit, f);
  }
  // (own: the pair radius's lower bound, which the GPU's walk culls cells by; every cell here)
  template <class Hit, class F>
  void within(Vec2 p, float Rs, Hit&& hit, F&& f, float) const {
    within(p, Rs, hit, f);
  }
};

}  // namespace

void CpuBackend::boundary_mass_2d() {
  const Fluid2D f = fluid2d();
  const GridView2D g = grid2d_view();
  const int nb = int(xb_.size());
  const CpuNeighbors2D nbr{g, f.x, c_.support_2d};
  if (variable_smoothing(c_)) {
    // every particle's support guess from its last density, then the masses over those supports
    const int n = f.n;
    float rs = c_.support_min_2d;
#pragma omp parallel for schedule(static) reduction(max : rs) if (n >= kParallelMin)
    for (int i = 0; i < n; ++i) {
      f.support[i] = support_of(c_, f.m[i], f.rho[i]);
      rs = std::max(rs, f.support[i]);
    }
#pragma omp parallel for schedule(static)
    for (int b = 0; b < nb; ++b)
      mb_[size_t(b)] = boundary_mass_variable(c_, nbr, f, xb_[size_t(b)], rs, BackendSum{});
    return;
  }
#pragma omp parallel for schedule(static)
  for (int b = 0; b < nb; ++b)
    mb_[size_t(b)] = boundary_mass(c_, nbr, f, xb_[size_t(b)], BackendSum{});
}

namespace {
// Fluid neighbours from the grid, appending each neighbour's index to `out` as it is visited.
struct RecordingNeighbors2D {
  CpuNeighbors2D grid;
  std::vector<int>* out;
  template <class F>
  void operator()(Vec2 p, F&& f) const {
    grid(p, [&](int j, Vec2 d, float r2) {
      out->push_back(j);
      f(j, d, r2);
    });
  }
  template <class Hit, class F>
  void within(Vec2 p, float Rs, Hit&& hit, F&& f) const {
    grid.within(p, Rs, hit, [&](int j, Vec2 d, float r2) {
      out->push_back(j);
      f(j, d, r2);
    });
  }
  // (own: the pair radius's lower bound, which the GPU's walk culls cells by; every cell here)
  template <class Hit, class F>
  void within(Vec2 p, float Rs, Hit&& hit, F&& f, float) const {
    within(p, Rs, hit, f);
  }
};
// Replays a recorded list: the same neighbours in the same order, with d and r^2 recomputed
// from the same positions, so the sums equal the grid walk's to the last bit.
struct ListNeighbors2D {
  const int* j;
  int count;
  const Vec2* x;
  template <class F>
  void operator()(Vec2 p, F&& f) const {
    for (int k = 0; k < count; ++k) {
      const Vec2 d = p - x[j[k]];
      f(j[k], d, length2(d));
    }
  }
  // (the list's walk held every pair the replay's hit passes: its radius was at least Rs)
  template <class Hit, class F>
  void within(Vec2 p, float, Hit&& hit, F&& f) const {
    for (int k = 0; k < count; ++k) {
      const Vec2 d = p - x[j[k]];
      const float r2 = length2(d);
      if (hit(j[k], r2)) f(j[k], d, r2);
    }
  }
  // (own: the pair radius's lower bound, which the GPU's walk culls cells by; every cell here)
  template <class Hit, class F>
  void within(Vec2 p, float Rs, Hit&& hit, F&& f, float) const {
    within(p, Rs, hit, f);
  }
};
// pass(i, nb) for every particle i, in parallel, nb a grid visitor that records the neighbours it
// visits: one list buffer per thread, each particle's slice recorded by (thread, begin, count),
// for the later passes of the step to replay.
struct NeighborLists {
  std::vector<std::vector<int>>& lists;
  std::vector<int>&thread_of, &begin_of, &count_of;
};
template <class Pass>
void record_lists(int n, const CpuNeighbors2D& grid, NeighborLists out, Pass&& pass) {
  out.lists.resize(size_t(thread_count()));
  out.thread_of.resize(size_t(n));
  out.begin_of.resize(size_t(n));
  out.count_of.resize(size_t(n));
#pragma omp parallel
  {
    const int t = thread_index();
    // a thread-local vector while filling: the vectors' headers in `lists` share cache lines
    std::vector<int> list;
    list.swap(out.lists[size_t(t)]);
    list.clear();
    const RecordingNeighbors2D nb{grid, &list};
    // dynamic: the neighbour counts follow the depth, and deep water piles up in places
#pragma omp for schedule(dynamic, 512)
    for (int i = 0; i < n; ++i) {
      const size_t begin = list.size();
      pass(i, nb);
      out.thread_of[size_t(i)] = t;
      out.begin_of[size_t(i)] = int(begin);
      out.count_of[size_t(i)] = int(list.size() - begin);
    }
    list.swap(out.lists[size_t(t)]);
  }
}
}  // namespace

void CpuBackend::density_2d() {
  const Fluid2D f = fluid2d();
  const Boundary2D b = boundary2d();
  const GridView2D g = grid2d_view(), gb = boundary_grid_view();
  const int n = f.n;
  if (variable_smoothing(c_)) {
    // density and support solved together (its walks' radii change: no list is kept; forces_2d
    // records its own); the largest support bounds the force pass's pairs
    const CpuNeighbors2D nb{g, f.x, c_.support_2d}, bnb{gb, b.x, c_.support_2d};
    float rs = c_.support_min_2d;
#pragma omp parallel for schedule(dynamic, 512) reduction(max : rs)
    for (int i = 0; i < n; ++i) {
      store_density_support_2d(c_, f, i, density_support_2d(c_, nb, f, bnb, b, i, BackendSum{}));
      rs = std::max(rs, f.support[i]);
    }
    support_bound_ = rs;
    return;
  }
  // The fluid neighbour lists of this pass are kept for forces_2d (positions do not move in
  // between).
  const CpuNeighbors2D bnb{gb, b.x, c_.support_2d};
  const NeighborLists lists{nb_lists_, nb_thread_, nb_begin_, nb_count_};
  record_lists(n, CpuNeighbors2D{g, f.x, c_.support_2d}, lists,
               [&](int i, const RecordingNeighbors2D& nb) {
                 store_density_2d(c_, f, i, ::swsph::density_2d(c_, nb, f, bnb, b, f.x[i], BackendSum{}));
               });
}


void CpuBackend::forces_2d() {
  const Fluid2D f = fluid2d();
  const Boundary2D b = boundary2d();
  const CpuNeighbors2D bnb{boundary_grid_view(), b.x, c_.support_2d};
  const int n = f.n;
  if (variable_smoothing(c_)) {
    // the pairs within max(R_i, R_j), walked on the grid and kept (as the density pass keeps its
    // lists with the fixed support) for bodies_2d
    const float rs = std::min(support_bound_, c_.support_max_2d);
    const NeighborLists lists{nb_lists_, nb_thread_, nb_begin_, nb_count_};
    record_lists(n, CpuNeighbors2D{grid2d_view(), f.x, c_.support_2d}, lists,
                 [&](int i, const RecordingNeighbors2D& nb) {
                   f.a[i] = acceleration_2d_gradh(c_, nb, f, bnb, b, i, rs, BackendSum{});
                 });
    return;
  }
  if (c_.params.shock_alpha_2d > 0.0f) {  // the fixed support with the shock term
#pragma omp parallel for schedule(dynamic, 512)
    for (int i = 0; i < n; ++i) {
      const std::vector<int>& list = nb_lists_[size_t(nb_thread_[size_t(i)])];
      const ListNeighbors2D nb{list.data() + nb_begin_[size_t(i)], nb_count_[size_t(i)], f.x};
      f.a[i] = acceleration_2d_gradh(c_, nb, f, bnb, b, i, c_.support_2d, BackendSum{});
    }
    return;
  }
#pragma omp parallel for schedule(dynamic, 512)
  for (int i = 0; i < n; ++i) {
    const std::vector<int>& list = nb_lists_[size_t(nb_thread_[size_t(i)])];
    const ListNeighbors2D nb{list.data() + nb_begin_[size_t(i)], nb_count_[size_t(i)], f.x};
    f.a[i] = acceleration_2d(c_, nb, f, bnb, b, i, BackendSum{});
  }
}

// The body stage (bodies.h): the head of every particle, then its gradient over the density
// pass's neighbour lists, then each body's shares summed in particle order.
void CpuBackend::bodies_2d() {
  const Fluid2D f = fluid2d();
  const int n = f.n;
  const float kappa = c_.params.body_stiffness;
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) f.body_head[i] = body_head(bodies_, kappa, f.x[i], f.s[i].y);
#pragma omp parallel for schedule(dynamic, 512)
  for (int i = 0; i < n; ++i) {
    const std::vector<int>& list = nb_lists_[size_t(nb_thread_[size_t(i)])];
    const ListNeighbors2D nb{list.data() + nb_begin_[size_t(i)], nb_count_[size_t(i)], f.x};
    apply_body_head(c_, f, i, body_head_gradient(c_, nb, f, i, BackendSum{}));
  }
  body_totals_.assign(size_t(bodies_.count), BodyShare{});
  for (int k = 0; k < bodies_.count; ++k)
    for (int i = 0; i < n; ++i)
      body_totals_[size_t(k)] += body_share(bodies_, k, c_.params.rest_density, c_.params.gravity,
                                            f.x[i], f.body_total_head[i],
                                            f.m[i] * f.inv_rho[i], f.body_push[i]);
}

void CpuBackend::clear_body_sums() {
  body_sums_.resize(size_t(thread_count()));
  for (std::vector<BodyShare>& p : body_sums_) p.assign(size_t(bodies_.count), BodyShare{});
}

void CpuBackend::add_body_sums() {
  if (body_totals_.size() != size_t(bodies_.count)) return;  // no body stage ran yet
  for (const std::vector<BodyShare>& p : body_sums_)
    for (size_t k = 0; k < p.size(); ++k) body_totals_[k] += p[k];
}

void CpuBackend::integrate_2d() {
  const Fluid2D f = fluid2d();
  const int n = f.n;
  // the bodies' walls' pushes (bodies.h)
  clear_body_sums();
#pragma omp parallel
  {
    std::vector<BodyShare>& mine = body_sums_[size_t(thread_index())];
#pragma omp for schedule(static)
    for (int i = 0; i < n; ++i) {
      Vec2 du;
      const int k = ::swsph::integrate_2d(c_, f.x[i], f.u[i], f.a[i], f.h[i], &du);
      if (k >= 0) mine[size_t(k)] += body_contact_share(bodies_, k, f.m[i], c_.params.dt, f.x[i], du);
    }
  }
  add_body_sums();
  if (c_.sources_2d.count == 0) return;
  // sources and sinks at the new positions (sources.h); the counters summed in particle order
  const Source2DSet& s = c_.sources_2d;
  for (int i = 0; i < n; ++i) {
    const float dm = source_mass_change(s, c_.params.rest_density, c_.params.dt, c_.mass_per_depth,
                                        f.x[i], f.m[i], f.inv_rho[i]);
    if (dm == 0.0f) continue;
    f.m[i] += dm;
    count_source_mass(counters_.mass_added_2d, counters_.mass_removed_2d, dm);
  }
}

void CpuBackend::emit_3d(const std::vector<Vec3>& x, const std::vector<Vec3>& v) {
  const int wanted = int(x.size());
  const int accepted = spawns_accepted(counters_, wanted, cap3_);
  const Fluid3D d = f3_.view(cap3_, cap3_);
  for (int k = 0; k < accepted; ++k)
    init_particle_3d(d, spawn_index(counters_, k), x[size_t(k)], v[size_t(k)], spawn_id(counters_, k));
  commit_emissions(counters_, wanted, accepted);
}

// ---- timers ----

void CpuBackend::timer_begin(int stage) { t0_[stage] = std::chrono::steady_clock::now(); }
void CpuBackend::timer_end(int stage) {
  seconds_[size_t(stage)] +=
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_[stage]).count();
}

}  // namespace swsph
