# hmesh::volume: isocontouring of dense and OpenVDB grids, mesh -> level set.
# OpenVDB is a PRIVATE dependency: its headers stay in src/ (vdb.cpp only, as
# they compile slowly); the public headers are plain C++.
set(_hmesh_openvdb_module_dir "" CACHE INTERNAL "")
foreach(_dir /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB /usr/lib/cmake/OpenVDB
             /usr/local/lib/cmake/OpenVDB /usr/share/OpenVDB/cmake)
  if(EXISTS "${_dir}/FindOpenVDB.cmake")
    set(_hmesh_openvdb_module_dir "${_dir}" CACHE INTERNAL "")
    break()
  endif()
endforeach()
if(NOT _hmesh_openvdb_module_dir)
  message(FATAL_ERROR "FindOpenVDB.cmake not found (Debian: apt-get install libopenvdb-dev)")
endif()
# Appended, not prepended: oneTBB's config was found first (top-level
# CMakeLists.txt), so OpenVDB's FindTBB.cmake does not shadow it.
list(APPEND CMAKE_MODULE_PATH "${_hmesh_openvdb_module_dir}")
find_package(OpenVDB REQUIRED)
set(HMESH_OPENVDB_MODULE_DIR "${_hmesh_openvdb_module_dir}" PARENT_SCOPE)

# STATIC like the other components (FindOpenVDB.cmake sets BUILD_SHARED_LIBS).
add_library(hmesh_volume STATIC
  src/contour_core.cpp
  src/isocontour.cpp
  src/vdb.cpp
)
add_library(hmesh::volume ALIAS hmesh_volume)
set_target_properties(hmesh_volume PROPERTIES EXPORT_NAME volume OUTPUT_NAME hmesh_volume
                      POSITION_INDEPENDENT_CODE ON)
target_include_directories(hmesh_volume PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(hmesh_volume PUBLIC hmesh::kernel
                      PRIVATE TBB::tbb TBB::tbbmalloc OpenVDB::openvdb $<BUILD_INTERFACE:hmesh_warnings>)
