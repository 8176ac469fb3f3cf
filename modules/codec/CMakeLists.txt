# codec: the keyframe codec (DESIGN §6) — how keyframes travel between robots and to the server.
# Depth and colour codecs are plugins (interfaces depth_codec, color_codec), one file each.
# OpenCV (PNG) and libjpeg are used only inside src/; public headers use core types.

# libjpeg-turbo (Debian libjpeg62-turbo-dev): colour JPEG, RGB in and out without OpenCV's
# conversions (src/jpeg_color.cpp); required.
find_package(JPEG QUIET)
if(NOT JPEG_FOUND)
  message(FATAL_ERROR "mapfuse codec: libjpeg (Debian package libjpeg62-turbo-dev, in "
                      "cmake/debian-packages.txt) was not found; it encodes and decodes the "
                      "keyframe codec's colour. Install it with cmake/install-deps.sh.")
endif()

mapfuse_add_module(NAME codec
  SOURCES
    src/builtins.cpp
    src/interfaces.cpp
    src/jpeg_color.cpp
    src/keyframe_codec.cpp
    src/legacy_formats.cpp
    src/opencv_image.cpp
    src/palette_rans8.cpp
    src/png_color.cpp
    src/png_depth.cpp
    src/quantize.cpp
  PUBLIC_DEPS mapfuse::core
  PRIVATE_DEPS mapfuse::io opencv_core opencv_imgproc opencv_imgcodecs JPEG::JPEG
  TESTS
    test/keyframe_codec_test.cpp
    test/codecs_test.cpp
  TEST_DEPS mapfuse::io opencv_core opencv_imgproc opencv_imgcodecs)

# zstd (Debian libzstd-dev): only a comparison in `mapfuse bench codec`; optional.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(MAPFUSE_ZSTD QUIET IMPORTED_TARGET GLOBAL libzstd)
endif()
