// Uniform-grid neighbour search shared by both backends (sort-by-cell, REFERENCES.md section 6).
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

namespace detail {
// f's result when it returns bool (false: stop the search), else true.
template <class F>
SWSPH_HD bool keep_searching(F& f, int j, Vec2 d, float r2) {
  if constexpr (std::is_same<decltype(f(j, d, r2)), bool>::value) {
    return f(j, d, r2);
  } else {
    f(j, d, r2);
    return true;
  }
}
// The xz position of a point of the 2D layer: a 2D particle's position, or its surface point
// s = (x, h + H, z) (which stays in the grid's order until the next rebuild).
SWSPH_HD Vec2 xz_of(Vec2 p) { return p; }
SWSPH_HD Vec2 xz_of(Vec3 p) { return {p.x, p.z}; }
}  // namespace detail

// Calls f(j, d, r2) for every point j with |p - pos[j]|^2 < R^2 in the xz plane, d = p - pos[j]
// (pos: Vec2 positions or Vec3 surface points). f may return bool; false ends the search early.
template <class P, class F>
SWSPH_HD void for_each_neighbor(const GridView2D& grid, const P* pos, Vec2 p, float R, F&& f) {
  const int cx = grid.g.cx(p.x), cz = grid.g.cz(p.z);
  const float R2 = R * R;
  for (int z = cz - 1; z <= cz + 1; ++z) {
    if (z < 0 || z >= grid.g.nz) continue;
    for (int x = cx - 1; x <= cx + 1; ++x) {
      if (x < 0 || x >= grid.g.nx) continue;
      const int c = z * grid.g.nx + x;
      const int end = grid.cell_end[c];
      for (int j = grid.cell_start[c]; j < end; ++j) {
        const Vec2 d = p - detail::xz_of(pos[j]);
        const float r2 = length2(d);
        if (r2 < R2 && !detail::keep_searching(f, j, d, r2)) return;
      }
    }
  }
}

template <class F>
SWSPH_HD void for_each_neighbor(const GridView3D& grid, const Vec3* pos, Vec3 p, float R, F&& f) {
  const int cx = grid.g.cx(p.x), cy = grid.g.cy(p.y), cz = grid.g.cz(p.z);
  const float R2 = R * R;
  for (int z = cz - 1; z <= cz + 1; ++z) {
    if (z < 0 || z >= grid.g.nz) continue;
    for (int y = cy - 1; y <= cy + 1; ++y) {
      if (y < 0 || y >= grid.g.ny) continue;
      for (int x = cx - 1; x <= cx + 1; ++x) {
        if (x < 0 || x >= grid.g.nx) continue;
        const int c = (z * grid.g.ny + y) * grid.g.nx + x;
        const int end = grid.cell_end[c];
        for (int j = grid.cell_start[c]; j < end; ++j) {
          const Vec3 d = p - pos[j];
          const float r2 = length2(d);
          if (r2 < R2) f(j, d, r2);
        }
      }
    }
  }
}

}  // namespace swsph
