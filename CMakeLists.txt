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
      set(CMAKE_CUDA_ARCHITECTURES 90)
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

find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(nlohmann_json 3 REQUIRED)
find_package(PNG REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

file(GLOB SWSPH_CORE_SOURCES CONFIGURE_DEPENDS src/*.cpp src/core/*.cpp src/cpu/*.cpp src/render/*.cpp)
add_library(swsph ${SWSPH_CORE_SOURCES})
add_library(swsph::swsph ALIAS swsph)
target_include_directories(swsph PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(swsph PRIVATE OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json PNG::PNG Eigen3::Eigen)
target_compile_options(swsph PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra>)

if(SWSPH_HAVE_CUDA)
  file(GLOB SWSPH_CUDA_SOURCES CONFIGURE_DEPENDS src/cuda/*.cu src/cuda/*.cpp)
  target_sources(swsph PRIVATE ${SWSPH_CUDA_SOURCES})
  target_compile_definitions(swsph PRIVATE SWSPH_WITH_CUDA=1)
  target_link_libraries(swsph PRIVATE CUDA::cudart_static)
  target_compile_options(swsph PRIVATE
    $<$<COMPILE_LANGUAGE:CUDA>:--expt-relaxed-constexpr --extended-lambda -Xcudafe --diag_suppress=20012>)
  set_target_properties(swsph PROPERTIES CUDA_SEPARABLE_COMPILATION OFF)
  if(NOT SWSPH_CUDA_FMAD)
    target_compile_options(swsph PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:--fmad=false>)
  endif()
endif()

file(GLOB SWSPH_APP_SOURCES CONFIGURE_DEPENDS apps/*.cpp)
add_executable(swsph_cli ${SWSPH_APP_SOURCES})
set_target_properties(swsph_cli PROPERTIES OUTPUT_NAME swsph)
target_link_libraries(swsph_cli PRIVATE swsph nlohmann_json::nlohmann_json)
target_compile_definitions(swsph_cli PRIVATE SWSPH_VERSION="${PROJECT_VERSION}")

include(GNUInstallDirs)
install(TARGETS swsph swsph_cli EXPORT swsphTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/swsph DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT swsphTargets NAMESPACE swsph:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/swsph)
include(CMakePackageConfigHelpers)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/swsphConfig.cmake.in
  "@PACKAGE_INIT@\ninclude(CMakeFindDependencyMacro)\nfind_dependency(OpenMP)\nfind_dependency(nlohmann_json)\nfind_dependency(PNG)\nfind_dependency(Eigen3)\nif(@SWSPH_HAVE_CUDA@)\n  find_dependency(CUDAToolkit)\nendif()\ninclude(\"\${CMAKE_CURRENT_LIST_DIR}/swsphTargets.cmake\")\n")
configure_package_config_file(${CMAKE_CURRENT_BINARY_DIR}/swsphConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/swsphConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/swsph)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/swsphConfigVersion.cmake COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/swsphConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/swsphConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/swsph)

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
