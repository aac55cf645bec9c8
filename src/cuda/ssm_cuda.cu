// CUDA Screen Space Mesher: thin kernels over the shared math of src/render/ssm_math.h, the same
// steps and the same vertex / triangle order as the CPU mesher (ssm_cpu.cpp). Buffers live on
// the device and are grown only when a larger view or more points come; the host sees the
// points going in and the mesh coming out.
#include <cuda_runtime.h>

#include <cub/device/device_scan.cuh>
#include <thrust/execution_policy.h>
#include <thrust/fill.h>
#include <thrust/transform.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <string>
#include <vector>

#include "../render/ssm_internal.h"
#include "cuda_device.h"
#include "swsph/error.hpp"

namespace swsph {
namespace ssm {
namespace {

void check(cudaError_t e, const char* what) {
  if (e != cudaSuccess) {
    cudaGetLastError();
    throw Error(std::string("cuda mesher: ") + what + ": " + cudaGetErrorString(e));
  }
}
#define SSM_CK(x) check((x), #x)

template <class T>
struct DevBuf {
  T* p = nullptr;
  size_t cap = 0;
  void ensure(size_t n) {
    if (n <= cap) return;
    if (p) cudaFree(p);
    p = nullptr;
    cap = 0;
    SSM_CK(cudaMalloc(&p, std::max<size_t>(n, 1) * sizeof(T)));
    cap = std::max<size_t>(n, 1);
  }
  ~DevBuf() {
    if (p) cudaFree(p);
  }
};

constexpr int kBlock = 256;
inline int blocks(long n) { return int((n + kBlock - 1) / kBlock); }

__global__ void k_splat_depth(const float* xyz, const float* rad, int n, View view, Grid g,
                              float* depth) {
  const int p = blockIdx.x * blockDim.x + threadIdx.x;
  if (p >= n) return;
  Splat s;
  if (!make_splat(view, g, Vec3{xyz[3 * p], xyz[3 * p + 1], xyz[3 * p + 2]}, rad[p], &s)) return;
  for_splat_nodes(s, g, [&](int node, float d) {
    atomicMin(reinterpret_cast<int*>(depth) + node, __float_as_int(d));  // d > 0
  });
}

__global__ void k_splat_cover(const float* xyz, const float* rad, int n, View view, Grid g,
                              const float* depth, float zmax, float* cov, int* count) {
  const int p = blockIdx.x * blockDim.x + threadIdx.x;
  if (p >= n) return;
  Splat s;
  if (!make_splat(view, g, Vec3{xyz[3 * p], xyz[3 * p + 1], xyz[3 * p + 2]}, rad[p], &s)) return;
  atomicAdd(count, 1);
  for_splat_edge_cover(s, g, depth, zmax, [&](int slot, float c) {
    atomicMax(reinterpret_cast<int*>(cov) + slot, __float_as_int(c));  // c > 0
  });
}

// The tag of the splat seen at each node (max over ties; tags >= 0).
__global__ void k_splat_tag(const float* xyz, const float* rad, const float* tag, int n, View view,
                            Grid g, const float* depth, float* node_tag) {
  const int p = blockIdx.x * blockDim.x + threadIdx.x;
  if (p >= n || !(tag[p] > 0.0f)) return;
  Splat s;
  if (!make_splat(view, g, Vec3{xyz[3 * p], xyz[3 * p + 1], xyz[3 * p + 2]}, rad[p], &s)) return;
  const float t = tag[p];
  for_splat_nodes(s, g, [&](int node, float d) {
    if (splat_seen(d, depth[node]))
      atomicMax(reinterpret_cast<int*>(node_tag) + node, __float_as_int(t));  // t > 0
  });
}

__global__ void k_filter_rows(const float* in, float* out, Grid g, FilterKernel fk, float zmax) {
  const int k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k >= num_nodes(g)) return;
  const int j = k / g.nx, i = k - j * g.nx;
  out[k] = filter_tap(in + size_t(j) * g.nx, 1, i, g.nx, fk, zmax);
}
__global__ void k_filter_cols(const float* in, float* out, Grid g, FilterKernel fk, float zmax) {
  const int k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k >= num_nodes(g)) return;
  const int j = k / g.nx, i = k - j * g.nx;
  out[k] = filter_tap(in + i, g.nx, j, g.ny, fk, zmax);
}

__global__ void k_counts(Grid g, const float* depth, float zmax, int* counts) {
  const int k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k >= num_nodes(g) + num_edges(g)) return;
  counts[k] = element_vertex_count(g, k, depth, zmax);
}

