# ctest -R install_consumer: installs the build into <build>/consumer-test/prefix, then builds and
# runs tests/consumer against it, once with find_package(gltf_uvpreserve CONFIG) and once through
# pkg-config. Arguments: -DUVP_BUILD_DIR=... -DUVP_SOURCE_DIR=... -DUVP_CXX=...
set(work ${UVP_BUILD_DIR}/consumer-test)
set(prefix ${work}/prefix)
file(REMOVE_RECURSE ${work})

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    string(REPLACE ";" " " cmd "${ARGN}")
    message(FATAL_ERROR "failed (${rc}): ${cmd}\n${out}\n${err}")
  endif()
  set(last_output "${out}" PARENT_SCOPE)
endfunction()

run(${CMAKE_COMMAND} --install ${UVP_BUILD_DIR} --prefix ${prefix})
foreach(f include/uvpreserve/transfer.h include/uvpreserve/convert.h include/uvpreserve/preview.h)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()

# CMake package.
run(${CMAKE_COMMAND} -S ${UVP_SOURCE_DIR}/tests/consumer -B ${work}/build -DCMAKE_PREFIX_PATH=${prefix}
    -DCMAKE_CXX_COMPILER=${UVP_CXX} -DCMAKE_BUILD_TYPE=Release)
run(${CMAKE_COMMAND} --build ${work}/build)
run(${work}/build/consumer)
message(STATUS "find_package consumer: ${last_output}")
if(NOT last_output MATCHES "^ok")
  message(FATAL_ERROR "consumer did not print ok")
endif()

# pkg-config.
find_program(PKG_CONFIG pkg-config)
if(PKG_CONFIG)
  file(GLOB_RECURSE pcs ${prefix}/uvpreserve.pc)
  list(GET pcs 0 pc)
  get_filename_component(pcdir ${pc} DIRECTORY)
  set(ENV{PKG_CONFIG_PATH} ${pcdir})
  run(${PKG_CONFIG} --cflags --libs --static uvpreserve)
  string(STRIP "${last_output}" flags)
  separate_arguments(flags UNIX_COMMAND "${flags}")
  get_filename_component(libdir ${pcdir} DIRECTORY)
  # The rpath only matters for a shared build; pkg-config files do not carry one.
  run(${UVP_CXX} -std=c++17 ${UVP_SOURCE_DIR}/tests/consumer/main.cpp ${flags} -Wl,-rpath,${libdir}
      -o ${work}/consumer-pc)
  run(${work}/consumer-pc)
  message(STATUS "pkg-config consumer: ${last_output}")
endif()
