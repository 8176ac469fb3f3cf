// The viewer's HTTP server on loopback, asked with raw requests (no client library rewriting
// the paths): what it serves, what it refuses.
#include "mapfuse/web/viewer_server.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>

#include "fixture.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/io/point_cloud_io.hpp"
#include "mapfuse/test/support.hpp"
#include "mapfuse/web/map_payload.hpp"

namespace mapfuse::web {
namespace fs = std::filesystem;

struct Reply {
  int status = 0;
  std::string headers, body;
};

/// One request over a fresh connection, sent byte for byte as given.
Reply rawRequest(int port, const std::string& request) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  Reply r;
  if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0) {
    close(fd);
    return r;
  }
  (void)!write(fd, request.data(), request.size());
  std::string all;
  char buf[65536];
  for (ssize_t n; (n = read(fd, buf, sizeof(buf))) > 0;) all.append(buf, static_cast<size_t>(n));
  close(fd);
  const auto end = all.find("\r\n\r\n");
  if (all.rfind("HTTP/1.1 ", 0) != 0 || end == std::string::npos) return r;
  r.status = std::stoi(all.substr(9, 3));
  r.headers = all.substr(0, end);
  r.body = all.substr(end + 4);
  return r;
}

Reply get(int port, const std::string& target, const std::string& extra = "",
          const std::string& method = "GET") {
  return rawRequest(port, method + " " + target + " HTTP/1.1\r\nHost: 127.0.0.1:" +
                              std::to_string(port) + "\r\n" + extra + "Connection: close\r\n\r\n");
}

class ViewerServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    test::writeFixtureFolder(dir.path() / "out");
    // A three.js folder of our own, with the escapes a careless server would follow.
    fs::create_directories(dir.path() / "three" / "examples");
    std::ofstream(dir.path() / "three" / "three.min.js") << "var THREE = {};";
    std::ofstream(dir.path() / "secret.txt") << "SECRET-CONTENT";
    fs::create_symlink(dir.path() / "secret.txt", dir.path() / "three" / "link.js");
    fs::create_symlink(dir.path(), dir.path() / "three" / "examples" / "up");
    // The output folder with a symlink leading out, where a trajectory would be.
    fs::create_symlink(dir.path() / "secret.txt", dir.path() / "out" / "trajectory_evil.txt");
  }
  ViewerOptions options() const {
    ViewerOptions o;
    o.folder = (dir.path() / "out").string();
    o.port = 0;
    o.three_dir = (dir.path() / "three").string();
    o.point_budget = 2000;
    return o;
  }
  mapfuse::test::TempDir dir;
};

TEST_F(ViewerServerTest, MapSinceAVersionIsADeltaToThatVersionsMap) {
  // The room grows along x (budget not reached, so the points kept are the map's own).
  const fs::path out = dir.path() / "out";
  io::writePly(test::roomUpTo(0.0f), (out / "map.ply").string());
  ViewerOptions o = options();
  o.point_budget = 1000000;
  ViewerServer s(o);
  const std::string v1 = nlohmann::json::parse(get(s.port(), "/api/version").body)["parts"]["map"];
  const DecodedMap held = decodeMap(get(s.port(), "/api/map").body);
  EXPECT_EQ(held.version, v1);
  io::writePly(test::roomUpTo(1.0f), (out / "map.ply.tmp").string());
  fs::rename(out / "map.ply.tmp", out / "map.ply");
  const std::string v2 = nlohmann::json::parse(get(s.port(), "/api/version").body)["parts"]["map"];
  ASSERT_NE(v1, v2);
  const std::string delta_bytes = get(s.port(), "/api/map?since=" + v1).body;
  const DecodedMap delta = decodeMap(delta_bytes);
  EXPECT_EQ(delta.base, v1);
  EXPECT_EQ(delta.version, v2);
  const std::string full_bytes = get(s.port(), "/api/map").body;
  EXPECT_LT(delta_bytes.size(), full_bytes.size());
  const DecodedMap full = decodeMap(full_bytes);
  const DecodedMap applied = applyMapDelta(held, delta);
  ASSERT_EQ(applied.chunks.size(), full.chunks.size());
  for (std::size_t i = 0; i < full.chunks.size(); ++i) {
    EXPECT_EQ(applied.chunks[i].id, full.chunks[i].id);
    EXPECT_EQ(applied.chunks[i].points.points, full.chunks[i].points.points);
    EXPECT_EQ(applied.chunks[i].points.colors, full.chunks[i].points.colors);
  }
  EXPECT_GT(full.cloud().size(), held.cloud().size());
  // A version it does not know: the whole map.
  EXPECT_TRUE(decodeMap(get(s.port(), "/api/map?since=nonsense").body).base.empty());
}

