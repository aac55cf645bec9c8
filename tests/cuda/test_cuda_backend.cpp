// CUDA backend against the CPU reference. Without a usable device every GPU test skips (CI);
// the tests of the run-time switch and of the error reporting run everywhere.
//
// Tolerances: each stage from identical inputs, float32 on both sides, compared per array as
// max_i |gpu_i - cpu_i| / max_i |cpu_i| <= 1e-5 (kStageTol), with orders and counts exact.
// 200-step runs of a scene: 2D count exact, 3D count within 2% (at least 2 particles), total mass
// within 1e-4 relative, total momentum within 1e-4 of sum_i m_i |v_i| (the momentum's own scale;
// the total itself can be near zero by symmetry).
#include <cuda_runtime.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "../lid_tank.h"
#include "../splash_basin.h"
#include "../sw_fixtures.h"
#include "../test_util.h"
#include "core/setup.h"
#include "core/step_sequence.h"
#include "cpu/cpu_backend.h"
#include "cuda/cuda_backend.h"
#include "swsph/swsph.hpp"

namespace {

using namespace swsph;

constexpr double kStageTol = 1e-5;

std::string no_gpu_reason() {
  int n = 0;
  const cudaError_t e = cudaGetDeviceCount(&n);
  if (e != cudaSuccess) {
    cudaGetLastError();
    return std::string("no usable CUDA device: ") + cudaGetErrorString(e);
  }
  if (n == 0) return "no CUDA device";
  return "";
}

#define REQUIRE_GPU()                                       \
  do {                                                      \
    const std::string why_ = no_gpu_reason();               \
    if (!why_.empty()) GTEST_SKIP() << why_;                \
  } while (0)

using swsph_test::splash_basin;

StepPlan plan_of(const SimConst& c, const InitialState& init) {
  StepPlan p = make_step_plan(c, init.capacity_2d);
  p.timers = false;
  return p;
}

// max |g - c| / max |c| over float arrays (0 when both are all zero)
double rel_err(const float* c, const float* g, size_t n) {
  double dmax = 0.0, cmax = 0.0;
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(g[i]) || !std::isfinite(c[i])) return 1e30;
    dmax = std::max(dmax, std::fabs(double(g[i]) - double(c[i])));
    cmax = std::max(cmax, std::fabs(double(c[i])));
  }
  if (dmax == 0.0) return 0.0;
  return cmax > 0.0 ? dmax / cmax : 1e30;
}
template <class T>
double rel_err_v(const T* c, const std::vector<T>& g, size_t n) {
  EXPECT_EQ(g.size(), n);
  const size_t k = sizeof(T) / sizeof(float);
  return rel_err(reinterpret_cast<const float*>(c), reinterpret_cast<const float*>(g.data()),
                 std::min(n, g.size()) * k);
}
double rel_err_f(const std::vector<float>& c, const std::vector<float>& g) {
  EXPECT_EQ(c.size(), g.size());
  return rel_err(c.data(), g.data(), std::min(c.size(), g.size()));
}

struct ErrTable {
  double tol = kStageTol;
  std::map<std::string, double> worst;
  void add(const std::string& what, double e) {
    double& w = worst[what];
    w = std::max(w, e);
    EXPECT_LE(e, tol) << what;
  }
  void print(const std::string& title) const {
    std::printf("[ %s: worst relative error per stage and array ]\n", title.c_str());
    for (const auto& kv : worst) std::printf("  %-28s %.3e\n", kv.first.c_str(), kv.second);
  }
};

void compare_2d(ErrTable& t, const std::string& st, const Snapshot& c, const Snapshot& g) {
  ASSERT_EQ(c.x2.size(), g.x2.size()) << st;
  ASSERT_EQ(c.id2, g.id2) << st << ": 2D order differs";
  t.add(st + ".x2", std::max(rel_err_f(c.x2, g.x2), rel_err_f(c.z2, g.z2)));
  t.add(st + ".u2", std::max(rel_err_f(c.vx2, g.vx2), rel_err_f(c.vz2, g.vz2)));
  t.add(st + ".y2", rel_err_f(c.y2, g.y2));
  t.add(st + ".depth2", rel_err_f(c.depth2, g.depth2));
  t.add(st + ".mass2", rel_err_f(c.mass2, g.mass2));
}
void compare_3d(ErrTable& t, const std::string& st, const Snapshot& c, const Snapshot& g) {
  ASSERT_EQ(c.x3.size(), g.x3.size()) << st << ": 3D count differs";
  ASSERT_EQ(c.id3, g.id3) << st << ": 3D order differs";
  t.add(st + ".x3", std::max({rel_err_f(c.x3, g.x3), rel_err_f(c.y3, g.y3), rel_err_f(c.z3, g.z3)}));
  t.add(st + ".v3",
        std::max({rel_err_f(c.vx3, g.vx3), rel_err_f(c.vy3, g.vy3), rel_err_f(c.vz3, g.vz3)}));
}

// Every field of a backend's state (fields.h), the boundary masses and the ghosts.
ParticleState state_of(const Backend& b) {
  ParticleState s;
  b.read_state(s, StateParts{});
  return s;
}

// One field of the two states, by its table name (2D or 3D), as the worst relative error.
double field_err(const ParticleState& c, const ParticleState& g, bool three_d, const char* name) {
  double e = -1.0;
  auto cmp = [&](FieldInfo fi, const auto& a, const auto& b) {
    if (std::string(fi.name) != name) return;
    EXPECT_EQ(a.size(), b.size()) << name;
    e = rel_err_v(a.data(), b, a.size());
  };
  if (three_d)
    visit_fields_3d(cmp, c.f3, g.f3);
  else
    visit_fields_2d(cmp, c.f2, g.f2);
  EXPECT_GE(e, 0.0) << "no field " << name;
  return e;
}

void expect_same_counters(const ParticleState& c, const ParticleState& g, const std::string& st) {
  EXPECT_EQ(c.counters.n3, g.counters.n3) << st;
  EXPECT_EQ(c.counters.n_ghosts, g.counters.n_ghosts) << st;
  EXPECT_EQ(c.counters.next_id, g.counters.next_id) << st;
  EXPECT_EQ(c.counters.spawned, g.counters.spawned) << st;
  EXPECT_EQ(c.counters.refused_spawns, g.counters.refused_spawns) << st;
  EXPECT_EQ(c.counters.deleted, g.counters.deleted) << st;
  EXPECT_EQ(c.counters.ghosts_dropped, g.counters.ghosts_dropped) << st;
  EXPECT_EQ(c.counters.n2, g.counters.n2) << st;
  EXPECT_EQ(c.counters.splits, g.counters.splits) << st;
  EXPECT_EQ(c.counters.refused_splits, g.counters.refused_splits) << st;
}

