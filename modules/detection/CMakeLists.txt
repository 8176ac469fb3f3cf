# detection: robot detectors (paper §III.B), cascade training, relative position from depth.
mapfuse_add_module(NAME detection
  SOURCES
    src/builtins.cpp
    src/detector.cpp
  PUBLIC_DEPS mapfuse::core
  PRIVATE_DEPS opencv_core opencv_imgproc)
