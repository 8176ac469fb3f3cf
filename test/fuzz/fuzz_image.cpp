// Dataset image decoding (io::ImageDecoder, as the grabbers use it; readColorImage and
// readDepthImage share its code). First byte: bit 0 colour/depth, bit 1 expected 640x480 or any
// size, bit 2 the TUM or the millimetre depth scale. One decoder for all iterations, as a grabber
// keeps one for a whole sequence (its reused buffers are part of what is tested).
#include <cstddef>
#include <cstdint>

#include "fuzz_support.hpp"
#include "mapfuse/io/image_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mapfuse;
  if (size == 0) return 0;
  static io::ImageDecoder decoder;
  const std::uint8_t mode = data[0];
  const std::string path = fuzz::writeScratch("image", fuzz::asText(data + 1, size - 1));
  const io::ImageSize expected = (mode & 2) ? io::ImageSize{640, 480} : io::ImageSize{};
  fuzz::expectOnlyTypedErrors([&] {
    if (mode & 1) {
      (void)decoder.readColor(path, expected);
    } else {
      const double units =
          (mode & 4) ? io::kTumDepthUnitsPerMetre : io::kMillimetreDepthUnitsPerMetre;
      (void)decoder.readDepth(path, units, expected);
    }
  });
  return 0;
}
