// Uniform-grid neighbour search shared by both backends (sort-by-cell, docs/references.md section 6).
// Particles are reordered by cell index, so the particles of cell c are the index range
// [cell_start[c], cell_end[c]). The grid covers the simulation domain (plus a margin for the
// boundary particles); positions outside are clamped to the border cells, so every particle has
// a valid cell. The cell size is at least the kernel support radius, so the 3x3 (2D) or 3x3x3 (3D)
// block of cells around a particle holds all of its neighbours.
#pragma once
#include <type_traits>

#include "vec.h"

namespace swsph {

struct GridGeom2D {
  Vec2 origin;
  float cell;
  int nx, nz;
  SWSPH_HD int num_cells() const { return nx * nz; }
  SWSPH_HD int cx(float x) const { return clampi(int(floorf((x - origin.x) / cell)), 0, nx - 1); }
  SWSPH_HD int cz(float z) const { return clampi(int(floorf((z - origin.z) / cell)), 0, nz - 1); }
  SWSPH_HD int cell_of(Vec2 p) const { return cz(p.z) * nx + cx(p.x); }
};

struct GridGeom3D {
  Vec3 origin;
  float cell;
  int nx, ny, nz;
  SWSPH_HD int num_cells() const { return nx * ny * nz; }
  SWSPH_HD int cx(float x) const { return clampi(int(floorf((x - origin.x) / cell)), 0, nx - 1); }
  SWSPH_HD int cy(float y) const { return clampi(int(floorf((y - origin.y) / cell)), 0, ny - 1); }
  SWSPH_HD int cz(float z) const { return clampi(int(floorf((z - origin.z) / cell)), 0, nz - 1); }
  SWSPH_HD int cell_of(Vec3 p) const { return (cz(p.z) * ny + cy(p.y)) * nx + cx(p.x); }
};

// A built grid: geometry plus the cell ranges of the particle arrays it indexes.
struct GridView2D {
  GridGeom2D g;
  const int* cell_start;
  const int* cell_end;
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
SWSPH_HD CellBlock2D neighbor_block(const GridGeom2D& g, Vec2 p) {
  const int cx = g.cx(p.x), cz = g.cz(p.z);
  return {cx > 0 ? cx - 1 : 0, cx < g.nx - 1 ? cx + 1 : g.nx - 1, cz > 0 ? cz - 1 : 0,
          cz < g.nz - 1 ? cz + 1 : g.nz - 1};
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

// cell(c) for each cell of the block, in the order above.
template <class F>
SWSPH_HD bool for_each_cell(const GridGeom2D& g, const CellBlock2D& b, F&& cell) {
  for (int z = b.z0; z <= b.z1; ++z)
    for (int x = b.x0; x <= b.x1; ++x)
      if (!detail::keep_going(cell, z * g.nx + x)) return false;
  return true;
}
template <class F>
SWSPH_HD bool for_each_cell(const GridGeom3D& g, const CellBlock3D& b, F&& cell) {
  for (int z = b.z0; z <= b.z1; ++z)
    for (int y = b.y0; y <= b.y1; ++y)
      for (int x = b.x0; x <= b.x1; ++x)
        if (!detail::keep_going(cell, (z * g.ny + y) * g.nx + x)) return false;
  return true;
}

namespace detail {
// The xz position of a point of the 2D layer: a 2D particle's position, or its surface point
// s = (x, h + H, z) (which stays in the grid's order until the next rebuild).
SWSPH_HD Vec2 xz_of(Vec2 p) { return p; }
SWSPH_HD Vec2 xz_of(Vec3 p) { return {p.x, p.z}; }
}  // namespace detail

// Calls f(j, d, r2) for every point j with |p - pos[j]|^2 < R^2 in the xz plane, d = p - pos[j]
// (pos: Vec2 positions or Vec3 surface points). f may return bool; false ends the search early.
template <class P, class F>
SWSPH_HD void for_each_neighbor(const GridView2D& grid, const P* pos, Vec2 p, float R, F&& f) {
  const float R2 = R * R;
  for_each_cell(grid.g, neighbor_block(grid.g, p), [&](int c) {
    const int end = grid.cell_end[c];
    for (int j = grid.cell_start[c]; j < end; ++j) {
      const Vec2 d = p - detail::xz_of(pos[j]);
      const float r2 = length2(d);
      if (r2 < R2 && !detail::keep_going(f, j, d, r2)) return false;
    }
    return true;
  });
}

template <class F>
SWSPH_HD void for_each_neighbor(const GridView3D& grid, const Vec3* pos, Vec3 p, float R, F&& f) {
  const float R2 = R * R;
  for_each_cell(grid.g, neighbor_block(grid.g, p), [&](int c) {
    const int end = grid.cell_end[c];
    for (int j = grid.cell_start[c]; j < end; ++j) {
      const Vec3 d = p - pos[j];
      const float r2 = length2(d);
      if (r2 < R2) f(j, d, r2);
    }
  });
}

}  // namespace swsph
