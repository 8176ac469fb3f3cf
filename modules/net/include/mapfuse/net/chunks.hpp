#pragma once
// A robot's upload as a resumable sequence of chunks (docs/distributed.md): chunk 0 holds the
// robot map (graph, links, frame poses), chunk i ≥ 1 holds keyframe i - 1, each a serialized
// protobuf message. Chunks are keyed by (robot, upload id, seq); the upload id is a hash of the
// content, so a robot that produces the same upload again (a restarted agent) sends the same keys
// and the server stores nothing twice.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "mapfuse/fusion/transport.hpp"

namespace mapfuse::net {

enum class ChunkKind { kMap = 1, kKeyframe = 2 };

struct Chunk {
  int robot = 0;
  std::string upload_id;
  std::uint32_t seq = 0;
  std::uint32_t total = 0;
  ChunkKind kind = ChunkKind::kMap;
  std::string payload;  ///< serialized pb::RobotMap or pb::EncodedKeyframe
};

/// Largest payload of one chunk (and of one peer reply): bigger messages are refused by both
/// ends with a message that says so.
inline constexpr std::size_t kMaxChunkBytes = 8u << 20;
/// gRPC's own limit sits above ours so that our check, with its clear message, comes first.
inline constexpr int kMaxGrpcMessageBytes = 2 * static_cast<int>(kMaxChunkBytes) + (1 << 16);

/// Splits an upload into chunks. Throws InputError when an item exceeds kMaxChunkBytes.
std::vector<Chunk> splitUpload(const fusion::RobotUpload& upload);
/// Rebuilds the upload from all its chunks (any order). Throws InputError for missing,
/// inconsistent or malformed chunks.
fusion::RobotUpload assembleUpload(const std::vector<Chunk>& chunks);
/// Checks that a payload parses as its kind and belongs to `robot` (the server does this before
/// storing). Returns "" when fine, else what is wrong.
std::string checkChunk(const Chunk& chunk);

/// CRC-32 (zlib polynomial) of a payload, carried with each chunk.
std::uint32_t crc32(const std::string& data);

}  // namespace mapfuse::net
