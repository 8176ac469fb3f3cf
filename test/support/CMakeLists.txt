# Header-only helpers shared by every test executable (data location, temp dirs).
add_library(mapfuse_test_support INTERFACE)
target_include_directories(mapfuse_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_definitions(mapfuse_test_support INTERFACE
  MAPFUSE_DEFAULT_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
  MAPFUSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  MAPFUSE_BINARY_DIR="${PROJECT_BINARY_DIR}")
target_link_libraries(mapfuse_test_support INTERFACE GTest::gtest)
