#include "cli.hpp"

#include <iostream>

#include "mapfuse/core/atomic_file.hpp"

namespace mapfuse::cli {

void writeOutput(const std::string& path, const std::string& text) {
  if (path.empty() || path == "-") {
    std::cout << text;
    std::cout.flush();
    return;
  }
  writeFileAtomically(path, text);
}

}  // namespace mapfuse::cli
