# Installs breccia from BRECCIA_BINARY_DIR into a prefix under WORK_DIR, then builds and runs the consumer
# project twice: against the installed package, and with breccia added as a subdirectory.
file(REMOVE_RECURSE "${WORK_DIR}")
set(prefix "${WORK_DIR}/prefix")

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE result OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT result EQUAL 0)
    message(FATAL_ERROR "failed (${result}): ${ARGN}\n${out}\n${err}")
  endif()
  message(STATUS "${out}")
endfunction()

run(${CMAKE_COMMAND} --install "${BRECCIA_BINARY_DIR}" --prefix "${prefix}")
if(NOT EXISTS "${prefix}/share/cmake/breccia/breccia-config.cmake" OR
   NOT EXISTS "${prefix}/share/cmake/breccia/breccia-config-version.cmake" OR
   NOT EXISTS "${prefix}/include/breccia/breccia.hpp")
  message(FATAL_ERROR "the install tree lacks the config, version file or headers")
endif()

# The consumer is built without a build type (no optimisation flags): its one collision runs in a blink,
# and the wide SIMD paths are checked without optimisation too, where calling conventions once broke them.
foreach(mode find_package add_subdirectory)
  set(build "${WORK_DIR}/${mode}")
  run(${CMAKE_COMMAND} -S "${BRECCIA_SOURCE_DIR}/tests/package" -B "${build}"
      -DCMAKE_CXX_COMPILER=${CXX_COMPILER}
      -DBRECCIA_CONSUMER_MODE=${mode}
      -DCMAKE_PREFIX_PATH=${prefix}
      -DBRECCIA_SOURCE_DIR=${BRECCIA_SOURCE_DIR}
      -DCMAKE_BUILD_TYPE=)
  run(${CMAKE_COMMAND} --build "${build}" -j2)
  run("${build}/consumer")
endforeach()
