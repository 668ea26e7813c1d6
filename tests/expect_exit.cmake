# Runs EXE with ARGS (a ;-list, or ARGS_PIPE) and checks its exit code and that EXPECT_OUT appears in its
# combined output.
# ARGS_PIPE: the arguments separated by '|' (for arguments that hold spaces or brackets).
if(DEFINED ARGS_PIPE)
  string(REPLACE "|" ";" ARGS "${ARGS_PIPE}")
endif()
execute_process(COMMAND ${EXE} ${ARGS} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message("${out}${err}")
if(NOT rc EQUAL EXPECT_RC)
  message(FATAL_ERROR "exit code ${rc}, expected ${EXPECT_RC}")
endif()
string(FIND "${out}${err}" "${EXPECT_OUT}" pos)
if(pos EQUAL -1)
  message(FATAL_ERROR "output does not contain '${EXPECT_OUT}'")
endif()
