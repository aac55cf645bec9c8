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

/* 2: counts are int64_t; swsph_sizeof_counts, swsph_version, swsph_create_from_json, run-time
 * parameters, save and restore added */
#define SWSPH_C_API_VERSION 2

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
} swsph_counts;

/* What the linked library was built with: an engine compares these with the header it compiled
 * against (swsph_abi_matches below does). */
SWSPH_API int swsph_api_version(void);
SWSPH_API size_t swsph_sizeof_counts(void);
SWSPH_API const char* swsph_version(void); /* the library's version, "MAJOR.MINOR.PATCH" */
static inline int swsph_abi_matches(void) {
  return swsph_api_version() == SWSPH_C_API_VERSION && swsph_sizeof_counts() == sizeof(swsph_counts);
}

/* Creates a solver from a scene file; backend is "cpu", "cuda", "cuda:N" (device N) or "auto". */
SWSPH_API swsph_status swsph_create(const char* scene_path, const char* backend, swsph_solver** out);
/* The same from the text of a scene (JSON); relative paths in it resolve from the working
 * directory. */
SWSPH_API swsph_status swsph_create_from_json(const char* scene_json, const char* backend,
                                              swsph_solver** out);
SWSPH_API void swsph_destroy(swsph_solver* s);
SWSPH_API swsph_status swsph_step(swsph_solver* s, int steps);
SWSPH_API swsph_status swsph_get_counts(const swsph_solver* s, swsph_counts* out);
/* Copies positions (x, y, z interleaved) of 2D surface points (kind 0), 3D particles (kind 1) or
 * ghosts (kind 2) into xyz, which holds capacity points; *count receives the number written. */
SWSPH_API swsph_status swsph_copy_positions(const swsph_solver* s, int kind, float* xyz,
                                            size_t capacity, size_t* count);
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
SWSPH_API const char* swsph_last_error(void);

#ifdef __cplusplus
}
#endif
#endif
