// The TUM grabber's folder parsing: associations.txt, or rgb.txt + depth.txt (timestamp matching),
// and groundtruth.txt. Input parts ("=====" separated): associations.txt (empty part: absent),
// rgb.txt, depth.txt, groundtruth.txt. No image is decoded (the constructor only reads lists).
#include <cstddef>
#include <cstdint>

#include "fuzz_support.hpp"
#include "mapfuse/io/tum.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mapfuse;
  const auto parts = fuzz::splitParts(fuzz::asText(data, size), 4);
  fuzz::clearScratch();
  const char* names[] = {"associations.txt", "rgb.txt", "depth.txt", "groundtruth.txt"};
  for (std::size_t i = 0; i < parts.size(); ++i)
    if (!parts[i].empty()) fuzz::writeScratch(names[i], parts[i]);
  fuzz::expectOnlyTypedErrors([&] {
    io::TumParams p;
    p.path = fuzz::scratchDir().string();
    io::TumGrabber grabber(p);
    (void)grabber.size();
    (void)grabber.describe();
  });
  return 0;
}
