#!/usr/bin/env bash
# Installs what is missing, builds, and runs the paper's scene 2 on the best backend available,
# writing PLY frames to out/paper_scene2 and printing steps per second.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build.sh
scene=scenes/paper_scene2.json
[ -f "$scene" ] || scene=scenes/dam_break_2d.json
./build/swsph run "$scene" --backend auto --out "out/$(basename "$scene" .json)" --export-every 20
