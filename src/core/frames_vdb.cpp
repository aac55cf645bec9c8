// OpenVDB frames (optional: built where libopenvdb-dev is found; include/swsph/io.hpp): the water
// of a step as a narrow-band level set, for meshing in Houdini or Blender.
//
// The water is a union of spheres (openvdb::tools::ParticlesToLevelSet):
// - a 2D particle is a column of water from the terrain (s - h) to its surface s: spheres of
//   radius r2 = spacing_2d every r2 down the column, the top one centred r2 below the surface and
//   none below the terrain + r2 (a column thinner than 2 r2 gets one sphere, centred half way);
//   a column deeper than kMaxSpheresPerColumn spacings gets that many spheres, spaced evenly,
//   the lower ones larger (radius = their spacing), so the union stays solid and the sphere
//   count stays bounded;
// - a 3D particle is a sphere of radius spacing_3d (neighbours at rest spacing overlap, so the
//   union is solid; its surface lies half a spacing beyond the outermost centres).
// Voxels are half the smaller spacing; the band is 3 voxels each side. Ghosts are not used (they
// exist for the screen-space mesher).
// OpenVDB's grid registry relies on its templates' symbols being shared with the library: its
// headers keep default visibility in this otherwise hidden build (the export map still keeps them
// out of libswsph's exports).
#pragma GCC visibility push(default)
#include <openvdb/openvdb.h>
#include <openvdb/tools/ParticlesToLevelSet.h>
#pragma GCC visibility pop

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "output_file.h"
#include "swsph/error.hpp"
#include "swsph/io.hpp"

namespace swsph {

namespace {
struct Spheres {  // the particle list ParticlesToLevelSet reads
  using PosType = openvdb::Vec3R;
  std::vector<openvdb::Vec3R> centre;
  std::vector<openvdb::Real> radius;
  size_t size() const { return centre.size(); }
  void getPos(size_t i, openvdb::Vec3R& p) const { p = centre[i]; }
  void getPosRad(size_t i, openvdb::Vec3R& p, openvdb::Real& r) const {
    p = centre[i];
    r = radius[i];
  }
};
}  // namespace

void write_vdb(const std::string& path, const Snapshot& s, const Params& p) {
  static const bool initialised = [] {
    openvdb::initialize();
    return true;
  }();
  (void)initialised;
  Spheres sp;
  const double r2 = p.spacing_2d, r3 = p.spacing_3d;
  constexpr int kMaxSpheresPerColumn = 32;
  for (size_t i = 0; i < s.x2.size(); ++i) {
    const double top = s.y2[i], h = s.depth2[i];
    if (!(h > 0) || !std::isfinite(h) || !std::isfinite(top)) continue;
    if (h < 2 * r2) {
      sp.centre.emplace_back(s.x2[i], top - 0.5 * h, s.z2[i]);
      sp.radius.push_back(std::max(0.5 * h, 0.5 * r2));
      continue;
    }
    // the top sphere, r2 below the surface; the rest down to the terrain + r2
    sp.centre.emplace_back(s.x2[i], top - r2, s.z2[i]);
    sp.radius.push_back(r2);
    const double span = h - 2 * r2;  // from the top centre down to the lowest
    const int n = std::min(kMaxSpheresPerColumn - 1, int(std::floor(span / r2 + 1e-9)));
    if (n <= 0) continue;
    const double step = span / n;
    for (int k = 1; k <= n; ++k) {
      sp.centre.emplace_back(s.x2[i], top - r2 - k * step, s.z2[i]);
      sp.radius.push_back(std::max(r2, step));
    }
  }
  for (size_t i = 0; i < s.x3.size(); ++i) {
    sp.centre.emplace_back(s.x3[i], s.y3[i], s.z3[i]);
    sp.radius.push_back(r3);
  }
  const double voxel = vdb_voxel_size(p);
  openvdb::FloatGrid::Ptr grid = openvdb::createLevelSet<openvdb::FloatGrid>(voxel, 3.0);
  openvdb::tools::ParticlesToLevelSet<openvdb::FloatGrid> raster(*grid);
  raster.setRmin(1.0);  // spheres under a voxel in radius would be dropped: none are this small
  raster.rasterizeSpheres(sp);
  raster.finalize(true);
  grid->setName("surface");
  grid->setGridClass(openvdb::GRID_LEVEL_SET);
  grid->insertMeta("time", openvdb::DoubleMetadata(s.time));
  grid->insertMeta("step", openvdb::Int64Metadata(s.step));
  grid->insertMeta("units", openvdb::StringMetadata("m"));
  OutputFile out(path);
  try {
    openvdb::io::File file(out.temp_path());
    file.write({grid});
    file.close();
  } catch (const openvdb::Exception& e) {
    throw Error(path + ": writing the VDB file failed: " + e.what());
  }
  out.commit();
}

}  // namespace swsph
