// Grabber `rosbag2`: a ROS 2 bag with SQLite3 storage. The folder holds metadata.yaml
// (rosbag2_bagfile_information: storage_identifier sqlite3, relative_file_paths) and one or more
// .db3 files with the tables
//   topics   (id, name, type, serialization_format, offered_qos_profiles)
//   messages (id, topic_id, timestamp, data)
// `data` is the CDR-serialised message (cdr.hpp). There is no Debian package of rosbag2, so the
// file is read with SQLite directly.
#include <sqlite3.h>

#include <algorithm>
#include <filesystem>

#include <yaml-cpp/yaml.h>

#include "bag_reader.hpp"
#include "cdr.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/io/bag.hpp"

namespace mapfuse::io {
namespace detail {
namespace {

namespace fs = std::filesystem;

/// The .db3 files of a bag folder (by metadata.yaml, else every *.db3), or the file itself.
std::vector<std::string> storageFiles(const std::string& path) {
  std::error_code ec;
  if (path.empty()) throw IoError("ROS 2 bag is not set (parameter 'path')");
  if (fs::is_regular_file(path, ec)) return {path};
  if (!fs::is_directory(path, ec))
    throw IoError("ROS 2 bag '" + path + "' does not exist (a bag folder or a .db3 file)");
  const fs::path meta = fs::path(path) / "metadata.yaml";
  std::vector<std::string> files;
  if (fs::exists(meta, ec)) {
    YAML::Node info;
    try {
      info = YAML::LoadFile(meta.string())["rosbag2_bagfile_information"];
    } catch (const YAML::Exception& e) {
      throw IoError("cannot read '" + meta.string() + "': " + e.what());
    }
    if (!info || !info.IsMap())
      throw IoError("'" + meta.string() + "' has no rosbag2_bagfile_information section");
    const std::string storage =
        info["storage_identifier"] ? info["storage_identifier"].as<std::string>("") : "";
    if (storage != "sqlite3")
      throw IoError("'" + meta.string() + "': storage '" + storage +
                    "' is not read (sqlite3 only; convert with `ros2 bag convert`)");
    for (const auto& f : info["relative_file_paths"])
      files.push_back((fs::path(path) / f.as<std::string>("")).string());
    for (const auto& f : files)
      if (!fs::is_regular_file(f, ec))
        throw IoError("'" + meta.string() + "' names '" + f + "', which does not exist");
  } else {
    for (const auto& e : fs::directory_iterator(path, ec))
      if (e.path().extension() == ".db3") files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
  }
  if (files.empty())
    throw IoError("ROS 2 bag folder '" + path + "' holds no .db3 file (and no metadata.yaml)");
  return files;
}

/// One .db3 file, read-only.
class Db3 {
 public:
  explicit Db3(std::string path) : path_(std::move(path)) {
    if (sqlite3_open_v2(path_.c_str(), &db_, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
      const std::string msg = db_ ? sqlite3_errmsg(db_) : "out of memory";
      sqlite3_close(db_);
      throw IoError("cannot open ROS 2 bag file '" + path_ + "': " + msg);
    }
  }
  ~Db3() { sqlite3_close(db_); }
  Db3(const Db3&) = delete;
  Db3& operator=(const Db3&) = delete;

  const std::string& path() const { return path_; }

  /// Runs `sql` with integer parameters bound in order; `row` sees each result row.
  template <class Row>
  void query(const char* sql, std::initializer_list<sqlite3_int64> params, Row&& row) const {
    sqlite3_stmt* stmt = nullptr;
    if (sqlite3_prepare_v2(db_, sql, -1, &stmt, nullptr) != SQLITE_OK) fail(stmt);
    int i = 1;
    for (auto p : params) sqlite3_bind_int64(stmt, i++, p);
    int rc;
    while ((rc = sqlite3_step(stmt)) == SQLITE_ROW) {
      try {
        row(stmt);
      } catch (...) {
        sqlite3_finalize(stmt);
        throw;
      }
    }
    if (rc != SQLITE_DONE) fail(stmt);
    sqlite3_finalize(stmt);
  }

  static std::string text(sqlite3_stmt* s, int col) {
    const auto* p = sqlite3_column_text(s, col);
    return p ? reinterpret_cast<const char*>(p) : "";
  }
  static std::pair<const std::uint8_t*, std::size_t> blob(sqlite3_stmt* s, int col) {
    const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(s, col));
    return {p, static_cast<std::size_t>(sqlite3_column_bytes(s, col))};
  }

