/* swsph C API: an opaque handle for embedding the solver in engines (C ABI, no exceptions
 * across it). Every call returns SWSPH_OK or an error code; swsph_last_error() gives the message
 * of the calling thread's last failure. */
#ifndef SWSPH_C_H
#define SWSPH_C_H
#include <stddef.h>
#include <stdint.h>

#include "swsph/export.h"

#ifdef __cplusplus
extern "C" {
#endif

/* 5: particle splitting: splits and refused_splits in swsph_counts (16 bytes more; check
 *    swsph_abi_matches() as for 4).
 * 4: dry landing: landed and refused_landings in swsph_counts (the 2D count can grow); the
 *    struct grew by 16 bytes, so a program built against an earlier version checks
 *    swsph_abi_matches() before it calls swsph_get_counts.
 * 3: sources, sinks, emitters and bodies; the emitters' and sources' counters in swsph_counts.
 * 2: counts are int64_t; swsph_sizeof_*, swsph_version, swsph_create_from_json and _with_options,
 * single-array copies, device arrays, run-time parameters, save and restore added */
#define SWSPH_C_API_VERSION 5

typedef struct swsph_solver swsph_solver; /* opaque */

typedef enum {
  SWSPH_OK = 0,
  SWSPH_ERROR_INVALID_ARGUMENT = 1, /* null pointer, bad backend name, bad parameter */
  SWSPH_ERROR_SCENE = 2,            /* the scene file was refused */
  SWSPH_ERROR_BACKEND = 3,          /* the backend is not available or failed */
  SWSPH_ERROR_CAPACITY = 4          /* a buffer given is too small */
} swsph_status;

typedef struct {
  int64_t n2d, n3d, n_ghosts, n_boundary;
  int64_t spawned, refused_spawns, deleted, ghosts_dropped;
  int64_t emitted, refused_emissions;   /* 3D particles sent by emitters, and refused (full) */
  double mass_added_2d, mass_removed_2d; /* kg added by 2D sources, removed by sinks */
  int64_t landed, refused_landings;     /* 3D particles that became 2D on dry ground, refused (full) */
  int64_t splits, refused_splits;       /* 2D particles split in two where water thinned, refused */
} swsph_counts;

/* One particle array (swsph_copy_array), as swsph::ParticleArray. */
typedef enum {
  SWSPH_ARRAY_POSITION_2D = 0, /* 3 floats a 2D particle: x, surface height, z */
  SWSPH_ARRAY_VELOCITY_2D = 1, /* 3 floats: ux, 0, uz */
  SWSPH_ARRAY_DEPTH_2D = 2,    /* 1 float */
  SWSPH_ARRAY_MASS_2D = 3,     /* 1 float, kg */
  SWSPH_ARRAY_ID_2D = 4,       /* 1 int32 */
  SWSPH_ARRAY_POSITION_3D = 5, /* 3 floats a 3D particle */
  SWSPH_ARRAY_VELOCITY_3D = 6, /* 3 floats */
  SWSPH_ARRAY_ID_3D = 7,       /* 1 int32 */
  SWSPH_ARRAY_GHOSTS = 8       /* 3 floats a ghost */
} swsph_array;

/* How a solver is built (swsph_create_with_options): start from swsph_default_options(). */
typedef struct {
  const char* backend; /* "cpu", "cuda", "cuda:N" or "auto" (the default); NULL: "auto" */
  void* cuda_stream;   /* a cudaStream_t the CUDA backend works in (NULL, the default: its own) */
  int32_t cuda_graph;  /* 1 (the default): replay each step as a CUDA graph; 0: plain launches */
  int32_t cuda_device; /* -1 (the default): the calling thread's current device; N: device N */
} swsph_options;

/* The CUDA backend's device arrays (all NULL on the CPU backend); valid until the next step, to
 * be used in stream order on cuda_stream. Live 3D and ghost counts are device ints (n3,
 * n_ghosts); the arrays hold capacity entries. */
typedef struct {
  void* cuda_stream;
  int64_t n2;
  const float* x2;       /* n2 x (x, z) */
  const float* u2;       /* n2 x (ux, uz) */
  const float* surface2; /* n2 x (x, h + H, z) */
  const float* depth2;
  const float* mass2;
  const int32_t* id2;
  int64_t capacity3;
  const int32_t* n3;
  const float* x3; /* (x, y, z) */
  const float* v3;
  const int32_t* id3;
  int64_t capacity_ghosts;
  const int32_t* n_ghosts;
  const float* ghosts;
} swsph_device_arrays;

/* What the linked library was built with: an engine compares these with the header it compiled
 * against (swsph_abi_matches below does). */
SWSPH_API int swsph_api_version(void);
SWSPH_API size_t swsph_sizeof_counts(void);
SWSPH_API size_t swsph_sizeof_options(void);
SWSPH_API size_t swsph_sizeof_device_arrays(void);
SWSPH_API const char* swsph_version(void); /* the library's version, "MAJOR.MINOR.PATCH" */
static inline int swsph_abi_matches(void) {
  return swsph_api_version() == SWSPH_C_API_VERSION && swsph_sizeof_counts() == sizeof(swsph_counts) &&
         swsph_sizeof_options() == sizeof(swsph_options) &&
         swsph_sizeof_device_arrays() == sizeof(swsph_device_arrays);
}

/* Creates a solver from a scene file; backend is "cpu", "cuda", "cuda:N" (device N) or "auto". */
SWSPH_API swsph_status swsph_create(const char* scene_path, const char* backend, swsph_solver** out);
/* The same from the text of a scene (JSON); relative paths in it resolve from the working
 * directory. */
SWSPH_API swsph_status swsph_create_from_json(const char* scene_json, const char* backend,
                                              swsph_solver** out);
SWSPH_API swsph_options swsph_default_options(void);
/* From a scene file (scene_path) or a scene's JSON text (scene_json): exactly one of the two. */
SWSPH_API swsph_status swsph_create_with_options(const char* scene_path, const char* scene_json,
                                                 const swsph_options* options, swsph_solver** out);
SWSPH_API void swsph_destroy(swsph_solver* s);
SWSPH_API swsph_status swsph_step(swsph_solver* s, int steps);
SWSPH_API swsph_status swsph_get_counts(const swsph_solver* s, swsph_counts* out);
/* Copies positions (x, y, z interleaved) of 2D surface points (kind 0), 3D particles (kind 1) or
 * ghosts (kind 2) into xyz, which holds capacity points; *count receives the number written. */
SWSPH_API swsph_status swsph_copy_positions(const swsph_solver* s, int kind, float* xyz,
                                            size_t capacity, size_t* count);
/* Copies one array (swsph_array) into out, which holds capacity points (3 or 1 values each:
 * float, or int32 for the id arrays); *count receives the points written. Only that array leaves
 * the backend. SWSPH_ERROR_CAPACITY (nothing written) where it does not fit. */
SWSPH_API swsph_status swsph_copy_array(const swsph_solver* s, int array, void* out, size_t capacity,
                                        size_t* count);
/* The 2D layer's water at n points (xz: n (x, z) pairs): out receives 4 floats a point,
 * surface height, depth, vx, vz (a dry point: the terrain's height and zeros). */
SWSPH_API swsph_status swsph_sample_water(const swsph_solver* s, const float* xz, size_t n, float* out);
/* The same on the GPU (SWSPH_ERROR_BACKEND on the CPU backend): xz and out are device pointers,
 * queued on the backend's CUDA stream without waiting; out holds 4 floats a point, or a node of
 * the nx x nz height field (index k nx + i). */
SWSPH_API swsph_status swsph_sample_water_device(const swsph_solver* s, const float* xz, size_t n,
                                                 float* out);
SWSPH_API swsph_status swsph_height_field_device(const swsph_solver* s, int32_t nx, int32_t nz,
                                                 float* out);
/* The CUDA backend's device arrays (SWSPH_ERROR_BACKEND on the CPU backend). */
SWSPH_API swsph_status swsph_get_device_arrays(const swsph_solver* s, swsph_device_arrays* out);
SWSPH_API const char* swsph_backend_name(const swsph_solver* s);
/* Run-time parameters (`swsph params` marks them "[run time]"): set between steps; a parameter
 * that cannot change while the solver runs, an unknown one or a bad value is refused with
 * SWSPH_ERROR_INVALID_ARGUMENT and a message naming it, and nothing changes. A choice or boolean
 * is set by text ("slip", "true") with swsph_set_param_text, or by its index / 0 or 1. */
SWSPH_API swsph_status swsph_set_param(swsph_solver* s, const char* name, double value);
SWSPH_API swsph_status swsph_set_param_text(swsph_solver* s, const char* name, const char* value);
SWSPH_API swsph_status swsph_get_param(const swsph_solver* s, const char* name, double* value);
/* The whole state to a file and back (restore continues bit for bit on the saving backend; any
 * backend reads any backend's file; a file of another scene or version is refused by name). */
SWSPH_API swsph_status swsph_save(const swsph_solver* s, const char* path);
SWSPH_API swsph_status swsph_restore(swsph_solver* s, const char* path);
/* Sources, sinks and emitters (swsph::Source2D, swsph::Emitter3D): a 2D source or sink over a
 * disc (rate in m^3/s, negative for a sink) and a 3D emitter (a nozzle: position and direction
 * 3 floats each, speed m/s, radius m). Indices stay valid for the solver's life; enabled = 0
 * turns one off. A bad one is refused with SWSPH_ERROR_INVALID_ARGUMENT naming why, and nothing
 * changes. `index` may be NULL. */
SWSPH_API swsph_status swsph_add_source_2d(swsph_solver* s, float center_x, float center_z,
                                           float radius, float rate, int32_t enabled,
                                           int32_t* index);
SWSPH_API swsph_status swsph_set_source_2d(swsph_solver* s, int32_t index, float center_x,
                                           float center_z, float radius, float rate,
                                           int32_t enabled);
SWSPH_API swsph_status swsph_add_emitter(swsph_solver* s, const float position[3],
                                         const float direction[3], float speed, float radius,
                                         int32_t enabled, int32_t* index);
SWSPH_API swsph_status swsph_set_emitter(swsph_solver* s, int32_t index, const float position[3],
                                         const float direction[3], float speed, float radius,
                                         int32_t enabled);
/* Bodies (swsph::Body): shape 0 box, 1 cylinder; half_extents (a cylinder's radius, half height,
 * unused), position of the centre, velocity: 3 floats each; yaw and yaw_rate about y. The force
 * (3 floats, N), torque about the centre (3 floats, N m) the water (2D and 3D) put on body
 * `index` in the last step and the 2D water it displaced (m^3); torque and volume may be NULL. */
SWSPH_API swsph_status swsph_add_body(swsph_solver* s, int32_t shape, const float half_extents[3],
                                      const float position[3], float yaw, const float velocity[3],
                                      float yaw_rate, int32_t* index);
SWSPH_API swsph_status swsph_set_body(swsph_solver* s, int32_t index, int32_t shape,
                                      const float half_extents[3], const float position[3],
                                      float yaw, const float velocity[3], float yaw_rate);
SWSPH_API swsph_status swsph_body_force(const swsph_solver* s, int32_t index, float force[3],
                                        float torque[3], float* displaced_volume);
SWSPH_API const char* swsph_last_error(void);

#ifdef __cplusplus
}
#endif
#endif
