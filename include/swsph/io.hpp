// Frame export for DCC tools and pipelines. Every frame holds the same attributes per point, in
// either format:
//   position (x y z), velocity (vx vy vz, a 3-vector in VTK), depth (2D particles; 0 otherwise),
//   kind (0 surface 2D particle, 1 3D particle, 2 ghost), id (unique across kinds, kept for a
//   particle's lifetime; -1 for ghosts).
// - PLY: binary little-endian, named per-vertex properties (Blender, Houdini, three.js).
// - VTK: XML PolyData (.vtp, raw binary appended data, one vertex cell per point) with every
//   attribute a named point array and the time as field data (ParaView, VTK, PyVista).
// - VDB (where the build has OpenVDB): a narrow-band level set of the water, grid "surface"
//   (Houdini, Blender); 2D particles count as water columns from the terrain to the surface, 3D
//   particles as spheres of one spacing (src/core/frames_vdb.cpp).
// FrameSeries writes a run's frames into a directory with a .pvd collection (frame times, for
// ParaView) and a JSON manifest (frames, times, counts, files, units, scene) kept up to date
// after every frame. Every file is written whole (a temporary renamed when complete).
#pragma once
#include "swsph/export.h"
#include <memory>
#include <string>
#include <vector>

#include "swsph/solver.hpp"

namespace swsph {

SWSPH_API void write_ply(const std::string& path, const Snapshot& s, bool with_ghosts);
SWSPH_API void write_vtp(const std::string& path, const Snapshot& s, bool with_ghosts);
// Throws swsph::Error where the build has no OpenVDB (frame_formats() lists "vdb" where it has).
SWSPH_API void write_vdb(const std::string& path, const Snapshot& s, const Params& p);
SWSPH_API float vdb_voxel_size(const Params& p);  // m: half the smaller particle spacing

// The frame formats this build writes ("ply", "vtk", and "vdb" where built with OpenVDB).
SWSPH_API std::vector<std::string> frame_formats();

class SWSPH_API FrameSeries {
 public:
  // formats: a non-empty subset of frame_formats(); throws swsph::Error naming an unknown or
  // unavailable one, or a directory that cannot be created or written (with the OS's reason).
  FrameSeries(const std::string& dir, const Scene& scene, const std::vector<std::string>& formats,
              bool with_ghosts);
  ~FrameSeries();
  FrameSeries(const FrameSeries&) = delete;
  FrameSeries& operator=(const FrameSeries&) = delete;
  // Writes the snapshot as frame `index` in every format, then the collection and manifest.
  void write(long index, const Snapshot& s, const Counters& c);
  long frames_written() const;
  std::string manifest_path() const;  // DIR/frames.json

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Creates a directory and its parents; throws swsph::Error with the OS's reason where it cannot,
// or where the directory exists but cannot be written.
SWSPH_API void make_output_dir(const std::string& dir);

}  // namespace swsph
