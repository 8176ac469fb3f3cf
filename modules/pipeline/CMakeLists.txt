# pipeline: composes the stages of all modules into runnable pipelines (replay, SLAM, multi-robot).
mapfuse_add_module(NAME pipeline
  SOURCES
    src/builtins.cpp
  PUBLIC_DEPS mapfuse::core)
