// Open3D / Redwood trajectory logs (io::readOpen3dLog): per frame "i j n" then a 4x4 matrix.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.hpp"
#include "mapfuse/io/redwood.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mapfuse;
  const std::string path = fuzz::writeScratch("trajectory.log", fuzz::asText(data, size));
  fuzz::expectOnlyTypedErrors([&] { (void)io::readOpen3dLog(path); });
  return 0;
}
