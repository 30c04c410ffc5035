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
option(UVP_FUZZ "Build the libFuzzer target fuzz_convert (needs clang; see fuzz/run.sh)" OFF)
option(UVP_LOOP_TRACE "Record every parallel loop's span for uvp-perf --loop-trace (a development aid; see bench/README.md)" OFF)

find_package(TinyGLTF REQUIRED)
find_package(meshoptimizer REQUIRED)
find_package(nanoflann REQUIRED)
find_package(glm REQUIRED)
find_package(Threads REQUIRED)
find_package(draco CONFIG REQUIRED)  # KHR_draco_mesh_compression inputs (Debian libdraco-dev)
find_path(STB_INCLUDE_DIR stb/stb_image.h REQUIRED)
find_library(STB_LIBRARY stb REQUIRED)
# libstb as an imported target, so the exported static library names it relocatably (the package
# config recreates it).
add_library(gltf_uvpreserve::stb UNKNOWN IMPORTED)
set_target_properties(gltf_uvpreserve::stb PROPERTIES IMPORTED_LOCATION "${STB_LIBRARY}")

if(UVP_SANITIZE)
  # float-cast-overflow is not in GCC's "undefined" group (it is in clang's, which the fuzzer uses).
  add_compile_options(-fsanitize=address,undefined,float-cast-overflow -fno-omit-frame-pointer -fno-sanitize-recover=undefined,float-cast-overflow)
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
endif()
if(UVP_FUZZ)
  # Everything instrumented for coverage and checked by ASan+UBSan; only fuzz_convert gets libFuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
endif()

