// Per-particle and per-cell math of the Screen Space Mesh (Mueller, Schirm, Duthaler 2007;
// docs/paper.md §5, docs/references.md section 8), written once as SWSPH_HD inline functions over plain values and used by
// both meshers: src/render/ssm_cpu.cpp (loops) and src/cuda/ssm_cuda.cu (kernels).
//
// Grid: nx x ny nodes, node (i, j) at pixel (i h, j h). Edges: horizontal edge (i, j) joins
// nodes (i, j) and (i + 1, j), ids [0, nh); vertical edge (i, j) joins (i, j) and (i, j + 1),
// ids [nh, nh + nv). Cell (i, j) has corners n0 (i, j), n1 (i + 1, j), n2 (i + 1, j + 1),
// n3 (i, j + 1) and sides e0 = n0n1, e1 = n1n2, e2 = n2n3, e3 = n3n0 (the walk around the cell).
#pragma once
#include <stdint.h>

#include "../core/hd.h"
#include "../core/vec.h"

namespace swsph {
namespace ssm {

// An uncovered node's depth (finite, so comparisons and atomics on its bit pattern stay simple).
constexpr float kEmpty = 1.0e30f;
SWSPH_HD bool covered(float z) { return z < 1.0e29f; }

// ---------------------------------------------------------------------------------------------
// Camera

struct View {
  Vec3 eye, right, up, fwd;  // orthonormal, right x up = -fwd
  float f;                   // focal length, px
  float cx, cy;              // principal point, px
  float near_z;              // smallest depth a splat may reach
};

// World point -> pixel (u right, v down) and view depth; false when not in front of the camera.
SWSPH_HD bool to_screen(const View& c, Vec3 p, float* u, float* v, float* z) {
  const Vec3 d = p - c.eye;
  const float zc = dot(d, c.fwd);
  if (!(zc > c.near_z)) return false;
  const float s = c.f / zc;
  *u = c.cx + s * dot(d, c.right);
  *v = c.cy - s * dot(d, c.up);
  *z = zc;
  return true;
}

// Back projection of pixel (u, v) at view depth z.
SWSPH_HD Vec3 back_project(const View& c, float u, float v, float z) {
  const float a = (u - c.cx) / c.f, b = (v - c.cy) / c.f;
  return c.eye + z * (c.fwd + a * c.right - b * c.up);
}

// ---------------------------------------------------------------------------------------------
// Grid indexing

struct Grid {
  int nx, ny;
  float h;  // spacing, px
};
SWSPH_HD int num_nodes(const Grid& g) { return g.nx * g.ny; }
SWSPH_HD int num_h_edges(const Grid& g) { return (g.nx - 1) * g.ny; }
SWSPH_HD int num_edges(const Grid& g) { return num_h_edges(g) + g.nx * (g.ny - 1); }
SWSPH_HD int num_cells(const Grid& g) { return (g.nx - 1) * (g.ny - 1); }
SWSPH_HD int h_edge(const Grid& g, int i, int j) { return j * (g.nx - 1) + i; }
SWSPH_HD int v_edge(const Grid& g, int i, int j) { return num_h_edges(g) + j * g.nx + i; }
// The two nodes of edge e.
SWSPH_HD void edge_nodes(const Grid& g, int e, int* a, int* b) {
  const int nh = num_h_edges(g);
  if (e < nh) {
    const int j = e / (g.nx - 1), i = e - j * (g.nx - 1);
    *a = j * g.nx + i;
    *b = *a + 1;
  } else {
    *a = e - nh;
    *b = *a + g.nx;
  }
}
// Corner k (0..3) of cell (i, j) as a node index; side k as an edge index.
SWSPH_HD int cell_node(const Grid& g, int i, int j, int k) {
  const int di = (k == 1 || k == 2) ? 1 : 0, dj = (k >= 2) ? 1 : 0;
  return (j + dj) * g.nx + i + di;
}
SWSPH_HD int cell_edge(const Grid& g, int i, int j, int k) {
  switch (k) {
    case 0: return h_edge(g, i, j);
    case 1: return v_edge(g, i + 1, j);
    case 2: return h_edge(g, i, j + 1);
    default: return v_edge(g, i, j);
  }
}

// ---------------------------------------------------------------------------------------------
// Step 1: splats. Each particle is a sphere of radius r; at a node the splat's depth is the
// sphere's front depth along the node's viewing ray (docs/references.md section 8 writes the orthographic form
// z - r sqrt(1 - d^2 / r_s^2); the exact ray-sphere intersection costs the same and has no
// O(r^2 / z) perspective error). In view coordinates (right, up, forward) the ray of pixel
// (u, v) is w = (a, -b, 1), a = (u - cx) / f, b = (v - cy) / f, and a point at depth t is
// eye + t w. With the centre c = (X, Y, Z): hit iff D = |w|^2 r^2 - |w x c|^2 > 0, and then
// t = (w . c - sqrt D) / |w|^2.

struct Splat {
  float X, Y, Z, r;          // centre in view coordinates, radius
  float a0, b0, dab;         // ray of node (i, j): a = a0 + i dab, b = b0 + j dab
  float i_lo, i_hi, j_lo, j_hi;  // grid-unit box holding the projected sphere
};

SWSPH_HD bool make_splat(const View& c, const Grid& g, Vec3 p, float r, Splat* s) {
  if (!(r > 0.0f)) return false;
  const Vec3 d = p - c.eye;
  s->X = dot(d, c.right);
  s->Y = dot(d, c.up);
  s->Z = dot(d, c.fwd);
  s->r = r;
  if (!(s->Z - r > c.near_z)) return false;
  s->dab = g.h / c.f;
  s->a0 = -c.cx / c.f;
  s->b0 = -c.cy / c.f;
  // x / z and y / z over the corners of the sphere's bounding cube bound its projection
  const float zn = s->Z - r, zf = s->Z + r;
  const float x0 = s->X - r, x1 = s->X + r, y0 = s->Y - r, y1 = s->Y + r;
  const float amin = fminf(x0 / zn, x0 / zf), amax = fmaxf(x1 / zn, x1 / zf);
  const float bmin = -fmaxf(y1 / zn, y1 / zf), bmax = -fminf(y0 / zn, y0 / zf);
  s->i_lo = (amin - s->a0) / s->dab;
  s->i_hi = (amax - s->a0) / s->dab;
  s->j_lo = (bmin - s->b0) / s->dab;
  s->j_hi = (bmax - s->b0) / s->dab;
  return s->i_hi > 0.0f && s->j_hi > 0.0f && s->i_lo < float(g.nx - 1) && s->j_lo < float(g.ny - 1);
}

// Nodes the projection may cover (inclusive), clipped to the grid.
struct NodeBox {
  int i0, i1, j0, j1;
};
SWSPH_HD NodeBox splat_box(const Splat& s, const Grid& g) {
  NodeBox b;
  b.i0 = int(ceilf(clampf(s.i_lo, 0.0f, float(g.nx - 1))));
  b.i1 = int(floorf(clampf(s.i_hi, 0.0f, float(g.nx - 1))));
  b.j0 = int(ceilf(clampf(s.j_lo, 0.0f, float(g.ny - 1))));
  b.j1 = int(floorf(clampf(s.j_hi, 0.0f, float(g.ny - 1))));
  return b;
}

// Front depth of the sphere along the ray of node (i, j); kEmpty where the ray misses it.
SWSPH_HD float splat_depth(const Splat& s, int i, int j) {
  const float a = s.a0 + float(i) * s.dab, b = s.b0 + float(j) * s.dab;
  const float cx = -b * s.Z - s.Y, cy = s.X - a * s.Z, cz = a * s.Y + b * s.X;  // w x c
  const float w2 = a * a + b * b + 1.0f;
  const float D = w2 * s.r * s.r - (cx * cx + cy * cy + cz * cz);
  if (!(D > 0.0f)) return kEmpty;
  return (a * s.X - b * s.Y + s.Z - sqrtf(D)) / w2;
}

// The chord [lo, hi] (grid units along the line) where the sphere covers grid row j
// (`row` true) or grid column i; false when the line misses it. D along the line is the
// quadratic A t^2 + B t + C in the line's ray coordinate t (a on a row, b on a column).
SWSPH_HD bool splat_chord(const Splat& s, bool row, int k, float* lo, float* hi) {
  const float r2 = s.r * s.r;
  float A, B, C, base;
  if (row) {
    const float b = s.b0 + float(k) * s.dab;
    A = r2 - s.Y * s.Y - s.Z * s.Z;
    B = 2.0f * s.X * (s.Z - b * s.Y);
    const float q = b * s.Z + s.Y;
    C = (1.0f + b * b) * (r2 - s.X * s.X) - q * q;
    base = s.a0;
  } else {
    const float a = s.a0 + float(k) * s.dab;
    A = r2 - s.X * s.X - s.Z * s.Z;
    B = -2.0f * s.Y * (s.Z + a * s.X);
    const float q = s.X - a * s.Z;
    C = (1.0f + a * a) * (r2 - s.Y * s.Y) - q * q;
    base = s.b0;
  }
  if (!(A < 0.0f)) return false;  // the eye inside the sphere's silhouette cylinder: skipped
  const float mid = -B / (2.0f * A);
  const float h2 = mid * mid - C / A;
  if (!(h2 > 0.0f)) return false;
  const float half = sqrtf(h2);
  *lo = (mid - half - base) / s.dab;
  *hi = (mid + half - base) / s.dab;
  return true;
}
// Fraction of edge [k, k + 1] the chord covers from the edge's first node k (0 if it does not
// hold k), and from its second node k + 1.
SWSPH_HD float cover_from_first(int k, float lo, float hi) {
  const float x = float(k);
  return (lo < x && x < hi) ? fminf(hi - x, 1.0f) : 0.0f;
}
SWSPH_HD float cover_from_second(int k, float lo, float hi) {
  const float x = float(k + 1);
  return (lo < x && x < hi) ? fminf(x - lo, 1.0f) : 0.0f;
}
// The splat is the one seen at a node (its depth there is the node's nearest depth; a relative
// slack of 1e-6 absorbs different rounding of the same expression in two passes).
SWSPH_HD bool splat_seen(float splat_z, float node_z) {
  return covered(splat_z) && splat_z <= node_z * (1.0f + 1e-6f);
}
// A splat belongs to the visible surface at a node when its depth there is within z_max of the
// node's (nearest) depth: only such splats say where that surface ends along an edge.
SWSPH_HD bool splat_on_surface(float splat_z, float node_z, float zmax) {
  return covered(splat_z) && splat_z <= node_z + zmax;
}

// Nodes of grid line k (a row when `row`) that lie inside the splat's chord there, clipped to
// the grid: [*k0, *k1] (empty when *k0 > *k1), with the chord itself.
SWSPH_HD void chord_nodes(const Splat& s, const Grid& g, bool row, int k, float* lo, float* hi,
                          int* k0, int* k1) {
  *k0 = 1;
  *k1 = 0;
  if (!splat_chord(s, row, k, lo, hi)) return;
  const int n = row ? g.nx : g.ny;
  const float l = clampf(*lo, -1.0f, float(n)), h = clampf(*hi, -1.0f, float(n));
  *k0 = int(floorf(l)) + 1;  // the first node > lo
  *k1 = int(ceilf(h)) - 1;   // the last node < hi
}

// Visits the covered nodes of a splat: visit(node index, depth), row by row over each row's
// chord; only rows row_lo..row_hi (a CPU thread's band of rows).
#if defined(__CUDACC__)
#pragma nv_exec_check_disable
#endif
template <class F>
SWSPH_HD void for_splat_nodes(const Splat& s, const Grid& g, F&& visit, int row_lo = 0,
                              int row_hi = 1 << 30) {
  const NodeBox b = splat_box(s, g);
  const int j0 = b.j0 > row_lo ? b.j0 : row_lo, j1 = b.j1 < row_hi ? b.j1 : row_hi;
  for (int j = j0; j <= j1; ++j) {
    float lo, hi;
    int i0, i1;
    chord_nodes(s, g, true, j, &lo, &hi, &i0, &i1);
    i0 = i0 < 0 ? 0 : i0;
    i1 = i1 > g.nx - 1 ? g.nx - 1 : i1;
    for (int i = i0; i <= i1; ++i) {
      const float d = splat_depth(s, i, j);
      if (covered(d)) visit(j * g.nx + i, d);
    }
  }
}

// Visits the coverage of the edges where the splat's chords end, when the splat belongs to the
// surface at the edge's covered node: visit(slot, fraction) with slot 2 e (coverage from the
// edge's first node) or 2 e + 1 (from its second). Edges the splat covers end to end are not
// visited (they hold no silhouette of this splat). `depth`: nearest (unfiltered) node depths.
// Only edges whose first node lies in rows row_lo..row_hi (a CPU thread's band of rows).
#if defined(__CUDACC__)
#pragma nv_exec_check_disable
#endif
template <class F>
SWSPH_HD void for_splat_edge_cover(const Splat& s, const Grid& g, const float* depth, float zmax,
                                   F&& visit, int row_lo = 0, int row_hi = 1 << 30) {
  const NodeBox b = splat_box(s, g);
  float lo, hi;
  int k0, k1;
  const int j0 = b.j0 > row_lo ? b.j0 : row_lo, j1 = b.j1 < row_hi ? b.j1 : row_hi;
  for (int j = j0; j <= j1; ++j) {  // horizontal edges of row j
    chord_nodes(s, g, true, j, &lo, &hi, &k0, &k1);
    if (k0 > k1) continue;
    if (k1 >= 0 && k1 <= g.nx - 2) {  // chord ends inside edge (k1, k1 + 1)
      const int n = j * g.nx + k1;
      if (splat_on_surface(splat_depth(s, k1, j), depth[n], zmax))
        visit(2 * h_edge(g, k1, j), cover_from_first(k1, lo, hi));
    }
    if (k0 >= 1 && k0 <= g.nx - 1) {  // chord starts inside edge (k0 - 1, k0)
      const int n = j * g.nx + k0;
      if (splat_on_surface(splat_depth(s, k0, j), depth[n], zmax))
        visit(2 * h_edge(g, k0 - 1, j) + 1, cover_from_second(k0 - 1, lo, hi));
    }
  }
  if (b.j1 < row_lo || b.j0 - 1 > row_hi) return;
  for (int i = b.i0; i <= b.i1; ++i) {  // vertical edges of column i
    chord_nodes(s, g, false, i, &lo, &hi, &k0, &k1);
    if (k0 > k1) continue;
    if (k1 >= 0 && k1 <= g.ny - 2 && k1 >= row_lo && k1 <= row_hi) {
      const int n = k1 * g.nx + i;
      if (splat_on_surface(splat_depth(s, i, k1), depth[n], zmax))
        visit(2 * v_edge(g, i, k1), cover_from_first(k1, lo, hi));
    }
    if (k0 >= 1 && k0 <= g.ny - 1 && k0 - 1 >= row_lo && k0 - 1 <= row_hi) {
      const int n = k0 * g.nx + i;
      if (splat_on_surface(splat_depth(s, i, k0), depth[n], zmax))
        visit(2 * v_edge(g, i, k0 - 1) + 1, cover_from_second(k0 - 1, lo, hi));
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Step 2: separable binomial filter over covered nodes that skips taps across jumps > z_max.

constexpr int kMaxFilterRadius = 8;

SWSPH_HD float binomial_weight(int radius, int k) {  // C(2 radius, radius + k)
  const int n = 2 * radius, m = radius + (k < 0 ? -k : k);
  float w = 1.0f;
  for (int t = 1; t <= n - m; ++t) w = w * float(m + t) / float(t);
  return w;
}

// The filter's weights, computed once per meshing.
struct FilterKernel {
  int radius;
  float w[2 * kMaxFilterRadius + 1];  // w[radius + k], k = -radius..radius
};
SWSPH_HD FilterKernel make_filter_kernel(int radius) {
  FilterKernel f;
  f.radius = radius < 0 ? 0 : (radius > kMaxFilterRadius ? kMaxFilterRadius : radius);
  for (int k = -f.radius; k <= f.radius; ++k) f.w[f.radius + k] = binomial_weight(f.radius, k);
  return f;
}

// Filtered depth at position `pos` (0..n-1) of a line of nodes; `line` points at the line's
// node 0, consecutive nodes `stride` apart.
SWSPH_HD float filter_tap(const float* line, int stride, int pos, int n, const FilterKernel& f,
                          float zmax) {
  const float c = line[pos * stride];
  if (!covered(c)) return c;
  float sw = 0.0f, s = 0.0f;
  for (int k = -f.radius; k <= f.radius; ++k) {
    const int p = pos + k;
    if (p < 0 || p >= n) continue;
    const float v = line[p * stride];
    if (!covered(v) || fabsf(v - c) > zmax) continue;
    sw += f.w[f.radius + k];
    s += f.w[f.radius + k] * v;
  }
  return s / sw;
}

// ---------------------------------------------------------------------------------------------
// Step 3: edges. Between a covered and an uncovered node: a silhouette edge with one vertex;
// between covered nodes with a depth jump > z_max: a front and a back vertex (same screen
// point, the two depths); otherwise none.

SWSPH_HD bool edge_connected(float da, float db, float zmax) {
  return covered(da) && covered(db) && fabsf(da - db) <= zmax;
}
SWSPH_HD int edge_vertex_count(float da, float db, float zmax) {
  const bool ca = covered(da), cb = covered(db);
  if (ca != cb) return 1;
  if (!ca) return 0;
  return fabsf(da - db) > zmax ? 2 : 0;
}
// Where the edge's vertices sit (0 at its first node a, 1 at b): where the front surface's
// coverage ends, from the splats' chords (cov_a: covered fraction from a by splats of a's
// surface; cov_b from b).
SWSPH_HD float edge_vertex_t(float da, float db, float cov_a, float cov_b) {
  const bool a_front = covered(da) && (!covered(db) || da < db);
  return a_front ? clampf(cov_a, 0.0f, 1.0f) : clampf(1.0f - cov_b, 0.0f, 1.0f);
}
// Which end (0: a, 1: b) gives vertex k (0 front, 1 back) of an edge its depth (and tag).
SWSPH_HD int edge_vertex_end(float da, float db, int k) {
  const bool a_front = covered(da) && (!covered(db) || da < db);
  return (k == 0) == a_front ? 0 : 1;
}
SWSPH_HD float edge_vertex_depth(float da, float db, int k) {
  return edge_vertex_end(da, db, k) == 0 ? da : db;
}

// ---------------------------------------------------------------------------------------------
// Step 4: marching squares. A cell's case is 8 bits: corner k covered (bit k) and side k
// connected (bit 4 + k). Corners joined through connected sides form components; each component
// is the convex polygon of its corners and of the edge vertices on its unconnected sides, taken
// in walk order, and is triangulated as a fan. Slots: 0..3 corner k; 4 + 2 e + s the vertex of
// side e on the side of its corner (e + s) % 4 (s = 0: the side's first corner in the walk).
// Silhouette segments (consecutive edge slots of different sides in a polygon) tell the
// silhouette smoothing which edge vertices are neighbours.

constexpr int kMaxCellTris = 10;
constexpr int kMaxCellSegs = 4;
constexpr int kNumCellCases = 256;

struct CellCase {
  uint8_t ntri, nseg;
  uint8_t tri[kMaxCellTris][3];  // slots, in walk order (clockwise on screen)
  uint8_t seg[kMaxCellSegs][2];  // sides
};

SWSPH_HD int cell_code(const bool node_covered[4], const bool side_connected[4]) {
  int code = 0;
  for (int k = 0; k < 4; ++k) {
    if (node_covered[k]) code |= 1 << k;
    if (side_connected[k]) code |= 1 << (4 + k);
  }
  return code;
}
SWSPH_HD bool slot_is_edge(int slot) { return slot >= 4; }
SWSPH_HD int slot_side(int slot) { return (slot - 4) >> 1; }
SWSPH_HD int slot_corner(int slot) { return slot < 4 ? slot : (slot_side(slot) + ((slot - 4) & 1)) & 3; }

// Builds the case of `code` (the table entry). Inconsistent bits (a connected side with an
// uncovered corner) are ignored.
SWSPH_HD void build_cell_case(int code, CellCase* out) {
  bool nc[4], sc[4];
  for (int k = 0; k < 4; ++k) nc[k] = (code >> k) & 1;
  for (int e = 0; e < 4; ++e) sc[e] = ((code >> (4 + e)) & 1) && nc[e] && nc[(e + 1) & 3];
  int comp[4];
  for (int k = 0; k < 4; ++k) comp[k] = nc[k] ? k : -1;
  for (int it = 0; it < 4; ++it)
    for (int e = 0; e < 4; ++e)
      if (sc[e]) {
        const int a = e, b = (e + 1) & 3;
        const int m = comp[a] < comp[b] ? comp[a] : comp[b];
        comp[a] = comp[b] = m;
      }
  out->ntri = 0;
  out->nseg = 0;
  for (int label = 0; label < 4; ++label) {
    if (!nc[label] || comp[label] != label) continue;  // one polygon per component root
    int poly[12], n = 0;
    for (int k = 0; k < 4; ++k) {
      if (nc[k] && comp[k] == label) poly[n++] = k;
      const int q = (k + 1) & 3;
      if (!sc[k]) {
        if (nc[k] && comp[k] == label) poly[n++] = 4 + 2 * k;
        if (nc[q] && comp[q] == label) poly[n++] = 4 + 2 * k + 1;
      }
    }
    for (int m = 1; m + 1 < n && out->ntri < kMaxCellTris; ++m) {
      out->tri[out->ntri][0] = uint8_t(poly[0]);
      out->tri[out->ntri][1] = uint8_t(poly[m]);
      out->tri[out->ntri][2] = uint8_t(poly[m + 1]);
      ++out->ntri;
    }
    for (int m = 0; m < n; ++m) {
      const int a = poly[m], b = poly[(m + 1) % n];
      if (slot_is_edge(a) && slot_is_edge(b) && slot_side(a) != slot_side(b) &&
          out->nseg < kMaxCellSegs) {
        out->seg[out->nseg][0] = uint8_t(slot_side(a));
        out->seg[out->nseg][1] = uint8_t(slot_side(b));
        ++out->nseg;
      }
    }
  }
}

// Case code of cell (i, j) from the smoothed depths.
SWSPH_HD int cell_code_at(const Grid& g, int i, int j, const float* depth, float zmax) {
  float d[4];
  bool nc[4], sc[4];
  for (int k = 0; k < 4; ++k) {
    d[k] = depth[cell_node(g, i, j, k)];
    nc[k] = covered(d[k]);
  }
  for (int e = 0; e < 4; ++e) sc[e] = edge_connected(d[e], d[(e + 1) & 3], zmax);
  return cell_code(nc, sc);
}

// Global vertex of a slot of cell (i, j). node_vid: vertex of each node (-1 uncovered);
// edge_vid: first vertex of each edge; depth: smoothed node depths.
SWSPH_HD int slot_vertex(const Grid& g, int i, int j, int slot, const int* node_vid,
                         const int* edge_vid, const float* depth, float zmax) {
  if (slot < 4) return node_vid[cell_node(g, i, j, slot)];
  const int side = slot_side(slot);
  const int e = cell_edge(g, i, j, side);
  const int k = slot_corner(slot);
  const int other = (k == side) ? ((side + 1) & 3) : side;
  const float dk = depth[cell_node(g, i, j, k)], dother = depth[cell_node(g, i, j, other)];
  if (edge_vertex_count(dk, dother, zmax) == 1) return edge_vid[e];
  return edge_vid[e] + (dk < dother ? 0 : 1);  // front vertex on the nearer corner's side
}

// Writes the cell's triangles (3 indices each, counter-clockwise seen from the camera: the walk
// is clockwise on screen, so each fan triangle is emitted reversed).
SWSPH_HD void emit_cell_triangles(const Grid& g, int i, int j, const CellCase& cc,
                                  const int* node_vid, const int* edge_vid, const float* depth,
                                  float zmax, uint32_t* out) {
  for (int t = 0; t < cc.ntri; ++t) {
    const int a = slot_vertex(g, i, j, cc.tri[t][0], node_vid, edge_vid, depth, zmax);
    const int b = slot_vertex(g, i, j, cc.tri[t][1], node_vid, edge_vid, depth, zmax);
    const int c = slot_vertex(g, i, j, cc.tri[t][2], node_vid, edge_vid, depth, zmax);
    out[3 * t] = uint32_t(a);
    out[3 * t + 1] = uint32_t(c);
    out[3 * t + 2] = uint32_t(b);
  }
}

// ---------------------------------------------------------------------------------------------
// Step 5: silhouette smoothing. An edge vertex moves (on screen) to the binomial average
// (2 p + sum of neighbours) / (2 + neighbours) of itself and its neighbours along the silhouette,
// the far ends of the segments through it in its (up to two) cells.

// Cells next to edge e, with the edge's side in each: up to 2; returns how many.
SWSPH_HD int edge_cells(const Grid& g, int e, int cell_i[2], int cell_j[2], int side[2]) {
  const int nh = num_h_edges(g);
  int n = 0;
  if (e < nh) {
    const int j = e / (g.nx - 1), i = e - j * (g.nx - 1);
    if (j < g.ny - 1) { cell_i[n] = i; cell_j[n] = j; side[n] = 0; ++n; }
    if (j > 0) { cell_i[n] = i; cell_j[n] = j - 1; side[n] = 2; ++n; }
  } else {
    const int v = e - nh, j = v / g.nx, i = v - j * g.nx;
    if (i < g.nx - 1) { cell_i[n] = i; cell_j[n] = j; side[n] = 3; ++n; }
    if (i > 0) { cell_i[n] = i - 1; cell_j[n] = j; side[n] = 1; ++n; }
  }
  return n;
}

// One smoothing step of edge e: uv holds 2 floats per edge (screen position of its vertices).
SWSPH_HD void smooth_edge_vertex(const Grid& g, int e, const uint8_t* cell_codes,
                                 const CellCase* table, const float* uv, float* out) {
  int ci[2], cj[2], cs[2];
  const int nc = edge_cells(g, e, ci, cj, cs);
  float su = 2.0f * uv[2 * e], sv = 2.0f * uv[2 * e + 1], w = 2.0f;
  for (int c = 0; c < nc; ++c) {
    const CellCase& cc = table[cell_codes[cj[c] * (g.nx - 1) + ci[c]]];
    for (int s = 0; s < cc.nseg; ++s) {
      int other = -1;
      if (cc.seg[s][0] == cs[c]) other = cc.seg[s][1];
      else if (cc.seg[s][1] == cs[c]) other = cc.seg[s][0];
      if (other < 0) continue;
      const int o = cell_edge(g, ci[c], cj[c], other);
      su += uv[2 * o];
      sv += uv[2 * o + 1];
      w += 1.0f;
    }
  }
  out[2 * e] = su / w;
  out[2 * e + 1] = sv / w;
}

// Screen position of the vertices of edge e before smoothing.
SWSPH_HD void edge_vertex_uv(const Grid& g, int e, float t, float* u, float* v) {
  int a, b;
  edge_nodes(g, e, &a, &b);
  const int ja = a / g.nx, ia = a - ja * g.nx;
  const bool horizontal = e < num_h_edges(g);
  *u = (float(ia) + (horizontal ? t : 0.0f)) * g.h;
  *v = (float(ja) + (horizontal ? 0.0f : t)) * g.h;
}

// Number of vertices element k owns: nodes [0, nodes) one when covered; edges after them as
// edge_vertex_count.
SWSPH_HD int element_vertex_count(const Grid& g, int k, const float* depth, float zmax) {
  const int nn = num_nodes(g);
  if (k < nn) return covered(depth[k]) ? 1 : 0;
  int a, b;
  edge_nodes(g, k - nn, &a, &b);
  return edge_vertex_count(depth[a], depth[b], zmax);
}

// ---------------------------------------------------------------------------------------------
// Step 6: back projection. Node vertex at its pixel and smoothed depth; edge vertex k (0 front,
// 1 back) at its smoothed screen position and its corner's depth.

SWSPH_HD Vec3 node_vertex_position(const View& c, const Grid& g, int n, const float* depth) {
  const int j = n / g.nx, i = n - j * g.nx;
  return back_project(c, float(i) * g.h, float(j) * g.h, depth[n]);
}
SWSPH_HD Vec3 edge_vertex_position(const View& c, const Grid& g, int e, int k, const float* uv,
                                   const float* depth) {
  int a, b;
  edge_nodes(g, e, &a, &b);
  return back_project(c, uv[2 * e], uv[2 * e + 1], edge_vertex_depth(depth[a], depth[b], k));
}
// Tag of a vertex: a node vertex's is its node's; edge vertex k takes the tag of the end that
// gives it its depth.
SWSPH_HD float edge_vertex_tag(const Grid& g, int e, int k, const float* depth,
                               const float* node_tag) {
  int a, b;
  edge_nodes(g, e, &a, &b);
  return node_tag[edge_vertex_end(depth[a], depth[b], k) == 0 ? a : b];
}

// Initial screen position of edge e's vertices from the coverage fractions cov (2 per edge).
SWSPH_HD void init_edge_uv(const Grid& g, int e, const float* depth, const float* cov, float* uv) {
  int a, b;
  edge_nodes(g, e, &a, &b);
  const float t = edge_vertex_t(depth[a], depth[b], cov[2 * e], cov[2 * e + 1]);
  edge_vertex_uv(g, e, t, &uv[2 * e], &uv[2 * e + 1]);
}

// Unnormalized face normal of a triangle.
SWSPH_HD Vec3 face_normal(Vec3 a, Vec3 b, Vec3 c) { return cross(b - a, c - a); }

}  // namespace ssm
}  // namespace swsph
