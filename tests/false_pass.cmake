# Never a false pass: runs that cannot complete are exit 2 with a report that does not pass,
# and a failed run leaves nothing of an earlier one that looks like a verdict or a program.
file(REMOVE_RECURSE ${OUT})
# An earlier, passing run's outputs in the folder (a given path: the quickest passing run).
execute_process(COMMAND ${EXE} run ${SRC}/scenarios/two_segment_test_path.yaml --out ${OUT}/run
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT EXISTS ${OUT}/run/TT_FINAL.JBI)
  message(FATAL_ERROR "the passing run: exit ${rc}\n${err}")
endif()
file(WRITE ${OUT}/run/mine.txt "a user's file")
# The robot controller cannot be reached: the run fails in the stage that connects it.
execute_process(COMMAND ${EXE} run ${SRC}/scenarios/two_segment_test_path.yaml --out ${OUT}/run
                        --set "devices.robot={driver: motoros, motion_port: 9, state_port: 9, timeout_s: 0.5}"
                RESULT_VARIABLE rc ERROR_VARIABLE err)
message("${err}")
if(NOT rc EQUAL 2 OR NOT err MATCHES "run stopped in stage 'connect robot'")
  message(FATAL_ERROR "unreachable controller: exit ${rc} (expected 2), stage not named")
endif()
file(READ ${OUT}/run/report.json j)
string(JSON pass GET "${j}" pass)
string(JSON stage GET "${j}" failed_stage)
if(pass OR NOT stage STREQUAL "connect robot")
  message(FATAL_ERROR "report.json: pass ${pass}, failed_stage '${stage}'")
endif()
foreach(f TT_FINAL.JBI TT_FINAL.csv TT_TEST.JBI TT_TEST.csv executed_corrected.ply)
  if(EXISTS ${OUT}/run/${f})
    message(FATAL_ERROR "the failed run left the earlier run's ${f}")
  endif()
endforeach()
if(NOT EXISTS ${OUT}/run/mine.txt)
  message(FATAL_ERROR "the run removed a file it did not write")
endif()
# The calibration entry: an unreachable controller is exit 2 and no calibration file.
execute_process(COMMAND ${EXE} calibrate robot ${SRC}/scenarios/default.yaml --out ${OUT}/cal.yaml
                        --set "devices.robot={driver: motoros, motion_port: 9, state_port: 9, timeout_s: 0.5}"
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 2 OR NOT err MATCHES "Connection refused" OR EXISTS ${OUT}/cal.yaml)
  message(FATAL_ERROR "calibrate robot, unreachable controller: exit ${rc}\n${err}")
endif()
# A config error before any run: the earlier report is gone all the same.
file(WRITE ${OUT}/run/report.json "{\"pass\": true}")
execute_process(COMMAND ${EXE} run ${SRC}/scenarios/default.yaml --out ${OUT}/run
                        --set pipeline.resample_mm=-5 RESULT_VARIABLE rc)
if(NOT rc EQUAL 2 OR EXISTS ${OUT}/run/report.json)
  message(FATAL_ERROR "a bad config: exit ${rc}, or an earlier report left in place")
endif()
# ... also in the scenario's default folder out/<name> (no --out).
file(WRITE ${OUT}/cwd2/out/valid/report.json "{\"pass\": true}")
file(WRITE ${OUT}/cwd2/out/valid/TT_FINAL.JBI "/JOB")
execute_process(COMMAND ${EXE} run ${SRC}/tests/data/valid.yaml --set pipeline.resample_mm=-5
                WORKING_DIRECTORY ${OUT}/cwd2 RESULT_VARIABLE rc)
if(NOT rc EQUAL 2 OR EXISTS ${OUT}/cwd2/out/valid/report.json
   OR EXISTS ${OUT}/cwd2/out/valid/TT_FINAL.JBI)
  message(FATAL_ERROR "a bad config (default folder): exit ${rc}, or an earlier report left")
endif()
# A name is a name: nothing is written outside out/.
execute_process(COMMAND ${EXE} check ${SRC}/scenarios/default.yaml --set name=../escaped
                RESULT_VARIABLE rc OUTPUT_VARIABLE out)
if(NOT rc EQUAL 2 OR NOT out MATCHES "name: expected a name")
  message(FATAL_ERROR "check accepted name ../escaped: exit ${rc}\n${out}")
endif()
file(MAKE_DIRECTORY ${OUT}/cwd/sub)
execute_process(COMMAND ${EXE} run ${SRC}/scenarios/default.yaml --set name=../../escaped
                WORKING_DIRECTORY ${OUT}/cwd/sub RESULT_VARIABLE rc)
if(NOT rc EQUAL 2 OR EXISTS ${OUT}/escaped OR EXISTS ${OUT}/cwd/escaped)
  message(FATAL_ERROR "run with name ../../escaped: exit ${rc}, or it wrote outside out/")
endif()
message("no false pass, no stale outputs, no path in a name")
