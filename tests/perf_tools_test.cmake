# Tests of perf/compare and perf/dashboard on the hand-made Google Benchmark
# JSON files in tests/perf_fixtures/, run as
#   cmake -DCASE=<case> -DPERF_DIR=<repo>/perf -DFIXTURES=<dir> -DWORK=<dir>
#         [-DCHROMIUM=<browser>] -P perf_tools_test.cmake
# One CASE per ctest test (see perf_tools.cmake). The dashboard_render case
# renders the page in headless Chromium and fails (never skips) without it.
#
# Fixtures: base.json (commit a, 2026-01-01), reps.json (commit b, 01-02,
# repetitions + aggregates), slower.json (commit c, 01-03: BM_a at 1 thread 2x
# slower than base), rerun.json (commit c again, BM_a back to 11.2 ms),
# busy.json (commit d: everything 2.5x base, BM_b 10x, as on a busy machine),
# full.json (another mode), bad_*.json (broken in one way each).
cmake_minimum_required(VERSION 3.22)

include("${CMAKE_CURRENT_LIST_DIR}/script_common.cmake")
script_setup(perf_tools_test.cmake CASE PERF_DIR FIXTURES WORK)
set(F "${FIXTURES}")

# run(<expected exit code> tool args...): runs perf/<tool>, sets out, err, rc
# (script_common's run() runs hmesh; these tests run the perf scripts).
macro(run expected tool)
  execute_process(COMMAND "${PERF_DIR}/${tool}" ${ARGN}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err
                  TIMEOUT 60)
  if(NOT "${rc}" STREQUAL "${expected}")
    string(REPLACE ";" " " cmdline "${ARGN}")
    fail("perf/${tool} ${cmdline}: exit ${rc}, expected ${expected}\nstdout:\n${out}\nstderr:\n${err}")
  endif()
endmacro()

function(expect_not_contains haystack needle what)
  string(FIND "${haystack}" "${needle}" pos)
  if(NOT pos EQUAL -1)
    fail("${what} contains '${needle}':\n${haystack}")
  endif()
endfunction()

function(expect_match haystack regex what)
  if(NOT haystack MATCHES "${regex}")
    fail("${what} does not match '${regex}':\n${haystack}")
  endif()
endfunction()

# count(<var> <haystack> <regex>): number of non-overlapping matches.
function(count var haystack regex)
  string(REGEX MATCHALL "${regex}" m "${haystack}")
  list(LENGTH m n)
  set(${var} ${n} PARENT_SCOPE)
endfunction()

set(row_a1 "BM_a/threads:1/mesh:0/real_time")

if(CASE STREQUAL "compare_same")
  run(0 compare "${F}/base.json" "${F}/base.json")
  expect_match("${out}" "BM_a/threads:1/mesh:0/real_time +10.0 ms +10.0 ms +1.00\n" "same-file table")
  expect_contains("${out}" "4 compared: 0 regressions" "summary")
  expect_contains("${out}" "skipped in both: mesh 1 not available" "skipped benchmark")

elseif(CASE STREQUAL "compare_regression")
  run(1 compare "${F}/base.json" "${F}/slower.json")
  expect_match("${out}" "BM_a/threads:1/mesh:0/real_time +10.0 ms +20.0 ms +2.00 +REGRESSION" "2x row")
  # Units are converted: 6 ms vs 6500 us, 100 us vs 110 us; not regressions.
  expect_match("${out}" "BM_a/threads:2/mesh:0/real_time +6.00 ms +6.50 ms +1.08\n" "us vs ms row")
  expect_match("${out}" "BM_b/threads:1/mesh:0/manual_time +100 us +110 us +1.10\n" "us row")
  expect_match("${out}" "BM_new/threads:1/mesh:0/real_time +3.00 ms +only in new" "new benchmark")
  expect_match("${out}" "BM_gone/threads:1/mesh:0/real_time +2.50 s +only in old" "removed benchmark")
  expect_contains("${out}" "3 compared: 1 regressions (> 1.25x), 0 faster; 1 only in new, 1 only in old, 1 skipped"
                  "summary")
  expect_contains("${err}" "1 benchmark(s) slower than 1.25x" "stderr")
  # The other way round it is faster, exit 0.
  run(0 compare "${F}/slower.json" "${F}/base.json")
  expect_match("${out}" "BM_a/threads:1/mesh:0/real_time +20.0 ms +10.0 ms +0.50 +faster" "reverse")
  # --regressions-out lists exactly the regressed names.
  run(1 compare "${F}/base.json" "${F}/slower.json" --regressions-out "${work}/slow.txt")
  file(READ "${work}/slow.txt" slow)
  if(NOT slow STREQUAL "${row_a1}\n")
    fail("--regressions-out wrote '${slow}'")
  endif()

