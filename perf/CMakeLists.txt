# Google Benchmark suite (added by the top-level CMakeLists.txt when
# find_package(benchmark CONFIG) succeeds). Run it through perf/run.
add_executable(hmesh_bench
  bench_kernel.cpp
  bench_parallel.cpp
  perf_support.cpp
  bench_repair.cpp  # triangulation, repair, face loops, Delaunay (issue 4, first half)
)
target_link_libraries(hmesh_bench PRIVATE hmesh::kernel hmesh::parallel benchmark::benchmark
                      $<BUILD_INTERFACE:hmesh_warnings>)
# The real meshes; benchmarks on them skip with a message where it is absent.
target_compile_definitions(hmesh_bench PRIVATE HMESH_DATA_DIR="${HMESH_DATA_DIR}")

# In-process reference for the cost of `hmesh batch` (perf/batch_speed): the
# same load / operations / save (and info summaries) as the command, through
# the command's own sources, in one process.
if(TARGET hmesh_cli)
  find_package(nlohmann_json 3 CONFIG REQUIRED)
  add_executable(hmesh_batch_reference
    batch_reference.cpp
    ${PROJECT_SOURCE_DIR}/cli/src/common.cpp
    ${PROJECT_SOURCE_DIR}/cli/src/info.cpp
    ${PROJECT_SOURCE_DIR}/cli/src/registry.cpp
  )
  target_include_directories(hmesh_batch_reference PRIVATE ${PROJECT_SOURCE_DIR}/cli/src)
  target_link_libraries(hmesh_batch_reference PRIVATE hmesh::hmesh hmesh::kernel
                        nlohmann_json::nlohmann_json $<BUILD_INTERFACE:hmesh_warnings>)
endif()
# accel (issue 5): MeshDistance benchmarks; Embree directly for the bare
# rtcPointQuery loop they are compared with.
if(TARGET hmesh_accel)
  find_package(embree 3 CONFIG REQUIRED)  # imported targets are per directory
  target_sources(hmesh_bench PRIVATE bench_accel.cpp)
  target_link_libraries(hmesh_bench PRIVATE hmesh::accel embree TBB::tbb)
endif()
# The volume component's benchmarks, next to OpenVDB's own tools (so this
# binary links OpenVDB too; FindOpenVDB.cmake as in volume/CMakeLists.txt).
list(APPEND CMAKE_MODULE_PATH "${HMESH_OPENVDB_MODULE_DIR}")
find_package(OpenVDB REQUIRED)
target_sources(hmesh_bench PRIVATE bench_volume.cpp)
target_link_libraries(hmesh_bench PRIVATE hmesh::volume OpenVDB::openvdb)
# Edge flips, quadric simplification, edge refinement (issue 4, second half).
target_sources(hmesh_bench PRIVATE bench_simplify.cpp)
# What hmesh batch adds per item on small meshes: summarize() (issue 7).
target_sources(hmesh_bench PRIVATE bench_batch.cpp)
# The machine's own 1 / 2-thread memory ceiling, for reading the speed-ups.
target_sources(hmesh_bench PRIVATE bench_machine.cpp)
# The fresh-memory floor under triangulate's growth (issue 4; not in the smoke set).
target_sources(hmesh_bench PRIVATE bench_first_touch.cpp)
# quadric_simplify's phases, counts, output hash and Hausdorff distance on the
# armadillo's Loop subdivisions (issue 4; a measuring tool, not a benchmark).
add_executable(hmesh_simplify_probe simplify_probe.cpp)
target_link_libraries(hmesh_simplify_probe PRIVATE hmesh::kernel hmesh::parallel $<BUILD_INTERFACE:hmesh_warnings>)
target_compile_definitions(hmesh_simplify_probe PRIVATE HMESH_DATA_DIR="${HMESH_DATA_DIR}")
# triangulate's wall / CPU per call and output hash (issue 4; a measuring tool).
add_executable(hmesh_triangulate_probe triangulate_probe.cpp)
target_link_libraries(hmesh_triangulate_probe PRIVATE hmesh::kernel hmesh::parallel $<BUILD_INTERFACE:hmesh_warnings>)
target_compile_definitions(hmesh_triangulate_probe PRIVATE HMESH_DATA_DIR="${HMESH_DATA_DIR}")
