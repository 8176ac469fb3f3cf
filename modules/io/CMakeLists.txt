# io: grabbers (TUM, 7-Scenes, Redwood, OpenNI2), image decoding, g2o / TUM / PLY / PCD files.
# OpenCV, PCL and OpenNI2 are used only inside src/; public headers use core types.
mapfuse_add_module(NAME io
  SOURCES
    src/g2o.cpp
    src/grabber.cpp
    src/image_io.cpp
  PUBLIC_DEPS mapfuse::core
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs
  TESTS
    test/g2o_test.cpp
    test/image_io_test.cpp)
