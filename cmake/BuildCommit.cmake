# cdkf_build_commit(OUT): the commit this build is configured from, for cmake/version.h.in.
#
# CDKF_BUILD_COMMIT, when set (-DCDKF_BUILD_COMMIT=..., e.g. an image built from a context with
# no .git), is taken as given. Else `git rev-parse HEAD` of the source tree: 40 hex digits, with
# "+dirty" when tracked files differ from it (as `git status --untracked-files=no` sees them);
# "unknown" when the source tree is not a git checkout or git is not installed (the Docker
# build context leaves .git out: .dockerignore).
#
# The value is taken when CMake configures; a commit or checkout (a change of HEAD or of the
# branch it points at) configures again at the next build. Edits made after the configure do not
# change "+dirty" until then.
function(cdkf_build_commit out)
  set(CDKF_BUILD_COMMIT "" CACHE STRING
      "The commit recorded in the binaries (empty: ask git at configure time)")
  if(NOT CDKF_BUILD_COMMIT STREQUAL "")
    set(${out} "${CDKF_BUILD_COMMIT}" PARENT_SCOPE)
    return()
  endif()
  set(commit "unknown")
  find_package(Git QUIET)
  if(GIT_FOUND)
    execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --verify -q HEAD
                    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                    OUTPUT_VARIABLE head RESULT_VARIABLE rc ERROR_QUIET
                    OUTPUT_STRIP_TRAILING_WHITESPACE)
    if(rc EQUAL 0 AND head MATCHES "^[0-9a-f]+$")
      set(commit "${head}")
      execute_process(COMMAND ${GIT_EXECUTABLE} status --porcelain --untracked-files=no
                      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                      OUTPUT_VARIABLE changes RESULT_VARIABLE rc ERROR_QUIET)
      if(NOT rc EQUAL 0 OR NOT changes STREQUAL "")
        string(APPEND commit "+dirty")
      endif()
      # Configure again when HEAD moves: HEAD itself (a checkout) and the ref it names (a commit).
      execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --git-path HEAD
                      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                      OUTPUT_VARIABLE path ERROR_QUIET OUTPUT_STRIP_TRAILING_WHITESPACE)
      execute_process(COMMAND ${GIT_EXECUTABLE} symbolic-ref -q HEAD
                      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                      OUTPUT_VARIABLE branch ERROR_QUIET OUTPUT_STRIP_TRAILING_WHITESPACE)
      set(watched "${path}")
      if(NOT branch STREQUAL "")
        execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --git-path ${branch}
                        WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                        OUTPUT_VARIABLE branch_path ERROR_QUIET OUTPUT_STRIP_TRAILING_WHITESPACE)
        list(APPEND watched "${branch_path}")
      endif()
      foreach(file IN LISTS watched)
        if(NOT IS_ABSOLUTE "${file}")
          set(file "${PROJECT_SOURCE_DIR}/${file}")
        endif()
        if(EXISTS "${file}")
          set_property(DIRECTORY ${PROJECT_SOURCE_DIR} APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
                       "${file}")
        endif()
      endforeach()
    endif()
  endif()
  set(${out} "${commit}" PARENT_SCOPE)
endfunction()
