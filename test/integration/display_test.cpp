// Rendering without a display: `mapfuse` starts its own Xvfb when $DISPLAY is unset and Xvfb is
// installed, stops it when it exits, and says what to install (exit code 4) when neither exists.
#include <signal.h>

#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <string>

#include <gtest/gtest.h>

#include "cli_runner.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::test {
namespace {

namespace fs = std::filesystem;

/// Sets or clears an environment variable (the program inherits it) and restores it at scope end.
class EnvFor {
 public:
  EnvFor(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value)
      ::setenv(name, value, 1);
    else
      ::unsetenv(name);
  }
  ~EnvFor() {
    if (old_)
      ::setenv(name_, old_->c_str(), 1);
    else
      ::unsetenv(name_);
  }
  EnvFor(const EnvFor&) = delete;
  EnvFor& operator=(const EnvFor&) = delete;

 private:
  const char* name_;
  std::optional<std::string> old_;
};

/// `mapfuse render` of a 20 x 20 red grid (ASCII PLY written here) to DIR/top.png.
std::string renderGrid(const TempDir& dir) {
  std::ofstream ply(dir / "map.ply");
  ply << "ply\nformat ascii 1.0\nelement vertex 400\nproperty float x\nproperty float y\n"
         "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
         "end_header\n";
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j) ply << i * 0.05 << " " << j * 0.05 << " 0 200 30 30\n";
  return "render " + (dir / "map.ply").string() + " --view top -o " + (dir / "top.png").string();
}

TEST(Display, WithoutDisplayMapfuseStartsAndStopsItsOwnXvfb) {
  if (std::system("command -v Xvfb >/dev/null 2>&1") != 0) GTEST_SKIP() << "Xvfb not installed";
  TempDir dir;
  const std::string cmd = "--log-level debug " + renderGrid(dir);
  EnvFor no_display("DISPLAY", nullptr);
  const auto r = runMapfuse(cmd);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_GT(fs::file_size(dir / "top.png"), 1000u);
  std::smatch m;
  ASSERT_TRUE(
      std::regex_search(r.output, m, std::regex("started \\S*Xvfb on :[0-9]+ \\(pid ([0-9]+)\\)")))
      << r.output;
  const pid_t pid = std::stoi(m[1]);
  EXPECT_TRUE(::kill(pid, 0) != 0 && errno == ESRCH) << "Xvfb " << pid << " outlived mapfuse";
}

TEST(Display, WithoutDisplayOrXvfbExitsWithCode4NamingXvfb) {
  TempDir dir;
  const std::string cmd = renderGrid(dir);
  EnvFor no_display("DISPLAY", nullptr);
  EnvFor no_xvfb("PATH", dir.path().c_str());  // nothing on PATH: Xvfb cannot be found
  const auto r = runMapfuse(cmd);
  EXPECT_EQ(r.exit_code, 4) << r.output;
  EXPECT_NE(r.output.find("mapfuse: error:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("no X display"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("apt-get install xvfb"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "top.png"));
}

TEST(Display, CommandsThatDoNotRenderStartNoXvfb) {
  EnvFor no_display("DISPLAY", nullptr);
  const auto r = runMapfuse("--log-level debug describe voxel");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.find("Xvfb"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace mapfuse::test
