# A C++ project using the installed swsph through its CMake package (tests/consumer/run.sh).
cmake_minimum_required(VERSION 3.16)
project(swsph_consumer_cpp LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(swsph 0.1 REQUIRED)
add_executable(consumer_cpp main.cpp)
target_link_libraries(consumer_cpp PRIVATE swsph::swsph)
