// 7-Scenes text files through the real grabber: camera-intrinsics.txt (3x3 K) and
// frame-000000.pose.txt (4x4 camera-to-world). Input parts: intrinsics (empty: absent), pose.
// The frame's depth image is a fixed, valid 8x6 PNG so that grab() reaches the pose.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.hpp"
#include "mapfuse/io/image_io.hpp"
#include "mapfuse/io/seven_scenes.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mapfuse;
  const auto parts = fuzz::splitParts(fuzz::asText(data, size), 2);
  fuzz::clearScratch();
  const auto dir = fuzz::scratchDir();
  DepthImage depth(8, 6);
  for (int v = 0; v < depth.height(); ++v)
    for (int u = 0; u < depth.width(); ++u) depth.at(u, v) = 1.0f + 0.01f * static_cast<float>(u);
  io::writeDepthPng(depth, (dir / "frame-000000.depth.png").string(), 1000.0);
  if (parts.size() > 1 && !parts[0].empty()) fuzz::writeScratch("camera-intrinsics.txt", parts[0]);
  fuzz::writeScratch("frame-000000.pose.txt", parts.back());
  fuzz::expectOnlyTypedErrors([&] {
    io::SevenScenesParams p;
    p.path = dir.string();
    p.camera = {6.0, 6.0, 4.0, 3.0, 8, 6};
    p.load_color = false;
    io::SevenScenesGrabber grabber(p);
    (void)grabber.grab();
  });
  return 0;
}
