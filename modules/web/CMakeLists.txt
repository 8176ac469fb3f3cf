# web: the map viewer's HTTP server (cpp-httplib, Debian libcpp-httplib-dev) serving one three.js
# page (resources/web; three.js from Debian libjs-three's installed files) and read-only
# endpoints over an output folder; the headless-Chromium driver behind its browser tests and
# `mapfuse bench view`.
find_package(PkgConfig REQUIRED)
pkg_check_modules(MAPFUSE_HTTPLIB QUIET IMPORTED_TARGET cpp-httplib)
if(NOT MAPFUSE_HTTPLIB_FOUND)
  message(FATAL_ERROR "mapfuse web: cpp-httplib (Debian package libcpp-httplib-dev, in "
                      "cmake/debian-packages.txt) was not found. Install it with "
                      "cmake/install-deps.sh, or leave web out of MAPFUSE_MODULES.")
endif()

mapfuse_add_module(NAME web
  SOURCES
    src/access.cpp
    src/headless_browser.cpp
    src/map_payload.cpp
    src/output_folder.cpp
    src/point_owners.cpp
    src/up_direction.cpp
    src/view_bench.cpp
    src/viewer_server.cpp
  PUBLIC_DEPS mapfuse::core nlohmann_json::nlohmann_json
  PRIVATE_DEPS mapfuse::io PkgConfig::MAPFUSE_HTTPLIB
  TESTS
    test/access_test.cpp
    test/browser_test.cpp
    test/map_payload_test.cpp
    test/output_folder_test.cpp
    test/point_owners_test.cpp
    test/server_test.cpp
  TEST_DEPS mapfuse::io PkgConfig::MAPFUSE_HTTPLIB opencv_core opencv_imgcodecs)

target_compile_definitions(mapfuse_web PRIVATE
  MAPFUSE_WEB_SOURCE_RESOURCES="${PROJECT_SOURCE_DIR}/resources/web"
  MAPFUSE_WEB_INSTALL_RESOURCES="${CMAKE_INSTALL_FULL_DATADIR}/mapfuse/web")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/resources/web/ DESTINATION ${CMAKE_INSTALL_DATADIR}/mapfuse/web)
