# One executable per test file: tests/test_*.cpp run everywhere; tests/cuda/test_*.cu need a GPU
# and skip cleanly (GTEST_SKIP) where there is none. Internal headers of src/ are visible to tests.
find_package(GTest REQUIRED)
include(GoogleTest)

file(GLOB SWSPH_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${SWSPH_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE swsph GTest::gtest_main OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_compile_definitions(${name} PRIVATE SWSPH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()
# the command-line tests run the built program
target_compile_definitions(test_cli PRIVATE SWSPH_CLI="$<TARGET_FILE:swsph_cli>")
add_dependencies(test_cli swsph_cli)

if(SWSPH_HAVE_CUDA)
  file(GLOB SWSPH_CUDA_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cuda/test_*.cu
       ${CMAKE_CURRENT_SOURCE_DIR}/cuda/test_*.cpp)
  foreach(src ${SWSPH_CUDA_TEST_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    set(name cuda_${name})
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE swsph GTest::gtest_main CUDA::cudart_static)
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
    target_compile_definitions(${name} PRIVATE SWSPH_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SWSPH_WITH_CUDA=1)
    target_compile_options(${name} PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:--expt-relaxed-constexpr --extended-lambda>)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 LABELS cuda)
  endforeach()
endif()
