#!/usr/bin/env bash
# Installs the built swsph into a fresh prefix and builds three consumers against it, as a user
# would: a C-only CMake project, a C++ CMake project, and a C program compiled with pkg-config
# flags only. Each runs and checks what it computed. The Python module, where built, is imported
# from the prefix too. Usage: run.sh BUILD_DIR WORK_DIR [PYTHON]
set -euo pipefail
build=$1
work=$2
python=${3:-}
here=$(cd "$(dirname "$0")" && pwd)
rm -rf "$work"
mkdir -p "$work"
prefix=$work/prefix
cmake --install "$build" --prefix "$prefix" >/dev/null
# the installed program finds its library (RPATH relative to itself)
"$prefix/bin/swsph" --version
# a consumer of the shared library is asked for no dependency of the library's
if [ -n "$(find "$prefix" -name 'libswsph.so')" ] &&
   grep -l -E 'find_dependency|OpenMP|nlohmann|PNG::|Eigen|CUDA::' $(find "$prefix" -name 'swsph*.cmake'); then
  echo "the CMake package of the shared library names a private dependency" >&2
  exit 1
fi
for lang in c cpp; do
  cmake -S "$here/$lang" -B "$work/$lang" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$work/$lang" >/dev/null
done
"$work/c/consumer_c"
"$work/cpp/consumer_cpp"
# pkg-config: the flags alone build and run it (rpath to the private prefix)
if command -v pkg-config >/dev/null; then
  libdir=$(find "$prefix" -name swsph.pc -printf '%h\n' | head -1)
  export PKG_CONFIG_PATH=$libdir
  cc "$here/c/main.c" -o "$work/consumer_pc" $(pkg-config --cflags --libs swsph) -lm \
    -Wl,-rpath,"$(pkg-config --variable=libdir swsph)"
  "$work/consumer_pc"
else
  echo "pkg-config not installed: the pkg-config consumer is left out"
fi
# the installed Python module imports from its install folder and finds its library
module=$(find "$prefix" -name 'swsph.cpython*.so' | head -1)
if [ -n "$module" ] && [ -n "$python" ]; then
  (cd "$work" && PYTHONPATH=$(dirname "$module") "$python" -c "
import swsph
assert swsph.__file__.startswith('$prefix'), swsph.__file__
s = swsph.Solver({'domain': {'min': [0, -1, 0], 'max': [1, 1, 1]},
                  'water_2d': [{'shape': 'rectangle', 'min': [0, 0], 'max': [1, 1], 'depth': 0.2}],
                  'params': {'spacing_2d': 0.05, 'max_particles_3d': 0}}, 'cpu')
m0 = s.particles_2d()['mass'].sum()
s.step(10)
assert abs(s.particles_2d()['mass'].sum() - m0) <= 1e-6 * m0
print('installed python module: swsph', swsph.__version__, 'from', swsph.__file__)
")
fi
# the library exports only its API: the C functions and namespace swsph
lib=$(find "$prefix" -name 'libswsph.so.*.*.*' | head -1)
if [ -n "$lib" ]; then
  others=$(nm -D --defined-only -C "$lib" | awk '{ $1 = ""; $2 = ""; sub(/^  /, ""); print }' |
           grep -v -E '^(swsph_|swsph::|typeinfo for swsph::|typeinfo name for swsph::|vtable for swsph::)' || true)
  if [ -n "$others" ]; then
    echo "libswsph exports symbols outside its API:" >&2
    echo "$others" | head -20 >&2
    exit 1
  fi
  echo "libswsph exports $(nm -D --defined-only "$lib" | wc -l) symbols, all of its API"
fi
