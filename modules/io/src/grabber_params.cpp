#include "mapfuse/io/grabber_params.hpp"

namespace mapfuse::io {

std::string FrameRange::validate() const {
  if (first < 0) return "first must be >= 0 (got " + std::to_string(first) + ")";
  if (stride < 1) return "stride must be >= 1 (got " + std::to_string(stride) + ")";
  if (last != -1 && last < first)
    return "last (" + std::to_string(last) + ") must be >= first (" + std::to_string(first) +
           ") or -1 for the end";
  return "";
}

std::vector<std::size_t> FrameRange::select(const std::vector<std::int64_t>& numbers) const {
  std::vector<std::size_t> out;
  std::size_t in_range = 0;
  for (std::size_t i = 0; i < numbers.size(); ++i) {
    if (numbers[i] < first || (last >= 0 && numbers[i] > last)) continue;
    if (in_range++ % static_cast<std::size_t>(stride) == 0) out.push_back(i);
  }
  return out;
}

std::string FrameRange::str() const {
  std::string s =
      std::to_string(first) + ".." + (last < 0 ? std::string("end") : std::to_string(last));
  if (stride != 1) s += " stride " + std::to_string(stride);
  return s;
}

}  // namespace mapfuse::io
