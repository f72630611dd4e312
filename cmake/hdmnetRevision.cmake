# Writes OUT (a header defining HDMNET_SOURCE_REVISION) from `git describe` of SOURCE_DIR, rewriting it only when the
# revision changed, so that `hdmnet --version` names the commit it was built from without rebuilding every time.
# Run by the hdmnet_revision target on every build: cmake -DSOURCE_DIR=... -DOUT=... -P hdmnetRevision.cmake
set(revision "unknown (not built from a git checkout)")
find_package(Git QUIET)
if(GIT_FOUND AND EXISTS "${SOURCE_DIR}/.git")
  execute_process(COMMAND "${GIT_EXECUTABLE}" -C "${SOURCE_DIR}" describe --always --dirty --abbrev=12
                  OUTPUT_VARIABLE described RESULT_VARIABLE failed OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(NOT failed AND described)
    set(revision "${described}")
  endif()
endif()
set(text "#pragma once\n#define HDMNET_SOURCE_REVISION \"${revision}\"\n")
if(EXISTS "${OUT}")
  file(READ "${OUT}" old)
endif()
if(NOT old STREQUAL text)
  file(WRITE "${OUT}" "${text}")
endif()