elseif(CASE STREQUAL "compare_threshold")
  run(0 compare "${F}/base.json" "${F}/slower.json" --threshold 3)
  expect_contains("${out}" "0 regressions (> 3x)" "summary at 3x")
  run(1 compare "${F}/base.json" "${F}/slower.json" --threshold=1.99)
  run(0 compare "${F}/base.json" "${F}/slower.json" --threshold 2.01)
  # A noise floor above both times: reported, not a regression.
  run(0 compare "${F}/base.json" "${F}/slower.json" --min-ms 25)
  expect_match("${out}" "${row_a1} +10.0 ms +20.0 ms +2.00 +slower, below the 25 ms floor" "floor row")
  run(1 compare "${F}/base.json" "${F}/slower.json" --min-ms 15)
  # --filter restricts the comparison.
  run(0 compare "${F}/base.json" "${F}/slower.json" --filter "threads:2")
  expect_contains("${out}" "1 compared: 0 regressions" "filtered summary")
  expect_not_contains("${out}" "BM_b" "filtered table")
  run(2 compare "${F}/base.json" "${F}/slower.json" --filter "^nothing$")
  expect_contains("${err}" "no benchmarks to compare (the filter matches none)" "empty filter")

elseif(CASE STREQUAL "compare_aggregates")
  # reps.json: BM_a at 1 thread has repetitions 10, 11, 50 ms and aggregates
  # mean 23.7, median 11 -> the median counts (a mean would be a 2.37x regression).
  # At 2 threads repetitions 6, 30, 7 without aggregates -> their median, 7.
  run(0 compare "${F}/base.json" "${F}/reps.json")
  expect_match("${out}" "${row_a1} +10.0 ms +11.0 ms +1.10\n" "median aggregate")
  expect_match("${out}" "BM_a/threads:2/mesh:0/real_time +6.00 ms +7.00 ms +1.17\n" "median of repetitions")
  expect_contains("${out}" "2 compared: 0 regressions" "summary")
  expect_contains("${out}" "+dirty" "dirty flag")

elseif(CASE STREQUAL "compare_rerun")
  # Several new files: the fastest run of each benchmark counts.
  run(0 compare "${F}/base.json" "${F}/slower.json" "${F}/rerun.json")
  expect_contains("${out}" "the fastest of the 2 new runs" "header")
  expect_match("${out}" "${row_a1} +10.0 ms +11.2 ms +1.12\n" "rerun row")
  expect_match("${out}" "BM_new/threads:1/mesh:0/real_time +3.00 ms +only in new" "kept from the first run")

elseif(CASE STREQUAL "compare_bad")
  foreach(pair "bad_syntax.json|bad_syntax.json:3:1: not valid JSON"
               "bad_shape.json|not Google Benchmark JSON (no \"benchmarks\" list)"
               "bad_time.json|benchmarks[0]: real_time must be a finite non-negative number, got 'fast'"
               "bad_unit.json|benchmarks[0]: unknown time_unit 'fortnights'"
               "bad_binary.json|not UTF-8 text"
               "missing.json|missing.json: cannot read: No such file or directory")
    string(REPLACE "|" ";" pair "${pair}")
    list(GET pair 0 file)
    list(GET pair 1 reason)
    run(2 compare "${F}/base.json" "${F}/${file}")
    expect_contains("${err}" "perf/compare: " "stderr for ${file}")
    expect_contains("${err}" "${reason}" "stderr for ${file}")
    expect_not_contains("${err}" "Traceback" "stderr for ${file}")
    run(2 compare "${F}/${file}" "${F}/base.json")
    expect_contains("${err}" "${reason}" "stderr for ${file} as OLD")
  endforeach()

