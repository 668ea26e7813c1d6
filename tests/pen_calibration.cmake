# The run calibrates the pen itself: with the real tip 1 mm off its drawing (and the scenario's
# default sigma on top), the pivot stage recovers it and the run meets its bounds; the same cell
# run with the drawing's tip misses them (what the stage is for).
file(REMOVE_RECURSE ${OUT})
set(err "cell.errors.pen_tip.xyz_mm=[1,0,0]")
execute_process(COMMAND ${EXE} run ${SCENARIO} --out ${OUT}/calibrated --set ${err}
                RESULT_VARIABLE rc ERROR_VARIABLE e)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "calibrated pen: exit ${rc}\n${e}")
endif()
file(READ ${OUT}/calibrated/report.json j)
string(JSON tip_err GET "${j}" metrics calibration pen_tip_error_mm)
string(JSON rms GET "${j}" metrics calibration pen_rms_mm)
# The pivot's samples scatter by the tracker's noise (< 0.06 mm per body pose) and the fit
# averages ~900 of them: the tip is known to well under 0.1 mm.
if(tip_err GREATER 0.1)
  message(FATAL_ERROR "the calibrated tip is ${tip_err} mm from the real one (pivot rms ${rms} mm)")
endif()
message("pivot calibration: tip ${tip_err} mm from the real one, residual ${rms} mm RMS")
execute_process(COMMAND ${EXE} run ${SCENARIO} --out ${OUT}/drawing --set ${err}
                        --set "calibration.pen.tip_mm=[0,0,-150]"
                RESULT_VARIABLE rc2 ERROR_VARIABLE e2)
if(NOT rc2 EQUAL 1)
  message(FATAL_ERROR "the drawing's tip on a pen 1 mm off: exit ${rc2} (expected a missed bound)\n${e2}")
endif()
file(READ ${OUT}/drawing/report.json j2)
string(JSON tip_err2 GET "${j2}" metrics calibration pen_tip_error_mm)
message("with the drawing's tip: ${tip_err2} mm off, bounds missed")
