# Run by the install_find_package test (see install.cmake).
cmake_minimum_required(VERSION 3.22)
set(prefix "${WORK}/prefix")
set(consumer_build "${WORK}/consumer-build")
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}")

function(step what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n${out}\n${err}")
  endif()
  message(STATUS "${what}: ok")
endfunction()

step("cmake --install" ${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${prefix}")
foreach(f include/hmesh/manifold.h include/hmesh/hmesh.h bin/hmesh)
  if(NOT EXISTS "${prefix}/${f}")
    message(FATAL_ERROR "the install has no ${f}")
  endif()
endforeach()
file(GLOB_RECURSE configs "${prefix}/*/hmeshConfig.cmake")
if(NOT configs)
  message(FATAL_ERROR "the install has no hmeshConfig.cmake")
endif()

set(flags "")
if(EXTRA_FLAGS)
  set(flags "-DCMAKE_CXX_FLAGS=${EXTRA_FLAGS}" "-DCMAKE_EXE_LINKER_FLAGS=${EXTRA_FLAGS}")
endif()
# Only the install prefix is searched for hmesh: never the build tree
# (CMAKE_FIND_USE_PACKAGE_REGISTRY off, no hmesh_DIR).
step("configure consumer" ${CMAKE_COMMAND} -S "${CONSUMER_SRC}" -B "${consumer_build}"
     -G "${GENERATOR}" "-DCMAKE_PREFIX_PATH=${prefix}" "-DCMAKE_CXX_COMPILER=${CXX}"
     "-DCMAKE_BUILD_TYPE=${BUILD_TYPE}" -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF ${flags})
step("build consumer" ${CMAKE_COMMAND} --build "${consumer_build}")
step("run consumer" "${consumer_build}/app")
step("run installed hmesh" "${prefix}/bin/hmesh" --version)
# The installed hmesh finds its module (<libdir>/hmesh/hmesh_cli_module.so,
# cli/src/module.h) for the commands that need Embree or OpenVDB.
if(SAMPLE AND EXISTS "${SAMPLE}")
  file(WRITE "${WORK}/points.txt" "0 0 0\n10 0 0\n")
  step("run installed hmesh distance" "${prefix}/bin/hmesh" distance "${SAMPLE}" "${WORK}/points.txt"
       -o "${WORK}/distances.txt")
  file(STRINGS "${WORK}/distances.txt" distances)
  list(LENGTH distances n)
  if(NOT n EQUAL 2)
    message(FATAL_ERROR "installed hmesh distance wrote ${n} lines, expected 2")
  endif()
endif()
