// PLY and PCD point clouds through pcl::io (io::readPointCloud). First byte: the extension.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.hpp"
#include "mapfuse/io/point_cloud_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mapfuse;
  if (size == 0) return 0;
  const char* name = (data[0] & 1) ? "cloud.pcd" : "cloud.ply";
  const std::string path = fuzz::writeScratch(name, fuzz::asText(data + 1, size - 1));
  fuzz::expectOnlyTypedErrors([&] { (void)io::readPointCloud(path); });
  return 0;
}
