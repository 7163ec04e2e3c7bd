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
  src/distance.cpp
  src/volume_cmd.cpp
)
set_target_properties(hmesh_cli PROPERTIES OUTPUT_NAME hmesh)
target_compile_definitions(hmesh_cli PRIVATE HMESH_VERSION="${PROJECT_VERSION}")
# hmesh::hmesh is every component, so operations that later components register
# (see src/registry.cpp) link without touching this file.
target_link_libraries(hmesh_cli PRIVATE hmesh::hmesh hmesh::kernel CLI11::CLI11
                      nlohmann_json::nlohmann_json $<BUILD_INTERFACE:hmesh_warnings>)
# hmesh batch forks one child per item: bind every symbol once in the parent
# (-z now) rather than lazily again in each child.
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  target_link_options(hmesh_cli PRIVATE "LINKER:-z,now")
endif()
install(TARGETS hmesh_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
