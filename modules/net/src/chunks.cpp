#include "mapfuse/net/chunks.hpp"

#include <algorithm>
#include <array>
#include <cstdio>
#include <map>
#include <memory>

#include <openssl/evp.h>

#include "convert.hpp"
#include "mapfuse/core/error.hpp"

namespace mapfuse::net {

std::uint32_t crc32(const std::string& data) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xedb88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xffffffffu;
  for (const char ch : data) c = table[(c ^ static_cast<std::uint8_t>(ch)) & 0xffu] ^ (c >> 8);
  return c ^ 0xffffffffu;
}

std::vector<Chunk> splitUpload(const fusion::RobotUpload& upload) {
  const int robot = upload.map.robot_id;
  std::vector<Chunk> chunks;
  pb::RobotMap map;
  toProto(upload.map, &map);
  chunks.push_back({robot, "", 0, 0, ChunkKind::kMap, serializeDeterministic(map, "robot map")});
  for (const auto& k : upload.keyframes) {
    if (k.robot_id != robot)
      throw InputError("upload of robot " + std::to_string(robot) + " holds a keyframe of robot " +
                       std::to_string(k.robot_id));
    pb::EncodedKeyframe m;
    toProto(k, &m);
    chunks.push_back(
        {robot, "", 0, 0, ChunkKind::kKeyframe, serializeDeterministic(m, "keyframe")});
  }
  // Upload id: SHA-256 over every payload (first 16 bytes, hex).
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> sha(EVP_MD_CTX_new(), EVP_MD_CTX_free);
  EVP_DigestInit_ex(sha.get(), EVP_sha256(), nullptr);
  for (std::size_t i = 0; i < chunks.size(); ++i) {
    const auto& p = chunks[i].payload;
    if (p.size() > kMaxChunkBytes)
      throw InputError("upload of robot " + std::to_string(robot) + ": item " + std::to_string(i) +
                       " is " + std::to_string(p.size()) + " bytes, above the message limit of " +
                       std::to_string(kMaxChunkBytes));
    const std::uint64_t n = p.size();
    EVP_DigestUpdate(sha.get(), &n, sizeof(n));
    EVP_DigestUpdate(sha.get(), p.data(), p.size());
  }
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int digest_size = 0;
  EVP_DigestFinal_ex(sha.get(), digest, &digest_size);
  char hex[33];
  for (int i = 0; i < 16; ++i) std::snprintf(hex + 2 * i, 3, "%02x", digest[i]);
  const auto total = static_cast<std::uint32_t>(chunks.size());
  for (std::uint32_t i = 0; i < total; ++i) {
    chunks[i].upload_id = hex;
    chunks[i].seq = i;
    chunks[i].total = total;
  }
  return chunks;
}

std::string checkChunk(const Chunk& c) {
  if (c.upload_id.empty() || c.upload_id.size() > 64) return "bad upload id";
  if (c.total == 0 || c.seq >= c.total)
    return "seq " + std::to_string(c.seq) + " outside 0.." + std::to_string(c.total);
  if (c.payload.size() > kMaxChunkBytes)
    return "payload of " + std::to_string(c.payload.size()) + " bytes exceeds the limit of " +
           std::to_string(kMaxChunkBytes);
  if ((c.seq == 0) != (c.kind == ChunkKind::kMap)) return "chunk 0 must be the map, and only it";
  try {
    if (c.kind == ChunkKind::kMap) {
      pb::RobotMap m;
      if (!m.ParseFromString(c.payload)) return "malformed robot map";
      if (m.robot_id() != c.robot) return "map of robot " + std::to_string(m.robot_id());
      (void)fromProto(m);
    } else {
      pb::EncodedKeyframe m;
      if (!m.ParseFromString(c.payload)) return "malformed keyframe";
      if (m.robot_id() != c.robot) return "keyframe of robot " + std::to_string(m.robot_id());
      (void)fromProto(m);
    }
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

fusion::RobotUpload assembleUpload(const std::vector<Chunk>& chunks) {
  if (chunks.empty()) throw InputError("upload: no chunks");
  std::map<std::uint32_t, const Chunk*> by_seq;
  const Chunk& first = chunks.front();
  const std::string what = "upload " + first.upload_id + " of robot " + std::to_string(first.robot);
  for (const auto& c : chunks) {
    if (c.robot != first.robot || c.upload_id != first.upload_id || c.total != first.total)
      throw InputError(what + ": chunks of different uploads mixed");
    if (!by_seq.emplace(c.seq, &c).second)
      throw InputError(what + ": chunk " + std::to_string(c.seq) + " twice");
  }
  if (by_seq.size() != first.total)
    throw InputError(what + ": " + std::to_string(by_seq.size()) + " of " +
                     std::to_string(first.total) + " chunks");
  fusion::RobotUpload upload;
  for (const auto& [seq, c] : by_seq) {
    if (const std::string why = checkChunk(*c); !why.empty())
      throw InputError(what + ": chunk " + std::to_string(seq) + ": " + why);
    if (c->kind == ChunkKind::kMap) {
      pb::RobotMap m;
      m.ParseFromString(c->payload);
      upload.map = fromProto(m);
    } else {
      pb::EncodedKeyframe m;
      m.ParseFromString(c->payload);
      upload.keyframes.push_back(fromProto(m));
    }
  }
  return upload;
}

}  // namespace mapfuse::net
