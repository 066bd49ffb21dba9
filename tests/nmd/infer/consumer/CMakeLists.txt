# A project that uses an installed nmd: find_package(nmd), then the C library
# and the header-only C++ library. Built and run by tests/nmd/infer/install_test.cmake.
cmake_minimum_required(VERSION 3.20)
project(nmd_consumer LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(nmd 0.1 REQUIRED)
add_executable(consumer_c consumer.c)
target_link_libraries(consumer_c PRIVATE nmd::c)
add_executable(consumer_cpp consumer.cpp)
target_link_libraries(consumer_cpp PRIVATE nmd::infer)
target_compile_options(consumer_cpp PRIVATE -fno-exceptions -fno-rtti)
