// `mapfuse view` end to end: a real run's output folder, the real program serving it on
// loopback, and headless Chromium drawing it (docs/viewer.md).
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli_runner.hpp"
#include "mapfuse/web/headless_browser.hpp"

namespace mapfuse::test {
namespace {
namespace fs = std::filesystem;

/// `mapfuse view DIR --http 127.0.0.1:0` as a child process; its URL read from its output.
class ViewProcess {
 public:
  explicit ViewProcess(const fs::path& folder) {
    int out[2];
    if (pipe(out) != 0) return;
    pid_ = fork();
    if (pid_ == 0) {
      dup2(out[1], 1);
      close(out[0]);
      const std::string exe = (binaryDir() / "bin" / "mapfuse").string();
      execl(exe.c_str(), exe.c_str(), "view", folder.c_str(), "--http", "127.0.0.1:0",
            static_cast<char*>(nullptr));
      _exit(127);
    }
    close(out[1]);
    fd_ = out[0];
    // "viewer: http://127.0.0.1:PORT/" within 60 s (the map is read before it is printed).
    const auto t0 = std::chrono::steady_clock::now();
    while (url_.empty() && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60)) {
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 200) <= 0) continue;
      char buf[512];
      const ssize_t n = read(fd_, buf, sizeof(buf));
      if (n <= 0) break;
      output_.append(buf, static_cast<std::size_t>(n));
      const auto at = output_.find("viewer: ");
      const auto nl = at == std::string::npos ? at : output_.find('\n', at);
      if (nl != std::string::npos) url_ = output_.substr(at + 8, nl - at - 8);
    }
  }
  ~ViewProcess() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);  // Ctrl-C's way out: the command stops its server and exits 0
      int status = 0;
      waitpid(pid_, &status, 0);
    }
    if (fd_ >= 0) close(fd_);
  }
  const std::string& url() const { return url_; }
  const std::string& output() const { return output_; }

 private:
  pid_t pid_ = -1;
  int fd_ = -1;
  std::string url_, output_;
};

/// Pixels of the 3D view (left of the 440-px side panel) farther than `tol` from the background.
int nonBackground(const cv::Mat& bgr) {
  int n = 0;
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols - 440; ++x) {
      const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
      if (std::abs(p[2] - 30) + std::abs(p[1] - 35) + std::abs(p[0] - 41) > 12) ++n;
    }
  return n;
}

int nearColour(const cv::Mat& bgr, int r, int g, int b) {
  int n = 0;
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols - 440; ++x) {
      const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
      if (std::abs(p[2] - r) <= 10 && std::abs(p[1] - g) <= 10 && std::abs(p[0] - b) <= 10) ++n;
    }
  return n;
}

/// The kitchen as two robots, a few dozen frames each: real SLAM, links, fusion, report (~s).
std::string shortKitchenRun(const fs::path& out, int last1, int first2, int last2) {
  return "run " + (sourceDir() / "pipelines" / "fuse_7scenes_two_robots.yaml").string() +
         " --no-progress --set outputs.snapshots=[] --set robots.0.grabber.params.last=" +
         std::to_string(last1) + " --set robots.1.grabber.params.first=" + std::to_string(first2) +
         " --set robots.1.grabber.params.last=" + std::to_string(last2) + " --out " + out.string();
}