elseif(CASE STREQUAL "compare_usage")
  run(2 compare "${F}/base.json")
  expect_contains("${err}" "perf/compare: the following arguments are required: new" "one file")
  foreach(t 0 -1 nan inf abc)
    run(2 compare "${F}/base.json" "${F}/slower.json" --threshold ${t})
    expect_contains("${err}" "--threshold" "threshold ${t}")
  endforeach()
  run(2 compare "${F}/base.json" "${F}/slower.json" --filter "(")
  expect_contains("${err}" "bad regular expression" "bad regex")
  run(2 compare "${F}/base.json" "${F}/slower.json" --no-such-flag)
  run(0 compare --help)
  expect_contains("${out}" "Exit status" "help")

elseif(CASE STREQUAL "check_decision")
  # perf/check's pass/fail rule on result files (--results: nothing is run).
  # busy.json: every benchmark 2.5x the baseline, BM_b 10x.
  run(1 check --baseline "${F}/base.json" --results "${F}/busy.json" --threshold 2)
  expect_contains("${out}" "4 compared: 4 regressions (> 2x)" "quiet machine: all count")
  # Busy machine: the run's own 2.5x slowdown is divided out; only BM_b stands out.
  run(1 check --baseline "${F}/base.json" --results "${F}/busy.json" --threshold 2 --others-share 0.6)
  expect_contains("${out}" "1 thread(s) 2.50x, 2 thread(s) 2.50x" "slowdown factors")
  expect_match("${out}" "${row_a1} +10.0 ms +25.0 ms +2.50 +slower, busy machine: 1.00x" "normalised row")
  expect_match("${out}" "BM_b/threads:1/mesh:0/manual_time +100 us +1.00 ms +10.00 +REGRESSION" "outlier row")
  expect_contains("${err}" "FAIL: 1 benchmark(s) more than 2x slower than the baseline: BM_b/threads:1/mesh:0/manual_time"
                  "stderr")
  # Below the busy limit (25%) nothing is divided out.
  run(1 check --baseline "${F}/base.json" --results "${F}/busy.json" --threshold 2 --others-share 0.1)
  expect_contains("${out}" "4 regressions" "light load")
  # A short benchmark (baseline under 5 ms) fails only above 1.5x the
  # threshold: BM_b (100 us) at 10x fails at threshold 6 (9x), passes at 7
  # (10.5x), while the 10 ms BM_a at 2.5x still fails at 2.
  run(1 check --baseline "${F}/base.json" --results "${F}/busy.json" --threshold 6)
  expect_contains("${out}" "1 regressions (> 6x)" "short benchmark over 9x")
  run(0 check --baseline "${F}/base.json" --results "${F}/busy.json" --threshold 7)
  expect_match("${out}" "BM_b/threads:1/mesh:0/manual_time +100 us +1.00 ms +10.00 +slower, short benchmark" "short row")
  expect_contains("${out}" "1 slower below the floor" "short benchmark within 10.5x")
  # At 3x: a benchmark missing from the baseline is listed, not failed.
  run(0 check --baseline "${F}/base.json" --results "${F}/slower.json")
  expect_contains("${out}" "1 benchmark(s) not in the baseline (not checked)" "new benchmark")
  expect_contains("${out}" "perf/check: pass" "pass line")
  run(2 check --baseline "${F}/bad_syntax.json" --results "${F}/slower.json")
  expect_contains("${err}" "baseline: " "bad baseline")
  expect_contains("${err}" "not valid JSON" "bad baseline")
  run(2 check --baseline "${F}/missing.json" --results "${F}/slower.json")
  expect_contains("${err}" "record one with perf/check --record" "missing baseline")

