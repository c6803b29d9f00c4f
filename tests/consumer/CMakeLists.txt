# A tiny project that uses an installed libblend through find_package.
cmake_minimum_required(VERSION 3.20)
project(libblend_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(libblend 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE libblend::libblend)
