add_library(hmesh_parallel
  src/smooth.cpp
  src/subdivide.cpp
  src/operations.cpp
  # repair, triangulation, face loops, Delaunay (issue 4, first half)
  src/triangulate.cpp
  src/repair.cpp
  src/face_loops.cpp
  src/delaunay.cpp
)
add_library(hmesh::parallel ALIAS hmesh_parallel)
set_target_properties(hmesh_parallel PROPERTIES EXPORT_NAME parallel OUTPUT_NAME hmesh_parallel
                      POSITION_INDEPENDENT_CODE ON)
target_include_directories(hmesh_parallel PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(hmesh_parallel PUBLIC hmesh::kernel
                      PRIVATE TBB::tbb $<BUILD_INTERFACE:hmesh_warnings>)

# Edge flips, quadric simplification, edge refinement (issue 4, second half).
target_sources(hmesh_parallel PRIVATE src/flips.cpp src/simplify.cpp src/refine.cpp)

# glibc's vector math library (libmvec, part of libc6-dev on x86-64): the
# anisotropic filter evaluates its exp weights two at a time through it.
find_library(HMESH_LIBMVEC mvec)
if(HMESH_LIBMVEC AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  target_link_libraries(hmesh_parallel PRIVATE mvec)
  target_compile_definitions(hmesh_parallel PRIVATE HMESH_HAVE_LIBMVEC=1)
endif()

# triangulate's quad shape scores are computed lane by lane and must round as
# the scalar rule does: no fused multiply-add contraction (HMESH_NATIVE builds).
# -fno-trapping-math changes no result (it only lets the compiler evaluate
# both sides of a select, so those loops vectorise); -Wno-psabi: the file's
# lambdas on GCC vector types are inlined, no call passes them by value.
set_source_files_properties(src/triangulate.cpp PROPERTIES
                            COMPILE_OPTIONS "$<$<CXX_COMPILER_ID:GNU,Clang>:-ffp-contract=off;-fno-trapping-math>;$<$<CXX_COMPILER_ID:GNU>:-Wno-psabi>")
