# Sanitizer and fuzzing builds (docs/hardening.md).
#
#   -DMAPFUSE_SANITIZE=address,undefined   AddressSanitizer + UndefinedBehaviorSanitizer on every
#                                          target of this project (GCC or Clang)
#   -DMAPFUSE_FUZZ=ON                      libFuzzer targets in test/fuzz (Clang only); the libraries
#                                          get coverage instrumentation (-fsanitize=fuzzer-no-link)
#
# Every compiled target of the project is a mapfuse target (third-party packages are imported,
# prebuilt), so the flags go on the directory scope that all of them inherit. UBSan findings abort
# (no recovery): a test or a fuzzer must fail on the first one, not print and carry on.
set(MAPFUSE_SANITIZE "" CACHE STRING
  "Comma-separated sanitizers for mapfuse targets (e.g. address,undefined); empty: none")
option(MAPFUSE_FUZZ "Build the libFuzzer targets of test/fuzz (Clang; implies address,undefined)"
  OFF)

if(MAPFUSE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "MAPFUSE_FUZZ needs Clang (libFuzzer): configure with "
      "-DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
  endif()
  if(MAPFUSE_SANITIZE STREQUAL "")
    set(MAPFUSE_SANITIZE "address,undefined")
  endif()
endif()

if(NOT MAPFUSE_SANITIZE STREQUAL "")
  string(REPLACE "," ";" mapfuse_sanitizers "${MAPFUSE_SANITIZE}")
  foreach(s ${mapfuse_sanitizers})
    if(NOT s MATCHES "^(address|undefined|leak|thread)$")
      message(FATAL_ERROR "MAPFUSE_SANITIZE: unknown sanitizer '${s}' "
        "(valid: address, undefined, leak, thread)")
    endif()
  endforeach()
  set(mapfuse_sanitize_flags -fsanitize=${MAPFUSE_SANITIZE} -fno-omit-frame-pointer -g1)
  if("undefined" IN_LIST mapfuse_sanitizers)
    list(APPEND mapfuse_sanitize_flags -fno-sanitize-recover=undefined)
  endif()
  add_compile_options(${mapfuse_sanitize_flags})
  add_link_options(-fsanitize=${MAPFUSE_SANITIZE})
  message(STATUS "mapfuse: sanitizers ${MAPFUSE_SANITIZE}")
endif()

if(MAPFUSE_FUZZ)
  # Coverage feedback for libFuzzer in every library; only the fuzz executables link the
  # fuzzer's main (-fsanitize=fuzzer, see test/fuzz/CMakeLists.txt).
  add_compile_options(-fsanitize=fuzzer-no-link)
  message(STATUS "mapfuse: libFuzzer targets (build target mapfuse_fuzzers)")
endif()
