mapfuse_add_module(NAME core
  SOURCES
    src/atomic_file.cpp
    src/camera_mount.cpp
    src/config.cpp
    src/format.cpp
    src/intrinsics.cpp
    src/log.cpp
    src/pose_graph.cpp
    src/progress.cpp
    src/registry.cpp
    src/se3.cpp
    src/stats.cpp
    src/timing.cpp
  PUBLIC_DEPS Eigen3::Eigen yaml-cpp spdlog::spdlog nlohmann_json::nlohmann_json
  PRIVATE_DEPS ${CMAKE_DL_LIBS}
  TESTS
    test/config_test.cpp
    test/params_test.cpp
    test/pose_graph_test.cpp
    test/registry_test.cpp
    test/se3_test.cpp
    test/util_test.cpp)

if(MAPFUSE_BUILD_TESTS)
  # A tiny out-of-tree plugin the registry test loads through YAML `plugins: [...]`.
  add_library(mapfuse_test_plugin MODULE test/plugin/example_plugin.cpp)
  target_link_libraries(mapfuse_test_plugin PRIVATE mapfuse::core)
  mapfuse_target_warnings(mapfuse_test_plugin)
  add_dependencies(mapfuse_core_tests mapfuse_test_plugin)  # path in mapfuse-test-paths.txt
endif()
