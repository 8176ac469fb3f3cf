#include "mapfuse/web/output_folder.hpp"

#include <sys/stat.h>
#include <algorithm>
#include <deque>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/core/pose_graph.hpp"
#include "mapfuse/io/g2o.hpp"
#include "mapfuse/io/point_cloud_io.hpp"
#include "mapfuse/io/trajectory_io.hpp"
#include "mapfuse/web/access.hpp"
#include "mapfuse/web/map_payload.hpp"
#include "mapfuse/web/point_owners.hpp"
#include "mapfuse/web/up_direction.hpp"

namespace mapfuse::web {
namespace fs = std::filesystem;

namespace {

const char* const kMapNames[] = {"map.ply", "map.pcd"};
/// Map versions a delta can start from: a page further behind gets the whole map.
constexpr std::size_t kMapHistory = 16;

/// "mtime-size-inode" of a file inside `dir` ("" when absent or leading outside).
std::string stampOf(const std::string& dir, const std::string& name) {
  try {
    const std::string real = resolveInside(dir, name);
    struct stat st {};
    if (::stat(real.c_str(), &st) != 0) return "";
    std::ostringstream s;
    s << st.st_mtim.tv_sec << "." << st.st_mtim.tv_nsec << "-" << st.st_size << "-" << st.st_ino;
    return s.str();
  } catch (const AccessError&) {
    return "";
  }
}

/// Modification time of a file inside `dir` (0 when absent or leading outside).
std::int64_t mtimeNs(const std::string& dir, const std::string& name) {
  try {
    struct stat st {};
    if (::stat(resolveInside(dir, name).c_str(), &st) != 0) return 0;
    return static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
  } catch (const AccessError&) {
    return 0;
  }
}

std::string hashed(const std::string& s) {
  std::ostringstream o;
  o << std::hex << std::hash<std::string>{}(s);
  return o.str();
}

/// trajectory_<robot>.txt names in the folder, sorted.
std::vector<std::string> trajectoryFiles(const std::string& dir) {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind("trajectory_", 0) == 0 && n.size() > 15 && n.substr(n.size() - 4) == ".txt")
      names.push_back(n);
  }
  std::sort(names.begin(), names.end());
  return names;
}

/// "r1:42" -> NodeId.
std::optional<NodeId> parseNode(const std::string& s) {
  int robot = 0;
  long long index = 0;
  char tail = 0;
  if (std::sscanf(s.c_str(), "r%d:%lld%c", &robot, &index, &tail) != 2) return std::nullopt;
  return NodeId{robot, index};
}

}  // namespace

std::string FolderStamps::combined() const {
  return hashed(folder + "|" + report + "|" + map + "|" + trajectories + "|" + links);
}

std::string robotColor(std::size_t i) {
  // Distinct on a light or dark background and far from the grey of walls.
  static const char* const palette[] = {"#e6194b", "#3cb44b", "#4363d8", "#f58231",
                                        "#911eb4", "#42d4f4", "#f032e6", "#bfef45"};
  return palette[i % (sizeof(palette) / sizeof(palette[0]))];
}

struct OutputFolder::Cache {
  mutable std::mutex mutex;
  mutable std::mutex encode_mutex;  ///< held while a map is read and encoded
  std::string report_stamp;
  nlohmann::json report = nlohmann::json::object();
  std::string map_stamp;
  std::shared_ptr<const std::string> map;  ///< the full payload of `chunks`
  std::shared_ptr<const MapChunks> chunks;
  /// The last versions' chunks (ids and hashes only, no points): the bases deltas can have.
  std::deque<MapChunks> history;
  PointCloudRGB sample;  ///< at most 20000 map points, for the floor
  std::string graph_stamp;
  PoseGraph graph;
  std::string scene_key;  ///< the stamps scene was computed from
  nlohmann::json scene;
};

OutputFolder::OutputFolder(std::string dir, std::size_t point_budget, std::string live_name)
    : dir_(std::move(dir)),
      budget_(point_budget),
      live_name_(std::move(live_name)),
      cache_(std::make_unique<Cache>()) {
  std::error_code ec;
  if (!fs::is_directory(dir_, ec)) throw IoError("'" + dir_ + "' is not a folder");
  cache_->chunks = std::make_shared<const MapChunks>();
  cache_->map = std::make_shared<const std::string>(web::mapPayload(*cache_->chunks));
}

OutputFolder::~OutputFolder() = default;

std::string OutputFolder::current() const {
  if (live_name_.empty()) return dir_;
  const fs::path live = fs::path(dir_) / live_name_;
  std::error_code ec;
  if (!fs::is_directory(live, ec)) return dir_;
  // Only a folder that really is inside dir_: a symlink named "live" leading elsewhere is not
  // followed.
  const fs::path real_dir = fs::canonical(dir_, ec);
  if (ec) return dir_;
  const fs::path real_live = fs::canonical(live, ec);
  if (ec || real_live.parent_path() != real_dir) return dir_;
  const std::int64_t live_t = mtimeNs(live.string(), "report.json");
  if (live_t == 0) return dir_;
  const std::int64_t final_t = mtimeNs(dir_, "report.json");
  return live_t > final_t ? live.string() : dir_;
}