// counts -> vertex ids (-1 for none) in place over the scanned offsets; edge uv init.
__global__ void k_vids(Grid g, const int* counts, const int* offsets, int* vid, const float* depth,
                       const float* cov, float* uv) {
  const int k = blockIdx.x * blockDim.x + threadIdx.x;
  const int nn = num_nodes(g);
  if (k >= nn + num_edges(g)) return;
  const bool has = counts[k] > 0;
  vid[k] = has ? offsets[k] : -1;
  if (has && k >= nn) init_edge_uv(g, k - nn, depth, cov, uv);
}

__global__ void k_cell_codes(Grid g, const float* depth, float zmax, const CellCase* table,
                             uint8_t* codes, int* ntri) {
  const int c = blockIdx.x * blockDim.x + threadIdx.x;
  if (c >= num_cells(g)) return;
  const int j = c / (g.nx - 1), i = c - j * (g.nx - 1);
  const int code = cell_code_at(g, i, j, depth, zmax);
  codes[c] = uint8_t(code);
  ntri[c] = table[code].ntri;
}

__global__ void k_emit(Grid g, const uint8_t* codes, const int* tri_offsets, const CellCase* table,
                       const int* vid, const float* depth, float zmax, uint32_t* indices) {
  const int c = blockIdx.x * blockDim.x + threadIdx.x;
  if (c >= num_cells(g)) return;
  const int j = c / (g.nx - 1), i = c - j * (g.nx - 1);
  const CellCase& cc = table[codes[c]];
  if (cc.ntri == 0) return;
  emit_cell_triangles(g, i, j, cc, vid, vid + num_nodes(g), depth, zmax,
                      indices + 3 * size_t(tri_offsets[c]));
}

__global__ void k_smooth(Grid g, const int* edge_vid, const uint8_t* codes, const CellCase* table,
                         const float* uv, float* out) {
  const int e = blockIdx.x * blockDim.x + threadIdx.x;
  if (e >= num_edges(g) || edge_vid[e] < 0) return;
  smooth_edge_vertex(g, e, codes, table, uv, out);
}

__global__ void k_positions(View view, Grid g, const int* vid, const float* depth, const float* uv,
                            float zmax, const float* node_tag, float* pos, float* tags) {
  const int k = blockIdx.x * blockDim.x + threadIdx.x;
  const int nn = num_nodes(g);
  if (k >= nn + num_edges(g) || vid[k] < 0) return;
  auto put = [&](int v, Vec3 p) {
    pos[3 * size_t(v)] = p.x;
    pos[3 * size_t(v) + 1] = p.y;
    pos[3 * size_t(v) + 2] = p.z;
  };
  if (k < nn) {
    put(vid[k], node_vertex_position(view, g, k, depth));
    tags[vid[k]] = node_tag[k];
    return;
  }
  const int e = k - nn;
  int a, b;
  edge_nodes(g, e, &a, &b);
  const int cnt = edge_vertex_count(depth[a], depth[b], zmax);
  for (int q = 0; q < cnt; ++q) {
    put(vid[k] + q, edge_vertex_position(view, g, e, q, uv, depth));
    tags[vid[k] + q] = edge_vertex_tag(g, e, q, depth, node_tag);
  }
}

__global__ void k_face_normals(const float* pos, const uint32_t* idx, int nt, float* nrm) {
  const int t = blockIdx.x * blockDim.x + threadIdx.x;
  if (t >= nt) return;
  const uint32_t v[3] = {idx[3 * t], idx[3 * t + 1], idx[3 * t + 2]};
  Vec3 p[3];
  for (int k = 0; k < 3; ++k) p[k] = Vec3{pos[3 * v[k]], pos[3 * v[k] + 1], pos[3 * v[k] + 2]};
  const Vec3 n = face_normal(p[0], p[1], p[2]);
  for (int k = 0; k < 3; ++k) {
    atomicAdd(&nrm[3 * v[k]], n.x);
    atomicAdd(&nrm[3 * v[k] + 1], n.y);
    atomicAdd(&nrm[3 * v[k] + 2], n.z);
  }
}

