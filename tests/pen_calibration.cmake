# The run calibrates the pen itself: with the real tip 1 mm off its drawing (and the scenario's
# default sigma on top), the pivot stage recovers it and the run meets its bounds; the same cell
# run with the drawing's tip misses them (what the stage is for).
file(REMOVE_RECURSE ${OUT})
# Runs the default scenario with the tip 1 mm off and ARGN; the exit must be `want`; sets
# `tip_err` and `rms` from the report.
function(run_with_tip_error name want)
  execute_process(COMMAND ${EXE} run ${SCENARIO} --out ${OUT}/${name}
                          --set "cell.errors.pen_tip.xyz_mm=[1,0,0]" ${ARGN}
                  RESULT_VARIABLE rc ERROR_VARIABLE e)
  if(NOT rc EQUAL want)
    message(FATAL_ERROR "${name}: exit ${rc}, expected ${want}\n${e}")
  endif()
  file(READ ${OUT}/${name}/report.json j)
  string(JSON t GET "${j}" metrics calibration pen_tip_error_mm)
  string(JSON r GET "${j}" metrics calibration pen_rms_mm)
  set(tip_err ${t} PARENT_SCOPE)
  set(rms ${r} PARENT_SCOPE)
endfunction()
run_with_tip_error(calibrated 0)
# The pivot's samples scatter by the tracker's noise (< 0.06 mm per body pose) and the fit
# averages ~900 of them: the tip is known to well under 0.1 mm.
if(tip_err GREATER 0.1)
  message(FATAL_ERROR "the calibrated tip is ${tip_err} mm from the real one (pivot rms ${rms} mm)")
endif()
message("pivot calibration: tip ${tip_err} mm from the real one, residual ${rms} mm RMS")
run_with_tip_error(drawing 1 --set "calibration.pen.tip_mm=[0,0,-150]")
message("with the drawing's tip: ${tip_err} mm off, bounds missed")
