file(GLOB SWSPH_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${SWSPH_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE swsph_dev benchmark::benchmark OpenMP::OpenMP_CXX)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_compile_definitions(${name} PRIVATE SWSPH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()

# the device-array queries (Solver::sample_water_device, height_field_device) need the runtime
# to allocate their buffers
if(SWSPH_HAVE_CUDA)
  target_link_libraries(bench_queries PRIVATE CUDA::cudart_static)
  target_compile_definitions(bench_queries PRIVATE SWSPH_WITH_CUDA=1)
endif()
# the CUDA graph of a step, node by node, and its replay time (a plain program, needs a GPU and
# CUDA 13's graph queries)
if(SWSPH_HAVE_CUDA AND CUDAToolkit_VERSION VERSION_GREATER_EQUAL 13.0)
  add_executable(graph_census ${CMAKE_CURRENT_SOURCE_DIR}/graph_census.cpp)
  target_link_libraries(graph_census PRIVATE swsph_dev CUDA::cudart_static)
  target_include_directories(graph_census PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_compile_definitions(graph_census PRIVATE SWSPH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# the soak run (a plain program: long runs with periodic checks, docs/testing.md)
add_executable(soak ${CMAKE_CURRENT_SOURCE_DIR}/soak.cpp)
target_link_libraries(soak PRIVATE swsph_dev nlohmann_json::nlohmann_json)
target_compile_definitions(soak PRIVATE SWSPH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
