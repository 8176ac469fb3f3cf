#pragma once
// Test helpers: where ../shared/data is, and scratch directories that clean up after themselves.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>

#include <gtest/gtest.h>

namespace mapfuse::test {

/// A value of <build>/mapfuse-test-paths.txt, which CMake writes beside bin/ (the test programs
/// live in <build>/bin). "" when the key or the file is missing.
inline std::string testPath(const std::string& key) {
  static const std::map<std::string, std::string> paths = [] {
    std::map<std::string, std::string> m;
    std::error_code ec;
    const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    std::ifstream in(exe.parent_path().parent_path() / "mapfuse-test-paths.txt");
    for (std::string line; std::getline(in, line);) {
      const auto eq = line.find('=');
      if (eq != std::string::npos) m[line.substr(0, eq)] = line.substr(eq + 1);
    }
    return m;
  }();
  const auto it = paths.find(key);
  return it == paths.end() ? std::string() : it->second;
}

/// MAPFUSE_DATA when set, else ../shared/data beside the source tree.
inline std::filesystem::path dataDir() {
  if (const char* env = std::getenv("MAPFUSE_DATA"); env && *env) return env;
  return testPath("data");
}

/// dataDir()/relative, or "" when it does not exist.
inline std::filesystem::path dataPath(const std::string& relative) {
  auto p = dataDir() / relative;
  return std::filesystem::exists(p) ? p : std::filesystem::path();
}

inline std::filesystem::path sourceDir() {
  return testPath("source");
}
inline std::filesystem::path binaryDir() {
  return testPath("binary");
}

/// A fresh directory under the system temp dir, removed with everything in it at scope exit.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() /
            ("mapfuse-test-" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

}  // namespace mapfuse::test

/// Skips the current test, visibly, when the shared data set `relative` is absent.
#define MAPFUSE_REQUIRE_DATA(var, relative)                              \
  const std::filesystem::path var = ::mapfuse::test::dataPath(relative); \
  if (var.empty())                                                       \
  GTEST_SKIP() << "shared data '" << relative << "' not found under "    \
               << ::mapfuse::test::dataDir() << " (set MAPFUSE_DATA)"
