# Tests of the hmesh command (tests/cli_test.cmake runs one case per test), the
# install + find_package consumer test, and the headers-compile-alone check.
# Included from tests/CMakeLists.txt.

if(TARGET hmesh_cli)
  set(HMESH_CLI_SAMPLE "${PROJECT_SOURCE_DIR}/data/sample/gel-torus.obj")
  set(HMESH_CLI_WORK "${CMAKE_CURRENT_BINARY_DIR}/cli_work")
  foreach(case info_json info_open_mesh info_text threads convert_roundtrip process_flip
               process_pipeline process_failure ops bad_op usage missing_file bad_garbage
               bad_corpus)
    add_test(NAME cli_${case}
             COMMAND ${CMAKE_COMMAND}
                     -DHMESH=$<TARGET_FILE:hmesh_cli>
                     -DCASE=${case}
                     -DSAMPLE=${HMESH_CLI_SAMPLE}
                     -DDATA_DIR=${HMESH_DATA_DIR}
                     -DWORK=${HMESH_CLI_WORK}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.cmake)
    set_tests_properties(cli_${case} PROPERTIES LABELS cli TIMEOUT 300)
  endforeach()
  # These two need the shared data and report "SKIP:" where it is absent.
  set_tests_properties(cli_bad_garbage cli_bad_corpus PROPERTIES SKIP_REGULAR_EXPRESSION "SKIP: ")

  # hmesh batch (tests/batch_test.cmake).
  foreach(case mixed all_ok text shard resume jobs timeout signal crash usage pool
               summary_threads)  # issue 7: summaries independent of --threads
    add_test(NAME cli_batch_${case}
             COMMAND ${CMAKE_COMMAND}
                     -DHMESH=$<TARGET_FILE:hmesh_cli>
                     -DCASE=${case}
                     -DSAMPLE=${HMESH_CLI_SAMPLE}
                     -DDATA_DIR=${HMESH_DATA_DIR}
                     -DWORK=${CMAKE_CURRENT_BINARY_DIR}/batch_work
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/batch_test.cmake)
    set_tests_properties(cli_batch_${case} PROPERTIES LABELS "cli;batch" TIMEOUT 120
                         SKIP_REGULAR_EXPRESSION "SKIP: ")
  endforeach()
  # The crash case kills a worker with SIGSEGV on purpose: under
  # AddressSanitizer the worker must die by that signal, not exit through
  # ASan's own SEGV handler.
  if(HMESH_SANITIZE)
    set_tests_properties(cli_batch_crash PROPERTIES ENVIRONMENT
                         "ASAN_OPTIONS=handle_segv=0:detect_leaks=1:abort_on_error=1")
  endif()
endif()

include(${CMAKE_CURRENT_LIST_DIR}/install.cmake)
include(${CMAKE_CURRENT_LIST_DIR}/headers.cmake)

# hmesh isocontour / level-set (tests/volume_cli_test.cmake).
if(TARGET hmesh_cli)
  foreach(case raw level_set bad_volumes usage)
    add_test(NAME cli_volume_${case}
             COMMAND ${CMAKE_COMMAND}
                     -DHMESH=$<TARGET_FILE:hmesh_cli>
                     -DCASE=${case}
                     -DSAMPLE=${PROJECT_SOURCE_DIR}/data/sample/gel-torus.obj
                     -DDATA_DIR=${HMESH_DATA_DIR}
                     -DWORK=${CMAKE_CURRENT_BINARY_DIR}/volume_cli_work
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/volume_cli_test.cmake)
    set_tests_properties(cli_volume_${case} PROPERTIES LABELS cli TIMEOUT 300
                         SKIP_REGULAR_EXPRESSION "SKIP: ")
  endforeach()
endif()

# issue 7 (start-up): only distance, isocontour and level-set load OpenVDB and
# Embree, through hmesh_cli_module.so (tests/cli_test.cmake, case lazy_module).
if(TARGET hmesh_cli)
  add_test(NAME cli_lazy_module
           COMMAND ${CMAKE_COMMAND} -DHMESH=$<TARGET_FILE:hmesh_cli> -DCASE=lazy_module
                   -DSAMPLE=${PROJECT_SOURCE_DIR}/data/sample/gel-torus.obj
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_work
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.cmake)
  set_tests_properties(cli_lazy_module PROPERTIES LABELS cli TIMEOUT 120)
endif()
