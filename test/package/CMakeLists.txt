# A separate project that uses an installed mapfuse through its package config.
cmake_minimum_required(VERSION 3.22)
project(mapfuse_consumer C CXX)
find_package(mapfuse REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE mapfuse::core)
