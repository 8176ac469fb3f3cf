#pragma once
// printf into a std::string: tables that are built before the caller decides where they go
// (stdout, or nowhere when --json takes stdout).
#include <string>

namespace mapfuse {

/// printf into a std::string.
#if defined(__GNUC__)
__attribute__((format(printf, 1, 2)))
#endif
std::string
strf(const char* format, ...);

/// `v` with `digits` decimals ("%.*f").
std::string fixed(double v, int digits);

}  // namespace mapfuse
