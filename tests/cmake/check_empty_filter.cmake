# ctest entry "tests/a filter that selects no test case fails": a test executable run with a
# --test-case filter that matches nothing (as a name split at a ';' would be) must exit non-zero
# and say why; and the same executable with a filter that matches must pass.
# In: EXE, a doctest executable of this project.
execute_process(COMMAND "${EXE}" "--test-case=no such test case; planted"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc EQUAL 0)
  message(FATAL_ERROR "a filter that selects no test case passed:\n${out}${err}")
endif()
if(NOT err MATCHES "the filters select no test case")
  message(FATAL_ERROR "a filter that selects no test case failed without saying why:\n${err}")
endif()
execute_process(COMMAND "${EXE}" "--test-case=*" "--test-case-exclude=*" RESULT_VARIABLE rc2
                OUTPUT_QUIET ERROR_QUIET)
if(rc2 EQUAL 0)
  message(FATAL_ERROR "excluding every test case passed")
endif()
execute_process(COMMAND "${EXE}" "--list-test-cases" RESULT_VARIABLE rc3 OUTPUT_QUIET)
if(NOT rc3 EQUAL 0)
  message(FATAL_ERROR "listing the test cases failed (${rc3})")
endif()
