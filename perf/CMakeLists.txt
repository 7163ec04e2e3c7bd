# Google Benchmark suite (added by the top-level CMakeLists.txt when
# find_package(benchmark CONFIG) succeeds). Run it through perf/run.
add_executable(hmesh_bench
  bench_kernel.cpp
  bench_parallel.cpp
  perf_support.cpp
)
target_link_libraries(hmesh_bench PRIVATE hmesh::kernel hmesh::parallel benchmark::benchmark
                      $<BUILD_INTERFACE:hmesh_warnings>)
# The real meshes; benchmarks on them skip with a message where it is absent.
target_compile_definitions(hmesh_bench PRIVATE HMESH_DATA_DIR="${HMESH_DATA_DIR}")

# The volume component's benchmarks, next to OpenVDB's own tools (so this
# binary links OpenVDB too; FindOpenVDB.cmake as in volume/CMakeLists.txt).
list(APPEND CMAKE_MODULE_PATH "${HMESH_OPENVDB_MODULE_DIR}")
find_package(OpenVDB REQUIRED)
target_sources(hmesh_bench PRIVATE bench_volume.cpp)
target_link_libraries(hmesh_bench PRIVATE hmesh::volume OpenVDB::openvdb)
