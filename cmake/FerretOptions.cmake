# Build options and the warning and sanitizer flags every ferret target gets through
# ferret_target_defaults().

option(FERRET_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
set(FERRET_SANITIZE "" CACHE STRING
    "Comma-separated sanitizers to build with, e.g. address,undefined (empty = none)")
option(FERRET_BUILD_TESTS "Build the gtest suites" ON)
option(FERRET_BUILD_BENCHMARKS "Build the benchmark programs" ON)
option(FERRET_FUZZ "Build the libFuzzer targets of fuzz/ (clang only; the fuzz preset)" OFF)

find_program(FERRET_CCACHE ccache)
if(FERRET_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_C_COMPILER_LAUNCHER "${FERRET_CCACHE}")
  set(CMAKE_CXX_COMPILER_LAUNCHER "${FERRET_CCACHE}")
  message(STATUS "ferret: compiling through ccache (${FERRET_CCACHE})")
endif()

set(FERRET_WARNING_FLAGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
    -Wcast-align -Woverloaded-virtual -Wnull-dereference -Wimplicit-fallthrough)
if(FERRET_WERROR)
  list(APPEND FERRET_WARNING_FLAGS -Werror)
endif()

if(FERRET_SANITIZE)
  string(REPLACE "," ";" _ferret_sanitizers "${FERRET_SANITIZE}")
  foreach(_s IN LISTS _ferret_sanitizers)
    if(NOT _s MATCHES "^(address|undefined|thread|leak)$")
      message(FATAL_ERROR "ferret: FERRET_SANITIZE has '${_s}'; allowed: address, undefined, "
                          "thread, leak")
    endif()
  endforeach()
  add_compile_options(-fsanitize=${FERRET_SANITIZE} -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=${FERRET_SANITIZE})
endif()

if(FERRET_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "ferret: FERRET_FUZZ needs clang (libFuzzer); use the fuzz preset")
  endif()
  # Coverage for libFuzzer everywhere; the fuzz targets alone link its driver.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# Applies the project's warnings to a target of ours (never to generated or third-party code).
function(ferret_target_defaults target)
  target_compile_options(${target} PRIVATE ${FERRET_WARNING_FLAGS})
  target_compile_features(${target} PUBLIC cxx_std_20)
endfunction()

# Fails the configure step when `target` reaches a library whose name matches `regex` through
# its link graph (direct or transitive, PUBLIC or PRIVATE), with `why` (the layering rule of
# ARCHITECTURE.md it breaks) in the message. Include directories travel with the same targets,
# so a target that cannot link them cannot include their headers either.
function(ferret_forbid_links target regex why)
  set(_seen "")
  set(_todo ${target})
  while(_todo)
    list(POP_FRONT _todo _t)
    if(_t IN_LIST _seen)
      continue()
    endif()
    list(APPEND _seen ${_t})
    if(NOT TARGET ${_t})
      continue()
    endif()
    get_target_property(_aliased ${_t} ALIASED_TARGET)
    if(_aliased)
      list(APPEND _todo ${_aliased})
    endif()
    foreach(_prop LINK_LIBRARIES INTERFACE_LINK_LIBRARIES)
      get_target_property(_deps ${_t} ${_prop})
      if(NOT _deps)
        continue()
      endif()
      foreach(_d IN LISTS _deps)
        string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" _d "${_d}")
        if(_d MATCHES "${regex}")
          message(FATAL_ERROR "ferret: ${target} must not depend on '${_d}' (reached through "
                              "${_t}). ${why}")
        endif()
        list(APPEND _todo ${_d})
      endforeach()
    endforeach()
  endwhile()
endfunction()
