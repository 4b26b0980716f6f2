# Runs one command line that must be refused (see moire_cli_rejects in CMakeLists.txt) and checks
# the outcome: a clean non-zero exit (EXIT, when given, is the exact code; a crash is no exit
# code at all), MESSAGE (a regex) in the output, and no file LEAVES_NO left behind.
# Arguments: APP, ARGS (separated by '|'), MESSAGE, optional EXIT, LEAVES_NO, TIMEOUT.
string(REPLACE "|" ";" args "${ARGS}")
if(LEAVES_NO)
  file(REMOVE "${LEAVES_NO}")
endif()
execute_process(COMMAND "${APP}" ${args} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err
                TIMEOUT ${TIMEOUT})
set(all "${out}${err}")
if(NOT rc MATCHES "^[0-9]+$")
  message(FATAL_ERROR "no clean exit (${rc}):\n${all}")
endif()
if(rc EQUAL 0)
  message(FATAL_ERROR "exit code 0 on input that must be refused:\n${all}")
endif()
if(DEFINED EXIT AND NOT EXIT STREQUAL "" AND NOT rc EQUAL EXIT)
  message(FATAL_ERROR "exit code ${rc}, expected ${EXIT}:\n${all}")
endif()
if(NOT all MATCHES "${MESSAGE}")
  message(FATAL_ERROR "the output does not say '${MESSAGE}':\n${all}")
endif()
if(LEAVES_NO AND EXISTS "${LEAVES_NO}")
  message(FATAL_ERROR "'${LEAVES_NO}' was left behind")
endif()
message(STATUS "refused (exit ${rc}): ${all}")
