# bench: the engines of `mapfuse bench <name>` (docs/development.md). Each runs modules as the
# program would and returns its figures (JSON) and a table; the program only parses the flags.
# An engine whose modules are not built is left out, and so is its sub-command. The Open3D engines
# (mapfuse_bench_open3d*, built beside their modules when Open3D is found) are comparison engines
# of the build tree only.
set(bench_sources src/process.cpp src/report.cpp)
set(bench_deps mapfuse::core mapfuse::pipeline)
set(bench_private_deps)
set(bench_tests test/process_test.cpp)
if(TARGET mapfuse_fusion)
  list(APPEND bench_sources src/live.cpp)
  list(APPEND bench_tests test/live_test.cpp)
endif()
if(TARGET mapfuse_detection)
  list(APPEND bench_sources src/detector.cpp)
  list(APPEND bench_deps mapfuse::detection)
  list(APPEND bench_private_deps opencv_core)
endif()
# graph, mapping and registration: modules the pipeline always has.
list(APPEND bench_sources src/pgo.cpp src/tsdf.cpp src/frontend.cpp src/gicp.cpp)
list(APPEND bench_private_deps opencv_imgcodecs)  # bench gicp reads depth PNGs with OpenCV
foreach(engine mapfuse_bench_open3d mapfuse_bench_open3d_odometry)  # Open3D's GICP, RGB-D odometry
  if(TARGET ${engine})
    list(APPEND bench_private_deps ${engine})
  endif()
endforeach()
set(bench_defs)
if(TARGET mapfuse_bench_open3d)
  list(APPEND bench_defs MAPFUSE_HAVE_OPEN3D_BENCH=1)
endif()
# bench codec: OpenCV's PNG/JPEG and zstd as the keyframe codec's peers.
list(APPEND bench_sources src/codec.cpp)
list(APPEND bench_private_deps opencv_core opencv_imgproc)
if(TARGET PkgConfig::MAPFUSE_ZSTD)
  list(APPEND bench_private_deps PkgConfig::MAPFUSE_ZSTD)
  list(APPEND bench_defs MAPFUSE_HAVE_ZSTD=1)
endif()
if(TARGET mapfuse_bench_open3d_tsdf)  # Open3D's ScalableTSDFVolume beside the TSDF mapper
  list(APPEND bench_private_deps mapfuse_bench_open3d_tsdf)
endif()
if(TARGET mapfuse_net)
  list(APPEND bench_sources src/badlink.cpp)
  list(APPEND bench_deps mapfuse::net)
  list(APPEND bench_tests test/badlink_test.cpp)
endif()

# The program's own library, not part of the installed package (mapfuseTargets): it links the
# Open3D comparison engines, which are build-tree libraries. So it is declared here rather than
# with mapfuse_add_module, which exports every module.
add_library(mapfuse_bench ${bench_sources})
add_library(mapfuse::bench ALIAS mapfuse_bench)
set_target_properties(mapfuse_bench PROPERTIES
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(mapfuse_bench PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mapfuse_bench PUBLIC ${bench_deps} PRIVATE ${bench_private_deps})
target_compile_features(mapfuse_bench PUBLIC cxx_std_17)
mapfuse_target_warnings(mapfuse_bench)
install(TARGETS mapfuse_bench
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
if(bench_defs)
  target_compile_definitions(mapfuse_bench PRIVATE ${bench_defs})
endif()

if(MAPFUSE_BUILD_TESTS)
  add_executable(mapfuse_bench_tests ${bench_tests})
  target_link_libraries(mapfuse_bench_tests PRIVATE mapfuse_bench mapfuse_test_support GTest::gtest
    GTest::gtest_main)
  mapfuse_target_warnings(mapfuse_bench_tests)
  if(TARGET mapfuse_sim)  # the live benchmark's simulated scenes
    target_compile_definitions(mapfuse_bench_tests PRIVATE MAPFUSE_HAVE_SIM=1)
  endif()
  # Listing the tests loads every module's library (gRPC, PCL, VTK): 5 s on the loaded 2-core
  # machine, gtest_discover_tests' default limit.
  gtest_discover_tests(mapfuse_bench_tests DISCOVERY_MODE PRE_TEST TEST_PREFIX "bench."
    DISCOVERY_TIMEOUT 60 PROPERTIES LABELS bench)
endif()
