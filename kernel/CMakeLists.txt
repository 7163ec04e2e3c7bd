add_library(hmesh_kernel
  src/errors.cpp
  src/threads.cpp
  src/manifold.cpp
  src/pages.cpp
  src/build.cpp
  src/edit.cpp
  src/measures.cpp
  src/stitch.cpp
  src/operations.cpp
  src/io/io.cpp
  src/io/format_double.cpp
  src/io/obj.cpp
  src/io/off.cpp
  src/io/ply.cpp
  src/io/x3d.cpp
  src/io/stl.cpp
)
add_library(hmesh::kernel ALIAS hmesh_kernel)
# fmt (libfmt-dev) is used header-only by src/io/format_double.cpp: its
# Dragonbox gives the writers' shortest decimal digits. Nothing is linked.
find_path(HMESH_FMT_INCLUDE_DIR fmt/format.h)
if(NOT HMESH_FMT_INCLUDE_DIR)
  message(FATAL_ERROR "fmt/format.h not found: install libfmt-dev (scripts/deps)")
endif()
target_include_directories(hmesh_kernel SYSTEM PRIVATE ${HMESH_FMT_INCLUDE_DIR})
set_target_properties(hmesh_kernel PROPERTIES EXPORT_NAME kernel OUTPUT_NAME hmesh_kernel
                      POSITION_INDEPENDENT_CODE ON)
target_include_directories(hmesh_kernel PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(hmesh_kernel PUBLIC TBB::tbb Eigen3::Eigen
                      PRIVATE $<BUILD_INTERFACE:hmesh_warnings>)

# The fused summary (summarize()) and area()/volume() compute the same
# floating-point operations in different code (SIMD lanes, scalar Eigen);
# without contraction into fused multiply-adds they are the same bits
# whatever -march says.
set_source_files_properties(src/measures.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
