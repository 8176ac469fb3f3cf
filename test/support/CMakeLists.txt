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

# A userspace TCP fault proxy (latency, bandwidth cap, scheduled outages; loopback only) for tests
# and benchmarks, and its command line `mapfuse_test_proxy` for scripts (docs/distributed.md).
find_package(Threads REQUIRED)
add_library(mapfuse_fault_proxy STATIC src/fault_proxy.cpp)
target_include_directories(mapfuse_fault_proxy PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mapfuse_fault_proxy PUBLIC Threads::Threads)
set_target_properties(mapfuse_fault_proxy PROPERTIES POSITION_INDEPENDENT_CODE ON)
mapfuse_target_warnings(mapfuse_fault_proxy)
add_executable(mapfuse_test_proxy src/proxy_main.cpp)
target_link_libraries(mapfuse_test_proxy PRIVATE mapfuse_fault_proxy)
mapfuse_target_warnings(mapfuse_test_proxy)
add_executable(mapfuse_test_support_tests test/fault_proxy_test.cpp)
target_link_libraries(mapfuse_test_support_tests PRIVATE mapfuse_fault_proxy mapfuse_test_support
  GTest::gtest GTest::gtest_main)
mapfuse_target_warnings(mapfuse_test_support_tests)
gtest_discover_tests(mapfuse_test_support_tests DISCOVERY_MODE PRE_TEST TEST_PREFIX "support."
  PROPERTIES LABELS support)