__global__ void k_normalize(float* nrm, int nv, Vec3 toward_camera) {
  const int v = blockIdx.x * blockDim.x + threadIdx.x;
  if (v >= nv) return;
  Vec3 n{nrm[3 * v], nrm[3 * v + 1], nrm[3 * v + 2]};
  const float l = length(n);
  n = l > 0.0f ? (1.0f / l) * n : toward_camera;
  nrm[3 * v] = n.x;
  nrm[3 * v + 1] = n.y;
  nrm[3 * v + 2] = n.z;
}

// The depth grid as the API gives it: the depth where a splat covers the node, +infinity elsewhere.
struct VisibleDepth {
  __device__ float operator()(float d) const { return covered(d) ? d : __int_as_float(0x7f800000); }
};

class CudaMesher final : public Mesher {
 public:
  CudaMesher() {
    SSM_CK(cudaStreamCreateWithFlags(&stream_, cudaStreamNonBlocking));
    SSM_CK(cudaEventCreate(&ev0_));
    SSM_CK(cudaEventCreate(&ev1_));
    table_.ensure(kNumCellCases);
    SSM_CK(cudaMemcpy(table_.p, cell_case_table(), kNumCellCases * sizeof(CellCase),
                      cudaMemcpyHostToDevice));
    count_.ensure(1);
  }
  ~CudaMesher() override {
    cudaStreamDestroy(stream_);
    cudaEventDestroy(ev0_);
    cudaEventDestroy(ev1_);
  }
  std::string name() const override { return "cuda"; }
  MeshStats stats() const override { return stats_; }

  DepthGrid depth_grid() const override {
    DepthGrid d;
    d.nx = grid_.nx;
    d.ny = grid_.ny;
    d.spacing_px = grid_.h;
    const int nn = num_nodes(grid_);
    if (nn <= 0 || !depth_.p) return d;
    d.depth.resize(size_t(nn));
    thrust::transform(thrust::cuda::par_nosync.on(stream_), depth_.p, depth_.p + nn, tmp_.p,
                      VisibleDepth{});
    SSM_CK(cudaMemcpyAsync(d.depth.data(), tmp_.p, size_t(nn) * sizeof(float),
                           cudaMemcpyDeviceToHost, stream_));
    SSM_CK(cudaStreamSynchronize(stream_));
    return d;
  }

