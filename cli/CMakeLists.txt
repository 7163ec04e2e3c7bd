# The `hmesh` command: batch processing of mesh files (info, convert, process, ops, batch).
find_package(CLI11 CONFIG REQUIRED)          # Debian libcli11-dev (header only)
find_package(nlohmann_json CONFIG REQUIRED)  # Debian nlohmann-json3-dev (header only)

add_executable(hmesh_cli
  src/main.cpp
  src/batch.cpp
  src/common.cpp
  src/info.cpp
  src/process.cpp
  src/registry.cpp
  src/module_loader.cpp
  src/volume_cli.cpp
)
set_target_properties(hmesh_cli PROPERTIES OUTPUT_NAME hmesh)
target_compile_definitions(hmesh_cli PRIVATE HMESH_VERSION="${PROJECT_VERSION}")
# Only the components without Embree or OpenVDB: the commands that need those
# (distance, isocontour, level-set) are in hmesh_cli_module below, loaded with
# dlopen when one of them runs (src/module.h), so that starting hmesh (and
# every hmesh batch) does not pay OpenVDB's and Embree's relocations. An
# operation registered in src/registry.cpp must come from these libraries.
target_link_libraries(hmesh_cli PRIVATE hmesh::kernel hmesh::parallel CLI11::CLI11
                      nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS} $<BUILD_INTERFACE:hmesh_warnings>)
# hmesh batch forks one child per item: bind every symbol once in the parent
# (-z now) rather than lazily again in each child.
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  target_link_options(hmesh_cli PRIVATE "LINKER:-z,now")
endif()
install(TARGETS hmesh_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# hmesh_cli_module.so: distance, isocontour, level-set (src/module.h). Its own
# static copies of the components stay inside it (hidden, --exclude-libs), its
# one export is hmesh_cli_module_run. Built whenever hmesh is; it sits beside
# the binary in the build tree and in <libdir>/hmesh when installed.
add_library(hmesh_cli_module MODULE
  src/module.cpp
  src/common.cpp
  src/distance.cpp
  src/volume_cmd.cpp
)
set_target_properties(hmesh_cli_module PROPERTIES PREFIX "" SUFFIX ".so" OUTPUT_NAME hmesh_cli_module
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
                      CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_compile_definitions(hmesh_cli_module PRIVATE HMESH_VERSION="${PROJECT_VERSION}")
target_link_libraries(hmesh_cli_module PRIVATE hmesh::accel hmesh::volume hmesh::kernel
                      nlohmann_json::nlohmann_json $<BUILD_INTERFACE:hmesh_warnings>)
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  target_link_options(hmesh_cli_module PRIVATE "LINKER:--exclude-libs,ALL")
  if(NOT HMESH_SANITIZE)
    target_link_options(hmesh_cli_module PRIVATE "LINKER:--no-undefined")
  endif()
endif()
add_dependencies(hmesh_cli hmesh_cli_module)
file(RELATIVE_PATH _hmesh_module_reldir "${CMAKE_INSTALL_FULL_BINDIR}" "${CMAKE_INSTALL_FULL_LIBDIR}/hmesh")
target_compile_definitions(hmesh_cli PRIVATE HMESH_MODULE_RELDIR="${_hmesh_module_reldir}")
install(TARGETS hmesh_cli_module LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/hmesh)
