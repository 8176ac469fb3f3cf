# sim: the multi-robot RGB-D simulator (VTK off-screen rendering, Kinect-like noise, TUM output).
mapfuse_add_module(NAME sim
  SOURCES
    src/builtins.cpp
    src/geometry.cpp
    src/motion.cpp
    src/path.cpp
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
  TEST_DEPS mapfuse::io mapfuse::render)

# VTK's object factories (the OpenGL render window) are registered through autoinit.
vtk_module_autoinit(TARGETS mapfuse_sim MODULES VTK::RenderingOpenGL2)
