// Neighbour search shared by both backends (sort by cell, docs/references.md section 6), with a
// table whose size follows the particles, not the domain (docs/equations.md, "Neighbour search").
//
// Space is cut into cells of at least the kernel support radius, so the 3x3 (2D) or 3x3x3 (3D)
// block of cells around a particle holds all of its neighbours. Cell (x, y, z) lives in bucket
// (x mod tx, y mod ty, z mod tz) of a table of tx ty tz buckets: where the domain's cells fit the
// table (nx <= tx, ...), every cell has a bucket of its own, as in a dense grid; beyond, far
// cells share buckets (a spatial hash that keeps neighbouring cells in neighbouring buckets), and
// the distance test of the walks drops the particles of the far cells. Every table axis holds at
// least 3 buckets (or all the domain's cells along it), so the cells of one block never share a
// bucket and no bucket is walked twice.
//
// Particles are reordered by bucket, so the particles of bucket b are the index range
// [cell_start[b], cell_end[b]). Positions outside the domain clamp to its border cells (in float,
// before the conversion to int, so no position can overflow the cell coordinate).
#pragma once
#include <type_traits>

#include "vec.h"

namespace swsph {

// The cell coordinate of x along an axis of n cells: floor((x - origin) / cell), clamped to
// [0, n - 1] (NaN reads 0).
SWSPH_HD int cell_coord(float x, float origin, float cell, int n) {
  const float f = floorf((x - origin) / cell);
  if (!(f > 0.0f)) return 0;
  if (f >= float(n - 1)) return n - 1;
  const int k = int(f);
  return k < n ? k : n - 1;
}
// The table coordinate of cell coordinate k on an axis of t buckets: k mod t.
SWSPH_HD int table_coord(int k, int t) { return k < t ? k : k % t; }

struct GridGeom2D {
  Vec2 origin;
  float cell;
  int nx, nz;  // the domain's cells along x and z
  int tx, tz;  // the table's buckets along x and z (make_grid_2d)
  int max_rings;  // the most rings of cells a walk takes around its own (neighbor_block_within)
  SWSPH_HD int num_buckets() const { return tx * tz; }
  SWSPH_HD int cx(float x) const { return cell_coord(x, origin.x, cell, nx); }
  SWSPH_HD int cz(float z) const { return cell_coord(z, origin.z, cell, nz); }
  SWSPH_HD int bucket(int x, int z) const { return table_coord(z, tz) * tx + table_coord(x, tx); }
  SWSPH_HD int bucket_of(Vec2 p) const { return bucket(cx(p.x), cz(p.z)); }
};

struct GridGeom3D {
  Vec3 origin;
  float cell;
  int nx, ny, nz;  // the domain's cells along each axis
  int tx, ty, tz;  // the table's buckets along each axis (make_grid_3d)
  SWSPH_HD int num_buckets() const { return tx * ty * tz; }
  SWSPH_HD int cx(float x) const { return cell_coord(x, origin.x, cell, nx); }
  SWSPH_HD int cy(float y) const { return cell_coord(y, origin.y, cell, ny); }
  SWSPH_HD int cz(float z) const { return cell_coord(z, origin.z, cell, nz); }
  SWSPH_HD int bucket(int x, int y, int z) const {
    return (table_coord(z, tz) * ty + table_coord(y, ty)) * tx + table_coord(x, tx);
  }
  SWSPH_HD int bucket_of(Vec3 p) const { return bucket(cx(p.x), cy(p.y), cz(p.z)); }
};

// Geometry with the table chosen: every axis capped at the same number of buckets T, the largest
// T whose table holds at most max_buckets (and T >= 3), so a table over a wide, shallow domain
// keeps the whole depth and wraps along the long axes only. A domain of at most max_buckets cells
// gets the dense table (tx = nx, ...). A 2D walk may search up to max_rings rings of cells (a
// radius up to max_rings cells: the variable smoothing length), so each 2D axis keeps at least
// 2 max_rings + 1 buckets (or all of its cells) and the cells of one block never share a bucket.
GridGeom2D make_grid_2d(Vec2 origin, float cell, int nx, int nz, long long max_buckets,
                        int max_rings = 1);
GridGeom3D make_grid_3d(Vec3 origin, float cell, int nx, int ny, int nz, long long max_buckets);

// A built grid: geometry plus the cell ranges of the particle arrays it indexes. A 2D table's
// ranges are contiguous: every bucket holds its range, an empty one included ([s, s) with s where
// the next bucket starts), so cell_end[b] == cell_start[b + 1] and the particles of buckets b0 to
// b1 are the one range [cell_start[b0], cell_end[b1]): a walk takes a row of cells as one range
// (for_each_row_run). A 3D table marks only its occupied buckets (the others read [0, 0)): its
// cells are mostly empty air.
struct GridView2D {
  GridGeom2D g;
  const int* cell_start;
  const int* cell_end;
  // per bucket, the largest support of the particles sorted into it (bucket_reach,
  // shallow_water.h), where a walk's pairs reach as far as the other particle's support; or null
  const float* reach = nullptr;
};
struct GridView3D {
  GridGeom3D g;
  const int* cell_start;
  const int* cell_end;
};

// ---- the cell order of every neighbour walk (both backends, every stage) ----
// A point's neighbours lie in the block of cells around its own, clamped to the grid. Cells are
// visited z outermost, then y (3D), then x innermost, and within a cell in ascending index: the
// order in which the summing rule of reduce.h ranks the neighbours, so every walk that must agree
// bitwise across backends visits cells through these functions. The walkers' callbacks may
// return bool; false ends the walk.
struct CellBlock2D {
  int x0, x1, z0, z1;  // inclusive
};
struct CellBlock3D {
  int x0, x1, y0, y1, z0, z1;
};
// The block of the 3 x 3 cells around p's own (clamped to the grid): the cells of a walk whose
// radius is at most a cell (the absorption's walk over cells of the 2D support).
SWSPH_HD CellBlock2D neighbor_block(const GridGeom2D& g, Vec2 p) {
  const int cx = g.cx(p.x), cz = g.cz(p.z);
  return {cx > 0 ? cx - 1 : 0, cx < g.nx - 1 ? cx + 1 : g.nx - 1, cz > 0 ? cz - 1 : 0,
          cz < g.nz - 1 ? cz + 1 : g.nz - 1};
}
// The block of the cells under [p - R, p + R] on each axis (widened by a hundredth of a cell
// against float rounding), within max_rings of p's own cell and clamped to the grid: every point
// within R of p lies in it. A larger radius only adds cells at the block's edges, visited in the
// same z, x order, so the hits that both blocks hold come in the same order; a support a little
// above the cell takes about 3 x 3 cells, where whole rings of cells would take 5 x 5.
SWSPH_HD CellBlock2D neighbor_block_within(const GridGeom2D& g, Vec2 p, float R) {
  const int cx = g.cx(p.x), cz = g.cz(p.z), n = g.max_rings;
  const float r = R + 0.01f * g.cell;
  const int x0 = g.cx(p.x - r), x1 = g.cx(p.x + r), z0 = g.cz(p.z - r), z1 = g.cz(p.z + r);
  return {x0 > cx - n ? x0 : cx - n, x1 < cx + n ? x1 : cx + n, z0 > cz - n ? z0 : cz - n,
          z1 < cz + n ? z1 : cz + n};
}
SWSPH_HD CellBlock3D neighbor_block(const GridGeom3D& g, Vec3 p) {
  const int cx = g.cx(p.x), cy = g.cy(p.y), cz = g.cz(p.z);
  return {cx > 0 ? cx - 1 : 0, cx < g.nx - 1 ? cx + 1 : g.nx - 1,
          cy > 0 ? cy - 1 : 0, cy < g.ny - 1 ? cy + 1 : g.ny - 1,
          cz > 0 ? cz - 1 : 0, cz < g.nz - 1 ? cz + 1 : g.nz - 1};
}

namespace detail {
// f's result when it returns bool (false: stop), else true.
template <class F, class... A>
SWSPH_HD bool keep_going(F& f, A... a) {
  if constexpr (std::is_same<decltype(f(a...)), bool>::value) {
    return f(a...);
  } else {
    f(a...);
    return true;
  }
}
}  // namespace detail

// cell(b) for each cell of the block, in the order above, with b the cell's bucket.
template <class F>
SWSPH_HD bool for_each_cell(const GridGeom2D& g, const CellBlock2D& b, F&& cell) {
  for (int z = b.z0; z <= b.z1; ++z)
    for (int x = b.x0; x <= b.x1; ++x)
      if (!detail::keep_going(cell, g.bucket(x, z))) return false;
  return true;
}
namespace detail {
// cell(x, y, z) for each cell of a 3D block, in the order above; false if cell ended the walk
template <class F>
SWSPH_HD bool for_each_cell_xyz(const CellBlock3D& b, F&& cell) {
  for (int z = b.z0; z <= b.z1; ++z)
    for (int y = b.y0; y <= b.y1; ++y)
      for (int x = b.x0; x <= b.x1; ++x)
        if (!cell(x, y, z)) return false;
  return true;
}
}  // namespace detail
template <class F>
SWSPH_HD bool for_each_cell(const GridGeom3D& g, const CellBlock3D& b, F&& cell) {
  return detail::for_each_cell_xyz(
      b, [&](int x, int y, int z) { return detail::keep_going(cell, g.bucket(x, y, z)); });
}
// The cells of block b, and the bucket of its q-th cell (0 <= q < block_cells(b)) in
// for_each_cell's order, for a walk that takes them out of order (the GPU groups load the cells'
// ranges all at once: cuda_group.cuh, group_cell_ranges).
SWSPH_HD int block_cells(const CellBlock3D& b) {
  return (b.x1 - b.x0 + 1) * (b.y1 - b.y0 + 1) * (b.z1 - b.z0 + 1);
}
SWSPH_HD int block_cell(const GridGeom3D& g, const CellBlock3D& b, int q) {
  const int nx = b.x1 - b.x0 + 1, nxy = nx * (b.y1 - b.y0 + 1);
  return g.bucket(b.x0 + q % nx, b.y0 + (q % nxy) / nx, b.z0 + q / nxy);
}

// The gap along one axis between coordinate q and cell k of n (cells of size `cell` from
// origin): no point sorted into the cell is nearer q along the axis. The cell is widened by a
// hundredth of a cell on every side (float rounding can sort a point just outside it: the domain
// resolves a thousandth of a spacing, and a cell is at least a tenth of a spacing) and is open
// on the outer side of the grid's edge cells (cell_coord clamps points beyond them into them);
// 0 for q inside.
SWSPH_HD float axis_gap(float q, float origin, float cell, int k, int n) {
  const float slack = 0.01f * cell;
  const float lo = origin + float(k) * cell - slack, hi = lo + cell + 2.0f * slack;
  return k > 0 && q < lo ? lo - q : (k < n - 1 && q > hi ? q - hi : 0.0f);
}
// The squared gap between p and the square of cell (x, z) (axis_gap on each axis).
SWSPH_HD float cell_gap2(const GridGeom2D& g, Vec2 p, int x, int z) {
  const float dx = axis_gap(p.x, g.origin.x, g.cell, x, g.nx);
  const float dz = axis_gap(p.z, g.origin.z, g.cell, z, g.nz);
  return dx * dx + dz * dz;
}
// The same in 3D: the squared gap between p and the box of cell (x, y, z).
SWSPH_HD float cell_gap2(const GridGeom3D& g, Vec3 p, int x, int y, int z) {
  const float dx = axis_gap(p.x, g.origin.x, g.cell, x, g.nx);
  const float dy = axis_gap(p.y, g.origin.y, g.cell, y, g.ny);
  const float dz = axis_gap(p.z, g.origin.z, g.cell, z, g.nz);
  return dx * dx + dy * dy + dz * dz;
}
// for_each_cell's cells of block b that can hold a point nearer p than R (cell_gap2 < R^2), in
// its order: every hit of a walk within R, in the same order. For cells of R about a quarter of
// the 27 lie farther (of the 8 corner cells about half, of the 12 edge cells a fifth).
template <class F>
SWSPH_HD bool for_each_cell_within(const GridGeom3D& g, const CellBlock3D& b, Vec3 p, float R,
                                   F&& cell) {
  const float R2 = R * R;
  return detail::for_each_cell_xyz(b, [&](int x, int y, int z) {
    return cell_gap2(g, p, x, y, z) >= R2 || detail::keep_going(cell, g.bucket(x, y, z));
  });
}

// The runs of row z of block b (for_each_row_run's): run(first, last) for each, one, or two
// where the row wraps the table, none where every cell is trimmed; false if run ended the walk.
template <class Reach, class F>
SWSPH_HD bool for_each_run_of_row(const GridGeom2D& g, const CellBlock2D& b, Vec2 p,
                                  const Reach& reach, int z, F&& run) {
  const int base = table_coord(z, g.tz) * g.tx;
  auto far = [&](int x) {
    const float r = reach(base + table_coord(x, g.tx));
    return cell_gap2(g, p, x, z) >= r * r;
  };
  int x0 = b.x0, x1 = b.x1;
  while (x0 <= x1 && far(x0)) ++x0;
  while (x1 > x0 && far(x1)) --x1;
  if (x0 > x1) return true;
  const int t0 = table_coord(x0, g.tx), t1 = t0 + (x1 - x0);
  if (t1 < g.tx) return detail::keep_going(run, base + t0, base + t1);
  return detail::keep_going(run, base + t0, base + g.tx - 1) &&
         detail::keep_going(run, base, base + t1 - g.tx);
}
// The rows of a 2D walk: run(b0, b1) (buckets b0 to b1, inclusive) for each row of block b, z
// ascending, over the row's cells trimmed at both ends to those that can hold a point nearer p
// than reach(c) (c the cell's bucket, a radius per bucket: cell_gap2 < reach(c)^2), as runs of
// consecutive buckets: one, or two where the row wraps the table along x (a block spans at most
// tx cells, so never more). A run's range (contiguous ranges, GridView2D) holds its cells'
// candidates in for_each_cell's order. The cells trimmed off, and any interior cell of a run
// that fails the test, hold no point within reach. So a walk gets every hit within reach of the
// whole block, in the same order and ranks, at one range a row instead of one a cell.
template <class Reach, class F>
SWSPH_HD bool for_each_row_run(const GridGeom2D& g, const CellBlock2D& b, Vec2 p,
                               const Reach& reach, F&& run) {
  for (int z = b.z0; z <= b.z1; ++z)
    if (!for_each_run_of_row(g, b, p, reach, z, run)) return false;
  return true;
}
// A radius for every cell (for_each_row_run's reach): a walk within R.
struct FixedReach {
  float R;
  SWSPH_HD float operator()(int) const { return R; }
};
// The reach of a walk whose pairs reach as far as the larger of the two supports: max(own, the
// bucket's reach) (GridView2D::reach, which must be set).
struct NearReach {
  const float* reach;
  float own;
  SWSPH_HD float operator()(int c) const { return fmaxf(own, reach[c]); }
};

namespace detail {
// The xz position of a point of the 2D layer: a 2D particle's position, or its surface point
// s = (x, h + H, z) (which stays in the grid's order until the next rebuild).
SWSPH_HD Vec2 xz_of(Vec2 p) { return p; }
SWSPH_HD Vec2 xz_of(Vec3 p) { return {p.x, p.z}; }
}  // namespace detail

// Calls f(j, d, r2) for every point j with |p - pos[j]|^2 < R^2 in the xz plane, d = p - pos[j]
// (pos: Vec2 positions or Vec3 surface points), over the rows of the cells under [p - R, p + R]
// (neighbor_block_within: R at most the grid's max_rings cells). f may return bool; false ends
// the search early.
// The variants with hit(j, r2) take only the points within R (the search radius) that also pass
// the pair's own test (the variable smoothing length's r < max(R_i, R_j); then R, called Rs,
// bounds every pair's radius). The hits and their order do not depend on Rs (a larger block adds
// cells, never reorders them), so any bound on the pairs' radii gives the same sums.
namespace detail {
// f(j, d, r^2) for the points of buckets b0..b1 within R2 of p that pass hit(j, r^2); false if f
// ended the walk
template <class P, class Hit, class F>
SWSPH_HD bool neighbors_in_run(const GridView2D& grid, const P* pos, Vec2 p, float R2, int b0,
                               int b1, Hit& hit, F& f) {
  const int end = grid.cell_end[b1];
  for (int j = grid.cell_start[b0]; j < end; ++j) {
    const Vec2 d = p - xz_of(pos[j]);
    const float r2 = length2(d);
    if (r2 < R2 && hit(j, r2) && !keep_going(f, j, d, r2)) return false;
  }
  return true;
}
}  // namespace detail
// hit for a walk whose radius is the pair's: every point within it
struct AnyPair {
  SWSPH_HD bool operator()(int, float) const { return true; }
};

template <class P, class Hit, class F>
SWSPH_HD void for_each_neighbor(const GridView2D& grid, const P* pos, Vec2 p, float Rs, Hit&& hit,
                                F&& f) {
  const float R2 = Rs * Rs;
  for_each_row_run(grid.g, neighbor_block_within(grid.g, p, Rs), p, FixedReach{Rs},
                   [&](int b0, int b1) {
                     return detail::neighbors_in_run(grid, pos, p, R2, b0, b1, hit, f);
                   });
}
template <class P, class F>
SWSPH_HD void for_each_neighbor(const GridView2D& grid, const P* pos, Vec2 p, float R, F&& f) {
  for_each_neighbor(grid, pos, p, R, AnyPair{}, f);
}
// The same over the cells nearer p than max(own, the bucket's reach) (grid.reach, which must be
// set; for_each_row_run): the hits of for_each_neighbor, in the same order, where no pair
// reaches beyond the larger of the two supports.
template <class P, class Hit, class F>
SWSPH_HD void for_each_neighbor_near(const GridView2D& grid, const P* pos, Vec2 p, float Rs,
                                     float own, Hit&& hit, F&& f) {
  const float R2 = Rs * Rs;
  for_each_row_run(grid.g, neighbor_block_within(grid.g, p, Rs), p, NearReach{grid.reach, own},
                   [&](int b0, int b1) {
                     return detail::neighbors_in_run(grid, pos, p, R2, b0, b1, hit, f);
                   });
}

template <class F>
SWSPH_HD void for_each_neighbor(const GridView3D& grid, const Vec3* pos, Vec3 p, float R, F&& f) {
  const float R2 = R * R;
  for_each_cell_within(grid.g, neighbor_block(grid.g, p), p, R, [&](int c) {
    const int end = grid.cell_end[c];
    for (int j = grid.cell_start[c]; j < end; ++j) {
      const Vec3 d = p - pos[j];
      const float r2 = length2(d);
      if (r2 < R2) f(j, d, r2);
    }
  });
}

}  // namespace swsph
