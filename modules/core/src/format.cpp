#include "mapfuse/core/format.hpp"

#include <cstdarg>
#include <cstdio>

namespace mapfuse {

std::string strf(const char* format, ...) {
  va_list args;
  va_start(args, format);
  va_list copy;
  va_copy(copy, args);
  const int n = std::vsnprintf(nullptr, 0, format, copy);
  va_end(copy);
  std::string out(n > 0 ? static_cast<std::size_t>(n) : 0, '\0');
  if (n > 0) std::vsnprintf(out.data(), out.size() + 1, format, args);
  va_end(args);
  return out;
}

std::string fixed(double v, int digits) {
  return strf("%.*f", digits, v);
}

}  // namespace mapfuse
