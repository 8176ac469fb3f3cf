# mapfuse_add_module(NAME <name>
#   SOURCES <src/*.cpp...>
#   PUBLIC_DEPS <targets...>     # appear in the module's public headers
#   PRIVATE_DEPS <targets...>    # used only inside src/
#   TESTS <test/*.cpp...>        # one GoogleTest executable mapfuse_<name>_tests
#   TEST_DEPS <targets...>)
# creates the library mapfuse_<name> (alias mapfuse::<name>) with include/ as its public include
# directory, warnings (as errors when MAPFUSE_WERROR) and install/export rules.
set(MAPFUSE_WARNINGS -Wall -Wextra -Wnon-virtual-dtor -Woverloaded-virtual)

function(mapfuse_target_warnings target)
  target_compile_options(${target} PRIVATE ${MAPFUSE_WARNINGS})
  if(MAPFUSE_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

function(mapfuse_add_module)
  cmake_parse_arguments(M "" "NAME" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS;TESTS;TEST_DEPS" ${ARGN})
  set(target mapfuse_${M_NAME})
  add_library(${target} ${M_SOURCES})
  add_library(mapfuse::${M_NAME} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${M_NAME} OUTPUT_NAME mapfuse_${M_NAME}
    VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${target} PUBLIC ${M_PUBLIC_DEPS} PRIVATE ${M_PRIVATE_DEPS})
  target_compile_features(${target} PUBLIC cxx_std_17)
  mapfuse_target_warnings(${target})
  install(TARGETS ${target} EXPORT mapfuseTargets
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  set_property(GLOBAL APPEND PROPERTY MAPFUSE_MODULES ${M_NAME})

  if(MAPFUSE_BUILD_TESTS AND M_TESTS)
    set(test_target mapfuse_${M_NAME}_tests)
    add_executable(${test_target} ${M_TESTS})
    target_link_libraries(${test_target} PRIVATE ${target} ${M_TEST_DEPS}
      mapfuse_test_support GTest::gtest GTest::gtest_main)
    mapfuse_target_warnings(${test_target})
    # PRE_TEST: list the tests when ctest runs, not at build time (keeps the build lean).
    gtest_discover_tests(${test_target} DISCOVERY_MODE PRE_TEST TEST_PREFIX "${M_NAME}."
      PROPERTIES LABELS ${M_NAME})
  endif()
endfunction()
