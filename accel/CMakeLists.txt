# The accel component: MeshDistance on Embree 3 BVHs (Debian libembree-dev).
# Embree is a PRIVATE dependency: no Embree header or type reaches the public
# header, but a static hmesh_accel still needs libembree3 at the consumer's
# link time, so the package config finds it again (cmake/hmeshConfig.cmake.in).
find_package(embree 3 CONFIG REQUIRED)

add_library(hmesh_accel
  src/mesh_distance.cpp
)
add_library(hmesh::accel ALIAS hmesh_accel)
set_target_properties(hmesh_accel PROPERTIES EXPORT_NAME accel OUTPUT_NAME hmesh_accel
                      POSITION_INDEPENDENT_CODE ON)
target_include_directories(hmesh_accel PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# Lets GCC vectorise the float distance pass (comparisons become masks); the
# code never relies on floating-point traps.
set_source_files_properties(src/mesh_distance.cpp PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
target_link_libraries(hmesh_accel PUBLIC hmesh::kernel
                      PRIVATE embree TBB::tbb $<BUILD_INTERFACE:hmesh_warnings>)
