#include "mapfuse/net/outbox.hpp"

#include <algorithm>

#include "convert.hpp"
#include "mapfuse.pb.h"
#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"

namespace mapfuse::net {
namespace {
constexpr const char* kComplete = "complete";
constexpr const char* kSent = ".sent";
}  // namespace

Outbox::Outbox(const std::filesystem::path& dir) : dir_(dir / "outbox") {
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec) throw IoError(dir_.string() + ": cannot create the outbox (" + ec.message() + ")");
}

void Outbox::save(const std::vector<Chunk>& chunks) {
  if (chunks.empty()) return;
  const auto dir = dir_ / chunks.front().upload_id;
  if (std::filesystem::exists(dir / kComplete)) return;
  std::filesystem::create_directories(dir);
  for (const auto& c : chunks) {
    pb::UploadChunk m;
    toProto(c, &m);
    writeFileAtomically((dir / (std::to_string(c.seq) + ".chunk")).string(), m.SerializeAsString());
  }
  writeFileAtomically((dir / kComplete).string(), std::to_string(chunks.size()) + "\n");
}

std::vector<std::vector<Chunk>> Outbox::pending() const {
  std::vector<std::pair<std::filesystem::file_time_type, std::filesystem::path>> dirs;
  for (const auto& e : std::filesystem::directory_iterator(dir_))
    if (e.is_directory() && std::filesystem::exists(e.path() / kComplete))
      dirs.emplace_back(std::filesystem::last_write_time(e.path() / kComplete), e.path());
  std::sort(dirs.begin(), dirs.end());
  std::vector<std::vector<Chunk>> out;
  for (const auto& [time, dir] : dirs) {
    const std::size_t n = std::stoul(readFile((dir / kComplete).string()));
    std::vector<Chunk> chunks;
    for (std::size_t seq = 0; seq < n; ++seq) {
      const auto file = dir / (std::to_string(seq) + ".chunk");
      pb::UploadChunk m;
      if (!m.ParseFromString(readFile(file.string())))
        throw IoError(file.string() + ": corrupt outbox chunk");
      chunks.push_back({m.robot(), m.upload_id(), m.seq(), m.total(),
                        static_cast<ChunkKind>(m.kind()), m.payload()});
    }
    out.push_back(std::move(chunks));
  }
  return out;
}

void Outbox::markSent(const std::string& upload_id) {
  writeFileAtomically((dir_ / (upload_id + kSent)).string(), upload_id + "\n");
  std::error_code ec;
  std::filesystem::remove(dir_ / upload_id / kComplete, ec);  // first: never half-pending
  std::filesystem::remove_all(dir_ / upload_id, ec);
}

std::vector<std::string> Outbox::sent() const {
  std::vector<std::pair<std::filesystem::file_time_type, std::string>> found;
  for (const auto& e : std::filesystem::directory_iterator(dir_))
    if (e.is_regular_file() && e.path().extension() == kSent)
      found.emplace_back(e.last_write_time(), e.path().stem().string());
  std::sort(found.rbegin(), found.rend());
  std::vector<std::string> ids;
  for (auto& f : found) ids.push_back(std::move(f.second));
  return ids;
}

}  // namespace mapfuse::net
