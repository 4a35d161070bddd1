# cmake/git_commit.cmake (SCRIPT) on made-up trees under WORK: a git checkout gives its HEAD, with
# "-dirty" once a tracked file changes, and a new value after a commit; a tree without .git, and
# one unpacked inside another checkout, give "unknown"; an unchanged value leaves the header
# untouched (so nothing that includes it recompiles).
#   cmake -D SCRIPT=cmake/git_commit.cmake -D WORK=DIR -P check_git_commit.cmake
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}/repo" "${WORK}/tarball")

# ARGN: a directory git may not search above (GIT_CEILING_DIRECTORIES), for a tree in no checkout.
function(commit_of src out)
  set(env "")
  if(ARGN)
    set(env ${CMAKE_COMMAND} -E env GIT_CEILING_DIRECTORIES=${ARGN})
  endif()
  execute_process(COMMAND ${env} ${CMAKE_COMMAND} -DSRC=${src} -DOUT=${out} -P ${SCRIPT}
                  RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "git_commit.cmake failed on ${src}")
  endif()
endfunction()
function(expect out value)
  file(READ "${out}" text)
  if(NOT text STREQUAL "#pragma once\n#define TBE_GIT_COMMIT \"${value}\"\n")
    message(FATAL_ERROR "${out}: expected ${value}, got: ${text}")
  endif()
endfunction()
function(git)
  execute_process(COMMAND git -C "${WORK}/repo" -c user.name=t -c user.email=t@t ${ARGN}
                  RESULT_VARIABLE rc OUTPUT_QUIET ERROR_QUIET)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "git ${ARGN} failed")
  endif()
endfunction()
function(head out)
  execute_process(COMMAND git -C "${WORK}/repo" rev-parse HEAD OUTPUT_VARIABLE h
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  set(${out} "${h}" PARENT_SCOPE)
endfunction()

# In no checkout (WORK lies in this project's build tree: git may not look above it).
file(WRITE "${WORK}/tarball/a.txt" "a\n")
commit_of("${WORK}/tarball" "${WORK}/tarball.hpp" "${WORK}")
expect("${WORK}/tarball.hpp" "unknown")

# A checkout: its HEAD; dirty; committed again.
git(init -q)
file(WRITE "${WORK}/repo/a.txt" "a\n")
git(add a.txt)
git(commit -q -m one)
head(h1)
commit_of("${WORK}/repo" "${WORK}/repo.hpp")
expect("${WORK}/repo.hpp" "${h1}")
# The same state again: the header is not rewritten.
execute_process(COMMAND touch -d "2001-01-01 00:00:00" "${WORK}/repo.hpp")
commit_of("${WORK}/repo" "${WORK}/repo.hpp")
file(TIMESTAMP "${WORK}/repo.hpp" year "%Y" UTC)
if(NOT year STREQUAL "2001")
  message(FATAL_ERROR "repo.hpp was rewritten although its value did not change")
endif()
file(WRITE "${WORK}/repo/a.txt" "b\n")
commit_of("${WORK}/repo" "${WORK}/repo.hpp")
expect("${WORK}/repo.hpp" "${h1}-dirty")
git(commit -q -a -m two)
head(h2)
if(h2 STREQUAL h1)
  message(FATAL_ERROR "the second commit has the first's hash")
endif()
commit_of("${WORK}/repo" "${WORK}/repo.hpp")
expect("${WORK}/repo.hpp" "${h2}")

# A tree unpacked inside a checkout (here the made-up one) is not that checkout.
file(MAKE_DIRECTORY "${WORK}/repo/unpacked")
file(WRITE "${WORK}/repo/unpacked/a.txt" "a\n")
commit_of("${WORK}/repo/unpacked" "${WORK}/unpacked.hpp")
expect("${WORK}/unpacked.hpp" "unknown")
file(REMOVE_RECURSE "${WORK}")
message(STATUS "git_commit.cmake: ok")
