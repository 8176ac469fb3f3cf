# io: grabbers (TUM, 7-Scenes, Redwood, OpenNI2), image decoding, g2o / TUM / PLY / PCD files.
# OpenCV, PCL and OpenNI2 are used only inside src/; public headers use core types.
set(io_private_deps opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d mapfuse_pcl
  nlohmann_json::nlohmann_json)
if(TARGET mapfuse_openni2)
  list(APPEND io_private_deps mapfuse_openni2)
endif()
# ROS 1 bags (grabber rosbag, src/rosbag_reader.cpp); optional, found in MapfuseDependencies.cmake.
if(TARGET mapfuse_rosbag)
  list(APPEND io_private_deps mapfuse_rosbag)
endif()
# ROS 2 bags (grabber rosbag2): SQLite3 storage (found in MapfuseDependencies.cmake); required.
if(NOT TARGET SQLite::SQLite3)
  message(FATAL_ERROR "mapfuse io: SQLite 3 (Debian package libsqlite3-dev, in "
                      "cmake/debian-packages.txt) was not found; it reads ROS 2 bags (.db3). "
                      "Install it with cmake/install-deps.sh.")
endif()
list(APPEND io_private_deps SQLite::SQLite3)

mapfuse_add_module(NAME io
  SOURCES
    src/bag_grabber.cpp
    src/bag_images.cpp
    src/builtins.cpp
    src/camera_model.cpp
    src/cdr.cpp
    src/dataset_util.cpp
    src/depth_registration.cpp
    src/g2o.cpp
    src/grabber.cpp
    src/grabber_params.cpp
    src/image_io.cpp
    src/openni2_grabber.cpp
    src/pcd_reader.cpp
    src/point_cloud_io.cpp
    src/redwood_grabber.cpp
    src/rosbag2_reader.cpp
    src/rosbag_reader.cpp
    src/seven_scenes_grabber.cpp
    src/trajectory_io.cpp
    src/tum_grabber.cpp
  PUBLIC_DEPS mapfuse::core
  PRIVATE_DEPS ${io_private_deps}
  TESTS
    test/g2o_test.cpp
    test/files_test.cpp
    test/grabber_test.cpp
    test/camera_model_test.cpp
    test/depth_registration_test.cpp
    test/cdr_test.cpp
    test/image_io_test.cpp
  TEST_DEPS opencv_core opencv_imgproc opencv_imgcodecs SQLite::SQLite3)

if(TARGET mapfuse_openni2)
  target_compile_definitions(mapfuse_io PRIVATE MAPFUSE_HAVE_OPENNI2=1)
endif()
if(TARGET mapfuse_rosbag)
  target_compile_definitions(mapfuse_io PRIVATE MAPFUSE_HAVE_ROSBAG=1)
endif()

if(MAPFUSE_BUILD_BENCHMARKS)
  # Google Benchmark: decode time per frame (colour JPEG, depth PNG, whole 7-Scenes grab()).
  add_executable(mapfuse_io_bench bench/decode_bench.cpp)
  target_link_libraries(mapfuse_io_bench PRIVATE mapfuse::io benchmark::benchmark
    opencv_core opencv_imgcodecs)
  target_compile_definitions(mapfuse_io_bench PRIVATE
    MAPFUSE_DEFAULT_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
  mapfuse_target_warnings(mapfuse_io_bench)
endif()
