# Cross-module integration tests (CLI end to end, bad input), packaging and formatting checks.
add_test(NAME repo.format
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_format.sh ${PROJECT_SOURCE_DIR})
add_test(NAME repo.package_config
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scripts/package_consumer.sh ${PROJECT_SOURCE_DIR}
          ${PROJECT_BINARY_DIR})
set_tests_properties(repo.package_config PROPERTIES RUN_SERIAL ON)
# docs/plugins.md's table lists every stage type `mapfuse describe` knows.
add_test(NAME repo.plugins_table
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scripts/plugins_table.sh $<TARGET_FILE:mapfuse>
          ${PROJECT_SOURCE_DIR}/docs/plugins.md)
# `make demo` / `make test` on a fresh machine: xvfb-run is installed by `deps`, after make has
# read the Makefile (a sandboxed PATH with fake dpkg-query, apt-get, cmake and mapfuse).
# A build folder from before the codec module (MAPFUSE_MODULES cached as that day's full list)
# configures today's tree with every module.
add_test(NAME repo.module_cache
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scripts/module_cache.sh ${PROJECT_SOURCE_DIR})
add_test(NAME repo.fresh_machine
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scripts/fresh_machine.sh ${PROJECT_SOURCE_DIR})

# The `mapfuse` program end to end (runs the real binary on real data).
add_executable(mapfuse_integration_tests integration/cli_test.cpp integration/tls_cli_test.cpp)
target_link_libraries(mapfuse_integration_tests PRIVATE mapfuse_test_support Eigen3::Eigen
  nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
mapfuse_target_warnings(mapfuse_integration_tests)
add_dependencies(mapfuse_integration_tests mapfuse)
# Hardening (docs/hardening.md): the bad-input matrix, determinism and a long run, on the same
# binary; OpenCV writes the malformed images.
target_sources(mapfuse_integration_tests PRIVATE integration/bad_input_test.cpp
  integration/determinism_test.cpp integration/long_run_test.cpp integration/display_test.cpp
  integration/provenance_test.cpp integration/cli_conventions_test.cpp)
target_link_libraries(mapfuse_integration_tests PRIVATE opencv_core opencv_imgcodecs)
gtest_discover_tests(mapfuse_integration_tests DISCOVERY_MODE PRE_TEST TEST_PREFIX "integration."
  PROPERTIES LABELS integration)

# The bag grabbers on recordings written by the test (ROS 1 with Debian's rosbag_storage when
# found, ROS 2 with SQLite and test/support's CDR writer): frames and SLAM against the folder.
add_executable(mapfuse_bag_tests integration/bag_test.cpp)
target_link_libraries(mapfuse_bag_tests PRIVATE mapfuse::io mapfuse_test_support SQLite::SQLite3
  nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d
  GTest::gtest GTest::gtest_main)
if(TARGET mapfuse_rosbag)
  target_link_libraries(mapfuse_bag_tests PRIVATE mapfuse_rosbag)
  target_compile_definitions(mapfuse_bag_tests PRIVATE MAPFUSE_HAVE_ROSBAG=1)
endif()
mapfuse_target_warnings(mapfuse_bag_tests)
add_dependencies(mapfuse_bag_tests mapfuse)
gtest_discover_tests(mapfuse_bag_tests DISCOVERY_MODE PRE_TEST TEST_PREFIX "integration."
  PROPERTIES LABELS integration)
# The browser viewer end to end (docs/viewer.md): `mapfuse view` on a real run's output, drawn by
# headless Chromium.
if(TARGET mapfuse_web)
  add_executable(mapfuse_viewer_tests integration/viewer_test.cpp)
  target_link_libraries(mapfuse_viewer_tests PRIVATE mapfuse::web mapfuse_test_support
    nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs GTest::gtest GTest::gtest_main)
  mapfuse_target_warnings(mapfuse_viewer_tests)
  add_dependencies(mapfuse_viewer_tests mapfuse)
  gtest_discover_tests(mapfuse_viewer_tests DISCOVERY_MODE PRE_TEST TEST_PREFIX "integration."
    PROPERTIES LABELS "integration;viewer")
endif()

# Hardening (docs/hardening.md): libFuzzer targets in a -DMAPFUSE_FUZZ=ON (Clang) build only.
if(MAPFUSE_FUZZ)
  add_subdirectory(fuzz)
endif()