 private:
  [[noreturn]] void fail(sqlite3_stmt* stmt) const {
    const std::string msg = sqlite3_errmsg(db_);
    sqlite3_finalize(stmt);
    throw IoError("cannot read ROS 2 bag file '" + path_ + "': " + msg +
                  " -- is it truncated or not a rosbag2 SQLite file?");
  }
  std::string path_;
  sqlite3* db_ = nullptr;
};

class Rosbag2Reader final : public BagReader {
 public:
  explicit Rosbag2Reader(const std::string& path) : path_(path) {
    for (const auto& f : storageFiles(path)) files_.push_back(std::make_unique<Db3>(f));
    if (files_.size() == 1) path_ = files_.front()->path();
    for (std::size_t f = 0; f < files_.size(); ++f)
      files_[f]->query("SELECT id, name, type, serialization_format FROM topics", {},
                       [&](sqlite3_stmt* s) {
                         const std::string name = Db3::text(s, 1);
                         topics_.emplace(name, rosOneTypeName(Db3::text(s, 2)));
                         ids_[name].push_back({f, sqlite3_column_int64(s, 0)});
                         formats_[name] = Db3::text(s, 3);
                       });
  }

  const std::string& path() const override { return path_; }
  const std::map<std::string, std::string>& topics() const override { return topics_; }

  std::vector<BagImageRef> imageRefs(const std::string& topic) override {
    std::vector<BagImageRef> out;
    auto& rows = rows_[topic];
    // Only the first 12 bytes (encapsulation + stamp): indexing never copies the pixels.
    forEachMessage(topic,
                   "SELECT id, substr(data, 1, 12) FROM messages WHERE topic_id = ? "
                   "ORDER BY timestamp, id",
                   [&](std::size_t file, sqlite3_stmt* s) {
                     const auto [data, size] = Db3::blob(s, 1);
                     const auto id = sqlite3_column_int64(s, 0);
                     out.push_back({cdrHeaderStamp(data, size, where(topic, id)), rows.size()});
                     rows.push_back({file, id});
                   });
    return out;
  }

  BagImage readImage(const std::string& topic, const BagImageRef& ref) override {
    const auto [file, id] = rows_.at(topic).at(ref.id);
    std::optional<BagImage> out;
    files_[file]->query("SELECT data FROM messages WHERE id = ?", {id}, [&](sqlite3_stmt* s) {
      const auto [data, size] = Db3::blob(s, 0);
      out = cdrImage(topics_.at(topic), data, size, where(topic, id));
    });
    if (!out) throw IoError(where(topic, id) + ": the message disappeared while reading");
    return std::move(*out);
  }

  std::optional<BagCameraInfo> firstCameraInfo(const std::string& topic) override {
    std::optional<BagCameraInfo> out;
    forEachMessage(topic,
                   "SELECT id, data FROM messages WHERE topic_id = ? ORDER BY timestamp, "
                   "id LIMIT 1",
                   [&](std::size_t, sqlite3_stmt* s) {
                     if (out) return;
                     const auto [data, size] = Db3::blob(s, 1);
                     out = cdrCameraInfo(data, size, where(topic, sqlite3_column_int64(s, 0)));
                   });
    return out;
  }

  std::vector<BagTransform> transforms(const std::string& topic) override {
    std::vector<BagTransform> out;
    forEachMessage(topic, "SELECT id, data FROM messages WHERE topic_id = ? ORDER BY timestamp, id",
                   [&](std::size_t, sqlite3_stmt* s) {
                     const auto [data, size] = Db3::blob(s, 1);
                     for (auto& t : cdrTransforms(topics_.at(topic), data, size,
                                                  where(topic, sqlite3_column_int64(s, 0))))
                       out.push_back(std::move(t));
                   });
    return out;
  }

 private:
  std::string where(const std::string& topic, sqlite3_int64 id) const {
    return path_ + ": topic " + topic + ", message " + std::to_string(id);
  }

  template <class Row>
  void forEachMessage(const std::string& topic, const char* sql, Row&& row) {
    if (formats_.at(topic) != "cdr")
      throw IoError("ROS 2 bag '" + path_ + "' topic '" + topic + "' is serialised as '" +
                    formats_.at(topic) + "', not cdr");
    for (const auto& [file, topic_id] : ids_.at(topic))
      files_[file]->query(sql, {topic_id}, [&](sqlite3_stmt* s) { row(file, s); });
  }

  std::string path_;
  std::vector<std::unique_ptr<Db3>> files_;
  std::map<std::string, std::string> topics_, formats_;
  /// Per topic: its (file, topics.id) in each .db3, and the (file, messages.id) of each image.
  std::map<std::string, std::vector<std::pair<std::size_t, sqlite3_int64>>> ids_, rows_;
};

}  // namespace
}  // namespace detail

Rosbag2Grabber::Rosbag2Grabber(Params params)
    : BagGrabber(params, std::make_unique<detail::Rosbag2Reader>(params.path), "ROS 2 bag") {}

}  // namespace mapfuse::io
