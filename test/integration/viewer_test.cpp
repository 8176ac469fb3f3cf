// `mapfuse view` end to end: a real run's output folder, the real program serving it on
// loopback, and headless Chromium drawing it (docs/viewer.md).
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <algorithm>
#include <cctype>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli_runner.hpp"
#include "mapfuse/web/headless_browser.hpp"

namespace mapfuse::test {
namespace {
namespace fs = std::filesystem;

/// Frames per robot in the live run: a few seconds of the recording at its pace.
constexpr int kLiveLast = 119;

/// The real `mapfuse` program as a child process (`args` after the program name), with its
/// output read on a thread (so a chatty child never blocks on a full pipe) and the viewer's URL
/// taken from its "viewer: URL" line.
class MapfuseProcess {
 public:
  explicit MapfuseProcess(const std::vector<std::string>& args) {
    int out[2];
    if (pipe(out) != 0) return;
    pid_ = fork();
    if (pid_ == 0) {
      dup2(out[1], 1);
      dup2(out[1], 2);
      close(out[0]);
      setenv("MAPFUSE_DATA", dataDir().c_str(), 1);
      const std::string exe = (binaryDir() / "bin" / "mapfuse").string();
      std::vector<char*> argv{const_cast<char*>(exe.c_str())};
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      execv(exe.c_str(), argv.data());
      _exit(127);
    }
    close(out[1]);
    reader_ = std::thread([this, fd = out[0]] {
      char buf[4096];
      for (ssize_t n; (n = read(fd, buf, sizeof(buf))) > 0;) {
        std::lock_guard<std::mutex> lock(mutex_);
        output_.append(buf, static_cast<std::size_t>(n));
      }
      close(fd);
    });
  }
  ~MapfuseProcess() {
    stop();
    if (reader_.joinable()) reader_.join();
  }
  /// "http://127.0.0.1:PORT/" once printed (within `timeout_s`), else "".
  std::string url(double timeout_s = 60) {
    const auto t0 = std::chrono::steady_clock::now();
    for (;;) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        const auto at = output_.find("viewer: ");
        const auto nl = at == std::string::npos ? at : output_.find('\n', at);
        if (nl != std::string::npos) return output_.substr(at + 8, nl - at - 8);
      }
      if (std::chrono::steady_clock::now() - t0 > std::chrono::duration<double>(timeout_s))
        return "";
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }
  std::string output() {
    std::lock_guard<std::mutex> lock(mutex_);
    return output_;
  }
  /// SIGTERM (Ctrl-C's way out: the command stops its server and exits 0); the exit code.
  int stop() {
    if (pid_ <= 0) return exit_code_;
    kill(pid_, SIGTERM);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return exit_code_;
  }

 private:
  pid_t pid_ = -1;
  int exit_code_ = -1;
  std::thread reader_;
  std::mutex mutex_;
  std::string output_;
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
    // Started first: Chromium starts up while the program does.
    browser = std::make_unique<web::HeadlessBrowser>();
  }
  /// `mapfuse view DIR` on a free loopback port, and the page loaded in headless Chromium.
  void view(const fs::path& folder) {
    process = std::make_unique<MapfuseProcess>(
        std::vector<std::string>{"view", folder.string(), "--http", "127.0.0.1:0"});
    load(process->url());
  }
  /// The page at `url` loaded (first frame drawn) in `browser`, or a test failure.
  void load(const std::string& url) {
    ASSERT_FALSE(url.empty()) << process->output();
    browser->open(url);
    browser->waitFor("document.body.dataset.ready || document.body.dataset.error", 90);
    ASSERT_EQ(browser->evaluate("document.body.dataset.error || ''"), "");
  }
  nlohmann::json status(const std::string& field) {
    return browser->evaluate("document.getElementById('status').dataset." + field);
  }

  std::unique_ptr<MapfuseProcess> process;
  std::unique_ptr<web::HeadlessBrowser> browser;
};