elseif(CASE STREQUAL "dashboard_render")
  if(NOT CHROMIUM OR NOT EXISTS "${CHROMIUM}")
    fail("headless Chromium not found (CHROMIUM='${CHROMIUM}'): install it with scripts/deps "
         "(Debian package chromium), then re-run cmake")
  endif()
  set(page "${work}/dashboard.html")
  # Given out of order: the page orders runs by commit date.
  run(0 dashboard "${F}/slower.json" "${F}/base.json" "${F}/full.json" "${F}/reps.json" -o "${page}")
  expect_contains("${out}" "4 runs, 6 benchmark families, 1 regression(s) flagged" "summary")
  file(READ "${page}" raw)
  # Self-contained: no external resources; the charts are not in the file,
  # the inline script draws them.
  foreach(bad "<link" " src=" "@import" "url(")
    expect_not_contains("${raw}" "${bad}" "the page")
  endforeach()
  expect_not_contains("${raw}" "<svg" "the page before the script ran")
  # The regression table is static HTML: BM_a at 1 thread went 11 -> 20 ms at commit c.
  expect_match("${raw}" "<tr class=\"regression\"><td><code>cccccccccc</code></td>[^\n]*BM_a/mesh:0/real_time</code></td><td>1</td><td>11.0 ms</td><td>20.0 ms</td><td>1.82&times;</td>"
               "regression row")

  execute_process(
    COMMAND ${CMAKE_COMMAND} -E env "HOME=${work}"
            "${CHROMIUM}" --headless --no-sandbox --disable-gpu --no-first-run
            --no-default-browser-check --disable-extensions --user-data-dir=${work}/profile
            --dump-dom "file://${page}"
    RESULT_VARIABLE crc OUTPUT_VARIABLE dom ERROR_VARIABLE cerr TIMEOUT 90)
  if(NOT crc EQUAL 0)
    fail("chromium exit ${crc}\n${cerr}")
  endif()
  file(WRITE "${work}/dom.html" "${dom}")
  expect_contains("${dom}" "data-status=\"drawn\"" "rendered DOM (script error?)")
  count(n_trend "${dom}" "<svg class=\"trend\"")
  count(n_speed "${dom}" "<svg class=\"speedup\"")
  count(n_red "${dom}" "<circle class=\"point regression\"[^>]*fill=\"#d00000\"")
  count(n_points "${dom}" "<circle class=\"point")
  count(n_lines "${dom}" "<polyline class=\"series\"")
  # Section "smoke, malloc=thp": BM_a (1 and 2 threads), BM_b, BM_gone, BM_skip
  # (never ran: an empty chart), BM_new; section "full, malloc=default": BM_full_only.
  if(NOT n_trend EQUAL 6)
    fail("${n_trend} trend charts drawn, expected 6 (see ${work}/dom.html)")
  endif()
  if(NOT n_speed EQUAL 1)  # only BM_a has 1- and 2-thread runs
    fail("${n_speed} speed-up charts drawn, expected 1")
  endif()
  if(NOT n_red EQUAL 1)
    fail("${n_red} red regression points, expected 1")
  endif()
  # Points: BM_a 3+3, BM_b 2, BM_gone 1, BM_new 1, BM_full_only 1, speed-up 3.
  if(NOT n_points EQUAL 14)
    fail("${n_points} points drawn, expected 14")
  endif()
  # Lines need 2+ points: BM_a x2, BM_b, speed-up.
  if(NOT n_lines EQUAL 4)
    fail("${n_lines} lines drawn, expected 4")
  endif()
  expect_contains("${dom}" "drawn: 6 trend charts, 1 speed-up charts, 1 regressions" "status line")
  expect_match("${dom}" "class=\"card has-regression\" data-benchmark=\"BM_a/mesh:0/real_time\"" "red card")
  # Speed-up at the latest run: 20 ms / 6.5 ms.
  expect_contains("${dom}" "3.08× at the latest run" "speed-up text")
  expect_contains("${dom}" "smoke, malloc=thp — 3 runs, 5 benchmarks" "section header")
  expect_contains("${dom}" "full, malloc=default — 1 run, 1 benchmarks" "second section")

elseif(CASE STREQUAL "dashboard_bad")
  run(2 dashboard "${F}/base.json" "${F}/bad_syntax.json" -o "${work}/d.html")
  expect_contains("${err}" "perf/dashboard: ${F}/bad_syntax.json:3:1: not valid JSON" "bad file")
  if(EXISTS "${work}/d.html")
    fail("a page was written despite the bad input")
  endif()
  run(2 dashboard "${F}/base.json" "${F}/missing.json" -o "${work}/d.html")
  expect_contains("${err}" "cannot read" "missing file")
  run(2 dashboard "${F}/base.json")
  expect_contains("${err}" "-o/--output" "no -o")
  run(2 dashboard "${F}/base.json" -o "${work}/d.html" --threshold 1)
  expect_contains("${err}" "--threshold" "threshold 1")
  run(2 dashboard "${F}/base.json" -o "${work}/no/such/folder/d.html")
  expect_contains("${err}" "cannot write" "unwritable output")
  # Good input still works (one run: no regressions).
  run(0 dashboard "${F}/base.json" -o "${work}/d.html")
  file(READ "${work}/d.html" raw)
  expect_contains("${raw}" "No regressions at the latest run." "one-run page")

else()
  fail("unknown CASE '${CASE}'")
endif()
