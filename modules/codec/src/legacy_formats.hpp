#pragma once
// Keyframe formats that earlier builds wrote and this one no longer reads (internal).
#include <cstddef>
#include <cstdint>
#include <string>

namespace mapfuse::codec {

/// The dropped depth format named `type` ("palette_rans4", ...), or nullptr.
const char* droppedDepthFormat(const std::string& type);
/// The dropped depth format whose container starts with the bytes `data` (its magic), or nullptr.
const char* droppedFormatOfMagic(const std::uint8_t* data, std::size_t size);
/// Throws InputError "unsupported keyframe format '<type>' (<magic>, written by ...); re-encode
/// with ..." for a dropped format.
[[noreturn]] void throwDroppedFormat(const std::string& type);

}  // namespace mapfuse::codec