TEST_F(ViewerServerTest, ServesThePageThreeAndTheApi) {
  ViewerServer s(options());
  const int port = s.port();
  const Reply page = get(port, "/");
  EXPECT_EQ(page.status, 200);
  EXPECT_NE(page.body.find("three/three.min.js"), std::string::npos);
  EXPECT_EQ(get(port, "/viewer.js").status, 200);
  EXPECT_EQ(get(port, "/three/three.min.js").body, "var THREE = {};");
  const Reply report = get(port, "/api/report");
  EXPECT_EQ(nlohmann::json::parse(report.body), test::fixtureReport());
  std::size_t total = 0;
  const PointCloudRGB map = decodeMapPayload(get(port, "/api/map").body, &total);
  EXPECT_LE(map.size(), 2000u);
  EXPECT_GE(map.size(), 1400u);
  EXPECT_EQ(total, test::roomCloud().size());
  EXPECT_EQ(nlohmann::json::parse(get(port, "/api/links").body)["links"].size(), 1u);
  EXPECT_EQ(nlohmann::json::parse(get(port, "/api/scene").body)["up_source"], "floor");
  const auto robots = nlohmann::json::parse(get(port, "/api/trajectories").body)["robots"];
  ASSERT_EQ(robots.size(), 3u);  // robot1, robot2 and the symlink's name, without its content
  EXPECT_TRUE(robots[2]["poses"].empty());
  // HEAD answers like GET without a body.
  const Reply head = get(port, "/api/report", "", "HEAD");
  EXPECT_EQ(head.status, 200);
  EXPECT_TRUE(head.body.empty());
}

