# `calibrate all` writes one cell calibration file; a run that reads it (calibration.file) makes
# no calibration stage of its own and still meets its bounds; a scenario that gives a
# calibration the file also has is refused (exit 2 naming both).
file(REMOVE_RECURSE ${OUT})
execute_process(COMMAND ${EXE} calibrate all ${SCENARIO} --out ${OUT}/cell.yaml
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "calibrate all: exit ${rc}\n${out}${err}")
endif()
message("${out}")
foreach(section robot tool scanner pen)
  string(FIND "${out}" "\n${section}:\n" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "the cell calibration has no ${section} section")
  endif()
endforeach()
execute_process(COMMAND ${EXE} run ${SCENARIO} --out ${OUT}/run
                        --set "calibration.file=${OUT}/cell.yaml"
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the run with the cell calibration: exit ${rc}\n${err}")
endif()
file(READ ${OUT}/run/report.json j)
foreach(stage "robot calibration" "tool calibration" "scanner calibration" "pen calibration")
  string(FIND "${j}" "\"${stage}\"" at)
  if(NOT at EQUAL -1)
    message(FATAL_ERROR "the run made the ${stage} although the file gives it")
  endif()
endforeach()
execute_process(COMMAND ${EXE} run ${SCENARIO} --out ${OUT}/clash
                        --set "calibration.file=${OUT}/cell.yaml"
                        --set "calibration.pen.tip_mm=[0,0,-150]"
                RESULT_VARIABLE rc ERROR_VARIABLE err)
string(FIND "${err}" "has the pen calibration and the scenario gives it too" at)
if(NOT rc EQUAL 2 OR at EQUAL -1)
  message(FATAL_ERROR "a pen tip in both the file and the scenario: exit ${rc}\n${err}")
endif()
