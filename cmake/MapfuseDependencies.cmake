# Every third-party package, found once here (the Debian packages are listed in
# cmake/debian-packages.txt). Modules link only the targets they need.
find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3.9 REQUIRED)
find_package(CLI11 REQUIRED)

# Debian's VTK config (through PCL) fails without MPI's C component found first.
find_package(MPI COMPONENTS C QUIET)
find_package(PCL 1.12 REQUIRED COMPONENTS common io kdtree search features filters registration)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d objdetect ml)
find_package(VTK REQUIRED COMPONENTS RenderingCore RenderingOpenGL2 RenderingAnnotation
  InteractionStyle IOImage IOPLY FiltersSources FiltersGeneral CommonCore)
find_package(Ceres QUIET)
# SQLite 3: ROS 2 bags (io, grabber rosbag2) and the server store (net).
find_package(SQLite3 QUIET)

# PCL exports its include dirs and definitions as variables; wrap them in one imported target so
# modules link `mapfuse_pcl` like any other dependency (no global include_directories).
if(NOT TARGET mapfuse_pcl)
  add_library(mapfuse_pcl INTERFACE IMPORTED GLOBAL)
  target_include_directories(mapfuse_pcl SYSTEM INTERFACE ${PCL_INCLUDE_DIRS})
  target_link_libraries(mapfuse_pcl INTERFACE ${PCL_LIBRARIES})
  target_compile_definitions(mapfuse_pcl INTERFACE ${PCL_DEFINITIONS})
endif()

# OpenNI2 ships no CMake config on Debian.
find_path(OPENNI2_INCLUDE_DIR OpenNI.h PATH_SUFFIXES openni2)
find_library(OPENNI2_LIBRARY OpenNI2)
if(OPENNI2_INCLUDE_DIR AND OPENNI2_LIBRARY AND NOT TARGET mapfuse_openni2)
  add_library(mapfuse_openni2 INTERFACE IMPORTED GLOBAL)
  target_include_directories(mapfuse_openni2 SYSTEM INTERFACE ${OPENNI2_INCLUDE_DIR})
  target_link_libraries(mapfuse_openni2 INTERFACE ${OPENNI2_LIBRARY})
endif()

# ROS 1 bags (grabber `rosbag`): Debian's rosbag_storage and message headers. Its CMake config
# and pkg-config files name packages Debian does not ship (catkin's pluginlib, roscpp_traits), so
# the headers and libraries are found directly. Optional: without them `rosbag` explains itself.
find_path(MAPFUSE_ROSBAG_INCLUDE_DIR rosbag/bag.h)
find_path(MAPFUSE_ROS_MSGS_INCLUDE_DIR sensor_msgs/CameraInfo.h)
find_path(MAPFUSE_PLUGINLIB_INCLUDE_DIR pluginlib/class_loader.hpp PATH_SUFFIXES pluginlib)
set(mapfuse_ros_includes ${MAPFUSE_ROSBAG_INCLUDE_DIR} ${MAPFUSE_ROS_MSGS_INCLUDE_DIR}
  ${MAPFUSE_PLUGINLIB_INCLUDE_DIR})
set(mapfuse_ros_missing)
foreach(what MAPFUSE_ROSBAG_INCLUDE_DIR MAPFUSE_ROS_MSGS_INCLUDE_DIR MAPFUSE_PLUGINLIB_INCLUDE_DIR)
  if(NOT ${what})
    list(APPEND mapfuse_ros_missing ${what})
  endif()
endforeach()
# pluginlib's headers (ROS 2 layout on Debian) include these packages' headers.
foreach(dir class_loader rcutils rcpputils ament_index_cpp)
  if(EXISTS /usr/include/${dir})
    list(APPEND mapfuse_ros_includes /usr/include/${dir})
  else()
    list(APPEND mapfuse_ros_missing ${dir})
  endif()
endforeach()
set(mapfuse_ros_libraries)
foreach(lib rosbag_storage roscpp_serialization rostime cpp_common console_bridge boost_filesystem)
  find_library(MAPFUSE_ROS_LIB_${lib} ${lib})
  if(MAPFUSE_ROS_LIB_${lib})
    list(APPEND mapfuse_ros_libraries ${MAPFUSE_ROS_LIB_${lib}})
  else()
    list(APPEND mapfuse_ros_missing lib${lib})
  endif()
endforeach()
if(NOT mapfuse_ros_missing AND NOT TARGET mapfuse_rosbag)
  add_library(mapfuse_rosbag INTERFACE IMPORTED GLOBAL)
  target_include_directories(mapfuse_rosbag SYSTEM INTERFACE ${mapfuse_ros_includes})
  target_link_libraries(mapfuse_rosbag INTERFACE ${mapfuse_ros_libraries})
elseif(mapfuse_ros_missing)
  message(STATUS "mapfuse: grabber rosbag (ROS 1 bags) disabled, missing: ${mapfuse_ros_missing} "
    "(Debian: librosbag-storage-dev libsensor-msgs-dev libgeometry-msgs-dev libnav-msgs-dev "
    "libtf2-msgs-dev); rosbag2 still works")
endif()

if(MAPFUSE_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(MAPFUSE_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  if(MAPFUSE_WITH_OPEN3D)
    find_package(Open3D QUIET)
  endif()
endif()
