# render: VTK off-screen snapshots (PNG) of maps with trajectories.
find_package(X11 QUIET)  # to check for a display before VTK would abort without one

mapfuse_add_module(NAME render
  SOURCES
    src/scene.cpp
    src/snapshot.cpp
  PUBLIC_DEPS mapfuse::core
  PRIVATE_DEPS VTK::CommonCore VTK::CommonDataModel VTK::RenderingCore VTK::RenderingOpenGL2
    VTK::IOImage
  TESTS
    test/scene_test.cpp
    test/snapshot_test.cpp
  TEST_DEPS VTK::IOImage VTK::CommonDataModel)

# VTK's object factories (the OpenGL render window) are registered through autoinit.
vtk_module_autoinit(TARGETS mapfuse_render MODULES VTK::RenderingOpenGL2)
if(X11_FOUND)
  target_link_libraries(mapfuse_render PRIVATE X11::X11)
  target_compile_definitions(mapfuse_render PRIVATE MAPFUSE_HAVE_XLIB)
endif()
