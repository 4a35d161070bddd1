# tbe_discover_doctests(TARGET PREFIX prefix WORKING_DIRECTORY dir): registers every doctest test
# case of TARGET with ctest, one entry per case, after each build of TARGET (like doctest's own
# doctest_discover_tests, which this replaces for two reasons):
#  - a test case whose name cannot reach doctest intact through a ctest entry (';' splits a CMake
#    list, '*' and '?' are doctest wildcards, '\' its escape) fails the build, naming the case;
#  - each entry is labelled: `slow` for the cases in doctest's test suite "slow"
#    (TEST_CASE("..." * doctest::test_suite("slow"))), `quick` for all others.
# The doctest main (doctest_main.cpp) makes a run whose filters select no case fail, so an
# entry can never pass by running nothing.
set(_TBE_DOCTEST_SCRIPT ${CMAKE_CURRENT_LIST_DIR}/tbe_doctest_add_tests.cmake)

function(tbe_discover_doctests target)
  cmake_parse_arguments(arg "" "PREFIX;WORKING_DIRECTORY" "" ${ARGN})
  set(include_file "${CMAKE_CURRENT_BINARY_DIR}/${target}_include.cmake")
  set(tests_file "${CMAKE_CURRENT_BINARY_DIR}/${target}_tests.cmake")
  add_custom_command(
    TARGET ${target} POST_BUILD
    BYPRODUCTS "${tests_file}"
    COMMAND "${CMAKE_COMMAND}" -D "TEST_EXECUTABLE=$<TARGET_FILE:${target}>"
            -D "TEST_PREFIX=${arg_PREFIX}" -D "TEST_WORKING_DIR=${arg_WORKING_DIRECTORY}"
            -D "CTEST_FILE=${tests_file}" -P "${_TBE_DOCTEST_SCRIPT}"
    VERBATIM)
  file(WRITE "${include_file}"
       "if(EXISTS \"${tests_file}\")\n"
       "  include(\"${tests_file}\")\n"
       "else()\n"
       "  add_test(${target}_NOT_BUILT ${target}_NOT_BUILT)\n"
       "endif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${include_file}")
endfunction()
