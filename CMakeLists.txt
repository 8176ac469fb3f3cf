cmake_minimum_required(VERSION 3.22)
# C is enabled because Debian's VTK config (pulled in by PCL) needs MPI's C component.
project(mapfuse VERSION 0.1.0 LANGUAGES C CXX)

option(MAPFUSE_BUILD_TESTS "Build unit and integration tests" ON)
option(MAPFUSE_BUILD_BENCHMARKS "Build Google Benchmark and `mapfuse bench` comparisons" ON)
option(MAPFUSE_WERROR "Treat warnings as errors on mapfuse targets" ON)
option(MAPFUSE_WITH_OPEN3D "Use Open3D as a comparison engine in benchmarks, when found" ON)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(MapfuseCompilerCache)
include(MapfuseDependencies)
include(MapfuseModule)
include(MapfuseSanitizers)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
set(BUILD_SHARED_LIBS ON)

if(MAPFUSE_BUILD_TESTS)
  enable_testing()
  include(GoogleTest)
  add_subdirectory(test/support)
endif()

# Modules in dependency order (DESIGN §2); each is one library target mapfuse::<name>.
set(MAPFUSE_ALL_MODULES core io codec registration detection graph fusion mapping render sim eval net pipeline web
  bench)
# `all` (the default) follows this list as it grows. Build folders configured before `all`
# existed cached the whole list of their day, so a version that adds a module (codec) failed to
# configure in them ("target mapfuse::codec not found"); that list is read as `all` once.
set(MAPFUSE_MODULES all CACHE STRING
  "Modules to build: all, or a subset for quick work on one module (dependencies must be included)")
set(mapfuse_modules_before_codec core io registration detection graph fusion mapping render sim eval
  net pipeline web)
set(mapfuse_cached_modules ${MAPFUSE_MODULES})
list(SORT mapfuse_cached_modules)
list(SORT mapfuse_modules_before_codec)
if(mapfuse_cached_modules STREQUAL mapfuse_modules_before_codec)
  message(STATUS "mapfuse: MAPFUSE_MODULES held every module of an earlier version: now 'all'")
  set(MAPFUSE_MODULES all CACHE STRING
    "Modules to build: all, or a subset for quick work on one module (dependencies must be included)"
    FORCE)
endif()
if(MAPFUSE_MODULES STREQUAL "all")
  # A normal variable shadows the cache entry here and below: modules test `IN_LIST MAPFUSE_MODULES`.
  set(MAPFUSE_MODULES ${MAPFUSE_ALL_MODULES})
endif()
foreach(module ${MAPFUSE_ALL_MODULES})
  if(module IN_LIST MAPFUSE_MODULES AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/modules/${module}/CMakeLists.txt)
    add_subdirectory(modules/${module})
  endif()
endforeach()

# The program reaches every module through the pipeline module; a subset without it builds
# libraries (and their tests) only.
if(TARGET mapfuse_pipeline)
  add_subdirectory(apps)
endif()
if(MAPFUSE_BUILD_TESTS)
  add_subdirectory(test)
endif()

include(MapfusePackage)
