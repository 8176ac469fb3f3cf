#pragma once
// The agent's unsent data on disk (`--state DIR`): an upload is written here, chunk by chunk and
// atomically, before the first byte goes to the server, and removed only when the server has
// acknowledged every chunk. A restarted agent sends what is left; the server skips what it has.
// What was sent is remembered (`<id>.sent`, a few bytes), so that a restarted agent can tell
// that its robot has nothing left to do.
#include <filesystem>
#include <string>
#include <vector>

#include "mapfuse/net/chunks.hpp"

namespace mapfuse::net {

class Outbox {
 public:
  /// Uses (creating) `dir`/outbox. Throws IoError when it cannot.
  explicit Outbox(const std::filesystem::path& dir);
  /// Keeps an upload's chunks (idempotent for the same upload id).
  void save(const std::vector<Chunk>& chunks);
  /// Complete uploads still waiting for acknowledgement, oldest first. Half-written ones (a crash
  /// during save()) are skipped: their content is recomputed and saved again by the next upload.
  std::vector<std::vector<Chunk>> pending() const;
  /// The server has all of it: forget its chunks, remember its id.
  void markSent(const std::string& upload_id);
  /// Ids of the uploads marked sent, newest first.
  std::vector<std::string> sent() const;
  const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path dir_;
};

}  // namespace mapfuse::net
