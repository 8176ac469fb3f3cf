# eval: trajectory accuracy (ATE/RPE), report.json pieces. Depends on core only (DESIGN §2).
mapfuse_add_module(NAME eval
  SOURCES
    src/alignment.cpp
    src/report.cpp
    src/stats.cpp
    src/trajectory_eval.cpp
  PUBLIC_DEPS mapfuse::core nlohmann_json::nlohmann_json
  TESTS
    test/alignment_test.cpp
    test/redkitchen_test.cpp
    test/report_test.cpp
    test/stats_test.cpp
    test/trajectory_eval_test.cpp)
