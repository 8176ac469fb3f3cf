# mapping: mappers that fuse frames at given poses into a map (voxel grid, TSDF mesh, OctoMap),
# and map quality scores against ground-truth geometry.
find_package(octomap QUIET)

set(mapping_sources
  src/builtins.cpp
  src/map_quality.cpp
  src/mapper.cpp
  src/mesh_io.cpp
  src/tsdf_mapper.cpp
  src/tsdf_mesh.cpp
  src/voxel_mapper.cpp)
set(mapping_tests
  test/voxel_mapper_test.cpp
  test/tsdf_mapper_test.cpp
  test/map_quality_test.cpp
  test/mapper_contract_test.cpp)
set(mapping_private_deps mapfuse_pcl)
if(octomap_FOUND)
  list(APPEND mapping_sources src/octomap_mapper.cpp)
  list(APPEND mapping_tests test/octomap_mapper_test.cpp)
  list(APPEND mapping_private_deps octomap octomath)
else()
  message(STATUS "mapping: OctoMap not found, mapper 'octomap' is left out")
endif()

mapfuse_add_module(NAME mapping
  SOURCES ${mapping_sources}
  PUBLIC_DEPS mapfuse::core
  PRIVATE_DEPS ${mapping_private_deps}
  TESTS ${mapping_tests}
  TEST_DEPS opencv_core opencv_imgcodecs mapfuse_pcl)
target_include_directories(mapfuse_mapping PRIVATE src)
if(octomap_FOUND)
  target_compile_definitions(mapfuse_mapping PRIVATE MAPFUSE_HAVE_OCTOMAP=1)
  if(TARGET mapfuse_mapping_tests)
    target_compile_definitions(mapfuse_mapping_tests PRIVATE MAPFUSE_HAVE_OCTOMAP=1)
    target_link_libraries(mapfuse_mapping_tests PRIVATE octomap octomath)
  endif()
endif()

if(MAPFUSE_BUILD_BENCHMARKS)
  # Google Benchmark of integrate() on one 640x480 frame: the voxel mapper beside pcl::VoxelGrid,
  # the TSDF mapper's integration and mesh extraction.
  add_executable(mapfuse_mapping_bench bench/voxel_bench.cpp bench/tsdf_bench.cpp)
  target_include_directories(mapfuse_mapping_bench PRIVATE src)
  target_link_libraries(mapfuse_mapping_bench PRIVATE mapfuse::mapping benchmark::benchmark
    mapfuse_pcl opencv_core opencv_imgcodecs)
  target_compile_definitions(mapfuse_mapping_bench PRIVATE
    MAPFUSE_DEFAULT_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
  mapfuse_target_warnings(mapfuse_mapping_bench)

  # Open3D's ScalableTSDFVolume is a comparison engine of `mapfuse bench tsdf` only: a separate
  # small library the app links when Open3D is found, never a dependency of mapfuse_mapping.
  if(Open3D_FOUND)
    add_library(mapfuse_bench_open3d_tsdf SHARED bench/open3d_tsdf.cpp)
    target_include_directories(mapfuse_bench_open3d_tsdf PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/bench/include)
    target_link_libraries(mapfuse_bench_open3d_tsdf PUBLIC Eigen3::Eigen PRIVATE Open3D::Open3D)
    target_compile_definitions(mapfuse_bench_open3d_tsdf INTERFACE MAPFUSE_HAVE_OPEN3D_TSDF=1)
    find_package(OpenMP QUIET)
    if(OpenMP_CXX_FOUND)
      target_link_libraries(mapfuse_bench_open3d_tsdf PRIVATE OpenMP::OpenMP_CXX)
    endif()
    mapfuse_target_warnings(mapfuse_bench_open3d_tsdf)
  endif()
endif()
