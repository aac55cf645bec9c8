#!/bin/bash
# The shortest check of the CUDA code on a GPU machine (docs/cuda.md): the CUDA tests, the paper
# scenes' bench against a baseline build, and the 4M + 1M scale scene. Run it from the source tree
# with binaries built elsewhere and copied beside it:
#   scripts/device-check.sh NEW_DIR [BASE_DIR] [LIB_DIR]
# NEW_DIR holds swsph, libswsph.so.0 and cuda_test_cuda_backend; BASE_DIR the same of the build
# to compare with; LIB_DIR the shared libraries they need besides (libgomp, libpng16, libz).
# Output under $OUT (default ./device-check-out): log.txt, the tests' output, the bench.
set -u
NEW=${1:?usage: scripts/device-check.sh NEW_DIR [BASE_DIR] [LIB_DIR]}
BASE=${2:-}
LIBS=${3:-}
OUT=${OUT:-$PWD/device-check-out}
mkdir -p "$OUT"
export SWSPH_SOURCE_DIR=$PWD
[ -n "$LIBS" ] && export LD_LIBRARY_PATH=$LIBS:${LD_LIBRARY_PATH:-}
L=$OUT/log.txt
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee "$L"
SECONDS=0
LD_LIBRARY_PATH=$NEW:${LD_LIBRARY_PATH:-} timeout 100 "$NEW/cuda_test_cuda_backend" > "$OUT/cuda_tests.txt" 2>&1
echo "tests rc $? (${SECONDS}s)" | tee -a "$L"
grep -E "^\[  PASSED|^\[  FAILED|Failure|64-bucket|excerpt|sources on both|bodies on both|landing on both|device queries" \
  "$OUT/cuda_tests.txt" | head -30 | tee -a "$L"
for v in "$NEW" $BASE; do
  echo "=== swsph bench $v (${SECONDS}s)" | tee -a "$L"
  LD_LIBRARY_PATH=$v:${LD_LIBRARY_PATH:-} timeout 25 "$v/swsph" bench --backend cuda 2>&1 |
    grep -E "mean fps|slowest|bytes|memory" | tee -a "$L"
done
echo "=== scale_4m (${SECONDS}s)" | tee -a "$L"
LD_LIBRARY_PATH=$NEW:${LD_LIBRARY_PATH:-} timeout 60 "$NEW/swsph" bench scenes/scale_4m.json \
  --backend cuda --steps 100 --warmup 0 --sync-every 10 > "$OUT/bench_4m.txt" 2>&1
echo "rc $? (${SECONDS}s)" | tee -a "$L"
grep -E "mean fps|slowest|particles|bytes|memory|spawned" "$OUT/bench_4m.txt" | tee -a "$L"
echo "done (${SECONDS}s)" | tee -a "$L"
