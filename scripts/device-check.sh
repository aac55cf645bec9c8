#!/bin/bash
# The shortest check of the CUDA code on a GPU machine (docs/cuda.md): the CUDA tests, then the
# 4M + 1M scale scene and the paper scenes' bench of the new build beside one or more baseline
# builds, alternately, on the same card. Run it from the source tree with binaries built
# elsewhere and copied beside it:
#   scripts/device-check.sh NEW_DIR [BASE_DIR ...]
# Each DIR holds swsph and libswsph.so.0 (NEW_DIR also cuda_test_cuda_backend); $LIB_DIR, if
# set, the shared libraries they need besides (libgomp, libpng16, libz). The most valuable
# checks come first, so a run cut short still says whether the new build is right.
# Output under $OUT (default ./device-check-out): log.txt, the tests' output, the benches.
set -u
NEW=${1:?usage: scripts/device-check.sh NEW_DIR [BASE_DIR ...]}
shift
BASES=("$@")
OUT=${OUT:-$PWD/device-check-out}
mkdir -p "$OUT"
export SWSPH_SOURCE_DIR=$PWD
[ -n "${LIB_DIR:-}" ] && export LD_LIBRARY_PATH=$LIB_DIR:${LD_LIBRARY_PATH:-}
L=$OUT/log.txt
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee "$L"
SECONDS=0
with() { local d=$1; shift; LD_LIBRARY_PATH=$d:${LD_LIBRARY_PATH:-} "$@"; }
with "$NEW" timeout 150 "$NEW/cuda_test_cuda_backend" --gtest_filter='-CudaScenes.*:Scenes/*' \
  > "$OUT/cuda_tests.txt" 2>&1
echo "tests rc $? (${SECONDS}s)" | tee -a "$L"
grep -E "^\[  PASSED|^\[  FAILED|Failure|64-bucket|excerpt|sources on both|bodies on both|landing on both|device queries" \
  "$OUT/cuda_tests.txt" | head -30 | tee -a "$L"
# the scale scene and the paper scenes, each build in turn, twice
for round in 1 2; do
  for v in "$NEW" "${BASES[@]}"; do
    echo "=== scale_4m, $v (round $round, ${SECONDS}s)" | tee -a "$L"
    with "$v" timeout 60 "$v/swsph" bench scenes/scale_4m.json --backend cuda --steps 200 \
      --warmup 0 --sync-every 10 2>&1 | grep -E "mean fps|memory|bytes" | tee -a "$L"
  done
done
for v in "$NEW" "${BASES[@]}"; do
  echo "=== swsph bench, $v (${SECONDS}s)" | tee -a "$L"
  with "$v" timeout 25 "$v/swsph" bench --backend cuda 2>&1 | grep -E "mean fps|slowest" | tee -a "$L"
  echo "=== swsph bench --sync-every 10, $v (${SECONDS}s)" | tee -a "$L"
  with "$v" timeout 25 "$v/swsph" bench --backend cuda --sync-every 10 2>&1 | grep -E "mean fps" |
    tee -a "$L"
done
echo "=== scale_4m per stage, $NEW (${SECONDS}s)" | tee -a "$L"
SWSPH_CUDA_GRAPH=0 with "$NEW" timeout 60 "$NEW/swsph" run scenes/scale_4m.json --backend cuda \
  --steps 200 --quiet 2>&1 | grep -E "steps per second|^    |memory" | tee -a "$L"
with "$NEW" timeout 150 "$NEW/cuda_test_cuda_backend" --gtest_filter='CudaScenes.*:Scenes/*' \
  > "$OUT/cuda_scene_tests.txt" 2>&1
echo "scene tests rc $? (${SECONDS}s)" | tee -a "$L"
grep -E "^\[  PASSED|^\[  FAILED|Failure" "$OUT/cuda_scene_tests.txt" | head -20 | tee -a "$L"
echo "done (${SECONDS}s)" | tee -a "$L"
