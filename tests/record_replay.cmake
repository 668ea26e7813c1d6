# `tracetwin run --record` then `run --replay`: the replay's report metrics equal the recorded
# run's exactly; a cut recording is an error (exit 2) that names the file.
file(REMOVE_RECURSE ${OUT})
# The exit codes are compared: the wall-time bound (compute_seconds, which a loaded machine can
# miss on one run and not the other) is lifted; the replay carries the recording's overrides.
execute_process(COMMAND ${EXE} run ${SCENARIO} --record ${OUT}/rec --out ${OUT}/recorded
                        --set expect.compute_seconds=600
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT (rc EQUAL 0 OR rc EQUAL 1))
  message(FATAL_ERROR "recording run: exit ${rc}\n${err}")
endif()
execute_process(COMMAND ${EXE} run --replay ${OUT}/rec --out ${OUT}/replayed
                RESULT_VARIABLE rc2 ERROR_VARIABLE err2)
if(NOT rc2 EQUAL rc)
  message(FATAL_ERROR "replay: exit ${rc2}, the recorded run exited ${rc}\n${err2}")
endif()
file(READ ${OUT}/recorded/report.json a)
file(READ ${OUT}/replayed/report.json b)
string(JSON ma GET "${a}" metrics)
string(JSON mb GET "${b}" metrics)
if(NOT ma STREQUAL mb)
  message(FATAL_ERROR "the replay's metrics differ from the recorded run's:\n${ma}\n---\n${mb}")
endif()
string(JSON sa GET "${a}" simulated_seconds)
string(JSON sb GET "${b}" simulated_seconds)
if(NOT sa STREQUAL sb)
  message(FATAL_ERROR "simulated_seconds differ: ${sa} vs ${sb}")
endif()
message("replay reproduces the recorded metrics exactly (simulated ${sa} s)")
# Cut the tracker stream in half: the replay must stop with an error naming the file.
file(SIZE ${OUT}/rec/tracker.rec size)
math(EXPR half "${size} / 2")
file(COPY ${OUT}/rec/ DESTINATION ${OUT}/cut)
execute_process(COMMAND truncate -s ${half} ${OUT}/cut/tracker.rec RESULT_VARIABLE trc)
if(NOT trc EQUAL 0)
  message(FATAL_ERROR "truncate failed")
endif()
execute_process(COMMAND ${EXE} run --replay ${OUT}/cut --out ${OUT}/cut_out
                RESULT_VARIABLE rc3 ERROR_VARIABLE err3)
if(NOT rc3 EQUAL 2 OR NOT err3 MATCHES "tracker.rec is truncated")
  message(FATAL_ERROR "a cut recording: exit ${rc3} (expected 2) and\n${err3}")
endif()
message("a cut recording stops the replay with: ${err3}")
