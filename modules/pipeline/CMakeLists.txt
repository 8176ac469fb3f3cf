# pipeline: composes the stages of all modules into runnable pipelines (replay, SLAM, multi-robot)
# and registers every module's built-in plugins. It is the one place that knows all modules, so
# the `mapfuse` program stays thin.
set(pipeline_optional_modules detection fusion sim net)
set(pipeline_deps mapfuse::core mapfuse::io mapfuse::registration mapfuse::graph mapfuse::mapping
  mapfuse::render mapfuse::eval)
set(pipeline_defs)
foreach(m ${pipeline_optional_modules})
  if(TARGET mapfuse_${m})
    list(APPEND pipeline_deps mapfuse::${m})
    string(TOUPPER ${m} M)
    list(APPEND pipeline_defs MAPFUSE_HAVE_${M}=1)
  endif()
endforeach()

mapfuse_add_module(NAME pipeline
  SOURCES
    src/builtins.cpp
    src/frame_queue.cpp
    src/pipeline.cpp
    src/pipeline_spec.cpp
  PUBLIC_DEPS ${pipeline_deps}
  TESTS
    test/frame_queue_test.cpp
    test/pipeline_test.cpp)
target_compile_definitions(mapfuse_pipeline PRIVATE ${pipeline_defs})
