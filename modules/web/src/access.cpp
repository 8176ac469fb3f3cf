#include "mapfuse/web/access.hpp"

#include <arpa/inet.h>
#include <filesystem>
#include <fstream>

namespace mapfuse::web {
namespace fs = std::filesystem;

bool constantTimeEqual(const std::string& a, const std::string& b) {
  // Every byte of the longer string is visited whatever the contents, so a mismatch position
  // cannot be read from the time taken.
  const std::size_t n = std::max(a.size(), b.size());
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff |= static_cast<unsigned char>(x ^ y);
  }
  return diff == 0;
}

std::string resolveInside(const std::string& root, const std::string& relative) {
  if (relative.empty()) throw AccessError("empty path");
  if (relative.front() == '/') throw AccessError("absolute path '" + relative + "'");
  if (relative.find('\\') != std::string::npos || relative.find('\0') != std::string::npos)
    throw AccessError("path with a backslash or NUL");
  std::size_t start = 0;
  while (start <= relative.size()) {
    const std::size_t end = std::min(relative.find('/', start), relative.size());
    const std::string segment = relative.substr(start, end - start);
    if (segment.empty() || segment == "." || segment == "..")
      throw AccessError("path segment '" + segment + "' in '" + relative + "'");
    start = end + 1;
  }
  std::error_code ec;
  const fs::path real_root = fs::canonical(root, ec);
  if (ec) throw AccessError("folder '" + root + "' does not exist");
  const fs::path real = fs::canonical(real_root / relative, ec);
  if (ec) throw AccessError("'" + relative + "' does not exist");
  // Component-wise prefix: /srv/out2 is not inside /srv/out.
  auto r = real_root.begin();
  auto p = real.begin();
  for (; r != real_root.end(); ++r, ++p)
    if (p == real.end() || *p != *r)
      throw AccessError("'" + relative + "' leads outside '" + root + "'");
  if (!fs::is_regular_file(real, ec)) throw AccessError("'" + relative + "' is not a file");
  return real.string();
}

bool isLoopbackHost(const std::string& host) {
  if (host == "localhost" || host == "::1" || host == "[::1]") return true;
  in_addr a{};
  if (inet_pton(AF_INET, host.c_str(), &a) == 1) return (ntohl(a.s_addr) >> 24) == 127;
  return false;
}

std::string randomToken() {
  std::ifstream in("/dev/urandom", std::ios::binary);
  unsigned char bytes[16];
  if (!in.read(reinterpret_cast<char*>(bytes), sizeof(bytes)))
    throw IoError("cannot read /dev/urandom for a token");
  static const char* hex = "0123456789abcdef";
  std::string t;
  for (unsigned char b : bytes) {
    t += hex[b >> 4];
    t += hex[b & 15];
  }
  return t;
}

}  // namespace mapfuse::web