TEST_F(ViewerServerTest, VersionRequestWaitsForTheNextVersion) {
  ViewerServer s(options());
  const int port = s.port();
  const nlohmann::json v1 = nlohmann::json::parse(get(port, "/api/version").body);
  // A version other than the current one: answered at once, with the current one.
  const Reply other = get(port, "/api/version?after=stale&wait_s=20");
  EXPECT_EQ(nlohmann::json::parse(other.body)["version"], v1["version"]);
  // The current one: held until the folder changes (a live version published).
  Reply held;
  std::thread waiter([&] {
    held = get(port, "/api/version?after=" + v1["version"].get<std::string>() + "&wait_s=20");
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  test::publishLiveVersion(dir.path() / "out", 5, test::roomUpTo(0.0f));
  waiter.join();
  ASSERT_EQ(held.status, 200);
  const nlohmann::json v2 = nlohmann::json::parse(held.body);
  EXPECT_NE(v2["version"], v1["version"]);
  EXPECT_EQ(v2["report_version"], 5);
  EXPECT_TRUE(v2["live"].get<bool>());
  // Nothing changes: answered after wait_s with the same version.
  const Reply same =
      get(port, "/api/version?after=" + v2["version"].get<std::string>() + "&wait_s=0.2");
  EXPECT_EQ(nlohmann::json::parse(same.body)["version"], v2["version"]);
  EXPECT_EQ(get(port, "/api/version?after=x&wait_s=soon").status, 400);
  EXPECT_EQ(get(port, "/api/version?after=x&wait_s=-1").status, 400);
}

TEST_F(ViewerServerTest, StopAnswersWaitingRequests) {
  auto s = std::make_unique<ViewerServer>(options());
  const int port = s->port();
  const std::string v =
      nlohmann::json::parse(get(port, "/api/version").body)["version"].get<std::string>();
  Reply held;
  std::thread waiter([&] { held = get(port, "/api/version?after=" + v + "&wait_s=25"); });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto t0 = std::chrono::steady_clock::now();
  s->stop();  // the held request is answered now, not after its 25 s
  waiter.join();
  EXPECT_EQ(held.status, 200);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(10));
}

TEST_F(ViewerServerTest, NothingOutsideTheFolders) {
  ViewerServer s(options());
  const int port = s.port();
  for (const std::string target : {"/three/../secret.txt",
                                   "/three/%2e%2e/secret.txt",
                                   "/three/%2E%2E/%2E%2E/etc/passwd",
                                   "/three/..%2fsecret.txt",
                                   "/three/%2e%2e%2fsecret.txt",
                                   "/three//etc/passwd",
                                   "/three/%2fetc%2fpasswd",
                                   "/three/link.js",
                                   "/three/examples/up/secret.txt",
                                   "/three/examples/up/out/report.json",
                                   "/three/.%2e/secret.txt",
                                   "/three/..\\secret.txt",
                                   "/../secret.txt",
                                   "/%2e%2e/secret.txt",
                                   "/api/../../secret.txt",
                                   "/three/%00secret.txt",
                                   "/three/three.min.js%00.png",
                                   "/out/report.json",
                                   "/report.json",
                                   "/etc/passwd",
                                   "//etc/passwd",
                                   "/viewer.js/../../secret.txt"}) {
    const Reply r = get(port, target);
    EXPECT_NE(r.status, 200) << target;
    EXPECT_EQ(r.body.find("SECRET-CONTENT"), std::string::npos) << target;
    EXPECT_EQ(r.body.find("root:"), std::string::npos) << target;
  }
  // Absolute-form request targets are not a way around it either.
  const Reply abs = get(port, "http://127.0.0.1/../secret.txt");
  EXPECT_EQ(abs.body.find("SECRET-CONTENT"), std::string::npos);
}

TEST_F(ViewerServerTest, ReadOnly) {
  ViewerServer s(options());
  for (const std::string m : {"POST", "PUT", "DELETE", "PATCH", "OPTIONS"}) {
    const Reply r = get(s.port(), "/api/report", "Content-Length: 0\r\n", m);
    EXPECT_EQ(r.status, 405) << m;
    EXPECT_NE(r.headers.find("Allow: GET, HEAD"), std::string::npos) << m;
  }
}

TEST_F(ViewerServerTest, LoopbackServerRefusesForeignHostNames) {
  ViewerServer s(options());
  const std::string req =
      "GET /api/report HTTP/1.1\r\nHost: attacker.example:" + std::to_string(s.port()) +
      "\r\nConnection: close\r\n\r\n";
  EXPECT_EQ(rawRequest(s.port(), req).status, 403);
  const std::string local =
      "GET /api/report HTTP/1.1\r\nHost: localhost:" + std::to_string(s.port()) +
      "\r\nConnection: close\r\n\r\n";
  EXPECT_EQ(rawRequest(s.port(), local).status, 200);
}

TEST_F(ViewerServerTest, TokenIsRequiredWhenSet) {
  ViewerOptions o = options();
  o.token = "0123456789abcdef0123456789abcdef";
  ViewerServer s(o);
  const int port = s.port();
  EXPECT_EQ(get(port, "/api/report").status, 401);
  EXPECT_EQ(get(port, "/").status, 401);
  EXPECT_EQ(get(port, "/api/report?token=0123456789abcdef0123456789abcdee").status, 401);
  EXPECT_EQ(get(port, "/api/report?token=0123456789abcdef").status, 401);
  EXPECT_EQ(get(port, "/api/report", "Authorization: Bearer wrong\r\n").status, 401);
  const Reply ok = get(port, "/?token=" + o.token);
  EXPECT_EQ(ok.status, 200);
  EXPECT_NE(ok.headers.find("Set-Cookie: mapfuse_token=" + o.token), std::string::npos);
  EXPECT_EQ(get(port, "/api/report", "Authorization: Bearer " + o.token + "\r\n").status, 200);
  EXPECT_EQ(get(port, "/api/map", "Cookie: a=b; mapfuse_token=" + o.token + "\r\n").status, 200);
  EXPECT_EQ(s.url(), "http://127.0.0.1:" + std::to_string(port) + "/?token=" + o.token);
}

TEST_F(ViewerServerTest, RemoteBindingNeedsTheFlagAndAToken) {
  ViewerOptions o = options();
  o.host = "0.0.0.0";
  EXPECT_THROW(ViewerServer{o}, ConfigError);
  o.allow_remote = true;
  EXPECT_THROW(ViewerServer{o}, ConfigError);  // no token
  o.token = "short";
  EXPECT_THROW(ViewerServer{o}, ConfigError);
  o.token = "0123456789abcdef0123456789abcdef";
  ViewerServer s(o);  // binds every address, answers only with the token
  EXPECT_EQ(get(s.port(), "/api/report").status, 401);
  EXPECT_EQ(get(s.port(), "/api/report?token=" + o.token).status, 200);
}

TEST(ViewerAddress, ParseHostPort) {
  std::string host;
  int port = 0;
  parseHostPort("127.0.0.1:8080", host, port);
  EXPECT_EQ(host, "127.0.0.1");
  EXPECT_EQ(port, 8080);
  parseHostPort("[::1]:0", host, port);
  EXPECT_EQ(host, "::1");
  EXPECT_EQ(port, 0);
  for (const char* bad : {"127.0.0.1", ":80", "127.0.0.1:", "h:x", "h:70000", "h:-1"})
    EXPECT_THROW(parseHostPort(bad, host, port), ConfigError) << bad;
}

TEST(ViewerAddress, BusyPortIsAClearError) {
  mapfuse::test::TempDir dir;
  test::writeFixtureFolder(dir.path());
  ViewerOptions o;
  o.folder = dir.path().string();
  o.port = 0;
  ViewerServer first(o);
  o.port = first.port();
  EXPECT_THROW(ViewerServer{o}, IoError);
}

}  // namespace mapfuse::web
