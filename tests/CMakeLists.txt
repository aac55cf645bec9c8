# One executable per test file: tests/test_*.cpp run everywhere; tests/cuda/test_*.cu need a GPU
# and skip cleanly (GTEST_SKIP) where there is none. Internal headers of src/ are visible to tests.
find_package(GTest REQUIRED)
include(GoogleTest)

file(GLOB SWSPH_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${SWSPH_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE swsph_dev GTest::gtest_main OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_compile_definitions(${name} PRIVATE SWSPH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()
# the command-line tests run the built program
target_compile_definitions(test_cli PRIVATE SWSPH_CLI="$<TARGET_FILE:swsph_cli>")
add_dependencies(test_cli swsph_cli)

# the scene fuzzer (tests/fuzz): a seeded mutation driver over the paper's scenes and the corpus
# of inputs that once found bugs; a bounded run is a test of the suite
set(SWSPH_FUZZ_SECONDS 20 CACHE STRING "Seconds the fuzz test mutates scenes for")
add_executable(fuzz_scenes ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz_scenes.cpp)
target_link_libraries(fuzz_scenes PRIVATE swsph_dev nlohmann_json::nlohmann_json)
target_include_directories(fuzz_scenes PRIVATE ${PROJECT_SOURCE_DIR}/src)
# The example engine loop (examples/engine_loop.cpp) in the harbour: it saves and loads the
# game half way and fails unless the loaded one continues bit for bit.
add_test(NAME Example.EngineLoop
  COMMAND engine_loop ${PROJECT_SOURCE_DIR}/scenes/harbour.json --backend cpu --frames 4
          --steps-per-frame 5 --render-every 2 --out ${CMAKE_CURRENT_BINARY_DIR}/engine_loop_out)
set_tests_properties(Example.EngineLoop PROPERTIES FAIL_REGULAR_EXPRESSION "DIFFERS|error"
                     PASS_REGULAR_EXPRESSION "continues bit for bit")

add_test(NAME FuzzScenes
         COMMAND fuzz_scenes ${PROJECT_SOURCE_DIR}/scenes ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus
                 --seconds ${SWSPH_FUZZ_SECONDS} --seed 1 --out ${CMAKE_CURRENT_BINARY_DIR}/fuzz-failures)
set_tests_properties(FuzzScenes PROPERTIES TIMEOUT 900 LABELS fuzz)

if(SWSPH_HAVE_CUDA)
  file(GLOB SWSPH_CUDA_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cuda/test_*.cu
       ${CMAKE_CURRENT_SOURCE_DIR}/cuda/test_*.cpp)
  foreach(src ${SWSPH_CUDA_TEST_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    set(name cuda_${name})
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE swsph_dev GTest::gtest_main CUDA::cudart_static)
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
    target_compile_definitions(${name} PRIVATE SWSPH_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SWSPH_WITH_CUDA=1)
    target_compile_options(${name} PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:--expt-relaxed-constexpr --extended-lambda>)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 LABELS cuda)
  endforeach()
endif()

# consumers of the installed library: a C-only and a C++ CMake project and a pkg-config build
# (not under the sanitizers: an instrumented library needs an instrumented program; for the
# shared library, the one the install defaults to)
if(NOT SWSPH_SANITIZE AND BUILD_SHARED_LIBS)
  add_test(NAME InstalledLibraryConsumers
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh ${PROJECT_BINARY_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/consumers ${SWSPH_PYTHON})
  set_tests_properties(InstalledLibraryConsumers PROPERTIES TIMEOUT 600)
endif()

# frames for DCC tools: PLY and VTK written by `swsph run`, read back by VTK's own reader
# (skipped, exit 77, where VTK's Python module is missing)
if(SWSPH_PYTHON)
  add_test(NAME FramesReadBackByVtk
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/frames/run.sh $<TARGET_FILE:swsph_cli> ${SWSPH_PYTHON}
                   ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/frames)
  set_tests_properties(FramesReadBackByVtk PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
endif()

# the Python module, by pytest (python3-pytest), with the module of this build on PYTHONPATH
set(SWSPH_PYTEST_OK FALSE)
if(SWSPH_HAVE_PYTHON_MODULE)
  execute_process(COMMAND ${SWSPH_PYTHON} -c "import pytest, numpy" RESULT_VARIABLE pytest_rc
                  OUTPUT_QUIET ERROR_QUIET)
  if(pytest_rc EQUAL 0)
    set(SWSPH_PYTEST_OK TRUE)
  else()
    message(STATUS "swsph: pytest or numpy missing for ${SWSPH_PYTHON}: the Python module's tests are left out")
  endif()
endif()
if(SWSPH_PYTEST_OK)
  add_test(NAME PythonModule
           COMMAND ${SWSPH_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(PythonModule PROPERTIES TIMEOUT 600
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;SWSPH_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endif()

# VDB frames read back by OpenVDB (only where the library was built with it)
if(SWSPH_HAVE_OPENVDB)
  add_executable(test_vdb_frames ${CMAKE_CURRENT_SOURCE_DIR}/vdb/test_vdb_frames.cpp)
  target_link_libraries(test_vdb_frames PRIVATE swsph_dev GTest::gtest_main)
  target_include_directories(test_vdb_frames SYSTEM PRIVATE ${SWSPH_OPENVDB_INCLUDE_DIR} ${SWSPH_BOOST_INCLUDE_DIR})
  target_include_directories(test_vdb_frames PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(test_vdb_frames PRIVATE SWSPH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(test_vdb_frames DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endif()
