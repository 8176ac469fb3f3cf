# graph: pose-graph optimizers (Ceres; PCL's LUM/ELCH as alternatives) and, later, the graph builder.
if(NOT TARGET Ceres::ceres)
  message(WARNING "Ceres not found: the graph module is not built")
  return()
endif()

set(graph_test_deps Ceres::ceres)
if(TARGET mapfuse_io)
  list(APPEND graph_test_deps mapfuse::io)
endif()

mapfuse_add_module(NAME graph
  SOURCES
    src/builtins.cpp
    src/chordal.cpp
    src/optimizer.cpp
    src/optimizer_ceres.cpp
    src/optimizer_index.cpp
    src/optimizer_init.cpp
    src/optimizer_pcl_elch.cpp
    src/optimizer_pcl_lum.cpp
    src/pose_graph_error.cpp
    src/pose_graph_error_ceres.cpp
    src/se_sync_objective.cpp
  PUBLIC_DEPS mapfuse::core
  PRIVATE_DEPS Ceres::ceres mapfuse_pcl
  TESTS
    test/chordal_test.cpp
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
