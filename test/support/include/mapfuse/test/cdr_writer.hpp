#pragma once
// Test helper: writes CDR (XCDR1) messages as ROS 2's rmw does, in either byte order, and a
// rosbag2 SQLite3 bag folder of them. The reader under test is modules/io/src/cdr.cpp; this
// writer follows the OMG CDR rules independently (alignment from the byte after the 4-byte
// encapsulation header, strings with their NUL counted, sequences prefixed by a uint32 count).
#include <sqlite3.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace mapfuse::test {

class CdrWriter {
 public:
  explicit CdrWriter(bool little_endian = true) : little_(little_endian) {
    out_ = {0x00, static_cast<std::uint8_t>(little_endian ? 1 : 0), 0x00, 0x00};
  }
  void u8(std::uint8_t v) { scalar(v); }
  void u32(std::uint32_t v) { scalar(v); }
  void i32(std::int32_t v) { scalar(v); }
  void f64(double v) { scalar(v); }
  void str(const std::string& s) {
    u32(static_cast<std::uint32_t>(s.size() + 1));
    out_.insert(out_.end(), s.begin(), s.end());
    out_.push_back(0);
  }
  void bytes(const std::vector<std::uint8_t>& b) {
    u32(static_cast<std::uint32_t>(b.size()));
    out_.insert(out_.end(), b.begin(), b.end());
  }
  /// std_msgs/Header: builtin_interfaces/Time (int32 sec, uint32 nanosec), string frame_id.
  void header(double t, const std::string& frame_id) {
    const auto ns = static_cast<std::int64_t>(std::llround(t * 1e9));
    i32(static_cast<std::int32_t>(ns / 1000000000));
    u32(static_cast<std::uint32_t>(ns % 1000000000));
    str(frame_id);
  }
  const std::vector<std::uint8_t>& data() const { return out_; }

 private:
  template <class T>
  void scalar(T v) {
    while ((out_.size() - 4) % sizeof(T) != 0) out_.push_back(0);
    std::uint8_t b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    if (!little_)
      for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    out_.insert(out_.end(), b, b + sizeof(T));
  }
  bool little_;
  std::vector<std::uint8_t> out_;
};

/// A rosbag2 folder (metadata.yaml + one .db3) written with SQLite, as `ros2 bag record` does.
class Rosbag2Writer {
 public:
  explicit Rosbag2Writer(const std::filesystem::path& folder) : folder_(folder) {
    std::filesystem::create_directories(folder);
    const std::string db = (folder / (folder.filename().string() + "_0.db3")).string();
    if (sqlite3_open(db.c_str(), &db_) != SQLITE_OK) throw std::runtime_error("sqlite open");
    exec(
        "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, "
        "serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);"
        "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp "
        "INTEGER NOT NULL, data BLOB NOT NULL);"
        "CREATE INDEX timestamp_idx ON messages (timestamp ASC);");
    exec("BEGIN");
  }
  ~Rosbag2Writer() { close(); }

  /// Registers a topic of a ROS 2 type ("sensor_msgs/msg/Image") and returns its id.
  int topic(const std::string& name, const std::string& type) {
    const int id = static_cast<int>(topics_.size()) + 1;
    topics_.push_back(name);
    sqlite3_stmt* s = nullptr;
    sqlite3_prepare_v2(db_, "INSERT INTO topics VALUES (?, ?, ?, 'cdr', '')", -1, &s, nullptr);
    sqlite3_bind_int(s, 1, id);
    sqlite3_bind_text(s, 2, name.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(s, 3, type.c_str(), -1, SQLITE_TRANSIENT);
    step(s);
    return id;
  }
  void write(int topic_id, std::int64_t receive_time_ns, const std::vector<std::uint8_t>& cdr) {
    sqlite3_stmt* s = nullptr;
    sqlite3_prepare_v2(db_, "INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)", -1,
                       &s, nullptr);
    sqlite3_bind_int(s, 1, topic_id);
    sqlite3_bind_int64(s, 2, receive_time_ns);
    sqlite3_bind_blob(s, 3, cdr.data(), static_cast<int>(cdr.size()), SQLITE_TRANSIENT);
    step(s);
    ++count_;
  }
  void close() {
    if (!db_) return;
    exec("COMMIT");
    sqlite3_close(db_);
    db_ = nullptr;
    std::ofstream meta(folder_ / "metadata.yaml");
    meta << "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n"
         << "  relative_file_paths:\n    - " << folder_.filename().string() << "_0.db3\n"
         << "  message_count: " << count_ << "\n";
  }

 private:
  void exec(const char* sql) {
    char* err = nullptr;
    if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
      const std::string msg = err ? err : "?";
      sqlite3_free(err);
      throw std::runtime_error("sqlite: " + msg);
    }
  }
  void step(sqlite3_stmt* s) {
    const int rc = sqlite3_step(s);
    sqlite3_finalize(s);
    if (rc != SQLITE_DONE) throw std::runtime_error(std::string("sqlite: ") + sqlite3_errmsg(db_));
  }
  std::filesystem::path folder_;
  sqlite3* db_ = nullptr;
  std::vector<std::string> topics_;
  std::size_t count_ = 0;
};

}  // namespace mapfuse::test
