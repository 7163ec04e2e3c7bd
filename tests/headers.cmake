# Every public kernel header compiles on its own (and twice, for #pragma once):
# one generated translation unit per header, containing only its #include.
# The TUs are written in the build tree at configure time; CONFIGURE_DEPENDS
# re-globs when a header is added or removed, and file(CONFIGURE) leaves
# unchanged TUs untouched so they are not rebuilt on every configure.
file(GLOB HMESH_PUBLIC_HEADERS CONFIGURE_DEPENDS
     "${PROJECT_SOURCE_DIR}/kernel/include/hmesh/*.h")
set(_hmesh_header_tus "")
foreach(header ${HMESH_PUBLIC_HEADERS})
  get_filename_component(name "${header}" NAME_WE)
  set(tu "${CMAKE_CURRENT_BINARY_DIR}/header_check/${name}.cpp")
  file(CONFIGURE OUTPUT "${tu}"
       CONTENT "#include <hmesh/${name}.h>\n#include <hmesh/${name}.h>\n" @ONLY)
  list(APPEND _hmesh_header_tus "${tu}")
endforeach()
if(_hmesh_header_tus)
  # Part of the default build, so a header that does not compile alone breaks
  # the build; the ctest test below names the check in the test report.
  add_library(hmesh_header_check OBJECT ${_hmesh_header_tus})
  target_link_libraries(hmesh_header_check PRIVATE hmesh::kernel hmesh_warnings)
  add_test(NAME headers_compile_alone
           COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target hmesh_header_check)
  set_tests_properties(headers_compile_alone PROPERTIES LABELS install TIMEOUT 600)
endif()

# The parallel component's public headers compile on their own too (issue 4
# block: one generated TU per header, built against hmesh::parallel).
file(GLOB HMESH_PARALLEL_HEADERS CONFIGURE_DEPENDS
     "${PROJECT_SOURCE_DIR}/parallel/include/hmesh/*.h")
set(_hmesh_parallel_tus "")
foreach(header ${HMESH_PARALLEL_HEADERS})
  get_filename_component(name "${header}" NAME_WE)
  set(tu "${CMAKE_CURRENT_BINARY_DIR}/header_check_parallel/${name}.cpp")
  file(CONFIGURE OUTPUT "${tu}"
       CONTENT "#include <hmesh/${name}.h>\n#include <hmesh/${name}.h>\n" @ONLY)
  list(APPEND _hmesh_parallel_tus "${tu}")
endforeach()
if(_hmesh_parallel_tus)
  add_library(hmesh_parallel_header_check OBJECT ${_hmesh_parallel_tus})
  target_link_libraries(hmesh_parallel_header_check PRIVATE hmesh::parallel hmesh_warnings)
  add_test(NAME parallel_headers_compile_alone
           COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target hmesh_parallel_header_check)
  set_tests_properties(parallel_headers_compile_alone PROPERTIES LABELS install TIMEOUT 600)
endif()

# The volume component's public headers, the same way (they must not need
# OpenVDB's headers).
file(GLOB HMESH_VOLUME_HEADERS CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/volume/include/hmesh/*.h")
set(_hmesh_volume_tus "")
foreach(header ${HMESH_VOLUME_HEADERS})
  get_filename_component(name "${header}" NAME_WE)
  set(tu "${CMAKE_CURRENT_BINARY_DIR}/header_check_volume/${name}.cpp")
  file(CONFIGURE OUTPUT "${tu}"
       CONTENT "#include <hmesh/${name}.h>\n#include <hmesh/${name}.h>\n" @ONLY)
  list(APPEND _hmesh_volume_tus "${tu}")
endforeach()
if(_hmesh_volume_tus)
  add_library(hmesh_header_check_volume OBJECT ${_hmesh_volume_tus})
  target_link_libraries(hmesh_header_check_volume PRIVATE hmesh::volume hmesh_warnings)
  add_test(NAME headers_compile_alone_volume
           COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target hmesh_header_check_volume)
  set_tests_properties(headers_compile_alone_volume PROPERTIES LABELS install TIMEOUT 600)
endif()
