#include "cli.hpp"

#include <iostream>

#include "mapfuse/core/atomic_file.hpp"

namespace mapfuse::cli {

void JsonOption::add(CLI::App& cmd, const std::string& what) {
  option = cmd.add_option("--json", path,
                          "Print " + what +
                              " as JSON instead of the table; with FILE, write the "
                              "JSON there (atomically) and print the table")
               ->expected(0, 1)
               ->type_name("[FILE]");
}

const std::string& JsonOption::target() {
  if (option && option->count() > 0 && path.empty()) path = "-";
  return path;
}

void warnDeprecated(const std::string& old_name, const std::string& new_name) {
  std::cerr << "mapfuse: warning: " << old_name << " is deprecated; use " << new_name << "\n";
}

void writeOutput(const std::string& path, const std::string& text) {
  if (path.empty() || path == "-") {
    std::cout << text;
    std::cout.flush();
    return;
  }
  writeFileAtomically(path, text);
}

}  // namespace mapfuse::cli
