#pragma once
// Shared pieces of the libFuzzer targets (docs/hardening.md).
//
// Policy: a parser may reject any input, but only with one of mapfuse's typed errors
// (mapfuse::Error and its subclasses: ConfigError, IoError, InputError). Any other exception
// escapes the target and libFuzzer reports it as a crash, like a segfault or a sanitizer finding.
//
// Most parsers read files, so the input is written to a file on tmpfs (/dev/shm, a RAM disk) per
// iteration. Targets that need several files split the input at lines "=====" (see splitParts);
// the seed corpora (test/fuzz/seeds.cmake) are written that way too, so they stay readable.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "mapfuse/core/error.hpp"

namespace mapfuse::fuzz {

/// A per-process scratch folder on tmpfs (falls back to the temp dir), emptied on each call.
inline const std::filesystem::path& scratchDir() {
  static const std::filesystem::path dir = [] {
    namespace fs = std::filesystem;
    const fs::path base =
        fs::is_directory("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
    fs::path d = base / ("mapfuse-fuzz-" + std::to_string(::getpid()));
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

/// Removes everything in the scratch folder (a previous iteration's files).
inline void clearScratch() {
  namespace fs = std::filesystem;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(scratchDir(), ec)) fs::remove_all(e.path(), ec);
}

/// Writes `bytes` to scratchDir()/name and returns the full path.
inline std::string writeScratch(const std::string& name, std::string_view bytes) {
  const std::filesystem::path p = scratchDir() / name;
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return p.string();
}

/// Splits the input at lines that are exactly "=====" into at most `max_parts` parts (the last
/// part keeps any further separators).
inline std::vector<std::string_view> splitParts(std::string_view data, std::size_t max_parts) {
  std::vector<std::string_view> parts;
  constexpr std::string_view kSep = "\n=====\n";
  while (parts.size() + 1 < max_parts) {
    const std::size_t at = data.find(kSep);
    if (at == std::string_view::npos) break;
    parts.push_back(data.substr(0, at + 1));
    data.remove_prefix(at + kSep.size());
  }
  parts.push_back(data);
  return parts;
}

inline std::string_view asText(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// Runs f(); a typed mapfuse error is an accepted rejection, anything else propagates.
template <class F>
void expectOnlyTypedErrors(F&& f) {
  try {
    f();
  } catch (const mapfuse::Error&) {
  }
}

}  // namespace mapfuse::fuzz
