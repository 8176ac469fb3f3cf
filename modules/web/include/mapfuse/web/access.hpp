#pragma once
// The viewer's access rules, kept apart from the HTTP code so they can be tested one by one:
// tokens compared in constant time, request paths that must stay inside one folder, and the
// Host header check that keeps a loopback server from answering a rebound DNS name.
#include <optional>
#include <string>

#include "mapfuse/core/error.hpp"

namespace mapfuse::web {

/// A path or name that would leave the folder it must stay in.
class AccessError : public Error {
 public:
  using Error::Error;
};

/// Equal strings; the time taken depends only on the lengths, not on where they differ.
bool constantTimeEqual(const std::string& a, const std::string& b);

/// `relative` (already URL-decoded) resolved inside `root`, following symlinks: the real path
/// of an existing regular file under the real path of `root`. Throws AccessError for an empty,
/// absolute or backslashed path, a "." or ".." segment, a NUL byte, a missing file or a file
/// whose real path is outside `root`.
std::string resolveInside(const std::string& root, const std::string& relative);

/// True for 127.0.0.0/8, ::1 and "localhost".
bool isLoopbackHost(const std::string& host);

/// A random token of 32 hex digits from /dev/urandom.
std::string randomToken();

}  // namespace mapfuse::web
