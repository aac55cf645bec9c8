/* A C program embedding swsph through the C ABI: checks the ABI it linked, builds a solver from a
 * scene text, steps it and checks that the dam-break water moves forward and stays finite. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "swsph/swsph_c.h"

static const char* kScene =
    "{\"name\": \"consumer dam break\", \"domain\": {\"min\": [-1, -1, -0.2], \"max\": [1, 1, 0.2]},"
    " \"params\": {\"spacing_2d\": 0.04, \"dt\": 0.002, \"max_particles_3d\": 0},"
    " \"terrain\": {\"type\": \"flat\", \"height\": 0},"
    " \"water_2d\": [{\"shape\": \"rectangle\", \"min\": [-1, -0.2], \"max\": [0, 0.2], \"depth\": 0.3}]}";

static int fail(const char* what) {
  fprintf(stderr, "consumer_c: %s: %s\n", what, swsph_last_error());
  return 1;
}

int main(int argc, char** argv) {
  if (!swsph_abi_matches()) {
    fprintf(stderr, "consumer_c: ABI mismatch (library %d, header %d)\n", swsph_api_version(),
            SWSPH_C_API_VERSION);
    return 1;
  }
  swsph_solver* s = NULL;
  if (swsph_create("/no/such/scene.json", "cpu", &s) != SWSPH_ERROR_SCENE || s != NULL)
    return fail("a missing scene file was not refused");
  const char* scene = argc > 1 ? argv[1] : NULL;
  swsph_status st = scene ? swsph_create(scene, "cpu", &s) : swsph_create_from_json(kScene, "cpu", &s);
  if (st != SWSPH_OK) return fail("create");
  swsph_counts c0;
  if (swsph_get_counts(s, &c0) != SWSPH_OK) return fail("counts");
  if (c0.n2d <= 0) return fail("no 2D particles");
  float* xyz = (float*)malloc(sizeof(float) * 3 * (size_t)c0.n2d);
  size_t n = 0;
  double front0 = -1e30, front1 = -1e30;
  if (swsph_copy_positions(s, 0, xyz, (size_t)c0.n2d, &n) != SWSPH_OK) return fail("positions");
  for (size_t i = 0; i < n; ++i) front0 = fmax(front0, xyz[3 * i]);
  if (swsph_step(s, 50) != SWSPH_OK) return fail("step");
  if (swsph_copy_positions(s, 0, xyz, (size_t)c0.n2d, &n) != SWSPH_OK) return fail("positions");
  for (size_t i = 0; i < n; ++i) {
    if (!isfinite(xyz[3 * i]) || !isfinite(xyz[3 * i + 1]) || !isfinite(xyz[3 * i + 2]))
      return fail("a position is not finite");
    front1 = fmax(front1, xyz[3 * i]);
  }
  free(xyz);
  swsph_destroy(s);
  printf("consumer_c: swsph %s (C API %d), %lld 2D particles, front %.3f -> %.3f m\n", swsph_version(),
         swsph_api_version(), (long long)c0.n2d, front0, front1);
  if (!(front1 > front0 + 0.05)) {
    fprintf(stderr, "consumer_c: the dam-break front did not advance\n");
    return 1;
  }
  return 0;
}
