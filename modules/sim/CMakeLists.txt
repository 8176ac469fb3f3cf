# sim: the multi-robot RGB-D simulator (VTK off-screen rendering, Kinect-like noise, TUM output).
mapfuse_add_module(NAME sim
  SOURCES
    src/builtins.cpp
    src/geometry.cpp
    src/motion.cpp
    src/path.cpp
    src/png_writer.cpp
    src/renderer.cpp
    src/scene.cpp
    src/sensor_noise.cpp
    src/simulator.cpp
    src/texture.cpp
    src/top_view.cpp
    src/visibility.cpp
    src/vtk_scene.cpp
  PUBLIC_DEPS mapfuse::core
  PRIVATE_DEPS mapfuse::render mapfuse::io Threads::Threads VTK::CommonCore VTK::CommonDataModel
    VTK::RenderingCore VTK::RenderingOpenGL2
  TESTS
    test/scene_test.cpp
    test/render_test.cpp
    test/tag_test.cpp
  TEST_DEPS mapfuse::io mapfuse::render)

# VTK's object factories (the OpenGL render window) are registered through autoinit.
vtk_module_autoinit(TARGETS mapfuse_sim MODULES VTK::RenderingOpenGL2)

# The frames' PNGs are written with zlib directly, the depth deflated by libdeflate (Debian
# libdeflate-dev) when it is there (half of zlib's time, 25 % smaller files). Without zlib's
# headers OpenCV (through mapfuse::io) writes them.
find_package(ZLIB QUIET)
if(ZLIB_FOUND)
  target_link_libraries(mapfuse_sim PRIVATE ZLIB::ZLIB)
  target_compile_definitions(mapfuse_sim PRIVATE MAPFUSE_SIM_HAVE_ZLIB=1)
endif()
find_library(MAPFUSE_SIM_LIBDEFLATE_LIBRARY NAMES deflate)
find_path(MAPFUSE_SIM_LIBDEFLATE_INCLUDE_DIR NAMES libdeflate.h)
if(MAPFUSE_SIM_LIBDEFLATE_LIBRARY AND MAPFUSE_SIM_LIBDEFLATE_INCLUDE_DIR)
  target_include_directories(mapfuse_sim SYSTEM PRIVATE ${MAPFUSE_SIM_LIBDEFLATE_INCLUDE_DIR})
  target_link_libraries(mapfuse_sim PRIVATE ${MAPFUSE_SIM_LIBDEFLATE_LIBRARY})
  target_compile_definitions(mapfuse_sim PRIVATE MAPFUSE_SIM_HAVE_LIBDEFLATE=1)
endif()

# Robots with `tag: true` wear a tag36h11 AprilTag; its bitmap comes from libapriltag (Debian
# libapriltag-dev). Without the library such scenes fail with a clear UnavailableError.
# (Debian ships image_u8_create/destroy in the separate libapriltag-utils.)
find_library(MAPFUSE_SIM_APRILTAG_LIBRARY NAMES apriltag)
find_library(MAPFUSE_SIM_APRILTAG_UTILS_LIBRARY NAMES apriltag-utils)
set(sim_apriltag_libs ${MAPFUSE_SIM_APRILTAG_LIBRARY})
if(MAPFUSE_SIM_APRILTAG_UTILS_LIBRARY)
  list(APPEND sim_apriltag_libs ${MAPFUSE_SIM_APRILTAG_UTILS_LIBRARY})
endif()
find_path(MAPFUSE_SIM_APRILTAG_INCLUDE_DIR NAMES apriltag/apriltag.h)
if(MAPFUSE_SIM_APRILTAG_LIBRARY AND MAPFUSE_SIM_APRILTAG_INCLUDE_DIR)
  target_include_directories(mapfuse_sim SYSTEM PRIVATE ${MAPFUSE_SIM_APRILTAG_INCLUDE_DIR})
  target_link_libraries(mapfuse_sim PRIVATE ${sim_apriltag_libs})
  target_compile_definitions(mapfuse_sim PRIVATE MAPFUSE_SIM_HAVE_APRILTAG=1)
  if(TARGET mapfuse_sim_tests)
    target_include_directories(mapfuse_sim_tests SYSTEM PRIVATE ${MAPFUSE_SIM_APRILTAG_INCLUDE_DIR})
    target_link_libraries(mapfuse_sim_tests PRIVATE ${sim_apriltag_libs})
    target_compile_definitions(mapfuse_sim_tests PRIVATE MAPFUSE_SIM_HAVE_APRILTAG=1)
  endif()
endif()

# The six-robot hall's convoy through the whole program (`mapfuse run`, rendering included): all six
# robots in one group, joint ATE bounded (test/six_robots_short.sh; exit 77 = skipped without an X
# server). Needs the program, which needs the pipeline module.
if(MAPFUSE_BUILD_TESTS AND "pipeline" IN_LIST MAPFUSE_MODULES)
  add_test(NAME sim.six_robots_short
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test/six_robots_short.sh $<TARGET_FILE:mapfuse>
            ${PROJECT_SOURCE_DIR})
  set_tests_properties(sim.six_robots_short PROPERTIES LABELS "sim;integration" TIMEOUT 900
    SKIP_RETURN_CODE 77)
endif()
