// The viewer page in a real browser (headless Chromium, SwiftShader WebGL) against the real
// server on loopback, on a known output folder: what it draws and what its table says.
#include <fcntl.h>
#include <cstring>
#include <filesystem>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "fixture.hpp"
#include "mapfuse/test/support.hpp"
#include "mapfuse/web/headless_browser.hpp"
#include "mapfuse/web/map_payload.hpp"
#include "mapfuse/web/output_folder.hpp"
#include "mapfuse/web/viewer_server.hpp"

namespace mapfuse::web {
namespace fs = std::filesystem;

/// Pixels of the 3D view (left of the 440-px side panel) within `tol` of `rgb` in every channel.
int countColour(const cv::Mat& bgr, cv::Vec3b rgb, int tol, int panel_px = 440) {
  int n = 0;
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols - panel_px; ++x) {
      const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
      if (std::abs(p[2] - rgb[0]) <= tol && std::abs(p[1] - rgb[1]) <= tol &&
          std::abs(p[0] - rgb[2]) <= tol)
        ++n;
    }
  return n;
}

cv::Mat decodePng(const std::string& png) {
  return cv::imdecode(
      cv::Mat(1, static_cast<int>(png.size()), CV_8U, const_cast<char*>(png.data())),
      cv::IMREAD_COLOR);
}

const cv::Vec3b kBackground{30, 35, 41};                               // #1e2329
const cv::Vec3b kRobot1{0xe6, 0x19, 0x4b}, kRobot2{0x3c, 0xb4, 0x4b};  // robotColor(0), (1)

class BrowserTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (const std::string why = browserUnavailableReason(); !why.empty()) GTEST_SKIP() << why;
    if (!fs::exists(threeJsDir() + "/three.min.js"))
      GTEST_SKIP() << "three.js not found in " << threeJsDir() << " (Debian package libjs-three)";
    test::writeFixtureFolder(dir.path());
    open();
  }
  /// The server on the folder and the page loaded in a fresh browser.
  void open() {
    ViewerOptions o;
    o.folder = dir.path().string();
    o.port = 0;
    server = std::make_unique<ViewerServer>(o);
    browser = std::make_unique<HeadlessBrowser>();
    browser->open(server->url());
    browser->waitFor("document.body.dataset.ready || document.body.dataset.error", 60);
    ASSERT_EQ(browser->evaluate("document.body.dataset.error || ''"), "");
  }
  cv::Mat screenshot() { return decodePng(browser->screenshotPng()); }
  /// Clicks an element and waits for the frame it causes.
  void click(const std::string& selector) {
    browser->evaluate("document.querySelector('" + selector + "').click()");
    browser->evaluate(
        "new Promise((ok) => requestAnimationFrame(() => requestAnimationFrame(ok)))");
  }
  std::string status(const std::string& field) {
    return browser->evaluate("document.getElementById('status').dataset." + field)
        .get<std::string>();
  }

  mapfuse::test::TempDir dir;
  std::unique_ptr<ViewerServer> server;
  std::unique_ptr<HeadlessBrowser> browser;
};

TEST(HeadlessBrowserStart, WhenItsPipesAreFds3And4) {
  // A process with nothing open but stdin/out/err gets fds 3 and 4 for the browser's pipes: the
  // very numbers Chromium reads them on (it once found them closed there and exited).
  if (const std::string why = browserUnavailableReason(); !why.empty()) GTEST_SKIP() << why;
  if (fcntl(3, F_GETFD) != -1 || fcntl(4, F_GETFD) != -1)
    GTEST_SKIP() << "fds 3 and 4 are taken in this process";
  HeadlessBrowser browser;
  browser.open("about:blank");
  EXPECT_EQ(browser.evaluate("6 * 7"), 42);
}

TEST_F(BrowserTest, DrawsTheMapAndEachRobotInItsColour) {
  const cv::Mat img = screenshot();
  ASSERT_FALSE(img.empty());
  const int view_px = (img.cols - 440) * img.rows;
  const int background = countColour(img, kBackground, 2);
  // The room fills a good part of the view (measured: about half of it).
  EXPECT_GT(view_px - background, view_px / 5);
  EXPECT_GT(countColour(img, {150, 120, 90}, 12), 2000);  // the floor's colour
  EXPECT_GT(countColour(img, kRobot1, 10), 40);           // robot1's path and marker
  EXPECT_GT(countColour(img, kRobot2, 10), 40);
  EXPECT_EQ(browser->evaluate("document.getElementById('status').dataset.points"),
            std::to_string(test::roomCloud().size()));
  EXPECT_EQ(browser->evaluate("document.getElementById('status').dataset.links"), "1");
  EXPECT_EQ(browser->evaluate("document.getElementById('up-info').dataset.upSource"), "floor");
}

