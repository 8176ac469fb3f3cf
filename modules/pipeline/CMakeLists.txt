# pipeline: composes the stages of all modules into runnable pipelines (replay, SLAM, multi-robot)
# and registers every module's built-in plugins. It is the one place that knows all modules, so
# the `mapfuse` program stays thin.
set(pipeline_optional_modules detection fusion sim net)
set(pipeline_deps mapfuse::core mapfuse::io mapfuse::codec mapfuse::registration mapfuse::graph mapfuse::mapping
  mapfuse::render mapfuse::eval)
set(pipeline_defs)
set(pipeline_multi_robot_sources)
if(TARGET mapfuse_fusion)
  set(pipeline_multi_robot_sources src/multi_robot.cpp src/robot_bodies.cpp src/robot_runner.cpp
    src/fusion_session.cpp src/live_fusion.cpp)
  set(pipeline_multi_robot_tests test/multi_robot_test.cpp)
  if(TARGET mapfuse_net)  # the fusion `mapfuse serve` runs for the net module's server
    list(APPEND pipeline_multi_robot_sources src/fusion_server.cpp)
  endif()
endif()
foreach(m ${pipeline_optional_modules})
  if(TARGET mapfuse_${m})
    list(APPEND pipeline_deps mapfuse::${m})
    string(TOUPPER ${m} M)
    list(APPEND pipeline_defs MAPFUSE_HAVE_${M}=1)
  endif()
endforeach()

mapfuse_add_module(NAME pipeline
  SOURCES
    src/ate_plot.cpp
    src/builtins.cpp
    src/frame_queue.cpp
    src/output_writer.cpp
    src/pipeline.cpp
    src/pipeline_spec.cpp
    src/provenance.cpp
    src/seen_reference.cpp
    src/simulated_robot.cpp
    ${pipeline_multi_robot_sources}
  PUBLIC_DEPS ${pipeline_deps}
  TESTS
    test/frame_queue_test.cpp
    test/pipeline_test.cpp
    test/plugins_test.cpp
    test/seen_reference_test.cpp
    test/simulated_robot_test.cpp
    ${pipeline_multi_robot_tests})
target_compile_definitions(mapfuse_pipeline PRIVATE ${pipeline_defs})
# The version and git commit report.json records (provenance.cpp), refreshed at every build.
set(build_info ${CMAKE_CURRENT_BINARY_DIR}/generated/mapfuse_build_info.hpp)
add_custom_target(mapfuse_build_info
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${build_info}
          -DVERSION=${PROJECT_VERSION} -P ${PROJECT_SOURCE_DIR}/cmake/build_info.cmake
  BYPRODUCTS ${build_info}
  COMMENT "mapfuse: version and git commit")
add_dependencies(mapfuse_pipeline mapfuse_build_info)
target_include_directories(mapfuse_pipeline PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
if(TARGET mapfuse_pipeline_tests)
  target_compile_definitions(mapfuse_pipeline_tests PRIVATE ${pipeline_defs})
  if(TARGET mapfuse_test_plugin)  # plugins_test.cpp loads it through `plugins: [...]`
    add_dependencies(mapfuse_pipeline_tests mapfuse_test_plugin)
  endif()
endif()
