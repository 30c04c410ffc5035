cmake_minimum_required(VERSION 3.16)
project(gltf_uvpreserve VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(UVP_BUILD_TESTS "Build the test suite" ON)
option(UVP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

find_package(TinyGLTF REQUIRED)
find_package(meshoptimizer REQUIRED)
find_package(nanoflann REQUIRED)
find_package(glm REQUIRED)
find_package(Threads REQUIRED)
find_path(STB_INCLUDE_DIR stb/stb_image.h REQUIRED)
find_library(STB_LIBRARY stb REQUIRED)

if(UVP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

file(GLOB UVP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(uvpreserve ${UVP_SOURCES})
add_library(gltf_uvpreserve::uvpreserve ALIAS uvpreserve)
target_include_directories(uvpreserve PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_include_directories(uvpreserve PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${STB_INCLUDE_DIR})
target_link_libraries(uvpreserve PUBLIC glm::glm PRIVATE TinyGLTF::TinyGLTF meshoptimizer::meshoptimizer
  nanoflann::nanoflann ${STB_LIBRARY} Threads::Threads)
target_compile_options(uvpreserve PRIVATE -Wall -Wextra)
target_compile_definitions(uvpreserve PRIVATE UVP_VERSION="${PROJECT_VERSION}")

add_executable(gltf-uvpreserve src/cli/main.cpp)
target_link_libraries(gltf-uvpreserve PRIVATE uvpreserve)
target_compile_definitions(gltf-uvpreserve PRIVATE UVP_VERSION="${PROJECT_VERSION}")

# The sample generator: makes assets/sample_scene.glb and assets/sample_remesh.glb.
add_executable(uvp-make-sample assets/make_sample.cpp)
target_link_libraries(uvp-make-sample PRIVATE uvpreserve)
target_include_directories(uvp-make-sample PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${STB_INCLUDE_DIR})

if(UVP_BUILD_TESTS)
  enable_testing()
  find_package(doctest REQUIRED)
  file(GLOB UVP_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.cpp)
  add_executable(uvpreserve_tests tests/doctest_main.cpp ${UVP_TEST_SOURCES})
  target_include_directories(uvpreserve_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR}/tests ${STB_INCLUDE_DIR})
  target_link_libraries(uvpreserve_tests PRIVATE uvpreserve doctest::doctest TinyGLTF::TinyGLTF ${STB_LIBRARY} Threads::Threads)
  target_compile_definitions(uvpreserve_tests PRIVATE
    UVP_SHARED_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../shared"
    UVP_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    UVP_CLI="$<TARGET_FILE:gltf-uvpreserve>")
  add_dependencies(uvpreserve_tests gltf-uvpreserve)
  include(doctest)
  doctest_discover_tests(uvpreserve_tests WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endif()

# Benchmarks and measurement tools (not tests: they report figures).
add_executable(uvp-quality-table bench/quality_table.cpp)
target_link_libraries(uvp-quality-table PRIVATE uvpreserve)
target_compile_definitions(uvp-quality-table PRIVATE UVP_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
