// graph_census SCENE...: the CUDA graph of one step of each scene, node by node, then the
// replay time of a step. For the latency-bound paper-size step (docs/cuda.md, "Performance"):
// at 10^4 particles a step costs about its chain of dependent nodes times a few microseconds, so
// the node count and the longest chain say what a fusion can win before it is built.
//
// Per node: its depth (the nodes on the longest chain of capture edges that ends at it), its
// kind, and for a kernel its name and launch size (blocks x threads). Then the totals, the
// longest chain, and the mean step time of 1,000 replays after 200 warm-up steps (events on the
// backend's stream). A step of 1 to 3 that replays a graph already captured prints nothing. Needs
// a GPU and CUDA 13 (the graph queries' signatures); scenes default to
// scenes/paper_scene1..5.json.
#include <cuda_runtime.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "core/setup.h"
#include "core/step_sequence.h"
#include "cuda/cuda_backend.h"
#include "swsph/swsph.hpp"

namespace {

using namespace swsph;

void check(cudaError_t e, const char* what) {
  if (e == cudaSuccess) return;
  std::fprintf(stderr, "graph_census: %s: %s\n", what, cudaGetErrorString(e));
  std::exit(1);
}

struct Census {
  size_t nodes = 0, edges = 0;
  int kernels = 0, memsets = 0, other = 0, longest = 0;
};

// The nodes of g in an order where every edge runs forwards (Kahn), each with its depth.
Census census(cudaGraph_t g, bool list) {
  Census c;
  check(cudaGraphGetNodes(g, nullptr, &c.nodes), "cudaGraphGetNodes");
  std::vector<cudaGraphNode_t> nodes(c.nodes);
  check(cudaGraphGetNodes(g, nodes.data(), &c.nodes), "cudaGraphGetNodes");
  check(cudaGraphGetEdges(g, nullptr, nullptr, nullptr, &c.edges), "cudaGraphGetEdges");
  std::vector<cudaGraphNode_t> from(c.edges), to(c.edges);
  std::vector<cudaGraphEdgeData> kind(c.edges);  // (programmatic edges cannot be read without)
  check(cudaGraphGetEdges(g, from.data(), to.data(), kind.data(), &c.edges), "cudaGraphGetEdges");
  std::map<cudaGraphNode_t, size_t> index;
  for (size_t i = 0; i < nodes.size(); ++i) index[nodes[i]] = i;
  std::vector<std::vector<size_t>> next(nodes.size());
  std::vector<int> waiting(nodes.size(), 0), depth(nodes.size(), 1);
  for (size_t e = 0; e < c.edges; ++e) {
    next[index[from[e]]].push_back(index[to[e]]);
    ++waiting[index[to[e]]];
  }
  std::vector<size_t> order;
  for (size_t i = 0; i < nodes.size(); ++i)
    if (waiting[i] == 0) order.push_back(i);
  for (size_t k = 0; k < order.size(); ++k)
    for (size_t j : next[order[k]]) {
      depth[j] = std::max(depth[j], depth[order[k]] + 1);
      if (--waiting[j] == 0) order.push_back(j);
    }
  for (size_t i : order) {
    c.longest = std::max(c.longest, depth[i]);
    cudaGraphNodeType type;
    check(cudaGraphNodeGetType(nodes[i], &type), "cudaGraphNodeGetType");
    if (type == cudaGraphNodeTypeKernel) {
      ++c.kernels;
      cudaKernelNodeParams p;
      check(cudaGraphKernelNodeGetParams(nodes[i], &p), "cudaGraphKernelNodeGetParams");
      const char* name = "?";
      if (cudaFuncGetName(&name, p.func) != cudaSuccess) {
        name = "?";
        cudaGetLastError();  // (not left for the backend's next launch check)
      }
      if (list)
        std::printf("  %3d  kernel  %7u x %4u  %s\n", depth[i], p.gridDim.x * p.gridDim.y * p.gridDim.z,
                    p.blockDim.x, name);
    } else if (type == cudaGraphNodeTypeMemset) {
      ++c.memsets;
      cudaMemsetParams p;
      check(cudaGraphMemsetNodeGetParams(nodes[i], &p), "cudaGraphMemsetNodeGetParams");
      if (list) std::printf("  %3d  memset  %zu bytes\n", depth[i], p.width * p.elementSize * p.height);
    } else {
      ++c.other;
      if (list) std::printf("  %3d  node of type %d\n", depth[i], int(type));
    }
  }
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> scenes(argv + 1, argv + argc);
  if (scenes.empty()) {
    const char* e = std::getenv("SWSPH_SOURCE_DIR");
    const std::string dir = e && *e ? e : SWSPH_SOURCE_DIR;
    for (int k = 1; k <= 5; ++k) scenes.push_back(dir + "/scenes/paper_scene" + std::to_string(k) + ".json");
  }
  int devices = 0;
  if (cudaGetDeviceCount(&devices) != cudaSuccess || devices == 0) {
    std::fprintf(stderr, "graph_census: no CUDA device\n");
    return 1;
  }
  try {
    for (const std::string& path : scenes) {
      const Scene s = load_scene(path);
      const SimConst c = make_sim_const(s);
      const InitialState init = make_initial_state(s, c);
      StepPlan plan = make_step_plan(c, init.capacity_2d);
      plan.timers = false;
      CudaBackend b;
      b.upload(init, c);
      prime(b);
      std::printf("== %s (%zu 2D particles, 3D capacity %d)\n", s.name.c_str(), init.x2.size(),
                  c.params.max_particles_3d);
      // The step runs its sequence only when it captures a graph (one per buffer state; the
      // first after the upload also sorts the 2D particles on the main stream). The graph under
      // capture then holds the whole step but the side branch's join (an edge at the end).
      // Steps 1 to 3 are counted, the second is listed node by node.
      for (int k = 1; k <= 3; ++k)
        b.run_step([&] {
          step_sequence(b, plan);
          cudaStreamCaptureStatus status;
          cudaGraph_t g = nullptr;
          check(cudaStreamGetCaptureInfo(b.stream(), &status, nullptr, &g, nullptr, nullptr,
                                         nullptr),
                "cudaStreamGetCaptureInfo");
          if (status != cudaStreamCaptureStatusActive || !g) {
            std::printf("  step %d: not captured (graphs off)\n", k);
            return;
          }
          if (k == 2) std::printf("  depth  kind   launch           kernel\n");
          const Census n = census(g, k == 2);
          std::printf("  step %d: %zu nodes (%d kernels, %d memsets, %d other), %zu edges, "
                      "longest chain %d\n",
                      k, n.nodes, n.kernels, n.memsets, n.other, n.edges, n.longest);
        });
      auto steps = [&](int n) {
        for (int k = 0; k < n; ++k) b.run_step([&] { step_sequence(b, plan); });
      };
      steps(197);
      cudaEvent_t t0, t1;
      check(cudaEventCreate(&t0), "cudaEventCreate");
      check(cudaEventCreate(&t1), "cudaEventCreate");
      check(cudaEventRecord(t0, b.stream()), "cudaEventRecord");
      steps(1000);
      check(cudaEventRecord(t1, b.stream()), "cudaEventRecord");
      check(cudaEventSynchronize(t1), "cudaEventSynchronize");
      float ms = 0.0f;
      check(cudaEventElapsedTime(&ms, t0, t1), "cudaEventElapsedTime");
      std::printf("  replay: %.1f us a step (%.0f steps/s), %d 3D particles after 1,200 steps\n",
                  ms, 1e6f / ms, b.live_counters().n3);
      cudaEventDestroy(t0);
      cudaEventDestroy(t1);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "graph_census: %s\n", e.what());
    return 1;
  }
  return 0;
}
