# Run by tbe_discover_doctests after a test executable is built: lists its test cases and writes
# the ctest file that registers them (see TbeDoctest.cmake).
# In: TEST_EXECUTABLE, TEST_PREFIX, TEST_WORKING_DIR, CTEST_FILE.

# The test case names of `exe` with the extra doctest arguments in ARGN, into `out` (a list).
function(list_cases out)
  execute_process(COMMAND "${TEST_EXECUTABLE}" --list-test-cases ${ARGN}
                  OUTPUT_VARIABLE listing RESULT_VARIABLE rc WORKING_DIRECTORY "${TEST_WORKING_DIR}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${TEST_EXECUTABLE} --list-test-cases failed (${rc}):\n${listing}")
  endif()
  # Checked before the listing becomes a CMake list, which would split such a name in two.
  string(REGEX MATCH "[^\n]*[;*?\\][^\n]*" bad "${listing}")
  if(bad)
    message(FATAL_ERROR "${TEST_EXECUTABLE}: the test case name \"${bad}\" holds ';', '*', '?' "
                        "or '\\', which a ctest entry cannot pass to doctest intact: rename it")
  endif()
  string(REPLACE "\n" ";" lines "${listing}")
  set(cases "")
  foreach(line IN LISTS lines)
    if(line STREQUAL "" OR line MATCHES "^===+$" OR line MATCHES "^\\[doctest\\] ")
      continue()
    endif()
    list(APPEND cases "${line}")
  endforeach()
  set(${out} "${cases}" PARENT_SCOPE)
endfunction()

list_cases(slow_cases --test-suite=slow)
list_cases(quick_cases --test-suite-exclude=slow)

set(script "")
foreach(label quick slow)
  foreach(name IN LISTS ${label}_cases)
    # doctest splits a filter at commas; an escaped comma is part of the name.
    string(REPLACE "," "\\," filter "${name}")
    string(APPEND script
           "add_test([==[${TEST_PREFIX}${name}]==] [==[${TEST_EXECUTABLE}]==] "
           "[==[--test-case=${filter}]==])\n"
           "set_tests_properties([==[${TEST_PREFIX}${name}]==] PROPERTIES "
           "WORKING_DIRECTORY [==[${TEST_WORKING_DIR}]==] LABELS ${label})\n")
  endforeach()
endforeach()
file(WRITE "${CTEST_FILE}" "${script}")
