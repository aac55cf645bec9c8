cmake_minimum_required(VERSION 3.24)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
project(swsph VERSION 0.1.0 LANGUAGES CXX)

option(SWSPH_ENABLE_CUDA "Build the CUDA backend (on where nvcc is found)" ON)
option(SWSPH_BUILD_TESTS "Build the tests" ON)
option(SWSPH_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
set(SWSPH_SANITIZE "" CACHE STRING "Host sanitizers for the C++ code, e.g. address,undefined (empty: none)")
option(SWSPH_CUDA_FMAD "Let nvcc contract a*b+c into FMA (faster; OFF keeps CPU/GPU parity near bitwise)" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(SWSPH_SANITIZE)
  # host code only (nvcc does not take -fsanitize); the GPU has compute-sanitizer (docs/cuda.md)
  add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-fsanitize=${SWSPH_SANITIZE}>
                      $<$<COMPILE_LANGUAGE:CXX>:-fno-omit-frame-pointer>
                      $<$<COMPILE_LANGUAGE:CXX>:-fno-sanitize-recover=all>)
  add_link_options(-fsanitize=${SWSPH_SANITIZE})
endif()

# CUDA is optional: enabled when asked for and a compiler is found.
set(SWSPH_HAVE_CUDA OFF)
if(SWSPH_ENABLE_CUDA)
  include(CheckLanguage)
  if(NOT DEFINED CMAKE_CUDA_COMPILER AND EXISTS /usr/local/cuda/bin/nvcc)
    set(CMAKE_CUDA_COMPILER /usr/local/cuda/bin/nvcc)
  endif()
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
      # a fat binary for the current generations (Turing, Ampere, Ada, Hopper) plus PTX that the
      # driver compiles for newer ones; -DCMAKE_CUDA_ARCHITECTURES=90 builds for one GPU only
      set(CMAKE_CUDA_ARCHITECTURES 75-real 80-real 86-real 89-real 90-real 90-virtual)
    endif()
    enable_language(CUDA)
    set(CMAKE_CUDA_STANDARD 17)
    set(CMAKE_CUDA_STANDARD_REQUIRED ON)
    find_package(CUDAToolkit REQUIRED)
    set(SWSPH_HAVE_CUDA ON)
  else()
    message(STATUS "swsph: no CUDA compiler found, building the CPU backend only")
  endif()
endif()
message(STATUS "swsph: CUDA backend ${SWSPH_HAVE_CUDA}")

# Python: the interpreter the tests use and the bindings (python/) are built for. The system's
# (Debian's, with its numpy, pytest and VTK packages) comes before one found first on PATH.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
set(SWSPH_PYTHON "")
if(Python3_Interpreter_FOUND)
  set(SWSPH_PYTHON ${Python3_EXECUTABLE})
endif()

find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(nlohmann_json 3 REQUIRED)
find_package(PNG REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
include(GNUInstallDirs)

# The library's code is compiled once, with hidden visibility (only SWSPH_API, include/swsph/
# export.h, is exported), into an object library that makes two libraries:
# - swsph: the product (shared by default: BUILD_SHARED_LIBS), installed, with every dependency
#   private: a consumer needs neither the CUDA toolkit nor OpenMP, nlohmann_json, PNG or Eigen;
# - swsph_dev: the same objects as a static library with src/ visible, for the tests and
#   benchmarks, which reach the internals.
option(BUILD_SHARED_LIBS "Build swsph as a shared library" ON)
file(GLOB SWSPH_CORE_SOURCES CONFIGURE_DEPENDS src/*.cpp src/core/*.cpp src/cpu/*.cpp src/render/*.cpp)
set(SWSPH_PRIVATE_DEPS OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json PNG::PNG Eigen3::Eigen)
# VDB frames: an optional component, built where OpenVDB (Debian libopenvdb-dev, with the Boost
# headers it includes: libboost-dev) is found
option(SWSPH_ENABLE_OPENVDB "Write OpenVDB level-set frames (where OpenVDB is found)" ON)
list(FILTER SWSPH_CORE_SOURCES EXCLUDE REGEX "frames_vdb\\.cpp$")
set(SWSPH_HAVE_OPENVDB OFF)
if(SWSPH_ENABLE_OPENVDB)
  find_path(SWSPH_OPENVDB_INCLUDE_DIR openvdb/openvdb.h)
  find_path(SWSPH_BOOST_INCLUDE_DIR boost/numeric/conversion/conversion_traits.hpp)
  find_library(SWSPH_OPENVDB_LIBRARY openvdb)
  find_library(SWSPH_TBB_LIBRARY tbb)
  find_library(SWSPH_IMATH_LIBRARY NAMES Imath-3_1 Imath)
  if(SWSPH_OPENVDB_INCLUDE_DIR AND SWSPH_BOOST_INCLUDE_DIR AND SWSPH_OPENVDB_LIBRARY AND
     SWSPH_TBB_LIBRARY AND SWSPH_IMATH_LIBRARY)
    set(SWSPH_HAVE_OPENVDB ON)
    list(APPEND SWSPH_CORE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/core/frames_vdb.cpp)
    list(APPEND SWSPH_PRIVATE_DEPS ${SWSPH_OPENVDB_LIBRARY} ${SWSPH_TBB_LIBRARY} ${SWSPH_IMATH_LIBRARY})
  endif()
endif()
message(STATUS "swsph: OpenVDB frames ${SWSPH_HAVE_OPENVDB}")
add_library(swsph_objects OBJECT ${SWSPH_CORE_SOURCES})
target_include_directories(swsph_objects PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_compile_definitions(swsph_objects PRIVATE SWSPH_BUILDING=1 SWSPH_VERSION="${PROJECT_VERSION}")
if(NOT BUILD_SHARED_LIBS)
  target_compile_definitions(swsph_objects PUBLIC SWSPH_STATIC=1)
endif()
target_link_libraries(swsph_objects PRIVATE ${SWSPH_PRIVATE_DEPS})
target_compile_options(swsph_objects PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra>)
if(SWSPH_HAVE_OPENVDB)
  target_compile_definitions(swsph_objects PRIVATE SWSPH_WITH_OPENVDB=1)
  target_include_directories(swsph_objects SYSTEM PRIVATE ${SWSPH_OPENVDB_INCLUDE_DIR} ${SWSPH_BOOST_INCLUDE_DIR})
endif()
set_target_properties(swsph_objects PROPERTIES CXX_VISIBILITY_PRESET hidden
  CUDA_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

if(SWSPH_HAVE_CUDA)
  file(GLOB SWSPH_CUDA_SOURCES CONFIGURE_DEPENDS src/cuda/*.cu src/cuda/*.cpp)
  target_sources(swsph_objects PRIVATE ${SWSPH_CUDA_SOURCES})
  string(REPLACE ";" " " SWSPH_CUDA_ARCH_LIST "${CMAKE_CUDA_ARCHITECTURES}")
  target_compile_definitions(swsph_objects PRIVATE SWSPH_WITH_CUDA=1
    SWSPH_CUDA_ARCHITECTURES="${SWSPH_CUDA_ARCH_LIST}")
  list(APPEND SWSPH_PRIVATE_DEPS CUDA::cudart_static)
  target_link_libraries(swsph_objects PRIVATE CUDA::cudart_static)
  target_compile_options(swsph_objects PRIVATE
    $<$<COMPILE_LANGUAGE:CUDA>:--expt-relaxed-constexpr --extended-lambda -Xcudafe --diag_suppress=20012>)
  set_target_properties(swsph_objects PROPERTIES CUDA_SEPARABLE_COMPILATION OFF)
  if(NOT SWSPH_CUDA_FMAD)
    target_compile_options(swsph_objects PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:--fmad=false>)
  endif()
endif()

add_library(swsph $<TARGET_OBJECTS:swsph_objects>)
add_library(swsph::swsph ALIAS swsph)
target_include_directories(swsph PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(swsph PRIVATE ${SWSPH_PRIVATE_DEPS})
if(NOT BUILD_SHARED_LIBS)
  target_compile_definitions(swsph INTERFACE SWSPH_STATIC=1)
endif()
# the soname follows the major version; static archives linked in (the CUDA runtime) stay hidden
set_target_properties(swsph PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
if(BUILD_SHARED_LIBS)
  target_link_options(swsph PRIVATE LINKER:--exclude-libs,ALL
    LINKER:--version-script=${CMAKE_CURRENT_SOURCE_DIR}/cmake/swsph.map)
  set_property(TARGET swsph APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmake/swsph.map)
endif()

add_library(swsph_dev STATIC $<TARGET_OBJECTS:swsph_objects>)
target_include_directories(swsph_dev PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(swsph_dev PUBLIC ${SWSPH_PRIVATE_DEPS})
if(NOT BUILD_SHARED_LIBS)
  target_compile_definitions(swsph_dev PUBLIC SWSPH_STATIC=1)
endif()

# the command-line program uses the public API only, through the product library
file(GLOB SWSPH_APP_SOURCES CONFIGURE_DEPENDS apps/*.cpp)
add_executable(swsph_cli ${SWSPH_APP_SOURCES})
set_target_properties(swsph_cli PROPERTIES OUTPUT_NAME swsph
  INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
target_link_libraries(swsph_cli PRIVATE swsph nlohmann_json::nlohmann_json)
target_compile_definitions(swsph_cli PRIVATE SWSPH_VERSION="${PROJECT_VERSION}")

# examples: programs an engine programmer reads first, on the public API only
add_executable(engine_loop examples/engine_loop.cpp)
target_link_libraries(engine_loop PRIVATE swsph)

install(TARGETS swsph swsph_cli EXPORT swsphTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/swsph DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT swsphTargets NAMESPACE swsph:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/swsph)
# The CMake package: a consumer of the shared library finds nothing else (a C-only project
# included); one of the static library needs the private dependencies too.
include(CMakePackageConfigHelpers)
if(BUILD_SHARED_LIBS)
  set(SWSPH_CONFIG_DEPENDENCIES "")
else()
  set(SWSPH_CONFIG_DEPENDENCIES "include(CMakeFindDependencyMacro)\nfind_dependency(OpenMP COMPONENTS CXX)\nfind_dependency(nlohmann_json)\nfind_dependency(PNG)\nfind_dependency(Eigen3)\n")
  if(SWSPH_HAVE_CUDA)
    string(APPEND SWSPH_CONFIG_DEPENDENCIES "find_dependency(CUDAToolkit)\n")
  endif()
endif()
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/swsphConfig.cmake.in
  "@PACKAGE_INIT@\n${SWSPH_CONFIG_DEPENDENCIES}include(\"\${CMAKE_CURRENT_LIST_DIR}/swsphTargets.cmake\")\n")
configure_package_config_file(${CMAKE_CURRENT_BINARY_DIR}/swsphConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/swsphConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/swsph)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/swsphConfigVersion.cmake COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/swsphConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/swsphConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/swsph)
# pkg-config (cmake/swsph.pc.in)
if(BUILD_SHARED_LIBS)
  set(SWSPH_PC_CFLAGS "")
  set(SWSPH_PC_LIBS_PRIVATE "")
else()
  set(SWSPH_PC_CFLAGS " -DSWSPH_STATIC=1")
  set(SWSPH_PC_LIBS_PRIVATE "-lstdc++ -lgomp -lpng -lm")
endif()
file(RELATIVE_PATH SWSPH_PC_PREFIX_FROM_PCDIR /p/${CMAKE_INSTALL_LIBDIR}/pkgconfig /p)
string(REGEX REPLACE "/$" "" SWSPH_PC_PREFIX_FROM_PCDIR "${SWSPH_PC_PREFIX_FROM_PCDIR}")
configure_file(cmake/swsph.pc.in ${CMAKE_CURRENT_BINARY_DIR}/swsph.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/swsph.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

# Python bindings (python/, pybind11 from Debian): the module `swsph`, built into
# build/python (import swsph with PYTHONPATH=build/python) and installed into
# lib/pythonX.Y/dist-packages (on sys.path for the /usr/local prefix on Debian;
# SWSPH_PYTHON_INSTALL_DIR sets another).
option(SWSPH_BUILD_PYTHON "Build the Python module (where pybind11 and Python are found)" ON)
set(SWSPH_HAVE_PYTHON_MODULE OFF)
if(SWSPH_BUILD_PYTHON AND Python3_Development.Module_FOUND AND NOT SWSPH_SANITIZE)
  find_package(pybind11 CONFIG QUIET)
  if(pybind11_FOUND)
    pybind11_add_module(swsph_python python/swsph_module.cpp)
    target_link_libraries(swsph_python PRIVATE swsph)
    target_compile_definitions(swsph_python PRIVATE SWSPH_VERSION="${PROJECT_VERSION}")
    set(SWSPH_PYTHON_INSTALL_DIR
      lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages
      CACHE STRING "Where the Python module is installed, relative to the prefix")
    file(RELATIVE_PATH SWSPH_PYTHON_TO_LIB /p/${SWSPH_PYTHON_INSTALL_DIR} /p/${CMAKE_INSTALL_LIBDIR})
    set_target_properties(swsph_python PROPERTIES OUTPUT_NAME swsph
      LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python
      INSTALL_RPATH "$ORIGIN/${SWSPH_PYTHON_TO_LIB}")
    install(TARGETS swsph_python LIBRARY DESTINATION ${SWSPH_PYTHON_INSTALL_DIR})
    set(SWSPH_HAVE_PYTHON_MODULE ON)
  else()
    message(STATUS "swsph: pybind11 not found, the Python module is not built")
  endif()
endif()
message(STATUS "swsph: Python module ${SWSPH_HAVE_PYTHON_MODULE}")

if(SWSPH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SWSPH_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(benchmarks)
  else()
    message(STATUS "swsph: Google Benchmark not found, benchmarks skipped")
  endif()
endif()
