#pragma once
// The server's durable store (docs/distributed.md "Store"): one SQLite database in WAL mode with
// one table of chunks keyed by (robot, upload, seq) under a uniqueness constraint. put() returns
// only after the chunk's transaction is committed with synchronous=FULL, i.e. the WAL is fsync'd:
// an acknowledged chunk survives a crash of the server process and of the machine.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "mapfuse/net/chunks.hpp"
#include "mapfuse/net/log_entry.hpp"

struct sqlite3;

namespace mapfuse::net {

class UploadStore {
 public:
  enum class Sync {
    kFull,    ///< fsync the WAL at every commit: survives power loss (default)
    kNormal,  ///< fsync at checkpoints only: survives a process crash, may lose the last commits
              ///< on power loss
  };
  /// Opens (creating) `dir`/chunks.sqlite. Throws IoError when it cannot.
  explicit UploadStore(const std::filesystem::path& dir, Sync sync = Sync::kFull);
  ~UploadStore();
  UploadStore(const UploadStore&) = delete;
  UploadStore& operator=(const UploadStore&) = delete;

  struct PutResult {
    bool stored = false;     ///< durable now (new, or there before)
    bool duplicate = false;  ///< it was there before (nothing written)
  };
  /// Stores a chunk durably (or finds it there). Throws IoError when the database fails, and
  /// InputError when `total` disagrees with chunks already stored for the upload.
  PutResult put(const Chunk& chunk);

  struct UploadInfo {
    int robot = 0;
    std::string upload_id;
    std::uint32_t chunks = 0, total = 0;
    bool complete = false;
    std::uint64_t bytes = 0;
    std::uint32_t keyframes = 0;
    std::int64_t first_rowid = 0;  ///< arrival order
  };
  /// Every upload, in order of arrival.
  std::vector<UploadInfo> uploads() const;
  /// Seqs stored of one upload, ascending.
  std::vector<std::uint32_t> storedSeqs(int robot, const std::string& upload_id) const;
  /// All stored chunks of one upload, by seq.
  std::vector<Chunk> chunks(int robot, const std::string& upload_id) const;
  /// Per robot, the most recent complete upload (robot ascending).
  std::vector<UploadInfo> latestCompleteUploads() const;
  /// Rows whose (robot, upload, seq) occurs more than once: 0 by construction (for tests).
  std::size_t duplicateRows() const;

  // --- Live logs (table `entries`, one row per (robot, seq)) --------------------------------
  /// Stores a log entry durably (committed like put()), or finds it there. Throws IoError.
  PutResult putEntry(const WireEntry& entry);
  /// Replaces the payload of the stored keyframe entry (entry.robot, entry.seq) by
  /// entry.payload (committed like put()): a keyframe sent at a lower quality first, refined
  /// later. Returns false when there is no such keyframe entry. Throws IoError.
  bool refineEntry(const WireEntry& entry);
  struct LogInfo {
    int robot = 0;
    std::uint64_t entries = 0;              ///< rows
    std::uint64_t held_below = 0;           ///< every seq below is stored
    std::vector<std::uint64_t> held_above;  ///< stored seqs above a gap
    std::uint64_t end_seq_plus_one = 0;     ///< 0: no end entry
    bool ended = false;                     ///< end entry and everything before it stored
    std::uint64_t bytes = 0;                ///< payload bytes
    std::uint32_t keyframes = 0;
    std::int64_t last_made_ns = 0;  ///< newest made_ns stored
  };
  /// Per robot that streamed (robot ascending).
  std::vector<LogInfo> logs() const;
  /// One robot's (all zero when it streamed nothing).
  LogInfo logOf(int robot) const;
  /// A robot's entries in the order they were stored (replay after a restart).
  std::vector<WireEntry> entries(int robot) const;
  /// Entry rows whose (robot, seq) occurs more than once: 0 by construction (for tests).
  std::size_t duplicateEntryRows() const;

  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  mutable std::mutex mutex_;
  sqlite3* db_ = nullptr;
};

}  // namespace mapfuse::net
