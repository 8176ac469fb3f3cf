#pragma once
// Runs the real `mapfuse` program for integration tests and captures its exit code and output.
#include <sys/wait.h>
#include <array>
#include <cstdio>
#include <string>

#include "mapfuse/test/support.hpp"

namespace mapfuse::test {

struct CliResult {
  int exit_code = -1;
  std::string output;  ///< stdout and stderr together
};

/// `args` is appended to the program path as it is (quote paths with spaces yourself).
inline CliResult runMapfuse(const std::string& args) {
  // Pipelines find the shared data through MAPFUSE_DATA, whatever the working directory.
  const std::string cmd = "MAPFUSE_DATA='" + dataDir().string() + "' " +
                          (binaryDir() / "bin" / "mapfuse").string() + " " + args + " 2>&1";
  CliResult r;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (pipe == nullptr) return r;
  std::array<char, 4096> buf{};
  std::size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) r.output.append(buf.data(), n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

}  // namespace mapfuse::test
