#include "snapshot.h"

namespace swsph {

void fill_snapshot(const HostArrays& a, Snapshot& o) {
  const size_t n2 = a.n2;
  o.x2.resize(n2); o.y2.resize(n2); o.z2.resize(n2); o.vx2.resize(n2); o.vz2.resize(n2);
  o.depth2.resize(n2); o.mass2.resize(n2); o.id2.resize(n2);
  for (size_t i = 0; i < n2; ++i) {
    o.x2[i] = a.x2[i].x; o.z2[i] = a.x2[i].z; o.y2[i] = a.s2[i].y;
    o.vx2[i] = a.u2[i].x; o.vz2[i] = a.u2[i].z;
    o.depth2[i] = a.h2[i]; o.mass2[i] = a.m2[i]; o.id2[i] = a.id2[i];
  }
  const size_t n3 = a.n3;
  o.x3.resize(n3); o.y3.resize(n3); o.z3.resize(n3);
  o.vx3.resize(n3); o.vy3.resize(n3); o.vz3.resize(n3); o.id3.resize(n3);
  for (size_t i = 0; i < n3; ++i) {
    o.x3[i] = a.x3[i].x; o.y3[i] = a.x3[i].y; o.z3[i] = a.x3[i].z;
    o.vx3[i] = a.v3[i].x; o.vy3[i] = a.v3[i].y; o.vz3[i] = a.v3[i].z; o.id3[i] = a.id3[i];
  }
  const size_t ng = a.ng;
  o.xg.resize(ng); o.yg.resize(ng); o.zg.resize(ng);
  for (size_t i = 0; i < ng; ++i) {
    o.xg[i] = a.xg[i].x; o.yg[i] = a.xg[i].y; o.zg[i] = a.xg[i].z;
  }
}

}  // namespace swsph
