# mapping: mappers that fuse frames at given poses into a map (voxel grid).
mapfuse_add_module(NAME mapping
  SOURCES
    src/builtins.cpp
    src/mapper.cpp
    src/voxel_mapper.cpp
  PUBLIC_DEPS mapfuse::core
  TESTS
    test/voxel_mapper_test.cpp
  TEST_DEPS opencv_core opencv_imgcodecs)

if(MAPFUSE_BUILD_BENCHMARKS)
  # Google Benchmark of integrate() on one 640x480 frame, beside pcl::VoxelGrid on the same points.
  add_executable(mapfuse_mapping_bench bench/voxel_bench.cpp)
  target_include_directories(mapfuse_mapping_bench PRIVATE src)
  target_link_libraries(mapfuse_mapping_bench PRIVATE mapfuse::mapping benchmark::benchmark
    mapfuse_pcl opencv_core opencv_imgcodecs)
  target_compile_definitions(mapfuse_mapping_bench PRIVATE
    MAPFUSE_DEFAULT_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
  mapfuse_target_warnings(mapfuse_mapping_bench)
endif()
