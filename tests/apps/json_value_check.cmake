# Checks one value in a JSON file that a command wrote:
#   cmake -DFILE=run/config.json -DKEYS="train|steps" -DEXPECT=25 -P json_value_check.cmake
# KEYS is the path of object keys (and array indices), "|"-separated.
file(READ "${FILE}" content)
string(REPLACE "|" ";" keys "${KEYS}")
string(JSON value ERROR_VARIABLE error GET "${content}" ${keys})
if(error)
  message(FATAL_ERROR "${FILE}: ${KEYS}: ${error}")
endif()
if(NOT value STREQUAL "${EXPECT}")
  message(FATAL_ERROR "${FILE}: ${KEYS} is ${value}, expected ${EXPECT}")
endif()
message("${FILE}: ${KEYS} = ${value}")