TEST_F(BrowserTest, DrawsAgainWhenItsLostWebGLContextIsRestored) {
  // What SwiftShader does on a loaded machine, done on purpose (WEBGL_lose_context): the context
  // goes, the view with it; when the browser gives it back the page draws the map again by
  // itself, its geometry uploaded anew.
  const cv::Vec3b floor{150, 120, 90};
  const int floor_px = countColour(screenshot(), floor, 12);
  ASSERT_GT(floor_px, 2000);
  browser->evaluate(
      "window.loseContext = viewer.gl().getExtension('WEBGL_lose_context'); "
      "loseContext.loseContext()");
  ASSERT_NO_THROW(
      browser->waitFor("document.getElementById('status').dataset.contextLosses === '1'", 10));
  EXPECT_LT(countColour(screenshot(), floor, 12), 100);  // a lost context shows nothing
  const std::string frames =
      browser->evaluate("document.getElementById('status').dataset.frames || '0'");
  browser->evaluate("loseContext.restoreContext()");
  ASSERT_NO_THROW(
      browser->waitFor("document.getElementById('status').dataset.contextRestores === '1'", 10));
  ASSERT_NO_THROW(browser->waitFor(
      "Number(document.getElementById('status').dataset.frames || 0) > " + frames, 10));
  EXPECT_GT(countColour(screenshot(), floor, 12), floor_px * 9 / 10);
  EXPECT_EQ(browser->evaluate("document.body.dataset.error || ''"), "");
}

TEST_F(BrowserTest, RobotSwitchHidesItsPointsAndPath) {
  // Points in their robot's colour: robot1 has the y < 0 half of the room, robot2 the other.
  click("#colour-by-robot");
  const cv::Mat both = screenshot();
  const int r1 = countColour(both, kRobot1, 10), r2 = countColour(both, kRobot2, 10);
  EXPECT_GT(r1, 2000);  // far more than its path and marker (measured: about 100 pixels)
  EXPECT_GT(r2, 2000);
  EXPECT_EQ(status("pointsDrawn"), std::to_string(test::roomCloud().size()));

  // Switching robot1 off takes every pixel of its colour away, robot2's stay.
  click("tr[data-robot=robot1] .robot-toggle");
  const cv::Mat off = screenshot();
  EXPECT_LT(countColour(off, kRobot1, 10), 5);
  EXPECT_GT(countColour(off, kRobot2, 10), r2 * 9 / 10);
  const int left = std::stoi(status("pointsDrawn"));
  EXPECT_GT(left, 0);
  EXPECT_LT(left, static_cast<int>(test::roomCloud().size()));

  // In the map's own colours too: with both off, hardly anything but the background is left.
  click("#colour-by-robot");
  click("tr[data-robot=robot2] .robot-toggle");
  const cv::Mat none = screenshot();
  const int view_px = (none.cols - 440) * none.rows;
  EXPECT_GT(countColour(none, kBackground, 2), view_px * 99 / 100);
  EXPECT_EQ(status("pointsDrawn"), "0");
  click("tr[data-robot=robot1] .robot-toggle");
  EXPECT_LT(countColour(screenshot(), kBackground, 2), view_px * 95 / 100);
}

TEST_F(BrowserTest, RobotTableEqualsTheReport) {
  const nlohmann::json report = test::fixtureReport();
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
    EXPECT_EQ(cell("lag"), "—");  // a finished run has no lag
  }
  EXPECT_EQ(browser->evaluate("document.querySelector('#groups li').textContent"),
            "group 1: robot1, robot2");
  EXPECT_EQ(browser->evaluate("document.querySelector('#accuracy li.ate').dataset.rmse"), "0.0123");
}

TEST_F(BrowserTest, PresetsAndPngExport) {
  browser->evaluate("document.getElementById('preset-top').click()");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  // Seen from above, the floor covers most of the view.
  const cv::Mat top = screenshot();
  EXPECT_GT(countColour(top, {150, 120, 90}, 12), (top.cols - 440) * top.rows / 5);
  // The button's image is the canvas as drawn (preserveDrawingBuffer), not a blank one.
  const std::string url =
      browser->evaluate("document.querySelector('#view canvas').toDataURL('image/png')")
          .get<std::string>();
  ASSERT_EQ(url.rfind("data:image/png;base64,", 0), 0u);
  const cv::Mat png = decodePng(decodeBase64(url.substr(22)));
  ASSERT_FALSE(png.empty());
  EXPECT_GT(countColour(png, {150, 120, 90}, 12, 0), png.cols * png.rows / 10);
  EXPECT_NO_THROW(browser->evaluate("document.getElementById('save-png').click()"));
}

TEST_F(BrowserTest, FollowsALiveFolderThenTheFinalOutputs) {
  // A live run publishes versions into live/; the page shows each as it comes, then the final
  // outputs the run writes at its end.
  fs::remove_all(dir.path());
  fs::create_directories(dir.path());
  test::publishLiveVersion(dir.path(), 1, test::roomUpTo(-2.0f));
  open();
  EXPECT_EQ(status("live"), "1");
  EXPECT_EQ(status("pointsTotal"), std::to_string(test::roomUpTo(-2.0f).size()));
  for (int v = 2; v <= 3; ++v) {
    const PointCloudRGB map = test::roomUpTo(-2.0f + 2.0f * (v - 1));
    test::publishLiveVersion(dir.path(), v, map);
    EXPECT_NO_THROW(browser->waitFor("document.getElementById('status').dataset.pointsTotal === '" +
                                         std::to_string(map.size()) + "'",
                                     20));
  }
  // The live table's counters.
  EXPECT_EQ(
      browser->evaluate("document.querySelector('tr[data-robot=robot1] td[data-field=frames]')"
                        ".textContent"),
      "40");
  EXPECT_EQ(browser->evaluate("document.querySelector('tr[data-robot=robot1] td[data-field=lag]')"
                              ".textContent"),
            "0.75");
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  test::writeFixtureFolder(dir.path());
  EXPECT_NO_THROW(browser->waitFor("document.getElementById('status').dataset.live === '0'", 20));
  EXPECT_EQ(status("pointsTotal"), std::to_string(test::roomCloud().size()));
}