  using Mesher::mesh;
  void mesh(const MeshPoints& pts, const Camera& cam, const MeshParams& mp, Mesh* out) override {
    const auto t0 = std::chrono::steady_clock::now();
    const Setup su = prepare(pts, cam, mp);
    const View view = su.view;
    const Grid g = su.grid;
    const float zmax = su.zmax;
    grid_ = g;
    const int np = int(pts.size());
    const int nn = num_nodes(g), ne = num_edges(g), nc = num_cells(g), nel = nn + ne;
    stats_ = MeshStats{};
    stats_.nx = g.nx;
    stats_.ny = g.ny;

    // buffers: once per resolution / point capacity
    const bool tagged = std::any_of(pts.tag.begin(), pts.tag.end(), [](float t) { return t != 0; });
    xyz_.ensure(3 * size_t(np));
    rad_.ensure(size_t(np));
    if (tagged) tag_.ensure(size_t(np));
    depth_.ensure(size_t(nn));
    node_tag_.ensure(size_t(nn));
    tmp_.ensure(size_t(nn));
    cov_.ensure(2 * size_t(ne));
    counts_.ensure(size_t(nel));
    offsets_.ensure(size_t(nel));
    vid_.ensure(size_t(nel));
    uv_.ensure(2 * size_t(ne));
    uv2_.ensure(2 * size_t(ne));
    codes_.ensure(size_t(nc));
    ntri_.ensure(size_t(nc));
    tri_off_.ensure(size_t(nc));
    size_t need = 0, need2 = 0;
    cub::DeviceScan::ExclusiveSum(nullptr, need, counts_.p, offsets_.p, nel, stream_);
    cub::DeviceScan::ExclusiveSum(nullptr, need2, ntri_.p, tri_off_.p, nc, stream_);
    scan_tmp_.ensure(std::max(need, need2));
    const size_t scan_bytes = scan_tmp_.cap;

    SSM_CK(cudaEventRecord(ev0_, stream_));
    if (np > 0) {
      SSM_CK(cudaMemcpyAsync(xyz_.p, pts.xyz.data(), 3 * size_t(np) * sizeof(float),
                             cudaMemcpyHostToDevice, stream_));
      SSM_CK(cudaMemcpyAsync(rad_.p, pts.radius.data(), size_t(np) * sizeof(float),
                             cudaMemcpyHostToDevice, stream_));
      if (tagged)
        SSM_CK(cudaMemcpyAsync(tag_.p, pts.tag.data(), size_t(np) * sizeof(float),
                               cudaMemcpyHostToDevice, stream_));
    }
    // 1. splats
    thrust::fill_n(thrust::cuda::par_nosync.on(stream_), depth_.p, nn, kEmpty);
    SSM_CK(cudaMemsetAsync(cov_.p, 0, 2 * size_t(ne) * sizeof(float), stream_));
    SSM_CK(cudaMemsetAsync(count_.p, 0, sizeof(int), stream_));
    if (np > 0) {
      k_splat_depth<<<blocks(np), kBlock, 0, stream_>>>(xyz_.p, rad_.p, np, view, g, depth_.p);
      k_splat_cover<<<blocks(np), kBlock, 0, stream_>>>(xyz_.p, rad_.p, np, view, g, depth_.p,
                                                         zmax, cov_.p, count_.p);
    }
    SSM_CK(cudaMemsetAsync(node_tag_.p, 0, size_t(nn) * sizeof(float), stream_));
    if (np > 0 && tagged)
      k_splat_tag<<<blocks(np), kBlock, 0, stream_>>>(xyz_.p, rad_.p, tag_.p, np, view, g, depth_.p,
                                                       node_tag_.p);
    // 2. filter
    const FilterKernel fk = make_filter_kernel(mp.filter_radius);
    for (int pass = 0; pass < mp.filter_passes && mp.filter_radius > 0; ++pass) {
      k_filter_rows<<<blocks(nn), kBlock, 0, stream_>>>(depth_.p, tmp_.p, g, fk, zmax);
      k_filter_cols<<<blocks(nn), kBlock, 0, stream_>>>(tmp_.p, depth_.p, g, fk, zmax);
    }
    // 3. vertices
    k_counts<<<blocks(nel), kBlock, 0, stream_>>>(g, depth_.p, zmax, counts_.p);
    size_t bytes = scan_bytes;
    SSM_CK(cub::DeviceScan::ExclusiveSum(scan_tmp_.p, bytes, counts_.p, offsets_.p, nel, stream_));
    k_vids<<<blocks(nel), kBlock, 0, stream_>>>(g, counts_.p, offsets_.p, vid_.p, depth_.p, cov_.p,
                                                 uv_.p);
    // 4. marching squares
    k_cell_codes<<<blocks(nc), kBlock, 0, stream_>>>(g, depth_.p, zmax, table_.p, codes_.p, ntri_.p);
    bytes = scan_bytes;
    SSM_CK(cub::DeviceScan::ExclusiveSum(scan_tmp_.p, bytes, ntri_.p, tri_off_.p, nc, stream_));
    int tail[5];
    SSM_CK(cudaMemcpyAsync(&tail[0], offsets_.p + nel - 1, sizeof(int), cudaMemcpyDeviceToHost, stream_));
    SSM_CK(cudaMemcpyAsync(&tail[1], counts_.p + nel - 1, sizeof(int), cudaMemcpyDeviceToHost, stream_));
    SSM_CK(cudaMemcpyAsync(&tail[2], tri_off_.p + nc - 1, sizeof(int), cudaMemcpyDeviceToHost, stream_));
    SSM_CK(cudaMemcpyAsync(&tail[3], ntri_.p + nc - 1, sizeof(int), cudaMemcpyDeviceToHost, stream_));
    SSM_CK(cudaMemcpyAsync(&tail[4], offsets_.p + nn, sizeof(int), cudaMemcpyDeviceToHost, stream_));
    SSM_CK(cudaStreamSynchronize(stream_));
    const int nv = tail[0] + tail[1], nt = tail[2] + tail[3];
    pos_.ensure(3 * size_t(nv));
    nrm_.ensure(3 * size_t(nv));
    vtag_.ensure(size_t(nv));
    idx_.ensure(3 * size_t(nt));
    if (nt > 0)
      k_emit<<<blocks(nc), kBlock, 0, stream_>>>(g, codes_.p, tri_off_.p, table_.p, vid_.p, depth_.p,
                                                  zmax, idx_.p);
    // 5. silhouette smoothing
    if (mp.silhouette_passes > 0)
      SSM_CK(cudaMemcpyAsync(uv2_.p, uv_.p, 2 * size_t(ne) * sizeof(float), cudaMemcpyDeviceToDevice,
                             stream_));
    float* uva = uv_.p;
    float* uvb = uv2_.p;
    for (int pass = 0; pass < mp.silhouette_passes; ++pass) {
      k_smooth<<<blocks(ne), kBlock, 0, stream_>>>(g, vid_.p + nn, codes_.p, table_.p, uva, uvb);
      std::swap(uva, uvb);
    }
    // 6. back projection, normals
    if (nv > 0) {
      k_positions<<<blocks(nel), kBlock, 0, stream_>>>(view, g, vid_.p, depth_.p, uva, zmax, node_tag_.p,
                                                       pos_.p, vtag_.p);
      SSM_CK(cudaMemsetAsync(nrm_.p, 0, 3 * size_t(nv) * sizeof(float), stream_));
      if (nt > 0) k_face_normals<<<blocks(nt), kBlock, 0, stream_>>>(pos_.p, idx_.p, nt, nrm_.p);
      k_normalize<<<blocks(nv), kBlock, 0, stream_>>>(nrm_.p, nv, -view.fwd);
    }
    SSM_CK(cudaGetLastError());
    SSM_CK(cudaEventRecord(ev1_, stream_));

    Mesh& m = *out;
    m.positions.resize(3 * size_t(nv));
    m.normals.resize(3 * size_t(nv));
    m.tags.resize(size_t(nv));
    m.indices.resize(3 * size_t(nt));
    if (nv > 0) {
      SSM_CK(cudaMemcpyAsync(m.positions.data(), pos_.p, 3 * size_t(nv) * sizeof(float),
                             cudaMemcpyDeviceToHost, stream_));
      SSM_CK(cudaMemcpyAsync(m.normals.data(), nrm_.p, 3 * size_t(nv) * sizeof(float),
                             cudaMemcpyDeviceToHost, stream_));
      SSM_CK(cudaMemcpyAsync(m.tags.data(), vtag_.p, size_t(nv) * sizeof(float),
                             cudaMemcpyDeviceToHost, stream_));
    }
    if (nt > 0)
      SSM_CK(cudaMemcpyAsync(m.indices.data(), idx_.p, 3 * size_t(nt) * sizeof(uint32_t),
                             cudaMemcpyDeviceToHost, stream_));
    int drawn = 0;
    SSM_CK(cudaMemcpyAsync(&drawn, count_.p, sizeof(int), cudaMemcpyDeviceToHost, stream_));
    SSM_CK(cudaStreamSynchronize(stream_));
    float ms = 0;
    SSM_CK(cudaEventElapsedTime(&ms, ev0_, ev1_));
    stats_.points = drawn;
    stats_.device_seconds = 1e-3 * double(ms);
    stats_.node_vertices = tail[4];  // the first edge element's offset
    stats_.edge_vertices = nv - tail[4];
    stats_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }

 private:
  cudaStream_t stream_ = nullptr;
  cudaEvent_t ev0_ = nullptr, ev1_ = nullptr;
  Grid grid_{0, 0, 1.0f};
  DevBuf<float> xyz_, rad_, tag_, depth_, node_tag_, tmp_, cov_, uv_, uv2_, pos_, nrm_, vtag_;
  DevBuf<int> counts_, offsets_, vid_, ntri_, tri_off_, count_;
  DevBuf<uint8_t> codes_;
  DevBuf<uint32_t> idx_;
  DevBuf<CellCase> table_;
  DevBuf<unsigned char> scan_tmp_;
  MeshStats stats_;
};

}  // namespace

std::string cuda_mesher_reason() {
  std::string why;
  return cuda_device_usable(-1, &why) ? std::string() : why;
}

std::unique_ptr<Mesher> make_cuda_mesher() {
  const std::string why = cuda_mesher_reason();
  if (!why.empty()) throw Error("mesher 'cuda' is not available: " + why);
  return std::make_unique<CudaMesher>();
}

}  // namespace ssm
}  // namespace swsph
