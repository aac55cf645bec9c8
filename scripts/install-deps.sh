#!/usr/bin/env bash
# Installs the Debian 12 packages swsph builds with, when any is missing (needs root for apt-get).
# Required: the compiler, CMake and the libraries the core links. Optional: what the Python module,
# VDB frames and their tests use (pkg-config for the consumer test); without root a missing
# optional package is only named, and the build leaves that part out.
set -euo pipefail
required=(cmake g++ make libgtest-dev libbenchmark-dev nlohmann-json3-dev libeigen3-dev libpng-dev)
optional=(pkg-config pybind11-dev python3-dev python3-numpy python3-pytest python3-vtk9
          libopenvdb-dev libboost-dev)
missing_of() {
  local p
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || echo "$p"
  done
}
mapfile -t need < <(missing_of "${required[@]}")
mapfile -t want < <(missing_of "${optional[@]}")
if [ ${#need[@]} -eq 0 ] && [ ${#want[@]} -eq 0 ]; then exit 0; fi
if [ "$(id -u)" -ne 0 ]; then
  if [ ${#want[@]} -gt 0 ]; then
    echo "swsph: optional Debian packages missing (their parts are left out): ${want[*]}" >&2
  fi
  if [ ${#need[@]} -gt 0 ]; then
    echo "swsph: missing Debian packages: ${need[*]} (run as root, or: sudo apt-get install ${need[*]})" >&2
    exit 1
  fi
  exit 0
fi
echo "swsph: installing ${need[*]} ${want[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${need[@]}" "${want[@]}"
