#!/usr/bin/env bash
# Configures and builds swsph (Release) into build/. CUDA is built where nvcc is found.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake --preset default >/dev/null
cmake --build build -j"$jobs"
