# What the script tests (cli_test, batch_test, distance_cli_test,
# volume_cli_test, perf_tools_test: `cmake -P`, one CASE per ctest test) share.
# Each includes this file first:
#   include("${CMAKE_CURRENT_LIST_DIR}/script_common.cmake")

# script_setup(<script name> <required -D variables>...): a FATAL_ERROR naming
# the first one missing, then `work` = a fresh, empty ${WORK}/${CASE}.
macro(script_setup name)
  foreach(_required ${ARGN})
    if(NOT DEFINED ${_required})
      message(FATAL_ERROR "${name}: -D${_required}=... missing")
    endif()
  endforeach()
  set(work "${WORK}/${CASE}")
  file(REMOVE_RECURSE "${work}")
  file(MAKE_DIRECTORY "${work}")
endmacro()

# fail(<text pieces>...): the test fails with the pieces joined.
function(fail)
  string(JOIN "" msg ${ARGN})
  message(FATAL_ERROR "${msg}")
endfunction()

# run(<expected exit code> args...): runs ${HMESH} args, sets out, err, rc, and
# fails unless it exits with the expected code. run_env (a list of VAR=value)
# is added to its environment; run_timeout (seconds, default 120) bounds it.
macro(run expected)
  if(NOT DEFINED run_timeout)
    set(run_timeout 120)
  endif()
  if(run_env)
    set(_launch ${CMAKE_COMMAND} -E env ${run_env})
  else()
    set(_launch "")
  endif()
  execute_process(COMMAND ${_launch} "${HMESH}" ${ARGN}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err
                  TIMEOUT ${run_timeout})
  if(NOT "${rc}" STREQUAL "${expected}")
    string(REPLACE ";" " " _cmdline "${ARGN}")
    fail("hmesh ${_cmdline}: exit ${rc}, expected ${expected}\nstdout:\n${out}\nstderr:\n${err}")
  endif()
endmacro()

# Functions, not macros: a macro would re-parse the text (backslashes).
function(expect_contains haystack needle what)
  string(FIND "${haystack}" "${needle}" pos)
  if(pos EQUAL -1)
    fail("${what} does not contain '${needle}':\n${haystack}")
  endif()
endfunction()

# expect_one_error_line(<stderr text> [needle]): exactly one line, starting
# with "hmesh: " (and mentioning needle, where given).
function(expect_one_error_line text)
  string(REGEX REPLACE "\n$" "" body "${text}")
  if(body STREQUAL "" OR body MATCHES "\n")
    fail("stderr should be exactly one line, got:\n${text}")
  endif()
  if(NOT body MATCHES "^hmesh: ")
    fail("stderr should start with 'hmesh: ', got:\n${text}")
  endif()
  if(ARGC GREATER 1)
    string(FIND "${body}" "${ARGV1}" pos)
    if(pos EQUAL -1)
      fail("error line does not mention '${ARGV1}': ${body}")
    endif()
  endif()
endfunction()