FolderStamps OutputFolder::stamps() const {
  FolderStamps s;
  s.folder = current();
  const std::string& d = s.folder;
  s.report = stampOf(d, "report.json");
  for (const char* n : kMapNames)
    if (s.map = stampOf(d, n); !s.map.empty()) break;
  for (const auto& n : trajectoryFiles(d)) s.trajectories += n + "=" + stampOf(d, n) + ";";
  s.links = s.report + "|" + stampOf(d, "graph_fused.g2o");
  return s;
}

nlohmann::json OutputFolder::versionJson() const {
  const FolderStamps s = stamps();
  const nlohmann::json r = report();
  return {{"version", s.combined()},
          {"report_version", r.contains("version") ? r["version"] : nlohmann::json()},
          {"live", s.folder != dir_},
          {"parts",
           {{"report", hashed(s.report)},
            {"map", hashed(s.map)},
            {"trajectories", hashed(s.trajectories)},
            {"links", hashed(s.links)}}}};
}

nlohmann::json OutputFolder::report() const {
  const std::string dir = current();
  const std::string stamp = stampOf(dir, "report.json");
  std::lock_guard<std::mutex> lock(cache_->mutex);
  if (stamp.empty() || stamp == cache_->report_stamp) return cache_->report;
  try {
    std::ifstream in(resolveInside(dir, "report.json"));
    cache_->report = nlohmann::json::parse(in);
    cache_->report_stamp = stamp;
  } catch (const std::exception& e) {
    // A half-written report cannot happen with atomic writers; keep the last good one anyway.
    logger().warn("viewer: {}/report.json: {}", dir, e.what());
  }
  return cache_->report;
}

namespace {

/// The robots of a folder: the report's order (its ids and colours) where it has one, then any
/// other trajectory file's.
std::vector<std::pair<std::string, int>> robotsOf(const std::string& dir, const nlohmann::json& r) {
  std::vector<std::pair<std::string, int>> robots;
  if (r.contains("robots") && r["robots"].is_array())
    for (const auto& j : r["robots"])
      if (j.is_object() && j.contains("name") && j["name"].is_string())
        robots.emplace_back(j["name"].get<std::string>(), j.value("id", 0));
  for (const auto& f : trajectoryFiles(dir)) {
    const std::string name = f.substr(11, f.size() - 15);
    if (std::none_of(robots.begin(), robots.end(), [&](const auto& p) { return p.first == name; }))
      robots.emplace_back(name, 0);
  }
  return robots;
}

/// trajectory_<name>.txt of `dir`; empty when it has none (yet) or it cannot be read.
Trajectory trajectoryOf(const std::string& dir, const std::string& name) {
  try {
    return io::readTumTrajectory(resolveInside(dir, "trajectory_" + name + ".txt"));
  } catch (const Error&) {
    return {};
  }
}

}  // namespace

std::shared_ptr<const std::string> OutputFolder::mapPayload(const std::string& since) const {
  const auto full = mapPayload();
  std::lock_guard<std::mutex> lock(cache_->mutex);
  if (since.empty()) return full;
  // A delta from a version still remembered; the full map otherwise (the page takes either).
  for (const MapChunks& base : cache_->history)
    if (base.version == since)
      return std::make_shared<const std::string>(web::mapPayload(*cache_->chunks, &base));
  return full;
}

std::shared_ptr<const std::string> OutputFolder::mapPayload() const {
  const std::string dir = current();
  std::string name, stamp;
  for (const char* n : kMapNames)
    if (stamp = stampOf(dir, n); !stamp.empty()) {
      name = n;
      break;
    }
  // One encoding at a time, outside the cache's lock: the other endpoints (the version a page
  // waits on) keep answering while a big map is read.
  std::lock_guard<std::mutex> encoding(cache_->encode_mutex);
  {
    std::lock_guard<std::mutex> lock(cache_->mutex);
    if (stamp.empty() || stamp == cache_->map_stamp) return cache_->map;
  }
  try {
    const PointCloudRGB cloud = io::readPointCloud(resolveInside(dir, name));
    // Each point's robot (point_owners.hpp): the robots' paths, and their own maps where the
    // folder has them (map_<robot>.ply of the final outputs).
    const auto robots = robotsOf(dir, report());
    std::vector<std::string> names;
    std::vector<RobotPoints> points(robots.size());
    std::vector<PointCloudRGB> own(robots.size());
    for (std::size_t i = 0; i < robots.size(); ++i) {
      names.push_back(robots[i].first);
      for (const auto& p : trajectoryOf(dir, robots[i].first))
        points[i].cameras.push_back(p.T_world_camera.translation().cast<float>());
      const std::string own_name = "map_" + robots[i].first + ".ply";
      if (stampOf(dir, own_name).empty()) continue;
      try {
        own[i] = io::readPointCloud(resolveInside(dir, own_name));
        points[i].own_map = &own[i];
      } catch (const Error& e) {
        logger().warn("viewer: {}/{}: {}", dir, own_name, e.what());
      }
    }
    const std::vector<int> owner = assignOwners(cloud, points);
    auto chunks =
        std::make_shared<const MapChunks>(chunkMap(cloud, budget_, owner, names, hashed(stamp)));
    auto payload = std::make_shared<const std::string>(web::mapPayload(*chunks));
    PointCloudRGB sample = decodeMapPayload(encodeMapPayload(cloud, 20000));
    MapChunks light = *chunks;  // what a delta needs of a base: ids and hashes
    for (auto& c : light.chunks) c.positions.clear(), c.colours.clear();
    std::lock_guard<std::mutex> lock(cache_->mutex);
    cache_->map = std::move(payload);
    cache_->chunks = std::move(chunks);
    cache_->history.push_back(std::move(light));
    if (cache_->history.size() > kMapHistory) cache_->history.pop_front();
    cache_->sample = std::move(sample);
    cache_->map_stamp = stamp;
  } catch (const Error& e) {
    logger().warn("viewer: {}/{}: {}", dir, name, e.what());
  }
  std::lock_guard<std::mutex> lock(cache_->mutex);
  return cache_->map;
}