// Runs `warm_steps` steps on the CPU, then hands that state to a fresh CPU backend and the CUDA
// backend and compares every stage of `steps` more steps. resync: before each stage the CUDA
// backend is given the CPU's state, so each stage is compared from identical inputs (tolerance
// kStageTol); else the two run on their own and the table shows how far they drift (tol).
// split_count: where given, the particles split in the compared steps (CPU count).
void stage_parity(const Scene& scene, int warm_steps, int steps, const std::string& title,
                  bool resync = true, double tol = kStageTol, long* split_count = nullptr) {
  validate_scene(scene);
  const SimConst c = make_sim_const(scene);
  const InitialState init = make_initial_state(scene, c);
  const StepPlan plan = plan_of(c, init);

  // identical inputs: a warmed-up CPU state (moving water, 3D particles in flight)
  InitialState mid = init;
  {
    CpuBackend warm;
    warm.upload(init, c);
    prime(warm);
    for (int k = 0; k < warm_steps; ++k) step_sequence(warm, plan);
    // the live 2D particles, those appended after the last step's (landings, split halves)
    // included; a split particle's level starts again at 0
    const Fluid2D f = warm.fluid2d();
    const int n2 = warm.live_counters().n2;
    mid.x2.assign(f.x, f.x + n2);
    mid.u2.assign(f.u, f.u + n2);
    mid.m2.assign(f.m, f.m + n2);
    const Fluid3D g = warm.fluid3d();
    mid.x3.assign(g.x, g.x + g.n);
    mid.v3.assign(g.v, g.v + g.n);
    std::printf("%s: %d 2D, %d 3D particles after %d CPU steps\n", title.c_str(), n2, g.n,
                warm_steps);
  }
  CpuBackend cpu;
  CudaBackend gpu;
  cpu.upload(mid, c);
  gpu.upload(mid, c);
  prime(cpu);
  prime(gpu);

  ErrTable t;
  t.tol = tol;
  Snapshot sc, sg;
  ParticleState xc, xg;  // every field of each backend's state after a stage
  auto sync = [&] {
    if (resync) gpu.write_state(state_of(cpu));
  };
  auto snap = [&] {
    cpu.download(sc);
    gpu.download(sg);
    xc = state_of(cpu);
    xg = state_of(gpu);
  };
  auto field = [&](const std::string& st, bool three_d, const char* name) {
    t.add(st + "." + name, field_err(xc, xg, three_d, name));
  };
  snap();
  compare_2d(t, "prime", sc, sg);
  t.add("prime.boundary_mass", rel_err_f(xc.boundary_mass, xg.boundary_mass));
  long spawned = 0, deleted = 0, ghosts = 0;
  const long splits0 = cpu.counters().splits;
  for (int s = 0; s < steps; ++s) {
    sync(); cpu.build_grid_2d(); gpu.build_grid_2d();
    snap(); compare_2d(t, "grid_2d", sc, sg);

    sync(); cpu.boundary_mass_2d(); gpu.boundary_mass_2d();
    snap(); t.add("boundary_2d.mass", rel_err_f(xc.boundary_mass, xg.boundary_mass));
    sync(); cpu.density_2d(); gpu.density_2d();
    snap(); compare_2d(t, "density_2d", sc, sg);
    field("density_2d", false, "rho");
    field("density_2d", false, "h_prev");
    field("density_2d", false, "s_prev");
    if (variable_smoothing(c)) {  // the variable support (written only then)
      field("density_2d", false, "support");
      field("density_2d", false, "grad_scale");
    }
    sync(); cpu.forces_2d(); gpu.forces_2d();
    snap(); field("forces_2d", false, "a");

    if (plan.coupling) {
      const long before = cpu.counters().n3d;
      sync(); cpu.spawn_3d(); gpu.spawn_3d();
      spawned += cpu.counters().n3d - before;
      snap(); compare_2d(t, "spawn", sc, sg); compare_3d(t, "spawn", sc, sg);
      expect_same_counters(xc, xg, "spawn");
      // the scratch fields agree only from identical inputs (free running, each backend's
      // current 3D set holds its own leftovers: they are rewritten before they are read)
      if (resync)
        for (const char* f : {"p", "dp", "lambda", "rho", "omega"}) field("spawn", true, f);
    }
    sync(); cpu.integrate_2d(); gpu.integrate_2d();
    snap(); compare_2d(t, "integrate_2d", sc, sg);
    if (plan.splitting) {  // particle splitting (splitting.h): the halves and the new count
      sync(); cpu.split_2d(); gpu.split_2d();
      snap(); compare_2d(t, "split_2d", sc, sg);
      field("split_2d", false, "split_level");
      field("split_2d", false, "id");
      expect_same_counters(xc, xg, "split_2d");
    }

    if (plan.pbf) {
      sync(); cpu.pbf_predict(); gpu.pbf_predict();
      snap(); compare_3d(t, "predict_3d", sc, sg);
      field("predict_3d", true, "p");
      sync(); cpu.build_grid_3d(); gpu.build_grid_3d();
      snap(); compare_3d(t, "grid_3d", sc, sg);
      field("grid_3d", true, "p");
      for (int k = 0; k < plan.pbf_iterations; ++k) {
        // the first iteration after a write_state runs without the GPU's recorded list: it
        // records it again from the same grid
        sync(); cpu.pbf_iterate(); gpu.pbf_iterate();
        snap();
        for (const char* f : {"p", "lambda", "rho"}) field("iterate_3d", true, f);
      }
      sync(); cpu.pbf_finalize(); gpu.pbf_finalize();
      snap(); compare_3d(t, "finalize_3d", sc, sg);
      field("finalize_3d", true, "omega");
      field("finalize_3d", true, "rho");  // |omega| there on both backends
    }
    if (plan.coupling) {
      const long before = cpu.counters().deleted;
      sync(); cpu.delete_and_couple(); gpu.delete_and_couple();
      deleted += cpu.counters().deleted - before;
      snap(); compare_2d(t, "delete_couple", sc, sg); compare_3d(t, "delete_couple", sc, sg);
      expect_same_counters(xc, xg, "delete_couple");
    }
    if (plan.ghosts) {
      sync(); cpu.ghosts(); gpu.ghosts();
      snap();
      ASSERT_EQ(sc.xg.size(), sg.xg.size()) << "ghost count";
      ghosts += long(sc.xg.size());
      t.add("ghosts.x", std::max({rel_err_f(sc.xg, sg.xg), rel_err_f(sc.yg, sg.yg), rel_err_f(sc.zg, sg.zg)}));
      expect_same_counters(xc, xg, "ghosts");
    }
    const Counters kc = cpu.counters(), kg = gpu.counters();
    EXPECT_EQ(kc.spawned, kg.spawned);
    EXPECT_EQ(kc.refused_spawns, kg.refused_spawns);
    EXPECT_EQ(kc.deleted, kg.deleted);
    EXPECT_EQ(kc.ghosts_dropped, kg.ghosts_dropped);
    if (::testing::Test::HasFatalFailure()) break;
  }
  t.print(title + (resync ? " (each stage from the CPU's inputs)" : " (free running, drift)"));
  const long splits = cpu.counters().splits - splits0;
  if (split_count) *split_count = splits;
  std::printf("%s: over %d compared steps: %ld spawned, %ld deleted, %ld ghosts, %ld splits "
              "(CPU counts)\n", title.c_str(), steps, spawned, deleted, ghosts, splits);
}

