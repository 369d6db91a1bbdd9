# Runs one command and checks its exit code and output (stdout + stderr):
#   cmake -DCOMMAND="exe|arg|..." -DEXPECT_RC=1 -DEXPECT_REGEX="..." [-DREJECT_REGEX="..."] -P run_and_check.cmake
# REJECT_REGEX: output that must not appear.
# ctest's PASS_REGULAR_EXPRESSION ignores the exit code; this checks both.
string(REPLACE "|" ";" COMMAND "${COMMAND}")
execute_process(COMMAND ${COMMAND} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
set(all "${out}${err}")
message("${all}")
if(NOT rc STREQUAL "${EXPECT_RC}")
  message(FATAL_ERROR "exit code ${rc}, expected ${EXPECT_RC}")
endif()
if(DEFINED EXPECT_REGEX AND NOT all MATCHES "${EXPECT_REGEX}")
  message(FATAL_ERROR "output does not match '${EXPECT_REGEX}'")
endif()
if(DEFINED REJECT_REGEX AND all MATCHES "${REJECT_REGEX}")
  message(FATAL_ERROR "output matches '${REJECT_REGEX}', which it must not")
endif()
if(DEFINED EXPECT_LINES)
  # Errors are one line: count the lines of stderr.
  string(REGEX MATCHALL "\n" newlines "${err}")
  list(LENGTH newlines count)
  if(NOT count EQUAL EXPECT_LINES)
    message(FATAL_ERROR "stderr has ${count} lines, expected ${EXPECT_LINES}")
  endif()
endif()
