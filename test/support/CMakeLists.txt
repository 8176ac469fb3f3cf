# Header-only helpers shared by every test executable (data location, temp dirs).
# Paths reach the tests at run time through <build>/mapfuse-test-paths.txt, not as compile
# definitions: an absolute path on every test's command line would make each fresh clone (CI's)
# miss the compiler cache for every test file.
add_library(mapfuse_test_support INTERFACE)
target_include_directories(mapfuse_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mapfuse_test_support INTERFACE GTest::gtest)
file(GENERATE OUTPUT ${PROJECT_BINARY_DIR}/mapfuse-test-paths.txt CONTENT
"source=${PROJECT_SOURCE_DIR}
binary=${PROJECT_BINARY_DIR}
data=${PROJECT_SOURCE_DIR}/../shared/data
test_plugin=$<$<TARGET_EXISTS:mapfuse_test_plugin>:$<TARGET_FILE:mapfuse_test_plugin>>
")
