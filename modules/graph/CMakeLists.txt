# graph: pose-graph optimizers (Ceres; PCL's LUM/ELCH as alternatives) and, later, the graph builder.
if(NOT TARGET Ceres::ceres)
  message(WARNING "Ceres not found: the graph module is not built")
  return()
endif()

set(graph_test_deps Ceres::ceres)
if(TARGET mapfuse_io)
  list(APPEND graph_test_deps mapfuse::io)
endif()
if("eval" IN_LIST MAPFUSE_MODULES)  # eval comes after graph: its target does not exist yet
  list(APPEND graph_test_deps mapfuse::eval)  # keyframe_graph tests: ATE of the builder
endif()

mapfuse_add_module(NAME graph
  SOURCES
    src/builtins.cpp
    src/chordal.cpp
    src/graph_builder.cpp
    src/keyframe_graph.cpp
    src/loop_closure.cpp
    src/optimizer.cpp
    src/optimizer_ceres.cpp
    src/optimizer_index.cpp
    src/optimizer_init.cpp
    src/optimizer_pcl_elch.cpp
    src/optimizer_pcl_lum.cpp
    src/pose_graph_error.cpp
    src/pose_graph_error_ceres.cpp
    src/se_sync_objective.cpp
  PUBLIC_DEPS mapfuse::core mapfuse::registration
  PRIVATE_DEPS Ceres::ceres mapfuse_pcl
  TESTS
    test/chordal_test.cpp
    test/keyframe_graph_test.cpp
    test/keyframe_graph_loop_test.cpp
    test/optimizer_data_test.cpp
    test/optimizer_test.cpp
    test/pose_graph_error_test.cpp
  TEST_DEPS ${graph_test_deps})

# CHOLMOD (SuiteSparse, which Ceres uses too) for the chordal initialisation's sparse solves.
find_path(MAPFUSE_CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
find_library(MAPFUSE_CHOLMOD_LIBRARY cholmod)
if(MAPFUSE_CHOLMOD_INCLUDE_DIR AND MAPFUSE_CHOLMOD_LIBRARY)
  target_include_directories(mapfuse_graph SYSTEM PRIVATE ${MAPFUSE_CHOLMOD_INCLUDE_DIR})
  target_link_libraries(mapfuse_graph PRIVATE ${MAPFUSE_CHOLMOD_LIBRARY})
  target_compile_definitions(mapfuse_graph PRIVATE MAPFUSE_GRAPH_HAVE_CHOLMOD=1)
endif()

# GCC 12 reports a false -Warray-bounds inside Eigen's Umeyama, instantiated through the ICP that
# pcl::registration::ELCH constructs by default.
set_source_files_properties(src/optimizer_pcl_elch.cpp PROPERTIES COMPILE_OPTIONS -Wno-array-bounds)

if(MAPFUSE_BUILD_TESTS AND TARGET mapfuse_io)
  target_compile_definitions(mapfuse_graph_tests PRIVATE MAPFUSE_GRAPH_TESTS_WITH_IO=1)
endif()

if(MAPFUSE_BUILD_BENCHMARKS)
  add_executable(mapfuse_graph_bench bench/pose_graph_error_bench.cpp)
  target_link_libraries(mapfuse_graph_bench PRIVATE mapfuse::graph Ceres::ceres benchmark::benchmark
    benchmark::benchmark_main)
  target_include_directories(mapfuse_graph_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  mapfuse_target_warnings(mapfuse_graph_bench)
endif()

if(MAPFUSE_BUILD_TESTS)
  # The tests check the private Ceres adapter against autodiff.
  target_include_directories(mapfuse_graph_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
endif()

# Open3D's RGB-D odometry is a comparison engine of `mapfuse bench frontend` only: a separate small
# library the app links when Open3D is found, never a dependency of mapfuse_graph.
if(MAPFUSE_BUILD_BENCHMARKS AND Open3D_FOUND)
  add_library(mapfuse_bench_open3d_odometry SHARED bench/keyframe_graph_open3d.cpp)
  target_include_directories(mapfuse_bench_open3d_odometry PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/bench/include)
  target_link_libraries(mapfuse_bench_open3d_odometry PUBLIC Eigen3::Eigen PRIVATE Open3D::Open3D)
  target_compile_definitions(mapfuse_bench_open3d_odometry INTERFACE MAPFUSE_HAVE_OPEN3D_ODOMETRY=1)
  find_package(OpenMP QUIET)
  if(TARGET OpenMP::OpenMP_CXX)
    target_link_libraries(mapfuse_bench_open3d_odometry PRIVATE OpenMP::OpenMP_CXX)
  endif()
  mapfuse_target_warnings(mapfuse_bench_open3d_odometry)
endif()
