#!/usr/bin/env bash
# Installs the built swsph into a fresh prefix and builds three consumers against it, as a user
# would: a C-only CMake project, a C++ CMake project, and a C program compiled with pkg-config
# flags only. Each runs and checks what it computed. Usage: run.sh BUILD_DIR WORK_DIR
set -euo pipefail
build=$1
work=$2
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
libdir=$(find "$prefix" -name swsph.pc -printf '%h\n' | head -1)
export PKG_CONFIG_PATH=$libdir
cc "$here/c/main.c" -o "$work/consumer_pc" $(pkg-config --cflags --libs swsph) -lm \
  -Wl,-rpath,"$(pkg-config --variable=libdir swsph)"
"$work/consumer_pc"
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
