# Tests of perf/compare and perf/dashboard (tests/perf_tools_test.cmake runs
# one case per test) on the hand-made JSON files in tests/perf_fixtures/.
# Included from tests/CMakeLists.txt. dashboard_render needs headless Chromium
# (Debian package chromium, installed by scripts/deps) and fails without it.
find_program(HMESH_CHROMIUM NAMES chromium chromium-browser
             DOC "Chromium for the dashboard's headless-browser test")
foreach(case compare_same compare_regression compare_threshold compare_aggregates
             compare_rerun compare_bad compare_usage check_decision dashboard_render
             dashboard_bad)
  add_test(NAME perf_tools_${case}
           COMMAND ${CMAKE_COMMAND}
                   -DCASE=${case}
                   -DPERF_DIR=${PROJECT_SOURCE_DIR}/perf
                   -DFIXTURES=${CMAKE_CURRENT_SOURCE_DIR}/perf_fixtures
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/perf_tools_work
                   -DCHROMIUM=${HMESH_CHROMIUM}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/perf_tools_test.cmake)
  set_tests_properties(perf_tools_${case} PROPERTIES LABELS perf_tools TIMEOUT 120)
endforeach()
