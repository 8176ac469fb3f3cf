// What the map server does with an upload chunk a robot sent (net::checkChunk, then
// net::assembleUpload and codec::decodeKeyframe): the payload is a serialized pb::RobotMap (chunk
// 0) or pb::EncodedKeyframe (chunk >= 1). First byte: bit 0 keyframe (else map), bit 1 the chunk's
// robot is 2 (else 1). Built when the net module is (MAPFUSE_MODULES with net and fusion).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz_support.hpp"
#include "mapfuse/codec/keyframe_codec.hpp"
#include "mapfuse/net/chunks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mapfuse;
  if (size == 0) return 0;
  // A valid, empty map of robot 1 to pair a fuzzed keyframe chunk with.
  static const net::Chunk map_chunk = [] {
    fusion::RobotUpload empty;
    empty.map.robot_id = 1;
    empty.map.name = "robot1";
    return net::splitUpload(empty).front();
  }();
  net::Chunk c;
  c.robot = (data[0] & 2) ? 2 : 1;
  c.upload_id = map_chunk.upload_id;
  c.total = 2;
  c.kind = (data[0] & 1) ? net::ChunkKind::kKeyframe : net::ChunkKind::kMap;
  c.seq = c.kind == net::ChunkKind::kMap ? 0 : 1;
  c.payload.assign(reinterpret_cast<const char*>(data + 1), size - 1);
  // checkChunk parses and converts the payload (fromProto) as the server does before storing.
  if (!net::checkChunk(c).empty() || c.kind == net::ChunkKind::kMap) return 0;
  fuzz::expectOnlyTypedErrors([&] {
    net::Chunk map = map_chunk;
    map.total = 2;
    const fusion::RobotUpload upload = net::assembleUpload({map, c});
    for (const auto& k : upload.keyframes) (void)codec::decodeKeyframe(k);
  });
  return 0;
}