nlohmann::json readJson(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

class Viewer : public ::testing::Test {
 protected:
  void SetUp() override {
    if (const std::string why = web::browserUnavailableReason(); !why.empty()) GTEST_SKIP() << why;
    if (!fs::exists("/usr/share/javascript/three/three.min.js"))
      GTEST_SKIP() << "three.js not installed (Debian package libjs-three)";
  }
};

TEST_F(Viewer, ShowsARunsOutputAndItsNumbers) {
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  TempDir dir;
  const fs::path out = dir / "out";
  const CliResult run = runMapfuse(shortKitchenRun(out, 39, 20, 59));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  ViewProcess view(out);
  ASSERT_FALSE(view.url().empty()) << view.output();

  web::HeadlessBrowser browser;
  browser.open(view.url());
  browser.waitFor("document.body.dataset.ready || document.body.dataset.error", 90);
  ASSERT_EQ(browser.evaluate("document.body.dataset.error || ''"), "");
  const std::string png = browser.screenshotPng();
  const cv::Mat img =
      cv::imdecode(cv::Mat(1, static_cast<int>(png.size()), CV_8U, const_cast<char*>(png.data())),
                   cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  // The kitchen's points fill a fair part of the view; both robots' paths are drawn.
  EXPECT_GT(nonBackground(img), (img.cols - 440) * img.rows / 20);
  EXPECT_GT(nearColour(img, 0xe6, 0x19, 0x4b), 20);  // robot1
  EXPECT_GT(nearColour(img, 0x3c, 0xb4, 0x4b), 20);  // robot2

  const nlohmann::json report = readJson(out / "report.json");
  EXPECT_EQ(browser.evaluate("document.getElementById('status').dataset.pointsTotal"),
            std::to_string(report["map"]["points"].get<std::size_t>()));
  ASSERT_EQ(report["robots"].size(), 2u);
  for (const auto& r : report["robots"]) {
    const std::string row = "tr[data-robot=" + r["name"].get<std::string>() + "] ";
    auto cell = [&](const std::string& field) {
      return browser.evaluate("document.querySelector('" + row + "td[data-field=" + field +
                              "]').textContent");
    };
    std::size_t bytes = 0;
    for (const auto& [kind, c] : r["bytes_sent"].items()) bytes += c["bytes"].get<std::size_t>();
    EXPECT_EQ(cell("frames"), std::to_string(r["frames_read"].get<int>()));
    EXPECT_EQ(cell("keyframes"), std::to_string(r["slam"]["keyframes"].get<int>()));
    EXPECT_EQ(cell("links"), std::to_string(r["links"]["links_found"].get<int>()));
    EXPECT_EQ(cell("lost"), std::to_string(r["slam"]["lost"].get<int>()));
    EXPECT_EQ(cell("bytes"), std::to_string(bytes));
  }
  EXPECT_EQ(browser.evaluate("document.querySelectorAll('#groups li').length").get<int>(),
            static_cast<int>(report["fusion"]["groups"].size()));
  if (report["accuracy"].contains("group1")) {
    const double rmse = report["accuracy"]["group1"]["ate_joint"]["translation_m"]["rmse"];
    EXPECT_NEAR(std::stod(browser
                              .evaluate("document.querySelector('#accuracy li.ate')"
                                        ".dataset.rmse")
                              .get<std::string>()),
                rmse, 1e-12);
  }
}

TEST_F(Viewer, MapGrowsWhileARunRewritesTheFolder) {
  // A real `mapfuse run` writes more frames into the folder being viewed; its outputs are
  // replaced atomically, and the page's point count grows without a reload.
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  TempDir dir;
  const fs::path out = dir / "out";
  const CliResult first = runMapfuse(shortKitchenRun(out, 19, 10, 29));
  ASSERT_EQ(first.exit_code, 0) << first.output;
  ViewProcess view(out);
  ASSERT_FALSE(view.url().empty()) << view.output();
  web::HeadlessBrowser browser;
  browser.open(view.url());
  browser.waitFor("document.body.dataset.ready || document.body.dataset.error", 90);
  const std::string shown = "Number(document.getElementById('status').dataset.pointsTotal)";
  const int before = browser.evaluate(shown).get<int>();
  ASSERT_GT(before, 0);
  const CliResult second = runMapfuse(shortKitchenRun(out, 59, 40, 99));
  ASSERT_EQ(second.exit_code, 0) << second.output;
  const int after = readJson(out / "report.json")["map"]["points"].get<int>();
  ASSERT_GT(after, before);
  EXPECT_NO_THROW(browser.waitFor(shown + " === " + std::to_string(after), 30));
}

}  // namespace
}  // namespace mapfuse::test
