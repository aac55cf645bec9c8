#!/usr/bin/env bash
# Writes frames of paper scene 1 in both formats with the command-line program, then reads them
# back with VTK (check_frames.py). Usage: run.sh SWSPH PYTHON SOURCE_DIR WORK_DIR
set -euo pipefail
swsph=$1 python=$2 src=$3 work=$4
rm -rf "$work"
"$swsph" run "$src/scenes/paper_scene1.json" --backend cpu --steps 30 --export-every 10 \
  --out "$work" --format ply,vtk --ghosts --quiet >/dev/null
exec "$python" "$src/tests/frames/check_frames.py" "$work"
