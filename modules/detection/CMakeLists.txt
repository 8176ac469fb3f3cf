# detection: robot detectors (paper §III.B), cascade training, relative position from depth.
set(detection_sources
  src/builtins.cpp
  src/detector.cpp
  src/cascade_trainer.cpp
  src/depth_position.cpp
  src/grey_histogram.cpp
  src/haar_histogram.cpp
  src/training_data.cpp
  src/annotation_export.cpp
  src/detection_eval.cpp)
set(detection_tests
  test/annotations_test.cpp
  test/cascade_trainer_test.cpp
  test/haar_histogram_test.cpp)

# The marker baseline needs libapriltag (Debian libapriltag-dev); without it the plugin is left out.
find_library(MAPFUSE_APRILTAG_LIBRARY NAMES apriltag)
# Debian ships image_u8_create/destroy (used by the test's tag bitmap) in libapriltag-utils.
find_library(MAPFUSE_APRILTAG_UTILS_LIBRARY NAMES apriltag-utils)
find_path(MAPFUSE_APRILTAG_INCLUDE_DIR NAMES apriltag/apriltag.h)
set(detection_have_apriltag FALSE)
if(MAPFUSE_APRILTAG_LIBRARY AND MAPFUSE_APRILTAG_INCLUDE_DIR
   AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/apriltag_detector.cpp)
  set(detection_have_apriltag TRUE)
  list(APPEND detection_sources src/apriltag_detector.cpp)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test/apriltag_test.cpp)
    list(APPEND detection_tests test/apriltag_test.cpp)
  endif()
endif()

mapfuse_add_module(NAME detection
  SOURCES ${detection_sources}
  PUBLIC_DEPS mapfuse::core
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_objdetect opencv_imgcodecs yaml-cpp
  TESTS ${detection_tests}
  TEST_DEPS opencv_core opencv_imgproc opencv_objdetect opencv_imgcodecs)

# Where the bundled cascade and histogram template are found at run time (detectorResourceDir()).
target_compile_definitions(mapfuse_detection PRIVATE
  MAPFUSE_DETECTOR_SOURCE_RESOURCES="${PROJECT_SOURCE_DIR}/resources/detector"
  MAPFUSE_DETECTOR_INSTALL_RESOURCES="${CMAKE_INSTALL_FULL_DATADIR}/mapfuse/detector")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/resources/detector/ DESTINATION ${CMAKE_INSTALL_DATADIR}/mapfuse/detector
  FILES_MATCHING PATTERN "*.xml" PATTERN "*.yaml" PATTERN "*.md")

if(detection_have_apriltag)
  target_include_directories(mapfuse_detection SYSTEM PRIVATE ${MAPFUSE_APRILTAG_INCLUDE_DIR})
  target_link_libraries(mapfuse_detection PRIVATE ${MAPFUSE_APRILTAG_LIBRARY})
  target_compile_definitions(mapfuse_detection PRIVATE MAPFUSE_HAVE_APRILTAG=1)
  if(TARGET mapfuse_detection_tests)
    target_compile_definitions(mapfuse_detection_tests PRIVATE MAPFUSE_HAVE_APRILTAG=1)
    target_include_directories(mapfuse_detection_tests SYSTEM PRIVATE ${MAPFUSE_APRILTAG_INCLUDE_DIR})
    target_link_libraries(mapfuse_detection_tests PRIVATE ${MAPFUSE_APRILTAG_LIBRARY})
    if(MAPFUSE_APRILTAG_UTILS_LIBRARY)
      target_link_libraries(mapfuse_detection_tests PRIVATE ${MAPFUSE_APRILTAG_UTILS_LIBRARY})
    endif()
  endif()
endif()

# issue 7's targets on a scene never used in training (test/unseen_scene_test.cpp): it renders
# with the simulator, so it is an executable of its own and the library does not depend on sim.
# Needs a display (ctest runs under xvfb-run); skips with the reason without one.
if(MAPFUSE_BUILD_TESTS AND "sim" IN_LIST MAPFUSE_MODULES AND "render" IN_LIST MAPFUSE_MODULES
   AND EXISTS ${PROJECT_SOURCE_DIR}/modules/sim/CMakeLists.txt)
  add_executable(mapfuse_detection_sim_tests test/unseen_scene_test.cpp
    test/annotated_training_test.cpp)
  target_link_libraries(mapfuse_detection_sim_tests PRIVATE mapfuse_detection mapfuse_sim
    mapfuse_render mapfuse_io mapfuse_test_support GTest::gtest GTest::gtest_main)
  mapfuse_target_warnings(mapfuse_detection_sim_tests)
  gtest_discover_tests(mapfuse_detection_sim_tests DISCOVERY_MODE PRE_TEST TEST_PREFIX "detection."
    PROPERTIES LABELS detection)
endif()
