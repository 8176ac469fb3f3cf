# registration: keypoint registration (orb, sift, akaze), RANSAC, refiners (gicp, icp, fast_gicp).
mapfuse_add_module(NAME registration
  SOURCES
    src/akaze.cpp
    src/descriptor_match.cpp
    src/builtins.cpp
    src/fast_gicp.cpp
    src/fast_gicp_kernels.cpp
    src/front_end_registration.cpp
    src/gate.cpp
    src/gicp.cpp
    src/grid_cloud.cpp
    src/icp.cpp
    src/interfaces.cpp
    src/keypoint_frontend.cpp
    src/orb.cpp
    src/ransac.cpp
    src/reprojection.cpp
    src/sift.cpp
  PUBLIC_DEPS mapfuse::core
  PRIVATE_DEPS mapfuse_pcl opencv_core opencv_imgproc opencv_features2d opencv_flann Threads::Threads
  TESTS
    test/keypoint_registration_test.cpp
    test/ransac_test.cpp
    test/refiner_test.cpp
    test/fast_gicp_test.cpp
    test/fast_gicp_workspace_test.cpp
    test/gate_test.cpp
    test/descriptor_match_test.cpp
    test/reprojection_test.cpp
  TEST_DEPS opencv_core opencv_imgcodecs opencv_features2d)

# GCC 12 reports a false -Warray-bounds inside Eigen's Umeyama as PCL instantiates it.
set_source_files_properties(src/gicp.cpp src/icp.cpp PROPERTIES COMPILE_OPTIONS -Wno-array-bounds)

if(MAPFUSE_BUILD_TESTS)
  # Tests reach the internal kernels (src/) for oracle checks.
  target_include_directories(mapfuse_registration_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
endif()

if(MAPFUSE_BUILD_BENCHMARKS)
  add_executable(mapfuse_registration_bench bench/fast_gicp_bench.cpp)
  target_include_directories(mapfuse_registration_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(mapfuse_registration_bench PRIVATE mapfuse::registration opencv_core
    opencv_imgcodecs benchmark::benchmark)
  target_compile_definitions(mapfuse_registration_bench PRIVATE
    MAPFUSE_DEFAULT_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
  mapfuse_target_warnings(mapfuse_registration_bench)

  # Open3D is a comparison engine of `mapfuse bench gicp` only: a separate small library that
  # the app links when Open3D is found, never a dependency of mapfuse_registration.
  if(Open3D_FOUND)
    add_library(mapfuse_bench_open3d SHARED bench/open3d_gicp.cpp)
    target_include_directories(mapfuse_bench_open3d PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/bench/include)
    target_link_libraries(mapfuse_bench_open3d PUBLIC Eigen3::Eigen PRIVATE Open3D::Open3D)
    find_package(OpenMP QUIET)
    if(TARGET OpenMP::OpenMP_CXX)
      target_link_libraries(mapfuse_bench_open3d PRIVATE OpenMP::OpenMP_CXX)
    endif()
    mapfuse_target_warnings(mapfuse_bench_open3d)
  endif()
endif()
