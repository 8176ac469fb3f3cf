# libFuzzer targets, one per parser (docs/hardening.md). Configured only with -DMAPFUSE_FUZZ=ON
# (Clang; see cmake/MapfuseSanitizers.cmake); build target mapfuse_fuzzers.
#
# CTest (label fuzz), per target <t>:
#   fuzz.<t>.regressions  every input in regressions/<t>/ (past findings; must not crash)
#   fuzz.<t>              fuzz for MAPFUSE_FUZZ_SECONDS from the seed corpus, which
#                         fuzz.seeds writes from the shared test data into the build tree
set(MAPFUSE_FUZZ_SECONDS 60 CACHE STRING "Seconds each fuzz target runs under ctest")
set(MAPFUSE_FUZZ_TARGETS pipeline_yaml tum_trajectory tum_lists seven_scenes redwood_log g2o
  point_cloud image keyframe_codec cdr)
set(fuzz_deps_pipeline_yaml mapfuse::pipeline)
set(fuzz_deps_keyframe_codec mapfuse::codec)
# The server's upload chunks (protobuf), when the net module is configured.
if(TARGET mapfuse_net)
  list(APPEND MAPFUSE_FUZZ_TARGETS net_chunks)
  set(fuzz_deps_net_chunks mapfuse::net)
endif()

# Seed corpora come from the test data at test time (never stored in the repository).
add_executable(mapfuse_fuzz_seeds seeds.cpp)
target_link_libraries(mapfuse_fuzz_seeds PRIVATE mapfuse::io mapfuse::codec)
# The CDR writer of the test helpers makes the cdr target's seeds.
target_include_directories(mapfuse_fuzz_seeds PRIVATE ${PROJECT_SOURCE_DIR}/test/support/include)
if(TARGET mapfuse_net)
  target_link_libraries(mapfuse_fuzz_seeds PRIVATE mapfuse::net)
  target_compile_definitions(mapfuse_fuzz_seeds PRIVATE MAPFUSE_FUZZ_HAVE_NET=1)
endif()
mapfuse_target_warnings(mapfuse_fuzz_seeds)
set(fuzz_corpus ${CMAKE_CURRENT_BINARY_DIR}/corpus)
if(DEFINED ENV{MAPFUSE_DATA})
  set(fuzz_data $ENV{MAPFUSE_DATA})
else()
  set(fuzz_data ${PROJECT_SOURCE_DIR}/../shared/data)
endif()
add_test(NAME fuzz.seeds COMMAND mapfuse_fuzz_seeds ${fuzz_data} ${PROJECT_SOURCE_DIR}/pipelines
  ${fuzz_corpus})
set_tests_properties(fuzz.seeds PROPERTIES FIXTURES_SETUP fuzz_seeds LABELS fuzz)

add_custom_target(mapfuse_fuzzers)
add_dependencies(mapfuse_fuzzers mapfuse_fuzz_seeds)
foreach(t ${MAPFUSE_FUZZ_TARGETS})
  set(exe mapfuse_fuzz_${t})
  add_executable(${exe} fuzz_${t}.cpp)
  target_link_libraries(${exe} PRIVATE mapfuse::io ${fuzz_deps_${t}})
  target_link_options(${exe} PRIVATE -fsanitize=fuzzer)
  mapfuse_target_warnings(${exe})
  add_dependencies(mapfuse_fuzzers ${exe})

  # Fresh working corpus per run (seeds + what this run finds), crash files into artifacts/.
  set(work ${CMAKE_CURRENT_BINARY_DIR}/work/${t})
  set(artifacts ${CMAKE_CURRENT_BINARY_DIR}/artifacts/${t})
  add_test(NAME fuzz.${t}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_target.sh $<TARGET_FILE:${exe}> ${fuzz_corpus}/${t}
      ${work} ${artifacts} ${MAPFUSE_FUZZ_SECONDS} ${CMAKE_CURRENT_SOURCE_DIR}/dict/${t}.dict)
  set_tests_properties(fuzz.${t} PROPERTIES FIXTURES_REQUIRED fuzz_seeds LABELS fuzz
    TIMEOUT 900)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
    add_test(NAME fuzz.${t}.regressions
      COMMAND ${exe} -runs=0 ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
    set_tests_properties(fuzz.${t}.regressions PROPERTIES LABELS fuzz)
  endif()
endforeach()
