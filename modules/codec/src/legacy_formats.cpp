#include "legacy_formats.hpp"

#include <cstring>

#include "mapfuse/core/error.hpp"

namespace mapfuse::codec {
namespace {

/// Depth formats of mapfuse 0.1 before the codec module. Their container magic is the first four
/// bytes of the depth payload (docs/formats.md, "Dropped formats").
struct DroppedFormat {
  const char* type;
  const char* magic;
  const char* history;
};

constexpr DroppedFormat kDropped[] = {
    {"palette_rans4", "MFN4", "the default depth codec before palette_rans8"},
    {"palette_rans", "MFN1", "an earlier default depth codec"},
    {"palette_rc", "MFA1", "an optional depth codec"},
    {"palette_zstd", "MFP1", "an optional depth codec"},
    {"rvl", "MFR1", "an optional depth codec"},
    {"rvl_zstd", "MFX1", "an optional depth codec"},
    {"zstd", "MFZ1", "an optional depth codec"},
};

}  // namespace

const char* droppedDepthFormat(const std::string& type) {
  for (const DroppedFormat& f : kDropped)
    if (type == f.type) return f.type;
  return nullptr;
}

const char* droppedFormatOfMagic(const std::uint8_t* data, std::size_t size) {
  if (size < 4) return nullptr;
  for (const DroppedFormat& f : kDropped)
    if (std::memcmp(data, f.magic, 4) == 0) return f.type;
  return nullptr;
}

void throwDroppedFormat(const std::string& type) {
  for (const DroppedFormat& f : kDropped)
    if (type == f.type)
      throw InputError(std::string("unsupported keyframe format '") + f.type + "' (" + f.magic +
                       ", written by mapfuse 0.1 before the codec module: " + f.history +
                       "); re-encode with depth codec 'palette_rans8' (the default) or 'png': "
                       "run the robot again with this build (codec: {depth: palette_rans8})");
  throw InputError("unsupported keyframe format '" + type + "'");
}

}  // namespace mapfuse::codec
