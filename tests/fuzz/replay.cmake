# Runs FUZZER once on every file of DIR (libFuzzer executes file arguments without fuzzing) and fails
# when any of them fails.
file(GLOB inputs ${DIR}/*)
list(LENGTH inputs n)
if(n EQUAL 0)
  message(FATAL_ERROR "no seeds in ${DIR}")
endif()
execute_process(COMMAND ${FUZZER} ${inputs} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${FUZZER} failed (${rc}) on a seed of ${DIR}:\n${out}")
endif()
message(STATUS "${n} inputs of ${DIR} replayed")
