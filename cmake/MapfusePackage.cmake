# Exported package config: another CMake project can
#   find_package(mapfuse REQUIRED) ; target_link_libraries(app PRIVATE mapfuse::io)
include(CMakePackageConfigHelpers)
get_property(MAPFUSE_MODULES GLOBAL PROPERTY MAPFUSE_MODULES)
set(MAPFUSE_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/mapfuse)
install(EXPORT mapfuseTargets NAMESPACE mapfuse:: DESTINATION ${MAPFUSE_CMAKE_DIR})
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/mapfuseConfig.cmake.in
  ${CMAKE_BINARY_DIR}/mapfuseConfig.cmake INSTALL_DESTINATION ${MAPFUSE_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_BINARY_DIR}/mapfuseConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/mapfuseConfig.cmake ${CMAKE_BINARY_DIR}/mapfuseConfigVersion.cmake
  ${CMAKE_CURRENT_LIST_DIR}/MapfuseDependencies.cmake
  DESTINATION ${MAPFUSE_CMAKE_DIR})
