// g2o pose graphs (io::readG2oDetailed): one or two files ("=====" separated) read as one graph,
// every id convention and both dangling-edge policies; what was read must format back.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz_support.hpp"
#include "mapfuse/io/g2o.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mapfuse;
  if (size == 0) return 0;
  // First byte: options (ids in bits 0-1, drop_dangling_edges in bit 2, robot in bits 3-4).
  const std::uint8_t mode = data[0];
  const auto parts = fuzz::splitParts(fuzz::asText(data + 1, size - 1), 2);
  fuzz::clearScratch();
  std::vector<std::string> paths;
  for (std::size_t i = 0; i < parts.size(); ++i)
    paths.push_back(fuzz::writeScratch(std::to_string(i) + ".g2o", parts[i]));
  io::G2oReadOptions options;
  const io::G2oIds ids[] = {io::G2oIds::kPlain, io::G2oIds::kSymbol, io::G2oIds::kAuto,
                            io::G2oIds::kAuto};
  options.ids = ids[mode & 3];
  options.drop_dangling_edges = (mode & 4) != 0;
  options.robot = 1 + ((mode >> 3) & 3);
  fuzz::expectOnlyTypedErrors([&] {
    const io::G2oReadResult r = io::readG2oDetailed(paths, options);
    io::G2oWriteOptions w;
    w.ids = io::G2oIds::kAuto;
    (void)io::formatG2o(r.graph, w);
  });
  return 0;
}
