# A tiny consumer of the installed package: what an engine's build does.
cmake_minimum_required(VERSION 3.16)
project(uvpreserve_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(gltf_uvpreserve CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE gltf_uvpreserve::uvpreserve)
