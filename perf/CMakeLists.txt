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
# Edge flips, quadric simplification, edge refinement (issue 4, second half).
target_sources(hmesh_bench PRIVATE bench_simplify.cpp)