// ---- run-time switch and errors: everywhere ----

TEST(CudaSwitch, CudaRefusedWithoutDeviceAutoFallsBack) {
  Scene s = load_scene(swsph_test::scene_path("dam_break_2d.json"));
  const std::string why = no_gpu_reason();
  if (!why.empty()) {
    try {
      Solver bad(s, "cuda");
      FAIL() << "backend cuda accepted without a device";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("backend 'cuda' is not available"), std::string::npos)
          << e.what();
    }
    Solver a(s, "auto");
    EXPECT_EQ(a.backend_name(), "cpu");
    EXPECT_FALSE(cuda_unavailable_reason().empty());
  } else {
    Solver a(s, "auto");
    EXPECT_EQ(a.backend_name(), "cuda");
    Solver g(s, "cuda");
    EXPECT_EQ(g.backend_name(), "cuda");
    std::printf("device: %s\n", g.device_name().c_str());
  }
}

// "cuda:N" picks device N; a device that does not exist, or a malformed N, is refused by name.
TEST(CudaSwitch, DeviceSelection) {
  const Scene s = load_scene(swsph_test::scene_path("dam_break_2d.json"));
  auto refused = [&](const std::string& backend, const std::string& part) {
    try {
      Solver bad(s, backend);
      ADD_FAILURE() << backend << " accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  refused("cuda:x", "expected cuda:N");
  refused("cuda:", "expected cuda:N");
  if (!no_gpu_reason().empty()) {
    refused("cuda:0", "backend 'cuda' is not available");
    return;
  }
  int count = 0;
  ASSERT_EQ(cudaGetDeviceCount(&count), cudaSuccess);
  refused("cuda:" + std::to_string(count), "does not exist");
  Solver a(s, "cuda:0"), b(s, "cuda");
  a.run(20);
  b.run(20);
  const Snapshot sa = a.snapshot(), sb = b.snapshot();
  EXPECT_EQ(sa.x2, sb.x2);  // device 0 is the default device
  EXPECT_EQ(sa.depth2, sb.depth2);
  std::printf("devices: %d; cuda:0 is %s\n", count, a.device_name().c_str());
}

TEST(CudaErrors, FailedCallBecomesErrorNamingTheCall) {
  try {
    SWSPH_CUDA(cudaMemcpy(nullptr, reinterpret_cast<void*>(16), 64, cudaMemcpyDeviceToHost));
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("cudaMemcpy(nullptr"), std::string::npos) << m;
    EXPECT_NE(m.find("CUDA error"), std::string::npos) << m;
  }
  cudaGetLastError();
}

// ---- GPU: the cell keys' sort ----

// Every onesweep tile sorts like std::stable_sort: keys of `bits` bits (many equal ones, and a
// run of the largest key as the grids' free slots have), values the keys' first places, across
// the lengths where CUB switches from one block to many and from one portion of blocks to more.
TEST(CudaSort, EveryTileIsAStableSortByKey) {
  REQUIRE_GPU();
  unsigned state = 12345u;
  auto next = [&] { return state = state * 1664525u + 1013904223u; };
  for (const int n : {1, 100, 4864, 4865, 13689, 24590, 60000, 250000}) {
    for (const int bits : {5, 14, 21}) {
      std::vector<unsigned> keys(static_cast<size_t>(n));
      for (int i = 0; i < n; ++i)
        keys[size_t(i)] = i > n - n / 5 ? (1u << bits) - 1u : (next() >> 8) & ((1u << bits) - 1u);
      std::vector<int> order(static_cast<size_t>(n));
      for (int i = 0; i < n; ++i) order[size_t(i)] = i;
      std::stable_sort(order.begin(), order.end(),
                       [&](int a, int b) { return keys[size_t(a)] < keys[size_t(b)]; });
      for (int t = 0; t < int(cuda::SortTile::kCount); ++t) {
        const cuda::SortTile tile = cuda::SortTile(t);
        size_t bytes = 0;
        ASSERT_EQ(cuda::sort_cell_keys(tile, nullptr, bytes, nullptr, nullptr, nullptr, nullptr, n,
                                       bits, nullptr),
                  cudaSuccess);
        DeviceArray<unsigned> kin, kout;
        DeviceArray<int> vin, vout;
        DeviceArray<unsigned char> temp;
        kin.allocate(static_cast<size_t>(n));
        kout.allocate(static_cast<size_t>(n));
        vin.allocate(static_cast<size_t>(n));
        vout.allocate(static_cast<size_t>(n));
        temp.allocate(bytes);
        std::vector<int> iota(static_cast<size_t>(n));
        for (int i = 0; i < n; ++i) iota[size_t(i)] = i;
        SWSPH_CUDA(cudaMemcpy(kin.get(), keys.data(), size_t(n) * 4, cudaMemcpyHostToDevice));
        SWSPH_CUDA(cudaMemcpy(vin.get(), iota.data(), size_t(n) * 4, cudaMemcpyHostToDevice));
        ASSERT_EQ(cuda::sort_cell_keys(tile, temp.get(), bytes, kin.get(), kout.get(), vin.get(),
                                       vout.get(), n, bits, nullptr),
                  cudaSuccess);
        std::vector<unsigned> k(static_cast<size_t>(n));
        std::vector<int> v(static_cast<size_t>(n));
        SWSPH_CUDA(cudaMemcpy(k.data(), kout.get(), size_t(n) * 4, cudaMemcpyDeviceToHost));
        SWSPH_CUDA(cudaMemcpy(v.data(), vout.get(), size_t(n) * 4, cudaMemcpyDeviceToHost));
        int wrong = 0;
        for (size_t i = 0; i < size_t(n); ++i)
          wrong += v[i] != order[i] || k[i] != keys[size_t(order[i])];
        EXPECT_EQ(wrong, 0) << "tile " << t << ", " << n << " keys of " << bits << " bits";
      }
    }
  }
}

// The short sorts take the short tile until CUB's own would fill the multiprocessors.
TEST(CudaSort, ShortTileUntilCubsTilesFillTheDevice) {
  if (std::getenv("SWSPH_CUDA_SORT_TILE")) GTEST_SKIP() << "SWSPH_CUDA_SORT_TILE forces a tile";
  EXPECT_EQ(cuda::sort_tile_for(24590, 132), cuda::SortTile::kShort);  // paper scene 5's 2D
  EXPECT_EQ(cuda::sort_tile_for(200000, 132), cuda::SortTile::kShort);  // the default 3D capacity
  EXPECT_EQ(cuda::sort_tile_for(132L * 8832 - 1, 132), cuda::SortTile::kShort);
  EXPECT_EQ(cuda::sort_tile_for(132L * 8832, 132), cuda::SortTile::kCub);
  EXPECT_EQ(cuda::sort_tile_for(4200000, 132), cuda::SortTile::kCub);  // scale_4m's 2D
  EXPECT_EQ(cuda::sort_tile_for(200000, 16), cuda::SortTile::kCub);
}

// ---- GPU: stage parity ----

// An excerpt of scenes/scale_4m.json at its spacings: a 6 m pool with a 0.6 m cube of 3D water
// dropped into it, tables of 4096 buckets.
Scene scale_excerpt() {
  Scene s = load_scene(swsph_test::scene_path("scale_4m.json"));
  s.domain_max = {6.0f, 8.5f, 6.0f};
  s.water_2d[0].max_x = 6.0f;
  s.water_2d[0].max_z = 6.0f;
  s.water_3d[0].min = {2.7f, 1.0f, 2.7f};
  s.water_3d[0].max = {3.3f, 1.6f, 3.3f};
  s.params.max_particles_3d = 20000;
  s.params.grid_buckets = 4096;
  return s;
}

TEST(CudaParity, EveryStageMatchesCpuFlatTerrain) {
  REQUIRE_GPU();
  stage_parity(splash_basin(false), 40, 6, "flat splash basin");
}

TEST(CudaParity, EveryStageMatchesCpuBumpyTerrain) {
  REQUIRE_GPU();
  stage_parity(splash_basin(true), 40, 4, "bumpy splash basin");
}

// The scaled spawn thresholds (spawn_limits, docs/hybrid.md §1): the same spawns on both.
TEST(CudaParity, EveryStageMatchesCpuScaledSpawnThresholds) {
  REQUIRE_GPU();
  Scene s = splash_basin(false);
  s.params.spawn_thresholds = SpawnThresholds::Scaled;
  stage_parity(s, 40, 6, "flat splash basin, scaled spawn thresholds");
}

TEST(CudaParity, DamBreak2DStages) {
  REQUIRE_GPU();
  stage_parity(load_scene(swsph_test::scene_path("dam_break_2d.json")), 20, 4, "dam break 2D");
}

// The variable smoothing length and the shock term (shallow_water.h) where they matter most: a
// dam break onto a dry bed, whose thinning front takes the supports to their bound (the walks
// then search 2 rings of cells) and whose particles approach at the dam. Every stage from the
// CPU's inputs (support and grad-h factor included), and a free run within 1e-3; then the fixed
// support with the shock term, and a 64-bucket table (far cells share buckets, each axis keeps
// the 5 buckets two rings need).
TEST(CudaParity, VariableSupportAndShockStages) {
  REQUIRE_GPU();
  Scene s = swsph_test::ritter_channel(0.3f, 0.02f, 2.0f, 0.3f, 0.0f);
  s.params.dt = 0.002f;
  ASSERT_EQ(s.params.smoothing_2d, Smoothing2D::Variable);
  long splits = 0;
  stage_parity(s, 150, 4, "dry-bed dam break, variable support", true, kStageTol, &splits);
  EXPECT_GT(splits, 0) << "the compared steps split nothing (splitting.h)";
  stage_parity(s, 150, 6, "dry-bed dam break, variable support", false, 1e-3);
  s.params.grid_buckets = 64;
  stage_parity(s, 150, 4, "dry-bed dam break, variable support, 64-bucket tables");
  s.params.grid_buckets = 0;
  s.params.smoothing_2d = Smoothing2D::Fixed;
  stage_parity(s, 150, 4, "dry-bed dam break, fixed support and shock term");
}

// The one-thread neighbour passes, forced here: the 2D passes, variable and fixed support
// (SWSPH_CUDA_THREAD_2D=1), and the 3D PBF passes with their column-major list
// (SWSPH_CUDA_THREAD_3D=1), on the dam break, a splash basin (spawns, vorticity and XSPH) and
// the scale excerpt: every stage from the CPU's inputs, as with the groups.
TEST(CudaParity, OneThreadPerParticlePasses) {
  REQUIRE_GPU();
  Scene s = swsph_test::ritter_channel(0.3f, 0.02f, 2.0f, 0.3f, 0.0f);
  s.params.dt = 0.002f;
  struct Forced {  // the backends made while it lives take the one-thread passes
    Forced() {
      setenv("SWSPH_CUDA_THREAD_2D", "1", 1);
      setenv("SWSPH_CUDA_THREAD_3D", "1", 1);
    }
    ~Forced() {
      unsetenv("SWSPH_CUDA_THREAD_2D");
      unsetenv("SWSPH_CUDA_THREAD_3D");
    }
  } forced;
  stage_parity(s, 150, 4, "dry-bed dam break, one thread per particle");
  stage_parity(splash_basin(false), 40, 6, "flat splash basin, one thread per particle");
  stage_parity(splash_basin(false), 40, 6, "flat splash basin, one thread per particle", false,
               1e-3);
  stage_parity(scale_excerpt(), 30, 3, "scale_4m excerpt, one thread per particle");
  // the fixed support's passes (the paper's rules), without and with the shock term
  Scene fixed = splash_basin(false);
  fixed.params.smoothing_2d = Smoothing2D::Fixed;
  fixed.params.shock_alpha_2d = 0.0f;
  stage_parity(fixed, 40, 6, "flat splash basin, fixed support, one thread per particle");
  fixed.params.shock_alpha_2d = 0.5f;
  stage_parity(fixed, 40, 6, "flat splash basin, fixed support and shock term, one thread per particle");
}

// 2D cells finer than the support (cells_per_support_2d 2 and 3; grid.h's row walks): every
// stage from the CPU's inputs, with the group passes and with the one-thread passes, on the
// dry-bed dam break (variable support, shock term, splits) and the splash basin (spawns,
// deletion and its absorption over the cells of R0), on dense and on 64-bucket tables.
TEST(CudaParity, FinerTwoDCellsEveryStage) {
  REQUIRE_GPU();
  Scene dam = swsph_test::ritter_channel(0.3f, 0.02f, 2.0f, 0.3f, 0.0f);
  dam.params.dt = 0.002f;
  for (int k = 2; k <= 3; ++k) {
    const std::string cells = ", cells of R0 / " + std::to_string(k);
    Scene d = dam, b = splash_basin(false);
    d.params.cells_per_support_2d = b.params.cells_per_support_2d = k;
    stage_parity(d, 150, 4, ("dry-bed dam break" + cells).c_str());
    stage_parity(b, 40, 6, ("flat splash basin" + cells).c_str());
    b.params.grid_buckets = 64;
    stage_parity(b, 40, 4, ("flat splash basin, 64-bucket tables" + cells).c_str());
    struct Forced {  // the backends made while it lives take the one-thread 2D passes
      Forced() { setenv("SWSPH_CUDA_THREAD_2D", "1", 1); }
      ~Forced() { unsetenv("SWSPH_CUDA_THREAD_2D"); }
    } forced;
    stage_parity(d, 150, 4, "dry-bed dam break, one thread per particle" + cells);
  }
}

// Tables smaller than the domain (grid.h): with grid_buckets = 64 the 2D grid has 8 x 8 buckets
// and the 3D grid 4 x 4 x 4, so far cells share buckets on both backends; every stage stays
// bitwise, and so does a free run.
TEST(CudaParity, SharedBucketsEveryStage) {
  REQUIRE_GPU();
  Scene s = splash_basin(false);
  s.params.grid_buckets = 64;
  stage_parity(s, 40, 6, "flat splash basin, 64-bucket tables");
  stage_parity(s, 40, 6, "flat splash basin, 64-bucket tables", false, 1e-3);
}

// The scale excerpt (the 3D domain has 60 x 85 x 60 cells in 4096 buckets): every stage.
TEST(CudaParity, ScaleSceneExcerpt) {
  REQUIRE_GPU();
  stage_parity(scale_excerpt(), 30, 3, "scale_4m excerpt, 4096-bucket tables");
}

// Without re-synchronisation the GPU must stay with the CPU over several steps: bitwise on flat
// terrain (same operations in the same order, FMA contraction off), within float rounding
// amplified by the PBF constraint (C = rho/rho0 - 1 cancels) where the terrain uses expf.
TEST(CudaParity, FreeRunningDrift) {
  REQUIRE_GPU();
  stage_parity(splash_basin(false), 40, 6, "flat splash basin", false, 1e-3);
  stage_parity(splash_basin(true), 40, 6, "bumpy splash basin", false, 1e-2);
}

// Sources, sinks and an emitter (src/core/sources.h) on both backends: the particles to the bit on
// flat terrain (graph replay on, the emitter's layers launched between steps), the counters'
// masses within float rounding (the GPU adds them by atomics).
TEST(CudaSources, FollowTheCpuBitwise) {
  REQUIRE_GPU();
  Scene s = splash_basin(false);
  s.params.mass_mode = MassMode::Conserve;
  auto setup = [&](Solver& sv) {
    Source2D q;
    q.center_x = s.domain_min[0] + 0.3f * (s.domain_max[0] - s.domain_min[0]);
    q.center_z = 0.5f * (s.domain_min[2] + s.domain_max[2]);
    q.radius = 0.2f;
    q.rate = 0.01f;
    sv.add_source_2d(q);
    q.center_x = s.domain_min[0] + 0.7f * (s.domain_max[0] - s.domain_min[0]);
    q.rate = -0.005f;
    sv.add_source_2d(q);
    Emitter3D e;
    e.position[0] = 0.5f * (s.domain_min[0] + s.domain_max[0]);
    e.position[1] = s.domain_min[1] + 0.8f * (s.domain_max[1] - s.domain_min[1]);
    e.position[2] = 0.5f * (s.domain_min[2] + s.domain_max[2]);
    e.direction[0] = 0.5f;
    e.speed = 1.5f;
    e.radius = 1.5f * s.params.spacing_3d;
    sv.add_emitter(e);
  };
  Solver cpu(s, "cpu"), gpu(s, "cuda");
  setup(cpu);
  setup(gpu);
  cpu.run(120);
  gpu.run(120);
  swsph_test::expect_same_particles(cpu.snapshot(), gpu.snapshot());
  const Counters ca = cpu.counters(), cb = gpu.counters();
  EXPECT_EQ(ca.emitted, cb.emitted);
  EXPECT_GT(ca.emitted, 0);
  EXPECT_NEAR(ca.mass_added_2d, cb.mass_added_2d, 1e-9 * ca.mass_added_2d + 1e-12);
  EXPECT_NEAR(ca.mass_removed_2d, cb.mass_removed_2d, 1e-9 * ca.mass_removed_2d + 1e-12);
  std::printf("sources on both backends: emitted %ld, added %.6f / %.6f kg, removed %.6f / %.6f\n",
              ca.emitted, ca.mass_added_2d, cb.mass_added_2d, ca.mass_removed_2d,
              cb.mass_removed_2d);
}

// Dry landing (docs/hybrid.md) on both backends: a drop on dry ground lands as 2D particles, the
// 2D count grows on the device, graph replay on; the particles and counters to the bit.
TEST(CudaLanding, FollowsTheCpuBitwise) {
  REQUIRE_GPU();
  const Scene s = swsph_test::dry_drop();
  Solver cpu(s, "cpu"), gpu(s, "cuda");
  for (int k = 0; k < 3; ++k) {  // compared three times on the way: the count grows between
    cpu.run(60);
    gpu.run(60);
    const Counters ca = cpu.counters(), cb = gpu.counters();
    EXPECT_EQ(ca.n2d, cb.n2d);
    EXPECT_EQ(ca.n3d, cb.n3d);
    EXPECT_EQ(ca.landed, cb.landed);
    EXPECT_EQ(ca.deleted, cb.deleted);
    EXPECT_EQ(ca.spawned, cb.spawned);
    swsph_test::expect_same_particles(cpu.snapshot(), gpu.snapshot());
    std::printf("landing on both backends, step %d: landed %ld / %ld, 2D %ld / %ld, 3D %ld / %ld\n",
                60 * (k + 1), ca.landed, cb.landed, ca.n2d, cb.n2d, ca.n3d, cb.n3d);
  }
  EXPECT_GT(cpu.counters().landed, 0);
  // room for 10 landings (splitting off, so that no split takes the room): the refused ones stay
  // 3D particles, in the same slots on both
  Scene small = s;
  small.params.split_ratio_2d = 0.0f;
  const Counters k = cpu.counters();
  small.params.max_particles_2d = int(k.n2d - k.landed - k.splits) + 10;
  Solver cpu2(small, "cpu"), gpu2(small, "cuda");
  cpu2.run(120);
  gpu2.run(120);
  EXPECT_EQ(cpu2.counters().landed, 10);
  EXPECT_EQ(gpu2.counters().landed, 10);
  EXPECT_EQ(cpu2.counters().refused_landings, gpu2.counters().refused_landings);
  EXPECT_GT(gpu2.counters().refused_landings, 0);
  swsph_test::expect_same_particles(cpu2.snapshot(), gpu2.snapshot());
}

// Bodies (src/core/bodies.h) on both backends, moved between steps with graph replay on: a
// floating box and a grounded one crossing the basin. The particles to the bit on flat terrain;
// the forces within float rounding (the GPU sums them by a tree and by atomics).
TEST(CudaBodies, FollowTheCpuBitwise) {
  REQUIRE_GPU();
  const Scene s = splash_basin(false);
  const float cx = 0.5f * (s.domain_min[0] + s.domain_max[0]);
  const float cz = 0.5f * (s.domain_min[2] + s.domain_max[2]);
  Body floating, grounded;
  floating.half_extents[0] = floating.half_extents[2] = 0.15f;
  floating.half_extents[1] = 0.1f;
  // the pool's surface is 0.15 m above the flat ground (y = 0): the box floats 5 cm deep and
  // the cylinder stands on the ground
  floating.position[0] = cx - 0.4f;
  floating.position[1] = 0.15f + floating.half_extents[1] - 0.05f;
  floating.position[2] = cz;
  floating.yaw = 0.3f;
  floating.yaw_rate = 0.5f;
  grounded = floating;
  grounded.shape = Body::Shape::Cylinder;
  grounded.position[0] = cx + 0.4f;
  grounded.position[1] = grounded.half_extents[1];
  grounded.velocity[2] = 0.3f;
  Solver cpu(s, "cpu"), gpu(s, "cuda");
  for (Solver* sv : {&cpu, &gpu}) {
    sv->add_body(floating);
    sv->add_body(grounded);
  }
  double worst = 0.0;
  for (int n = 0; n < 60; ++n) {
    grounded.position[2] += s.params.dt * grounded.velocity[2];
    for (Solver* sv : {&cpu, &gpu}) {
      sv->step();
      sv->set_body(1, grounded);
    }
    for (int k = 0; k < 2; ++k) {
      const BodyForce a = cpu.body_force(k), b = gpu.body_force(k);
      const double scale = std::max(1.0, double(std::fabs(a.force[1])));
      for (int d = 0; d < 3; ++d) worst = std::max(worst, std::fabs(double(a.force[d] - b.force[d])) / scale);
    }
  }
  swsph_test::expect_same_particles(cpu.snapshot(), gpu.snapshot());
  std::printf("bodies on both backends: largest force difference %.2e (relative to the buoyancy)\n", worst);
  EXPECT_LT(worst, 1e-4);
  EXPECT_GT(cpu.body_force(0).displaced_volume, 0.0f);
}

// 3D water dropped onto a lid (tests/lid_tank.h, no 2D layer) on both backends, graph replay
// on: the particles to the bit, the lid's force and torque from the collisions (bodies.h,
// body_impact_share) within float rounding of the CPU's each step (the GPU adds the impacts by
// atomics, in no fixed order), and the impulse over the run alike.
TEST(CudaBodies, ThreeDImpactsFollowTheCpu) {
  REQUIRE_GPU();
  const Scene s = swsph_test::lid_tank();
  Solver cpu(s, "cpu"), gpu(s, "cuda");
  cpu.add_body(swsph_test::lid_body());
  gpu.add_body(swsph_test::lid_body());
  const double weight = double(cpu.counters().n3d) * s.params.mass_3d() * s.params.gravity;
  double worst = 0.0, impulse_cpu = 0.0, impulse_gpu = 0.0;
  for (int n = 0; n < 150; ++n) {
    cpu.step();
    gpu.step();
    const BodyForce a = cpu.body_force(0), b = gpu.body_force(0);
    impulse_cpu += double(a.force[1]) * s.params.dt;
    impulse_gpu += double(b.force[1]) * s.params.dt;
    for (int d = 0; d < 3; ++d) {
      worst = std::max(worst, std::fabs(double(a.force[d] - b.force[d])) / weight);
      worst = std::max(worst, std::fabs(double(a.torque[d] - b.torque[d])) / (0.5 * weight));
    }
  }
  swsph_test::expect_same_particles(cpu.snapshot(), gpu.snapshot());
  std::printf("3D impacts on both backends: largest force or torque difference %.2e (of the "
              "weight), impulse %.4f / %.4f N s\n", worst, impulse_cpu, impulse_gpu);
  EXPECT_LT(worst, 1e-4);
  EXPECT_NEAR(impulse_gpu, impulse_cpu, 1e-5 * std::fabs(impulse_cpu));
  EXPECT_LT(impulse_cpu, -0.5 * weight * cpu.time());  // the lid did carry the water
}

// Water queries on the device equal the host's (the same per-point function over a grid of the
// same order): points inside, outside and on the walls of paper scene 5 after 60 steps of its
// flood, and a height field.
TEST(CudaQueries, DeviceEqualsHost) {
  REQUIRE_GPU();
  Solver sv(load_scene(swsph_test::scene_path("paper_scene5.json")), "cuda");
  sv.run(60);
  std::vector<float> xz;
  for (int k = 0; k < 4000; ++k) {
    xz.push_back(-1.0f + 22.0f * float((k * 7919) % 4000) / 4000.0f);
    xz.push_back(-0.5f + 13.4f * float((k * 104729) % 4000) / 4000.0f);
  }
  const size_t n = xz.size() / 2;
  std::vector<WaterSample> host(n), dev(n);
  sv.sample_water(xz.data(), n, host.data());
  float* d_xz = nullptr;
  WaterSample* d_out = nullptr;
  ASSERT_EQ(cudaMalloc(&d_xz, xz.size() * sizeof(float)), cudaSuccess);
  ASSERT_EQ(cudaMalloc(&d_out, 128 * 96 * sizeof(WaterSample) + n * sizeof(WaterSample)), cudaSuccess);
  ASSERT_EQ(cudaMemcpy(d_xz, xz.data(), xz.size() * sizeof(float), cudaMemcpyHostToDevice), cudaSuccess);
  sv.sample_water_device(d_xz, n, d_out);
  const HeightField hf = sv.height_field(128, 96);
  sv.height_field_device(128, 96, d_out + n);
  ASSERT_EQ(cudaDeviceSynchronize(), cudaSuccess);
  ASSERT_EQ(cudaMemcpy(dev.data(), d_out, n * sizeof(WaterSample), cudaMemcpyDeviceToHost), cudaSuccess);
  std::vector<WaterSample> field(128 * 96);
  ASSERT_EQ(cudaMemcpy(field.data(), d_out + n, field.size() * sizeof(WaterSample),
                       cudaMemcpyDeviceToHost), cudaSuccess);
  cudaFree(d_xz);
  cudaFree(d_out);
  double worst = 0.0;
  int wet = 0;
  for (size_t k = 0; k < n; ++k) {
    wet += host[k].depth > 0.0f;
    worst = std::max({worst, double(std::fabs(host[k].depth - dev[k].depth)),
                      double(std::fabs(host[k].surface - dev[k].surface)),
                      double(std::fabs(host[k].vx - dev[k].vx)), double(std::fabs(host[k].vz - dev[k].vz))});
  }
  for (size_t k = 0; k < field.size(); ++k)
    worst = std::max({worst, double(std::fabs(hf.depth[k] - field[k].depth)),
                      double(std::fabs(hf.surface[k] - field[k].surface)),
                      double(std::fabs(hf.vx[k] - field[k].vx))});
  std::printf("device queries: %zu points (%d wet) and a 128 x 96 field, largest difference from "
              "the host %.3g\n", n, wet, worst);
  EXPECT_GT(wet, 1000);
  EXPECT_LT(worst, 1e-5);
}

// ---- GPU: graphs, streams, device pointers ----

TEST(CudaGraph, ReplayMatchesStreamLaunchesBitwise) {
  REQUIRE_GPU();
  const Scene s = splash_basin(false);
  SolverOptions on{"cuda", nullptr, true}, off{"cuda", nullptr, false};
  Solver a(s, on), b(s, off);
  a.run(30);
  b.run(30);
  const Snapshot sa = a.snapshot(), sb = b.snapshot();
  EXPECT_EQ(sa.id2, sb.id2);
  EXPECT_EQ(sa.x2, sb.x2);
  EXPECT_EQ(sa.vx2, sb.vx2);
  EXPECT_EQ(sa.mass2, sb.mass2);
  EXPECT_EQ(sa.x3.size(), sb.x3.size());
  EXPECT_EQ(sa.id3, sb.id3);
  EXPECT_EQ(sa.x3, sb.x3);
  EXPECT_EQ(sa.vy3, sb.vy3);
  EXPECT_EQ(sa.xg.size(), sb.xg.size());
  EXPECT_EQ(a.counters().spawned, b.counters().spawned);
  EXPECT_EQ(a.counters().deleted, b.counters().deleted);
}

TEST(CudaGraph, CallersStreamAndDevicePointers) {
  REQUIRE_GPU();
  cudaStream_t st;
  ASSERT_EQ(cudaStreamCreateWithFlags(&st, cudaStreamNonBlocking), cudaSuccess);
  {
    SolverOptions o{"cuda", st, true};
    Solver g(splash_basin(false), o);
    g.run(5);
    const DeviceArrays d = g.device_arrays();
    EXPECT_EQ(d.cuda_stream, static_cast<void*>(st));
    ASSERT_NE(d.x2, nullptr);
    ASSERT_NE(d.x3, nullptr);
    ASSERT_NE(d.n3, nullptr);
    int n3 = -1;
    ASSERT_EQ(cudaMemcpyAsync(&n3, d.n3, sizeof n3, cudaMemcpyDeviceToHost, st), cudaSuccess);
    ASSERT_EQ(cudaStreamSynchronize(st), cudaSuccess);
    EXPECT_EQ(long(n3), g.counters().n3d);
    const Snapshot s = g.snapshot();
    std::vector<float> x3(size_t(3) * size_t(n3));
    ASSERT_EQ(cudaMemcpy(x3.data(), d.x3, x3.size() * sizeof(float), cudaMemcpyDeviceToHost),
              cudaSuccess);
    for (int i = 0; i < n3; ++i) EXPECT_EQ(x3[size_t(3 * i + 1)], s.y3[size_t(i)]);
    std::vector<float> surf(size_t(3) * size_t(d.n2));
    ASSERT_EQ(cudaMemcpy(surf.data(), d.surface2, surf.size() * sizeof(float),
                         cudaMemcpyDeviceToHost),
              cudaSuccess);
    for (long i = 0; i < d.n2; ++i) EXPECT_EQ(surf[size_t(3 * i + 1)], s.y2[size_t(i)]);
  }
  cudaStreamDestroy(st);
}

// Two CUDA backends run `steps` steps of a scene from the same upload, the second made with the
// environment variable `var` set to `value` (a test hook); every 2D and 3D field and counter of
// the two must be bitwise equal. Returns the first backend's counters.
LiveCounters expect_same_under_hook(const Scene& s, const char* var, const char* value,
                                    int steps, const std::string& what) {
  validate_scene(s);
  const SimConst c = make_sim_const(s);
  const InitialState init = make_initial_state(s, c);
  const StepPlan plan = plan_of(c, init);
  CudaBackend plain;
  setenv(var, value, 1);
  CudaBackend hooked;
  unsetenv(var);
  for (CudaBackend* b : {&plain, &hooked}) {
    b->upload(init, c);
    prime(*b);
    for (int k = 0; k < steps; ++k) step_sequence(*b, plan);
  }
  const ParticleState a = state_of(plain), b = state_of(hooked);
  expect_same_counters(a, b, what);
  auto same = [&](FieldInfo fi, const auto& x, const auto& y) {
    ASSERT_EQ(x.size(), y.size()) << what << ": " << fi.name;
    EXPECT_EQ(0, std::memcmp(x.data(), y.data(), x.size() * sizeof(x[0])))
        << what << ": " << fi.name << " differs";
  };
  visit_fields_2d(same, a.f2, b.f2);
  visit_fields_3d(same, a.f3, b.f3);
  std::printf("%s: %ld spawned, %ld deleted in %d steps, %d 3D particles\n", what.c_str(),
              long(a.counters.spawned), long(a.counters.deleted), steps, a.n3);
  return a.counters;
}

// The spawn candidates found by the group force passes (forces_2d, where no body stage runs
// before the spawn stage) against those of the spawn stage's own kernel
// (SWSPH_CUDA_SPAWN_IN_FORCES=0): 60 steps of the splash basin with the variable and the fixed
// support (k_forces_2d_gradh_spawn and k_forces_2d_spawn).
TEST(CudaSpawn, ForcePassCandidatesEqualTheSpawnKernel) {
  REQUIRE_GPU();
  for (const bool fixed : {false, true}) {
    Scene s = splash_basin(false);
    if (fixed) s.params.smoothing_2d = Smoothing2D::Fixed;
    const std::string what =
        fixed ? "spawn candidates, fixed support" : "spawn candidates, variable support";
    EXPECT_GT(expect_same_under_hook(s, "SWSPH_CUDA_SPAWN_IN_FORCES", "0", 60, what).spawned, 0);
  }
}

// The PBF list's 16-bit offsets (cuda_backend_pbf.cu): with SWSPH_CUDA_LIST_REACH=4 almost every
// particle has a neighbour beyond the offsets' reach and walks the grid again in every pass; the
// run must not change by a bit, with the groups' row-major list and the threads' column-major
// one (SWSPH_CUDA_THREAD_3D=1 on both backends).
TEST(CudaList, NeighboursBeyondTheOffsetsWalkTheGrid) {
  REQUIRE_GPU();
  const Scene s = splash_basin(false);
  EXPECT_GT(expect_same_under_hook(s, "SWSPH_CUDA_LIST_REACH", "4", 40, "list reach 4, groups").n3,
            0);
  setenv("SWSPH_CUDA_THREAD_3D", "1", 1);
  EXPECT_GT(expect_same_under_hook(s, "SWSPH_CUDA_LIST_REACH", "4", 40, "list reach 4, threads").n3,
            0);
  unsetenv("SWSPH_CUDA_THREAD_3D");
}

// ---- GPU: 200-step aggregates on scenes ----

struct Aggregates {
  long n2 = 0, n3 = 0;
  double mass = 0, px = 0, py = 0, pz = 0, pscale = 0;
};
Aggregates aggregates(const Snapshot& s, float m3) {
  Aggregates a;
  a.n2 = long(s.x2.size());
  a.n3 = long(s.x3.size());
  for (size_t i = 0; i < s.x2.size(); ++i) {
    const double m = s.mass2[i];
    a.mass += m;
    a.px += m * s.vx2[i];
    a.pz += m * s.vz2[i];
    a.pscale += m * std::hypot(double(s.vx2[i]), double(s.vz2[i]));
  }
  for (size_t i = 0; i < s.x3.size(); ++i) {
    a.mass += m3;
    a.px += m3 * s.vx3[i];
    a.py += m3 * s.vy3[i];
    a.pz += m3 * s.vz3[i];
    a.pscale += m3 * std::sqrt(double(s.vx3[i]) * s.vx3[i] + double(s.vy3[i]) * s.vy3[i] +
                               double(s.vz3[i]) * s.vz3[i]);
  }
  return a;
}

// ---- GPU: saved states ----

using swsph_test::same_snapshot;

TEST(CudaState, SaveRestoreContinuesBitwiseAndCrossesBackends) {
  REQUIRE_GPU();
  const Scene s = splash_basin(false);
  const std::string dir = ::testing::TempDir().empty() ? "/tmp/" : ::testing::TempDir();
  const std::string pg = dir + "swsph_cuda_state.bin", pc = dir + "swsph_cpu_state.bin";
  const swsph_test::Resumed r =
      swsph_test::resume_after_save(s, "cuda", dir + "swsph_cuda_resume.bin", 30, 40);
  EXPECT_TRUE(same_snapshot(r.whole, r.resumed))
      << "CUDA: 70 steps differ from 30 + save + restore + 40";
  EXPECT_EQ(r.whole_counters.spawned, r.resumed_counters.spawned);
  {
    Solver gpu(s, "cuda");
    gpu.run(30);
    gpu.save(pg);
    Solver cpu(s, "cpu");
    cpu.run(30);
    cpu.save(pc);
  }
  // a CPU state on the GPU and a GPU state on the CPU: the state arrives whole
  Solver g_from_c(s, "cuda"), c_from_g(s, "cpu");
  g_from_c.restore(pc);
  c_from_g.restore(pg);
  Solver c30(s, "cpu");
  c30.run(30);
  EXPECT_TRUE(same_snapshot(g_from_c.snapshot(), c30.snapshot()));
  Solver g30(s, "cuda");
  g30.run(30);
  EXPECT_TRUE(same_snapshot(c_from_g.snapshot(), g30.snapshot()));
  // and runs on: the GPU continuing the CPU's state stays with the CPU (flat terrain: bitwise)
  g_from_c.run(20);
  c30.run(20);
  const Aggregates a = aggregates(c30.snapshot(), s.params.mass_3d());
  const Aggregates b = aggregates(g_from_c.snapshot(), s.params.mass_3d());
  EXPECT_EQ(a.n3, b.n3);
  EXPECT_LE(std::fabs(a.mass - b.mass) / a.mass, 1e-6);
  std::remove(pg.c_str());
  std::remove(pc.c_str());
}

// Run-time parameters on the GPU: the captured step graph follows a change (the same as plain
// launches, bit for bit), and the GPU stays with the CPU through it (flat terrain).
TEST(CudaState, RunTimeParametersFollowTheCpuAndTheGraph) {
  REQUIRE_GPU();
  const Scene s = splash_basin(false);
  SolverOptions stream_opts;
  stream_opts.backend = "cuda";
  stream_opts.cuda_graph = false;
  Solver cpu(s, "cpu"), graph(s, "cuda"), stream(s, stream_opts), unchanged(s, "cuda");
  for (Solver* v : {&cpu, &graph, &stream, &unchanged}) v->run(10);
  for (Solver* v : {&cpu, &graph, &stream}) {
    v->set_param("gravity", 6.0);
    v->set_param("pbf_iterations", 6);
    v->set_param("viscosity_2d", 0.03);
    v->set_param("wall_contact", "slip");
    v->set_param("spawn_thresholds", "scaled");
  }
  for (Solver* v : {&cpu, &graph, &stream, &unchanged}) v->run(20);
  EXPECT_TRUE(same_snapshot(graph.snapshot(), stream.snapshot()))
      << "the replayed graph did not follow the new parameters";
  EXPECT_FALSE(same_snapshot(graph.snapshot(), unchanged.snapshot()));
  const Aggregates a = aggregates(cpu.snapshot(), s.params.mass_3d());
  const Aggregates b = aggregates(graph.snapshot(), s.params.mass_3d());
  EXPECT_EQ(a.n3, b.n3);
  EXPECT_LE(std::fabs(a.mass - b.mass) / a.mass, 1e-6);
  EXPECT_EQ(cpu.counters().spawned, graph.counters().spawned);
}

// The CPU run again with one 2D particle moved by one float ulp: how far two runs that differ
// by rounding drift apart in `steps` steps (the noise floor of any CPU/GPU comparison).
Aggregates perturbed_cpu_run(const Scene& scene, int steps) {
  const SimConst c = make_sim_const(scene);
  InitialState init = make_initial_state(scene, c);
  if (!init.x2.empty()) init.x2[init.x2.size() / 2].x = std::nextafter(init.x2[init.x2.size() / 2].x, 1e9f);
  CpuBackend cpu;
  cpu.upload(init, c);
  prime(cpu);
  const StepPlan plan = plan_of(c, init);
  for (int k = 0; k < steps; ++k) step_sequence(cpu, plan);
  Snapshot s;
  cpu.download(s);
  return aggregates(s, scene.params.mass_3d());
}

double momentum_diff(const Aggregates& a, const Aggregates& b) {
  return std::sqrt((a.px - b.px) * (a.px - b.px) + (a.py - b.py) * (a.py - b.py) +
                   (a.pz - b.pz) * (a.pz - b.pz));
}

void aggregate_run(const Scene& scene, int steps) {
  Solver cpu(scene, "cpu"), gpu(scene, "cuda");
  cpu.run(steps);
  gpu.run(steps);
  const float m3 = scene.params.mass_3d();
  const Aggregates c = aggregates(cpu.snapshot(), m3), g = aggregates(gpu.snapshot(), m3);
  const Aggregates q = perturbed_cpu_run(scene, steps);
  std::printf("%s noise floor (CPU vs CPU with one 2D particle moved 1 ulp): n3 %ld vs %ld, "
              "momentum rel %.2e\n",
              scene.name.c_str(), c.n3, q.n3, momentum_diff(c, q) / std::max(c.pscale, 1e-30));
  const double dp = momentum_diff(c, g);
  const double pscale = std::max(c.pscale, 1e-30);
  const double dmass = std::fabs(c.mass - g.mass) / c.mass;
  const long d3 = std::labs(c.n3 - g.n3);
  std::printf("%s, %d steps: n2 %ld/%ld, n3 cpu %ld gpu %ld (%.2f%%), mass rel %.2e, "
              "momentum rel %.2e (|P| cpu %.4g, scale %.4g), spawned %ld/%ld deleted %ld/%ld\n",
              scene.name.c_str(), steps, c.n2, g.n2, c.n3, g.n3,
              c.n3 ? 100.0 * double(d3) / double(c.n3) : 0.0, dmass, dp / pscale,
              std::sqrt(c.px * c.px + c.py * c.py + c.pz * c.pz), pscale,
              cpu.counters().spawned, gpu.counters().spawned, cpu.counters().deleted,
              gpu.counters().deleted);
  EXPECT_EQ(c.n2, g.n2);
  EXPECT_LE(double(d3), std::max(0.02 * double(c.n3), 2.0));
  EXPECT_LE(dmass, 1e-4);
  EXPECT_LE(dp / pscale, 1e-4);
}

TEST(CudaScenes, SplashBasin200Steps) {
  REQUIRE_GPU();
  aggregate_run(splash_basin(false), 200);
}

class CudaPaperScene : public ::testing::TestWithParam<int> {};

TEST_P(CudaPaperScene, Matches200CpuSteps) {
  REQUIRE_GPU();
  const std::string path =
      swsph_test::scene_path("paper_scene" + std::to_string(GetParam()) + ".json");
  if (!std::ifstream(path)) GTEST_SKIP() << path << " does not exist yet";
  Scene s = load_scene(path);
  s.params.mass_mode = MassMode::Conserve;
  aggregate_run(s, 200);
}

INSTANTIATE_TEST_SUITE_P(Scenes, CudaPaperScene, ::testing::Values(1, 2, 3, 4, 5));

}  // namespace
