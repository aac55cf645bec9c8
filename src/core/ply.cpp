#include <cstdint>
#include <cstdio>
#include <vector>

#include "output_file.h"
#include "swsph/error.hpp"
#include "swsph/io.hpp"

namespace swsph {

void write_ply(const std::string& path, const Snapshot& s, bool with_ghosts) {
  const size_t n2 = s.x2.size(), n3 = s.x3.size(), ng = with_ghosts ? s.xg.size() : 0;
  const size_t n = n2 + n3 + ng;
  OutputFile out(path);
  FILE* f = out.open("wb");
  std::fprintf(f,
               "ply\nformat binary_little_endian 1.0\ncomment swsph frame, step %ld, time %.6f\n"
               "element vertex %zu\nproperty float x\nproperty float y\nproperty float z\n"
               "property float vx\nproperty float vy\nproperty float vz\nproperty float depth\n"
               "property uchar kind\nproperty int id\nend_header\n",
               s.step, s.time, n);
#pragma pack(push, 1)
  struct Rec {
    float x, y, z, vx, vy, vz, depth;
    uint8_t kind;
    int32_t id;
  };
#pragma pack(pop)
  std::vector<Rec> recs;
  recs.reserve(n);
  for (size_t i = 0; i < n2; ++i)
    recs.push_back({s.x2[i], s.y2[i], s.z2[i], s.vx2[i], 0.0f, s.vz2[i], s.depth2[i],
                    uint8_t(kSurface2D), s.id2[i]});
  for (size_t i = 0; i < n3; ++i)
    recs.push_back({s.x3[i], s.y3[i], s.z3[i], s.vx3[i], s.vy3[i], s.vz3[i], 0.0f,
                    uint8_t(kFluid3D), s.id3[i]});
  for (size_t i = 0; i < ng; ++i)
    recs.push_back({s.xg[i], s.yg[i], s.zg[i], 0, 0, 0, 0, uint8_t(kGhost), -1});
  const size_t written = recs.empty() ? 0 : std::fwrite(recs.data(), sizeof(Rec), recs.size(), f);
  if (written != recs.size()) throw Error(path + ": write failed (disk full?)");
  out.commit();
}

}  // namespace swsph
