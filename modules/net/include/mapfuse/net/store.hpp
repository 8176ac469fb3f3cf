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

  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  mutable std::mutex mutex_;
  sqlite3* db_ = nullptr;
};

}  // namespace mapfuse::net
