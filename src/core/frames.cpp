// Frame export (include/swsph/io.hpp): the per-point attributes of a frame are gathered once
// (FrameRecords), then written as PLY or as VTK XML PolyData; FrameSeries adds the .pvd
// collection and the JSON manifest of a run.
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <algorithm>
#include <nlohmann/json.hpp>
#include <vector>

#include "output_file.h"
#include "swsph/error.hpp"
#include "swsph/io.hpp"

namespace swsph {

namespace {

// The attributes of every point of a frame, in file order: 2D particles, 3D particles, ghosts.
struct FrameRecords {
  std::vector<float> position, velocity;  // 3 per point
  std::vector<float> depth;
  std::vector<uint8_t> kind;
  std::vector<int32_t> id;
  size_t size() const { return depth.size(); }
};

FrameRecords gather(const Snapshot& s, bool with_ghosts) {
  const size_t n2 = s.x2.size(), n3 = s.x3.size(), ng = with_ghosts ? s.xg.size() : 0;
  FrameRecords r;
  const size_t n = n2 + n3 + ng;
  r.position.reserve(3 * n);
  r.velocity.reserve(3 * n);
  r.depth.reserve(n);
  r.kind.reserve(n);
  r.id.reserve(n);
  auto add = [&](float x, float y, float z, float vx, float vy, float vz, float depth, int kind,
                 int id) {
    r.position.insert(r.position.end(), {x, y, z});
    r.velocity.insert(r.velocity.end(), {vx, vy, vz});
    r.depth.push_back(depth);
    r.kind.push_back(uint8_t(kind));
    r.id.push_back(id);
  };
  for (size_t i = 0; i < n2; ++i)
    add(s.x2[i], s.y2[i], s.z2[i], s.vx2[i], 0.0f, s.vz2[i], s.depth2[i], kSurface2D, s.id2[i]);
  for (size_t i = 0; i < n3; ++i)
    add(s.x3[i], s.y3[i], s.z3[i], s.vx3[i], s.vy3[i], s.vz3[i], 0.0f, kFluid3D, s.id3[i]);
  for (size_t i = 0; i < ng; ++i) add(s.xg[i], s.yg[i], s.zg[i], 0, 0, 0, 0, kGhost, -1);
  return r;
}

void put(FILE* f, const void* data, size_t bytes, const std::string& path) {
  if (bytes > 0 && std::fwrite(data, 1, bytes, f) != bytes)
    throw Error(path + ": write failed: " + std::strerror(errno));
}

template <class T>
void put_vector(FILE* f, const std::vector<T>& v, const std::string& path) {
  put(f, v.data(), v.size() * sizeof(T), path);
}

}  // namespace

void write_ply(const std::string& path, const Snapshot& s, bool with_ghosts) {
  const FrameRecords r = gather(s, with_ghosts);
  OutputFile out(path);
  FILE* f = out.open("wb");
  std::fprintf(f,
               "ply\nformat binary_little_endian 1.0\ncomment swsph frame, step %ld, time %.6f\n"
               "element vertex %zu\nproperty float x\nproperty float y\nproperty float z\n"
               "property float vx\nproperty float vy\nproperty float vz\nproperty float depth\n"
               "property uchar kind\nproperty int id\nend_header\n",
               s.step, s.time, r.size());
#pragma pack(push, 1)
  struct Rec {
    float x, y, z, vx, vy, vz, depth;
    uint8_t kind;
    int32_t id;
  };
#pragma pack(pop)
  std::vector<Rec> recs(r.size());
  for (size_t i = 0; i < r.size(); ++i)
    recs[i] = {r.position[3 * i], r.position[3 * i + 1], r.position[3 * i + 2], r.velocity[3 * i],
               r.velocity[3 * i + 1], r.velocity[3 * i + 2], r.depth[i], r.kind[i], r.id[i]};
  put_vector(f, recs, path);
  out.commit();
}

// VTK XML PolyData, "appended" raw binary: each array is a UInt64 byte count and its bytes,
// after the '_' that opens the AppendedData element; the XML gives each array's offset there.
void write_vtp(const std::string& path, const Snapshot& s, bool with_ghosts) {
  const FrameRecords r = gather(s, with_ghosts);
  const size_t n = r.size();
  std::vector<int64_t> connectivity(n), offsets(n);
  for (size_t i = 0; i < n; ++i) {
    connectivity[i] = int64_t(i);
    offsets[i] = int64_t(i + 1);  // one vertex cell per point: cell i ends after point i
  }
  struct Block {
    const char* type;
    const char* name;
    int components;
    const void* data;
    size_t bytes;
  };
  const Block point_data[] = {
      {"Float32", "velocity", 3, r.velocity.data(), r.velocity.size() * 4},
      {"Float32", "depth", 1, r.depth.data(), n * 4},
      {"UInt8", "kind", 1, r.kind.data(), n},
      {"Int32", "id", 1, r.id.data(), n * 4},
  };
  const Block points = {"Float32", "position", 3, r.position.data(), r.position.size() * 4};
  const Block verts[] = {{"Int64", "connectivity", 1, connectivity.data(), n * 8},
                         {"Int64", "offsets", 1, offsets.data(), n * 8}};
  uint64_t offset = 0;
  std::string xml;
  auto array = [&](const Block& b) {
    char line[256];
    std::snprintf(line, sizeof line,
                  "        <DataArray type=\"%s\" Name=\"%s\" NumberOfComponents=\"%d\" "
                  "format=\"appended\" offset=\"%llu\"/>\n",
                  b.type, b.name, b.components, (unsigned long long)offset);
    xml += line;
    offset += sizeof(uint64_t) + b.bytes;
  };
  char head[512];
  std::snprintf(head, sizeof head,
                "<?xml version=\"1.0\"?>\n"
                "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
                "header_type=\"UInt64\">\n  <PolyData>\n    <FieldData>\n"
                "      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" "
                "format=\"ascii\">%.9g</DataArray>\n"
                "      <DataArray type=\"Int64\" Name=\"Step\" NumberOfTuples=\"1\" "
                "format=\"ascii\">%ld</DataArray>\n    </FieldData>\n"
                "    <Piece NumberOfPoints=\"%zu\" NumberOfVerts=\"%zu\" NumberOfLines=\"0\" "
                "NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n",
                s.time, s.step, n, n);
  xml += head;
  xml += "      <PointData Scalars=\"depth\" Vectors=\"velocity\">\n";
  for (const Block& b : point_data) array(b);
  xml += "      </PointData>\n      <Points>\n";
  array(points);
  xml += "      </Points>\n      <Verts>\n";
  for (const Block& b : verts) array(b);
  xml += "      </Verts>\n    </Piece>\n  </PolyData>\n  <AppendedData encoding=\"raw\">\n   _";

  OutputFile out(path);
  FILE* f = out.open("wb");
  put(f, xml.data(), xml.size(), path);
  auto block = [&](const Block& b) {
    const uint64_t bytes = b.bytes;
    put(f, &bytes, sizeof bytes, path);
    put(f, b.data, b.bytes, path);
  };
  for (const Block& b : point_data) block(b);
  block(points);
  for (const Block& b : verts) block(b);
  const char tail[] = "\n  </AppendedData>\n</VTKFile>\n";
  put(f, tail, sizeof tail - 1, path);
  out.commit();
}

float vdb_voxel_size(const Params& p) { return 0.5f * std::min(p.spacing_2d, p.spacing_3d); }

#if !defined(SWSPH_WITH_OPENVDB)
// The optional OpenVDB component is absent from this build: the format is refused by name.
void write_vdb(const std::string& path, const Snapshot&, const Params&) {
  throw Error(path + ": format 'vdb' is not available: this build has no OpenVDB (install "
              "libopenvdb-dev and libboost-dev, then reconfigure)");
}
#endif

std::vector<std::string> frame_formats() {
#if defined(SWSPH_WITH_OPENVDB)
  return {"ply", "vtk", "vdb"};
#else
  return {"ply", "vtk"};
#endif
}

void make_output_dir(const std::string& dir) {
  if (dir.empty()) throw Error("output directory: empty name");
  std::string cur;
  for (size_t i = 0; i <= dir.size(); ++i) {
    if (i == dir.size() || dir[i] == '/') {
      if (!cur.empty() && mkdir(cur.c_str(), 0755) != 0 && errno != EEXIST)
        throw Error("cannot create directory '" + cur + "': " + std::strerror(errno));
    }
    if (i < dir.size()) cur += dir[i];
  }
  struct stat st {};
  if (stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
    throw Error("'" + dir + "' is not a directory");
  if (access(dir.c_str(), W_OK | X_OK) != 0)
    throw Error("cannot write into directory '" + dir + "': " + std::strerror(errno));
}

struct FrameSeries::Impl {
  std::string dir;
  Params params;
  bool ply = false, vtk = false, vdb = false, with_ghosts = false;
  nlohmann::json manifest;
  std::vector<std::pair<double, std::string>> vtk_frames;  // (time, file) for the .pvd
};

FrameSeries::FrameSeries(const std::string& dir, const Scene& scene,
                         const std::vector<std::string>& formats, bool with_ghosts)
    : impl_(std::make_unique<Impl>()) {
  const std::vector<std::string> known = frame_formats();
  std::string names;
  for (const std::string& k : known) names += (names.empty() ? "" : ", ") + k;
  if (formats.empty()) throw Error("frames: no format given (expected " + names + ")");
  for (const std::string& f : formats) {
    if (std::find(known.begin(), known.end(), f) == known.end()) {
      if (f == "vdb")
        throw Error("frames: format 'vdb' is not available: this build has no OpenVDB");
      throw Error("frames: unknown format '" + f + "' (expected " + names + ")");
    }
    impl_->ply |= f == "ply";
    impl_->vtk |= f == "vtk";
    impl_->vdb |= f == "vdb";
  }
  impl_->params = scene.params;
  make_output_dir(dir);
  impl_->dir = dir;
  impl_->with_ghosts = with_ghosts;
  nlohmann::json& m = impl_->manifest;
  m["format"] = "swsph frames";
  m["version"] = 1;
  m["scene"] = {{"name", scene.name}, {"dt", scene.params.dt},
                {"domain_min", scene.domain_min}, {"domain_max", scene.domain_max}};
  m["units"] = {{"length", "m"}, {"time", "s"}, {"velocity", "m/s"}, {"depth", "m"}};
  m["up_axis"] = "y";
  m["attributes"] = nlohmann::json::array({
      {{"name", "position"}, {"components", 3}, {"unit", "m"}},
      {{"name", "velocity"}, {"components", 3}, {"unit", "m/s"}},
      {{"name", "depth"}, {"components", 1}, {"unit", "m"},
       {"description", "water depth h of a 2D particle; 0 for other kinds"}},
      {{"name", "kind"}, {"components", 1},
       {"values", {{"0", "2D surface particle"}, {"1", "3D particle"}, {"2", "ghost"}}}},
      {{"name", "id"}, {"components", 1},
       {"description", "unique across kinds, kept for a particle's lifetime; -1 for ghosts"}},
  });
  m["ghosts"] = with_ghosts;
  if (impl_->vdb)
    m["vdb"] = {{"grid", "surface"}, {"class", "level set"}, {"voxel_size", vdb_voxel_size(scene.params)},
                {"description", "narrow-band signed distance (m) of the water: negative inside"}};
  m["frames"] = nlohmann::json::array();
}

FrameSeries::~FrameSeries() = default;

long FrameSeries::frames_written() const { return long(impl_->manifest["frames"].size()); }
std::string FrameSeries::manifest_path() const { return impl_->dir + "/frames.json"; }

void FrameSeries::write(long index, const Snapshot& s, const Counters& c) {
  Impl& d = *impl_;
  char base[64];
  std::snprintf(base, sizeof base, "frame_%06ld", index);
  nlohmann::json files = nlohmann::json::object();
  if (d.ply) {
    write_ply(d.dir + "/" + base + ".ply", s, d.with_ghosts);
    files["ply"] = std::string(base) + ".ply";
  }
  if (d.vtk) {
    write_vtp(d.dir + "/" + base + ".vtp", s, d.with_ghosts);
    files["vtk"] = std::string(base) + ".vtp";
    d.vtk_frames.emplace_back(s.time, std::string(base) + ".vtp");
    // the collection, rewritten whole after each frame: an interrupted run leaves a valid one
    OutputFile pvd(d.dir + "/frames.pvd");
    FILE* f = pvd.open("w");
    std::fprintf(f, "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" "
                    "byte_order=\"LittleEndian\">\n  <Collection>\n");
    for (const auto& [t, file] : d.vtk_frames)
      std::fprintf(f, "    <DataSet timestep=\"%.9g\" group=\"\" part=\"0\" file=\"%s\"/>\n", t,
                   file.c_str());
    std::fprintf(f, "  </Collection>\n</VTKFile>\n");
    pvd.commit();
  }
  if (d.vdb) {
    write_vdb(d.dir + "/" + base + ".vdb", s, d.params);
    files["vdb"] = std::string(base) + ".vdb";
  }
  d.manifest["frames"].push_back(
      {{"index", index},
       {"step", s.step},
       {"time", s.time},
       {"counts", {{"2d", s.x2.size()}, {"3d", s.x3.size()}, {"ghosts", d.with_ghosts ? s.xg.size() : 0}}},
       {"totals", {{"spawned", c.spawned}, {"deleted", c.deleted}, {"refused_spawns", c.refused_spawns}}},
       {"files", files}});
  OutputFile mf(manifest_path());
  FILE* f = mf.open("w");
  const std::string text = d.manifest.dump(1) + "\n";
  put(f, text.data(), text.size(), manifest_path());
  mf.commit();
}

}  // namespace swsph
