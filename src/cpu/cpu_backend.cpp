#include "cpu_backend.h"

#include <algorithm>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <unistd.h>

#include "../core/snapshot.h"
#include "swsph/error.hpp"
#include <thread>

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

template <class T>
void CpuBackend::permute(std::vector<T>& a, const std::vector<int>& order, size_t n) {
  // O(n), not O(capacity): only the first n entries are live
  static thread_local std::vector<T> scratch;
  scratch.resize(n);
  for (size_t k = 0; k < n; ++k) scratch[k] = a[size_t(order[k])];
  std::copy(scratch.begin(), scratch.begin() + std::ptrdiff_t(n), a.begin());
}

namespace {
// The 3D and ghost arrays are allocated at their capacities up front; a capacity the machine
// cannot hold is refused here rather than by the allocator (or the kernel's OOM killer).
void check_host_memory(size_t cap3, size_t cap_ghosts) {
  const double per_3d = 5 * sizeof(Vec3) + 2 * sizeof(float) + 2 * sizeof(int);
  const double need = double(cap3) * per_3d + double(cap_ghosts) * sizeof(Vec3);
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

void CpuBackend::upload(const InitialState& s, const SimConst& c) {
  c_ = c;
  height_map_ = s.height_map;
  c_.terrain.map = height_map_.empty() ? nullptr : height_map_.data();

  const size_t n2 = s.x2.size();
  x2_ = s.x2;
  u2_ = s.u2;
  m2_ = s.m2;
  a2_.assign(n2, Vec2{0, 0});
  rho2_.assign(n2, 0.0f);
  h2_.assign(n2, 0.0f);
  hprev2_.assign(n2, 0.0f);
  s2_.assign(n2, Vec3{0, 0, 0});
  sprev2_.assign(n2, Vec3{0, 0, 0});
  id2_.resize(n2);
  for (size_t i = 0; i < n2; ++i) id2_[i] = int(i);

  // Boundary particles never move: sort them by cell once.
  gridb_.build(c_.grid2d, s.boundary.data(), int(s.boundary.size()));
  xb_.resize(s.boundary.size());
  for (size_t k = 0; k < xb_.size(); ++k) xb_[k] = s.boundary[size_t(gridb_.order[k])];
  mb_.assign(xb_.size(), 0.0f);

  const size_t cap = size_t(c_.max_particles_3d);
  check_host_memory(cap, size_t(c_.max_ghosts));
  if (s.x3.size() > cap)
    throw Error("scene holds " + std::to_string(s.x3.size()) +
                " 3D particles, more than max_particles_3d = " + std::to_string(cap));
  x3_.assign(cap, Vec3{0, 0, 0});
  v3_ = p3_ = dp3_ = omega3_ = x3_;
  lambda3_.assign(cap, 0.0f);
  rho3_.assign(cap, 0.0f);
  id3_.assign(cap, -1);
  n3_ = int(s.x3.size());
  for (int i = 0; i < n3_; ++i) {
    x3_[size_t(i)] = s.x3[size_t(i)];
    v3_[size_t(i)] = s.v3[size_t(i)];
    p3_[size_t(i)] = s.x3[size_t(i)];
    id3_[size_t(i)] = i;
  }
  next_id3_ = n3_;
  spawn_flag_.assign(n2, 0);
  spawn_slot_.assign(n2, 0);
  delete_flag_.assign(cap, 0);
  ghosts_.assign(size_t(c_.max_ghosts), Vec3{0, 0, 0});
  n_ghosts_ = 0;
  counters_ = Counters{};
}

Fluid2D CpuBackend::fluid2d() {
  return {x2_.data(), u2_.data(), a2_.data(), m2_.data(), rho2_.data(), h2_.data(),
          hprev2_.data(), s2_.data(), sprev2_.data(), id2_.data(), int(x2_.size())};
}
Boundary2D CpuBackend::boundary2d() { return {xb_.data(), mb_.data(), int(xb_.size())}; }
Fluid3D CpuBackend::fluid3d() {
  return {x3_.data(), v3_.data(), p3_.data(), dp3_.data(), lambda3_.data(), rho3_.data(),
          omega3_.data(), id3_.data(), n3_, int(x3_.size())};
}
GridView2D CpuBackend::grid2d_view() const {
  return {c_.grid2d, grid2_.cell_start.data(), grid2_.cell_end.data()};
}
GridView2D CpuBackend::boundary_grid_view() const {
  return {c_.grid2d, gridb_.cell_start.data(), gridb_.cell_end.data()};
}
GridView3D CpuBackend::grid3d_view() const {
  return {c_.grid3d, grid3_.cell_start.data(), grid3_.cell_end.data()};
}

void CpuBackend::download(Snapshot& o) const {
  fill_snapshot({x2_.data(), u2_.data(), s2_.data(), h2_.data(), m2_.data(), id2_.data(),
                 x2_.size(), x3_.data(), v3_.data(), id3_.data(), size_t(n3_), ghosts_.data(),
                 size_t(n_ghosts_)},
                o);
}

Counters CpuBackend::counters() const {
  Counters k = counters_;
  k.n2d = long(x2_.size());
  k.n3d = n3_;
  k.n_ghosts = n_ghosts_;
  k.n_boundary = long(xb_.size());
  return k;
}

// ---- 2D shallow-water stages (SPEC 1) ----

void CpuBackend::build_grid_2d() {
  const int n = int(x2_.size());
  grid2_.build(c_.grid2d, x2_.data(), n);
  const auto& o = grid2_.order;
  const size_t nn = size_t(n);
  permute(x2_, o, nn); permute(u2_, o, nn); permute(a2_, o, nn); permute(m2_, o, nn);
  permute(rho2_, o, nn); permute(h2_, o, nn); permute(hprev2_, o, nn);
  permute(s2_, o, nn); permute(sprev2_, o, nn); permute(id2_, o, nn);
}

void CpuBackend::boundary_mass_2d() {
  const Fluid2D f = fluid2d();
  const GridView2D g = grid2d_view();
  const int nb = int(xb_.size());
  const GridNeighbors2D nbr{g, f.x, c_.R2d};
#pragma omp parallel for schedule(static)
  for (int b = 0; b < nb; ++b)
    mb_[size_t(b)] = boundary_mass(c_, nbr, f, xb_[size_t(b)], BackendSum{});
}

namespace {
// Fluid neighbours from the grid, appending each neighbour's index to `out` as it is visited.
struct RecordingNeighbors2D {
  GridNeighbors2D grid;
  std::vector<int>* out;
  template <class F>
  void operator()(Vec2 p, F&& f) const {
    grid(p, [&](int j, Vec2 d, float r2) {
      out->push_back(j);
      f(j, d, r2);
    });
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
};
int thread_index() {
#ifdef _OPENMP
  return omp_get_thread_num();
#else
  return 0;
#endif
}
int thread_count() {
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return 1;
#endif
}
}  // namespace

void CpuBackend::density_2d() {
  const Fluid2D f = fluid2d();
  const Boundary2D b = boundary2d();
  const GridView2D g = grid2d_view(), gb = boundary_grid_view();
  const int n = f.n;
  // The fluid neighbour lists of this pass are kept for forces_2d (positions do not move in
  // between): one list buffer per thread, each particle's slice recorded by (thread, begin, count).
  nb_lists_.resize(size_t(thread_count()));
  nb_thread_.resize(size_t(n));
  nb_begin_.resize(size_t(n));
  nb_count_.resize(size_t(n));
#pragma omp parallel
  {
    const int t = thread_index();
    // a thread-local vector while filling: the vectors' headers in nb_lists_ share cache lines
    std::vector<int> list;
    list.swap(nb_lists_[size_t(t)]);
    list.clear();
    const RecordingNeighbors2D nb{GridNeighbors2D{g, f.x, c_.R2d}, &list};
    const GridNeighbors2D bnb{gb, b.x, c_.R2d};
#pragma omp for schedule(static)
    for (int i = 0; i < n; ++i) {
      f.h_prev[i] = f.h[i];
      f.s_prev[i] = f.s[i];
      const size_t begin = list.size();
      f.rho[i] = ::swsph::density_2d(c_, nb, f, bnb, b, f.x[i], BackendSum{});
      f.h[i] = depth_from_density(c_, f.rho[i]);
      f.s[i] = surface_point(c_, f.x[i], f.h[i]);
      nb_thread_[size_t(i)] = t;
      nb_begin_[size_t(i)] = int(begin);
      nb_count_[size_t(i)] = int(list.size() - begin);
    }
    list.swap(nb_lists_[size_t(t)]);
  }
}

void CpuBackend::forces_2d() {
  const Fluid2D f = fluid2d();
  const Boundary2D b = boundary2d();
  const GridNeighbors2D bnb{boundary_grid_view(), b.x, c_.R2d};
  const int n = f.n;
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) {
    const std::vector<int>& list = nb_lists_[size_t(nb_thread_[size_t(i)])];
    const ListNeighbors2D nb{list.data() + nb_begin_[size_t(i)], nb_count_[size_t(i)], f.x};
    f.a[i] = acceleration_2d(c_, nb, f, bnb, b, i, BackendSum{});
  }
}

void CpuBackend::integrate_2d() {
  const Fluid2D f = fluid2d();
  const int n = f.n;
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) ::swsph::integrate_2d(c_, f.x[i], f.u[i], f.a[i], f.h[i]);
}

// ---- timers ----

void CpuBackend::timer_begin(int stage) { t0_[stage] = std::chrono::steady_clock::now(); }
void CpuBackend::timer_end(int stage) {
  seconds_[size_t(stage)] +=
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_[stage]).count();
}

}  // namespace swsph