/// Per chunk of a full map payload, in id order: [id, count, sum of its int16 position words,
/// sum of its colour bytes] (what the page holds, summed the same way, must equal it).
nlohmann::json chunkSums(const std::string& payload) {
  std::uint32_t n = 0, m = 0;
  std::memcpy(&n, payload.data() + 8, 4);
  std::memcpy(&m, payload.data() + 40, 4);
  const nlohmann::json index = nlohmann::json::parse(payload.substr(kMapHeaderBytes, m));
  EXPECT_EQ(index["base"], "");
  nlohmann::json out = nlohmann::json::array();
  std::size_t k = 0;
  for (const auto& c : index["chunks"]) {
    const std::size_t count = c["count"].get<std::size_t>();
    double sp = 0, sc = 0;
    for (std::size_t i = 4 * k; i < 4 * (k + count); ++i) {
      std::int16_t q = 0;
      std::memcpy(&q, payload.data() + kMapHeaderBytes + m + 2 * i, 2);
      sp += q;
      sc += static_cast<unsigned char>(payload[kMapHeaderBytes + m + 8 * n + i]);
    }
    out.push_back({c["id"], count, sp, sc});
    k += count;
  }
  return out;
}

TEST_F(BrowserTest, ALiveMapArrivesAsDeltasThatMakeTheFullMap) {
  // Each new live version of a growing map comes as a delta from the one the page holds; what
  // the page then draws is, chunk by chunk and byte by byte, the full map of that version.
  fs::remove_all(dir.path());
  fs::create_directories(dir.path());
  test::publishLiveVersion(dir.path(), 1, test::roomUpTo(-1.0f));
  open();
  int shown = std::stoi(status("points"));
  // Versions 2 and 3 grow; 4 is version 1's map again (chunks of 2 and 3 must go).
  for (int v = 2; v <= 4; ++v) {
    test::publishLiveVersion(dir.path(), v,
                             test::roomUpTo(v == 4 ? -1.0f : -1.0f + 1.0f * (v - 1)));
    // The server's own reading of the folder, done a second time: the full map of this version.
    const OutputFolder folder(dir.path().string(), ViewerOptions{}.point_budget);
    const std::string map_version = folder.versionJson()["parts"]["map"];
    ASSERT_NO_THROW(browser->waitFor(
        "document.getElementById('status').dataset.mapVersion === '" + map_version + "'", 20));
    EXPECT_EQ(status("mapDeltas"), std::to_string(v - 1));
    const int now = std::stoi(status("points"));
    if (v < 4) {
      EXPECT_GT(now, shown) << "version " << v;
    }
    shown = now;
    const nlohmann::json held = nlohmann::json::parse(
        browser
            ->evaluate("JSON.stringify([...viewer.state.chunks.values()].map((o) => {"
                       "  let sp = 0, sc = 0;"
                       "  for (const q of o.geometry.attributes.position.array) sp += q;"
                       "  for (const c of o.geometry.attributes.color.array) sc += c;"
                       "  return [o.userData.id, o.userData.count, sp, sc];"
                       "}).sort((a, b) => (a[0] < b[0] ? -1 : 1)))")
            .get<std::string>());
    EXPECT_EQ(held, chunkSums(*folder.mapPayload())) << "version " << v;
  }
  EXPECT_EQ(shown, static_cast<int>(test::roomUpTo(-1.0f).size()));
}

TEST_F(BrowserTest, ReloadsWhenTheFolderIsRewritten) {
  // The page polls /api/version; an atomic rewrite of the map (a live server's refresh) shows.
  const int before = std::stoi(
      browser->evaluate("document.getElementById('status').dataset.points").get<std::string>());
  PointCloudRGB bigger = test::roomCloud();
  const PointCloudRGB extra = test::roomCloud(Eigen::Isometry3f(Eigen::Translation3f(0, 0, 3)));
  bigger.points.insert(bigger.points.end(), extra.points.begin(), extra.points.end());
  bigger.colors.insert(bigger.colors.end(), extra.colors.begin(), extra.colors.end());
  io::writePly(bigger, (dir.path() / "map.ply").string());
  const std::string expr =
      "Number(document.getElementById('status').dataset.points) > " + std::to_string(before);
  EXPECT_NO_THROW(browser->waitFor(expr, 20));
  EXPECT_EQ(browser->evaluate("document.getElementById('status').dataset.points"),
            std::to_string(bigger.size()));
}

}  // namespace mapfuse::web