TEST_F(Viewer, ShowsARunsOutputAndItsNumbers) {
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  TempDir dir;
  const fs::path out = dir / "out";
  const CliResult run = runMapfuse(shortKitchenRun(out, 39, 20, 59));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  view(out);
  if (HasFatalFailure()) return;
  const std::string png = browser->screenshotPng();
  const cv::Mat img =
      cv::imdecode(cv::Mat(1, static_cast<int>(png.size()), CV_8U, const_cast<char*>(png.data())),
                   cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  // The kitchen's points fill a fair part of the view; both robots' paths are drawn.
  EXPECT_GT(nonBackground(img), (img.cols - 440) * img.rows / 20);
  EXPECT_GT(nearColour(img, 0xe6, 0x19, 0x4b), 20);  // robot1
  EXPECT_GT(nearColour(img, 0x3c, 0xb4, 0x4b), 20);  // robot2

  const nlohmann::json report = readJson(out / "report.json");
  EXPECT_EQ(status("pointsTotal"), std::to_string(report["map"]["points"].get<std::size_t>()));
  ASSERT_EQ(report["robots"].size(), 2u);
  for (const auto& r : report["robots"]) {
    const std::string row = "tr[data-robot=" + r["name"].get<std::string>() + "] ";
    auto cell = [&](const std::string& field) {
      return browser->evaluate("document.querySelector('" + row + "td[data-field=" + field +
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
  EXPECT_EQ(browser->evaluate("document.querySelectorAll('#groups li').length").get<int>(),
            static_cast<int>(report["fusion"]["groups"].size()));
  if (report["accuracy"].contains("group1")) {
    const double rmse = report["accuracy"]["group1"]["ate_joint"]["translation_m"]["rmse"];
    EXPECT_NEAR(std::stod(browser
                              ->evaluate("document.querySelector('#accuracy li.ate')"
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
  view(out);
  if (HasFatalFailure()) return;
  const std::string shown = "Number(document.getElementById('status').dataset.pointsTotal)";
  const int before = browser->evaluate(shown).get<int>();
  ASSERT_GT(before, 0);
  const CliResult second = runMapfuse(shortKitchenRun(out, 59, 40, 99));
  ASSERT_EQ(second.exit_code, 0) << second.output;
  const int after = readJson(out / "report.json")["map"]["points"].get<int>();
  ASSERT_GT(after, before);
  EXPECT_NO_THROW(browser->waitFor(shown + " === " + std::to_string(after), 30));
}

TEST_F(Viewer, WatchesALiveRunGrow) {
  // `mapfuse run --http` with live fusion, the recording played at its pace: the page shows the
  // live versions as they are published (the point count grows while the run goes on), then
  // the run's final outputs.
  MAPFUSE_REQUIRE_DATA(kitchen, "7scenes-redkitchen");
  TempDir dir;
  const fs::path out = dir / "out";
  const std::string yaml = (sourceDir() / "pipelines" / "fuse_7scenes_two_robots.yaml").string();
  process = std::make_unique<MapfuseProcess>(
      std::vector<std::string>{"run",
                               yaml,
                               "--no-progress",
                               "--out",
                               out.string(),
                               "--http",
                               "127.0.0.1:0",
                               "--set",
                               "outputs.snapshots=[]",
                               "--set",
                               "fusion.mode=live",
                               "--set",
                               "fusion.live.period_s=0.5",
                               "--set",
                               "playback.speed=1",
                               "--set",
                               "robots.0.grabber.params.last=" + std::to_string(kLiveLast),
                               "--set",
                               "robots.1.grabber.params.first=40",
                               "--set",
                               "robots.1.grabber.params.last=" + std::to_string(40 + kLiveLast)});
  load(process->url());
  if (HasFatalFailure()) return;
  // Every point count the page showed while it was live, in order.
  std::vector<long> live_counts;
  std::string live_lost;  // the first robot's "lost" cell while a live version was shown
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(50)) {
    const bool live = status("live") == "1";
    const long n = std::stol(status("pointsTotal").get<std::string>());
    if (!live && fs::exists(out / "report.json")) break;  // the final outputs are shown
    if (live && (live_counts.empty() || live_counts.back() != n)) live_counts.push_back(n);
    if (live)
      live_lost = browser
                      ->evaluate(
                          "(document.querySelector('#robots tbody td[data-field=lost]') "
                          "|| {}).textContent || ''")
                      .get<std::string>();
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  // The live report tells each robot's lost frames (a number, not "—").
  EXPECT_TRUE(!live_lost.empty() && std::all_of(live_lost.begin(), live_lost.end(), ::isdigit))
      << "lost frames in the live table: '" << live_lost << "'";
  ASSERT_GE(live_counts.size(), 2u) << "the page saw too few live versions; output:\n"
                                    << process->output();
  EXPECT_GT(*std::max_element(live_counts.begin(), live_counts.end()), live_counts.front());
  // Then the final map, as report.json counts it.
  ASSERT_TRUE(fs::exists(out / "report.json")) << process->output();
  const long final_points = readJson(out / "report.json")["map"]["points"].get<long>();
  EXPECT_NO_THROW(browser->waitFor(
      "document.getElementById('status').dataset.pointsTotal === '" + std::to_string(final_points) +
          "' && document.getElementById('status').dataset.live === '0'",
      30))
      << "shown: " << status("pointsTotal") << " points, live " << status("live") << ", version "
      << browser->evaluate("document.body.dataset.version || ''")
      << "; the server's: " << browser->evaluate("fetch('api/version').then((r) => r.text())");
  EXPECT_EQ(process->stop(), 0) << process->output();
}

}  // namespace
}  // namespace mapfuse::test
