# A C-only project using the installed swsph through its CMake package (tests/consumer/run.sh).
cmake_minimum_required(VERSION 3.16)
project(swsph_consumer_c LANGUAGES C)
find_package(swsph 0.1 REQUIRED)
add_executable(consumer_c main.c)
target_link_libraries(consumer_c PRIVATE swsph::swsph m)
