#!/usr/bin/env bash
# Builds swsph and runs the whole test suite (CUDA tests skip where there is no GPU).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build.sh
jobs=$(nproc 2>/dev/null || echo 2)
ctest --test-dir build --output-on-failure -j"$jobs"