nlohmann::json OutputFolder::trajectories() const {
  const std::string dir = current();
  const auto robots = robotsOf(dir, report());
  nlohmann::json out = nlohmann::json::array();
  for (std::size_t i = 0; i < robots.size(); ++i) {
    nlohmann::json poses = nlohmann::json::array();
    // No trajectory (yet): the robot is still listed, with its colour.
    for (const auto& p : trajectoryOf(dir, robots[i].first)) {
      const Eigen::Vector3d t = p.T_world_camera.translation();
      const Eigen::Quaterniond q(p.T_world_camera.linear());
      poses.push_back({p.timestamp_s, t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()});
    }
    out.push_back({{"name", robots[i].first},
                   {"id", robots[i].second},
                   {"color", robotColor(i)},
                   {"poses", poses}});
  }
  return {{"robots", out}};
}

nlohmann::json OutputFolder::links() const {
  const std::string dir = current();
  const nlohmann::json r = report();
  nlohmann::json out = nlohmann::json::array();
  if (!r.contains("fusion") || !r["fusion"].contains("links")) return {{"links", out}};
  const std::string stamp = stampOf(dir, "graph_fused.g2o");
  std::lock_guard<std::mutex> lock(cache_->mutex);
  if (!stamp.empty() && stamp != cache_->graph_stamp) {
    try {
      io::G2oReadOptions o;
      o.ids = io::G2oIds::kAuto;
      cache_->graph = io::readG2o(resolveInside(dir, "graph_fused.g2o"), o);
      cache_->graph_stamp = stamp;
    } catch (const Error& e) {
      logger().warn("viewer: {}/graph_fused.g2o: {}", dir, e.what());
    }
  }
  const PoseGraph& g = cache_->graph;
  for (const auto& l : r["fusion"]["links"]) {
    const auto a = parseNode(l.value("observer", "")), b = parseNode(l.value("observed", ""));
    if (!a || !b || !g.hasNode(*a) || !g.hasNode(*b)) continue;
    const Eigen::Vector3d pa = g.node(*a).T_world_node.translation();
    const Eigen::Vector3d pb = g.node(*b).T_world_node.translation();
    out.push_back({{"observer", l.value("observer", "")},
                   {"observed", l.value("observed", "")},
                   {"accepted", l.value("accepted", false)},
                   {"cue", l.value("cue", "")},
                   {"a", {pa.x(), pa.y(), pa.z()}},
                   {"b", {pb.x(), pb.y(), pb.z()}}});
  }
  return {{"links", out}};
}

nlohmann::json OutputFolder::scene() const {
  (void)mapPayload();  // brings the sample up to date
  // The floor search (RANSAC over the sample) runs once per change of what it reads.
  const FolderStamps st = stamps();
  const std::string key = st.folder + "|" + st.report + "|" + st.map + "|" + st.trajectories;
  {
    std::lock_guard<std::mutex> lock(cache_->mutex);
    if (key == cache_->scene_key) return cache_->scene;
  }
  const std::string& dir = st.folder;
  std::vector<Trajectory> trajs;
  for (const auto& f : trajectoryFiles(dir)) {
    try {
      trajs.push_back(io::readTumTrajectory(resolveInside(dir, f)));
    } catch (const Error&) {
    }
  }
  PointCloudRGB sample;
  {
    std::lock_guard<std::mutex> lock(cache_->mutex);
    sample = cache_->sample;
  }
  const UpDirection up = estimateUp(report(), sample, trajs);
  nlohmann::json j = {{"up", {up.up.x(), up.up.y(), up.up.z()}},
                      {"up_source", up.source},
                      {"floor_offset_m", up.floor_offset_m},
                      {"floor_inliers", up.floor_inliers}};
  std::lock_guard<std::mutex> lock(cache_->mutex);
  cache_->scene_key = key;
  cache_->scene = j;
  return j;
}

}  // namespace mapfuse::web
