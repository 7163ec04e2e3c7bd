find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

add_library(hmesh_test_support STATIC support/shapes.cpp support/test_util.cpp)
target_include_directories(hmesh_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hmesh_test_support PUBLIC hmesh::kernel GTest::gtest
                      PRIVATE hmesh_warnings)
target_compile_definitions(hmesh_test_support PUBLIC
  HMESH_DATA_DIR="${HMESH_DATA_DIR}"
  HMESH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  HMESH_BINARY_DIR="${PROJECT_BINARY_DIR}")

# One executable per feature file, so a slow or crashing file is isolated.
function(hmesh_test name)
  if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
    return()  # a feature whose tests have not landed yet
  endif()
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE hmesh_test_support GTest::gtest_main hmesh_warnings ${ARGN})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

hmesh_test(test_ids_attributes)
hmesh_test(test_build)
hmesh_test(test_manifold)
hmesh_test(test_measures)
hmesh_test(test_cleanup)
hmesh_test(test_edit)
hmesh_test(test_stitch)
hmesh_test(test_io_formats)
hmesh_test(test_io_bad)
hmesh_test(test_io_roundtrip)
find_package(nlohmann_json 3 CONFIG REQUIRED)
hmesh_test(test_properties nlohmann_json::nlohmann_json)
hmesh_test(test_reference nlohmann_json::nlohmann_json)
hmesh_test(test_operations)
hmesh_test(test_determinism)
hmesh_test(test_smooth hmesh::parallel nlohmann_json::nlohmann_json)
hmesh_test(test_subdivide hmesh::parallel nlohmann_json::nlohmann_json)
hmesh_test(test_subdivide_more hmesh::parallel nlohmann_json::nlohmann_json)
# repair, triangulation, face loops, Delaunay (issue 4, first half)
hmesh_test(test_triangulate hmesh::parallel nlohmann_json::nlohmann_json)
hmesh_test(test_triangulate_walks hmesh::parallel)
hmesh_test(test_repair hmesh::parallel nlohmann_json::nlohmann_json)
hmesh_test(test_face_loops hmesh::parallel)
hmesh_test(test_delaunay hmesh::parallel)
hmesh_test(test_volume hmesh::volume)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cli.cmake)
  include(cli.cmake)  # the hmesh command's tests and the install/consumer test
endif()

# perf/compare and perf/dashboard (the perf tools, not the benchmarks).
include(perf_tools.cmake)
# accel (issue 5)
if(TARGET hmesh_accel)
  hmesh_test(test_distance hmesh::accel)
  # (Its public headers' compile-alone check is in headers.cmake.)
  if(TARGET hmesh_cli)
    foreach(case text npy bad_points usage replace)
      add_test(NAME cli_distance_${case}
               COMMAND ${CMAKE_COMMAND} -DHMESH=$<TARGET_FILE:hmesh_cli> -DCASE=${case}
                       -DSAMPLE=${PROJECT_SOURCE_DIR}/data/sample/gel-torus.obj
                       -DPOINTS=${CMAKE_CURRENT_SOURCE_DIR}/distance_data
                       -DWORK=${CMAKE_CURRENT_BINARY_DIR}/distance_work
                       -P ${CMAKE_CURRENT_SOURCE_DIR}/distance_cli_test.cmake)
      set_tests_properties(cli_distance_${case} PROPERTIES LABELS cli TIMEOUT 120)
    endforeach()
  endif()
endif()
# Edge flips, quadric simplification, edge refinement (issue 4, second half).
hmesh_test(test_flips hmesh::parallel)
hmesh_test(test_simplify hmesh::parallel nlohmann_json::nlohmann_json)

# issue 7 (batch speed): the measures' serial fast path and area_and_volume
hmesh_test(test_measures_fast)

# issue 4 (quadric_simplify speed): the patch phase
hmesh_test(test_simplify_patches hmesh::parallel)

# issue 7 (batch speed): loads, batch operations and saves give the same bits
# for any thread count on both sides of the kernel's serial threshold
hmesh_test(test_io_threads)
hmesh_test(test_io_format_double)

# issue 4 (quadric_simplify speed, sixth pass): the placement's singular solve
hmesh_test(test_simplify_place hmesh::parallel)

# issue 4 (triangulate speed, eighth pass): the connectivity arrays' vector
# type and growth by moving pages
hmesh_test(test_pod_vector hmesh::parallel TBB::tbb)
