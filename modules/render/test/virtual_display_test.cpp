// The private Xvfb: started when there is no $DISPLAY, usable for rendering, gone afterwards.
#include <signal.h>
#include <sys/wait.h>

#include <cerrno>
#include <cstdlib>
#include <optional>
#include <string>

#include <gtest/gtest.h>

#include "mapfuse/render/snapshot.hpp"
#include "mapfuse/render/virtual_display.hpp"

namespace mapfuse::render {
namespace {

TEST(VirtualDisplay, StartsWithoutDisplayAndStopsAtTheEnd) {
  if (findOnPath("Xvfb").empty()) GTEST_SKIP() << "Xvfb is not installed";
  std::optional<std::string> old;
  if (const char* d = std::getenv("DISPLAY")) old = d;
  ::unsetenv("DISPLAY");
  {
    auto display = VirtualDisplay::startIfNeeded();
    ASSERT_NE(display, nullptr);
    ASSERT_NE(std::getenv("DISPLAY"), nullptr);
    EXPECT_EQ(display->display(), std::getenv("DISPLAY"));
    EXPECT_EQ(offscreenUnavailableReason(), "");
    EXPECT_EQ(VirtualDisplay::startIfNeeded(), nullptr) << "a display is set now";
  }
  EXPECT_EQ(std::getenv("DISPLAY"), nullptr);
  EXPECT_NE(offscreenUnavailableReason(), "");
  if (old) ::setenv("DISPLAY", old->c_str(), 1);
}

TEST(VirtualDisplay, FindsProgramsOnPathOnly) {
  EXPECT_NE(findOnPath("sh"), "");
  EXPECT_EQ(findOnPath("mapfuse-no-such-program"), "");
}

}  // namespace
}  // namespace mapfuse::render
