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

if(MAPFUSE_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(MAPFUSE_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  if(MAPFUSE_WITH_OPEN3D)
    find_package(Open3D QUIET)
  endif()
endif()
