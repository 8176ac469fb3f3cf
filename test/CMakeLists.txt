# Cross-module integration tests (CLI end to end, bad input), packaging and formatting checks.
add_test(NAME repo.format
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_format.sh ${PROJECT_SOURCE_DIR})
add_test(NAME repo.package_config
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scripts/package_consumer.sh ${PROJECT_SOURCE_DIR}
          ${PROJECT_BINARY_DIR})
set_tests_properties(repo.package_config PROPERTIES RUN_SERIAL ON)
