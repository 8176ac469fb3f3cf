#pragma once
// Internal: strict parsing of whitespace-separated text records (g2o, TUM, Open3D .log), with
// errors that name the file and line.
#include <charconv>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "mapfuse/core/error.hpp"

namespace mapfuse::io::detail {

/// Splits on spaces, tabs and '\r'.
inline std::vector<std::string_view> splitFields(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\r') ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

/// "file:line: " prefix of every parse error.
inline std::string where(const std::string& file, std::size_t line) {
  return file + ":" + std::to_string(line) + ": ";
}

/// Parses a finite double; throws IoError naming file:line and the field.
inline double parseDouble(std::string_view field, const std::string& file, std::size_t line,
                          const char* what) {
  double value = 0.0;
  const char* end = field.data() + field.size();
  auto [ptr, ec] = std::from_chars(field.data(), end, value);
  if (ec != std::errc() || ptr != end || !std::isfinite(value))
    throw IoError(where(file, line) + what + " is '" + std::string(field) +
                  "', expected a finite number");
  return value;
}

inline std::uint64_t parseUnsigned(std::string_view field, const std::string& file,
                                   std::size_t line, const char* what) {
  std::uint64_t value = 0;
  const char* end = field.data() + field.size();
  auto [ptr, ec] = std::from_chars(field.data(), end, value);
  if (ec != std::errc() || ptr != end)
    throw IoError(where(file, line) + what + " is '" + std::string(field) +
                  "', expected a non-negative integer");
  return value;
}

/// Calls f(line_number, line) for each line of `text` (1-based numbers, '\n' separated).
template <class F>
void forEachLine(const std::string& text, F&& f) {
  std::size_t line_no = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) nl = text.size();
    ++line_no;
    f(line_no, std::string_view(text).substr(pos, nl - pos));
    pos = nl + 1;
  }
}

/// Shortest text that reads back to the same double.
inline std::string formatDouble(double v) {
  char buf[32];
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), v);
  return ec == std::errc() ? std::string(buf, ptr) : std::string("nan");
}

}  // namespace mapfuse::io::detail
