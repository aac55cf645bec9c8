// Small POD vector types usable on the host and in CUDA device code.
#pragma once
#include <cmath>

#include "hd.h"

namespace swsph {

// Aligned to its size, so the GPU loads and stores one in a single 8-byte access (two 4-byte
// ones otherwise: at every neighbour candidate of the 2D walks).
struct alignas(8) Vec2 {
  float x, z;  // 2D particles live in the xz plane
};

struct Vec3 {
  float x, y, z;
};

SWSPH_HD Vec2 operator+(Vec2 a, Vec2 b) { return {a.x + b.x, a.z + b.z}; }
SWSPH_HD Vec2 operator-(Vec2 a, Vec2 b) { return {a.x - b.x, a.z - b.z}; }
SWSPH_HD Vec2 operator-(Vec2 a) { return {-a.x, -a.z}; }
SWSPH_HD Vec2 operator*(float s, Vec2 a) { return {s * a.x, s * a.z}; }
SWSPH_HD Vec2 operator*(Vec2 a, float s) { return {s * a.x, s * a.z}; }
SWSPH_HD Vec2& operator+=(Vec2& a, Vec2 b) { a.x += b.x; a.z += b.z; return a; }
SWSPH_HD Vec2& operator-=(Vec2& a, Vec2 b) { a.x -= b.x; a.z -= b.z; return a; }
SWSPH_HD float dot(Vec2 a, Vec2 b) { return a.x * b.x + a.z * b.z; }
SWSPH_HD float length2(Vec2 a) { return dot(a, a); }
SWSPH_HD float length(Vec2 a) { return sqrtf(dot(a, a)); }

SWSPH_HD Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
SWSPH_HD Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
SWSPH_HD Vec3 operator-(Vec3 a) { return {-a.x, -a.y, -a.z}; }
SWSPH_HD Vec3 operator*(float s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
SWSPH_HD Vec3 operator*(Vec3 a, float s) { return {s * a.x, s * a.y, s * a.z}; }
SWSPH_HD Vec3& operator+=(Vec3& a, Vec3 b) { a.x += b.x; a.y += b.y; a.z += b.z; return a; }
SWSPH_HD Vec3& operator-=(Vec3& a, Vec3 b) { a.x -= b.x; a.y -= b.y; a.z -= b.z; return a; }
SWSPH_HD float dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
SWSPH_HD Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
SWSPH_HD float length2(Vec3 a) { return dot(a, a); }
SWSPH_HD float length(Vec3 a) { return sqrtf(dot(a, a)); }

SWSPH_HD float clampf(float v, float lo, float hi) { return v < lo ? lo : (v > hi ? hi : v); }
SWSPH_HD int clampi(int v, int lo, int hi) { return v < lo ? lo : (v > hi ? hi : v); }

}  // namespace swsph
