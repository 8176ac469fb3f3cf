# render: VTK off-screen snapshots (PNG) of maps with trajectories, trajectory error plots
# (OpenCV), and a private Xvfb for machines without a display.
find_package(X11 QUIET)  # to check for a display before VTK would abort without one

mapfuse_add_module(NAME render
  SOURCES
    src/scene.cpp
    src/snapshot.cpp
    src/trajectory_plot.cpp
    src/up_axis.cpp
    src/virtual_display.cpp
  PUBLIC_DEPS mapfuse::core
  PRIVATE_DEPS VTK::CommonCore VTK::CommonDataModel VTK::RenderingCore VTK::RenderingOpenGL2
    VTK::IOImage opencv_core opencv_imgproc opencv_imgcodecs
  TESTS
    test/scene_test.cpp
    test/snapshot_test.cpp
    test/trajectory_plot_test.cpp
    test/up_axis_test.cpp
    test/virtual_display_test.cpp
  TEST_DEPS VTK::IOImage VTK::CommonDataModel opencv_core opencv_imgcodecs)

# VTK's object factories (the OpenGL render window) are registered through autoinit.
vtk_module_autoinit(TARGETS mapfuse_render MODULES VTK::RenderingOpenGL2)
if(X11_FOUND)
  target_link_libraries(mapfuse_render PRIVATE X11::X11)
  target_compile_definitions(mapfuse_render PRIVATE MAPFUSE_HAVE_XLIB)
endif()
