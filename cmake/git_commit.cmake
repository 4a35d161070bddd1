# Writes OUT (a header defining TBE_GIT_COMMIT) from `git rev-parse HEAD` in SRC, with "-dirty"
# when tracked files differ from it, or "unknown" where SRC is not the top of a git checkout (a
# tarball, also one unpacked inside another repository). Run at every build (cmake -P, the
# tbe_git_commit target of tools/CMakeLists.txt); the file is rewritten only when the value
# changes, so only the files that include it recompile, and only then.
set(commit "unknown")
execute_process(COMMAND git -C "${SRC}" rev-parse --show-toplevel
                OUTPUT_VARIABLE top OUTPUT_STRIP_TRAILING_WHITESPACE
                RESULT_VARIABLE status ERROR_QUIET)
if(status EQUAL 0 AND NOT top STREQUAL "")
  file(REAL_PATH "${SRC}" src_real)
  file(REAL_PATH "${top}" top_real)
  if(src_real STREQUAL top_real)
    execute_process(COMMAND git -C "${SRC}" rev-parse HEAD
                    OUTPUT_VARIABLE head OUTPUT_STRIP_TRAILING_WHITESPACE
                    RESULT_VARIABLE status ERROR_QUIET)
    if(status EQUAL 0 AND NOT head STREQUAL "")
      set(commit "${head}")
      execute_process(COMMAND git -C "${SRC}" diff --quiet HEAD -- RESULT_VARIABLE dirty ERROR_QUIET)
      if(NOT dirty EQUAL 0)
        string(APPEND commit "-dirty")
      endif()
    endif()
  endif()
endif()
set(text "#pragma once\n#define TBE_GIT_COMMIT \"${commit}\"\n")
if(EXISTS "${OUT}")
  file(READ "${OUT}" old)
endif()
if(NOT old STREQUAL text)
  file(WRITE "${OUT}" "${text}")
endif()