file(GLOB UVP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(uvpreserve ${UVP_SOURCES})
add_library(gltf_uvpreserve::uvpreserve ALIAS uvpreserve)
target_include_directories(uvpreserve PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_include_directories(uvpreserve PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${STB_INCLUDE_DIR})
target_link_libraries(uvpreserve PUBLIC glm::glm PRIVATE TinyGLTF::TinyGLTF meshoptimizer::meshoptimizer
  nanoflann::nanoflann gltf_uvpreserve::stb Threads::Threads
  # libdraco statically (Debian ships both): only the decoder is linked in, and the shared library's
  # relocations cost every run 0.85 MB of resident memory (sydney_dec35: 8.9 -> 9.8 MB; static: 9.3).
  draco::draco_static)
target_compile_options(uvpreserve PRIVATE -Wall -Wextra)
target_compile_definitions(uvpreserve PRIVATE UVP_VERSION="${PROJECT_VERSION}")
if(UVP_LOOP_TRACE)
  target_compile_definitions(uvpreserve PRIVATE UVP_LOOP_TRACE=1)
endif()

if(UVP_FUZZ)
  add_executable(fuzz_convert fuzz/fuzz_convert.cpp)
  target_link_libraries(fuzz_convert PRIVATE uvpreserve)
  target_include_directories(fuzz_convert PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_options(fuzz_convert PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(fuzz_convert PRIVATE UVP_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  add_executable(fuzz_make_seeds fuzz/make_seeds.cpp)  # the generated part of the seed corpus
  target_link_libraries(fuzz_make_seeds PRIVATE draco::draco_static)
endif()

add_executable(gltf-uvpreserve src/cli/main.cpp)
target_link_libraries(gltf-uvpreserve PRIVATE uvpreserve)
target_compile_definitions(gltf-uvpreserve PRIVATE UVP_VERSION="${PROJECT_VERSION}")

# The sample generator: makes assets/sample_scene.glb and assets/sample_remesh.glb.
add_executable(uvp-make-sample assets/make_sample.cpp)
target_link_libraries(uvp-make-sample PRIVATE uvpreserve)
# support/: code the generators, benchmarks and tests share (never part of the library).
set(UVP_SUPPORT_DIR ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_include_directories(uvp-make-sample PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${UVP_SUPPORT_DIR} ${STB_INCLUDE_DIR})

if(UVP_BUILD_TESTS)
  enable_testing()
  find_package(doctest REQUIRED)
  file(GLOB UVP_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.cpp)
  add_executable(uvpreserve_tests tests/doctest_main.cpp ${UVP_TEST_SOURCES})
  target_include_directories(uvpreserve_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR}/tests ${UVP_SUPPORT_DIR} ${STB_INCLUDE_DIR})
  target_link_libraries(uvpreserve_tests PRIVATE uvpreserve doctest::doctest TinyGLTF::TinyGLTF meshoptimizer::meshoptimizer ${STB_LIBRARY} Threads::Threads
    draco::draco_static)  # (its encoder makes the Draco test inputs)
  target_compile_definitions(uvpreserve_tests PRIVATE
    UVP_SHARED_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../shared"
    UVP_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    UVP_CLI="$<TARGET_FILE:gltf-uvpreserve>")
  add_dependencies(uvpreserve_tests gltf-uvpreserve)
  include(doctest)
  # A test whose name ctest cannot pass back intact (a ';' splits it) would run nothing and pass:
  # running no test case fails.
  doctest_discover_tests(uvpreserve_tests WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
                         PROPERTIES FAIL_REGULAR_EXPRESSION "test cases: +0 [|]")
  if(NOT UVP_SANITIZE AND NOT UVP_FUZZ)
    # The whole suite again in the sanitized build (scripts/setup.sh makes it); skipped when absent.
    set(UVP_ASAN_DIR "${CMAKE_CURRENT_SOURCE_DIR}/build-asan" CACHE PATH "Build folder configured with -DUVP_SANITIZE=ON")
    add_test(NAME "sanitizers-asan-ubsan-full-suite"
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/run_sanitized.sh ${UVP_ASAN_DIR}/uvpreserve_tests)
    set_tests_properties("sanitizers-asan-ubsan-full-suite" PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1800)
  endif()
endif()

# Benchmarks and measurement tools (not tests: they report figures).
add_executable(uvp-quality-table bench/quality_table.cpp)
target_link_libraries(uvp-quality-table PRIVATE uvpreserve)
target_include_directories(uvp-quality-table PRIVATE ${UVP_SUPPORT_DIR})
target_compile_definitions(uvp-quality-table PRIVATE UVP_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

# Speed and memory benchmark (paper's Table 2 sizes on generated surfaces + the shared cases).
add_executable(uvp-perf bench/perf.cpp)
target_link_libraries(uvp-perf PRIVATE uvpreserve TinyGLTF::TinyGLTF ${STB_LIBRARY})
target_include_directories(uvp-perf PRIVATE ${UVP_SUPPORT_DIR} ${STB_INCLUDE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(uvp-perf PRIVATE UVP_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
add_dependencies(uvp-perf gltf-uvpreserve)

# Output sizes, vertex-cache ACMR and overdraw per shared case, next to gltfpack (bench/size_table.cpp).
add_executable(uvp-size-table bench/size_table.cpp)
target_link_libraries(uvp-size-table PRIVATE uvpreserve meshoptimizer::meshoptimizer)
target_include_directories(uvp-size-table PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(uvp-size-table PRIVATE UVP_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
add_dependencies(uvp-size-table gltf-uvpreserve)

# Install: headers, the library, the CLI and its man page, a CMake package
# (find_package(gltf_uvpreserve CONFIG) -> gltf_uvpreserve::uvpreserve) and uvpreserve.pc.
# Static by default; -DBUILD_SHARED_LIBS=ON for a shared library.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
get_target_property(UVP_LIBRARY_TYPE uvpreserve TYPE)
if(UVP_LIBRARY_TYPE STREQUAL "STATIC_LIBRARY")
  set(UVP_STATIC 1)
else()
  set(UVP_STATIC 0)
endif()
set(UVP_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/gltf_uvpreserve)
install(TARGETS uvpreserve EXPORT gltf_uvpreserveTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/uvpreserve DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
install(TARGETS gltf-uvpreserve RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES docs/gltf-uvpreserve.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
install(EXPORT gltf_uvpreserveTargets NAMESPACE gltf_uvpreserve:: DESTINATION ${UVP_CMAKE_DIR})
configure_package_config_file(cmake/gltf_uvpreserveConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/gltf_uvpreserveConfig.cmake INSTALL_DESTINATION ${UVP_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/gltf_uvpreserveConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/gltf_uvpreserveConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/gltf_uvpreserveConfigVersion.cmake DESTINATION ${UVP_CMAKE_DIR})
file(RELATIVE_PATH UVP_PC_RELPREFIX "/prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/prefix")
string(REGEX REPLACE "/$" "" UVP_PC_RELPREFIX "${UVP_PC_RELPREFIX}")
configure_file(cmake/uvpreserve.pc.in ${CMAKE_CURRENT_BINARY_DIR}/uvpreserve.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/uvpreserve.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

if(UVP_BUILD_TESTS)
  # Installs into the build folder, then configures, builds and runs tests/consumer against it
  # (find_package + the plain-arrays core API), and compiles it once more through pkg-config.
  add_test(NAME install_consumer COMMAND ${CMAKE_COMMAND}
    -DUVP_BUILD_DIR=${CMAKE_CURRENT_BINARY_DIR} -DUVP_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}
    -DUVP_CXX=${CMAKE_CXX_COMPILER} -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/consumer/run.cmake)
  # The library and CLI built once more with clang, warnings as errors (tests/build_with_clang.sh;
  # skipped without clang++).
  add_test(NAME "build-with-clang-cxx17"
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/build_with_clang.sh ${CMAKE_CURRENT_SOURCE_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/clang-build)
  set_tests_properties("build-with-clang-cxx17" PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
endif()
