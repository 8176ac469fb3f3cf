// Keyframe codec (codec::decodeKeyframe / codec::decodeDepth): what a peer or the server decodes
// from bytes another machine sent. Input layout (seeds.cpp writes real keyframes in it):
//   byte 0      flags: bits 0-1 depth codec (the low bits of its index in kDepthCodecs below),
//               2-3 colour codec, 4 colour intrinsics present, 5 intrinsics disagree with the
//               depth size, 6 1000 units/m (else 5000), 7 zero units
//   bytes 1-4   depth width, height (uint16 little-endian)
//   bytes 5-8   depth byte count n (30 bits, little-endian); the top two bits of byte 8 are bits
//               2-3 of the depth codec: a 4-bit index, modulo the list kDepthCodecs
//   then        n depth bytes, then the colour bytes
// kDepthCodecs keeps the indices the seeds and regressions were written with: the formats that
// earlier builds wrote and this one refuses ("unsupported keyframe format") keep their places.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz_support.hpp"
#include "mapfuse/codec/keyframe_codec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mapfuse;
  if (size < 9) return 0;
  const std::uint8_t flags = data[0];
  const auto u16 = [&](std::size_t at) { return data[at] | (data[at + 1] << 8); };
  const std::uint32_t n = static_cast<std::uint32_t>(data[5]) | (data[6] << 8) | (data[7] << 16) |
                          (static_cast<std::uint32_t>(data[8] & 0x3f) << 24);
  const unsigned depth_codec_index = (flags & 3u) | ((data[8] >> 6u) << 2u);
  const std::uint8_t* payload = data + 9;
  const std::size_t payload_size = size - 9;
  const std::size_t depth_size = n < payload_size ? n : payload_size;

  codec::EncodedKeyframe e;
  e.robot_id = 2;
  e.index = 7;
  e.sequence = 70;
  e.timestamp_s = 2.3;
  e.depth_width = u16(1);
  e.depth_height = u16(3);
  const int skew = (flags & 32) ? 1 : 0;
  e.intrinsics = {
      525.0,         525.0, e.depth_width / 2.0, e.depth_height / 2.0, e.depth_width + skew,
      e.depth_height};
  if (flags & 16) e.color_intrinsics = e.intrinsics;
  static const char* const kDepthCodecs[] = {
      "png",  "rvl",      "palette_rans4", "palette_rans",  "palette_rc",
      "zstd", "rvl_zstd", "palette_zstd",  "palette_rans8", "no-such-codec"};
  const char* color_codecs[] = {"jpeg", "png", "", "bmp"};
  e.depth_codec = kDepthCodecs[depth_codec_index % (sizeof(kDepthCodecs) / sizeof(*kDepthCodecs))];
  e.color_codec = color_codecs[(flags >> 2) & 3];
  e.depth_units_per_metre = (flags & 128) ? 0.0 : (flags & 64) ? 1000.0 : 5000.0;
  e.depth.assign(payload, payload + depth_size);
  e.color.assign(payload + depth_size, payload + payload_size);

  fuzz::expectOnlyTypedErrors([&] { (void)codec::decodeKeyframe(e); });
  fuzz::expectOnlyTypedErrors([&] {
    (void)codec::decodeDepth(e.depth.data(), e.depth.size(), e.depth_codec, e.depth_width,
                             e.depth_height, e.depth_units_per_metre);
  });
  return 0;
}
