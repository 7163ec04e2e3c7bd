# Every public header of every component compiles on its own (and twice, for
# #pragma once): one generated translation unit per header, containing only
# its #include, built against that component's target alone (so a header that
# needs a third-party header the component does not export, Embree's or
# OpenVDB's, fails here). The TUs are written in the build tree at configure
# time; CONFIGURE_DEPENDS re-globs when a header is added or removed, and
# file(CONFIGURE) leaves unchanged TUs untouched so they are not rebuilt on
# every configure. The object libraries are part of the default build, so a
# header that does not compile alone breaks the build; the ctest tests name
# the check in the test report.

# hmesh_header_check(<component folder> <target to link> <object library>
#                    <ctest test name>)
function(hmesh_header_check dir target lib test)
  file(GLOB headers CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/${dir}/include/hmesh/*.h")
  set(tus "")
  foreach(header ${headers})
    get_filename_component(name "${header}" NAME_WE)
    set(tu "${CMAKE_CURRENT_BINARY_DIR}/header_check_${dir}/${name}.cpp")
    file(CONFIGURE OUTPUT "${tu}"
         CONTENT "#include <hmesh/${name}.h>\n#include <hmesh/${name}.h>\n" @ONLY)
    list(APPEND tus "${tu}")
  endforeach()
  if(NOT tus)
    return()
  endif()
  add_library(${lib} OBJECT ${tus})
  target_link_libraries(${lib} PRIVATE ${target} hmesh_warnings)
  add_test(NAME ${test} COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target ${lib})
  set_tests_properties(${test} PROPERTIES LABELS install TIMEOUT 600)
endfunction()

hmesh_header_check(kernel hmesh::kernel hmesh_header_check headers_compile_alone)
hmesh_header_check(parallel hmesh::parallel hmesh_parallel_header_check parallel_headers_compile_alone)
if(TARGET hmesh::volume)
  hmesh_header_check(volume hmesh::volume hmesh_header_check_volume headers_compile_alone_volume)
endif()
if(TARGET hmesh::accel)
  hmesh_header_check(accel hmesh::accel hmesh_accel_header_check headers_compile_alone_accel)
endif()
