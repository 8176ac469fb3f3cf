#include "cli.hpp"

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <iostream>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"

namespace mapfuse::cli {

void JsonOption::add(CLI::App& cmd, const std::string& what) {
  option = cmd.add_option("--json", path,
                          "Print " + what +
                              " as JSON instead of the table; with FILE, write the "
                              "JSON there (atomically) and print the table")
               ->expected(0, 1)
               ->type_name("[FILE]");
}

std::string JsonOption::target() const {
  if (option && option->count() > 0 && path.empty()) return "-";
  return path;
}

void JsonOption::emit(const std::string& json_text, const std::string& table) const {
  const std::string to = target();
  if (to != "-") {
    std::cout << table;
    std::cout.flush();
  }
  if (!to.empty()) writeOutput(to, json_text);
}

void FrameRangeOption::add(CLI::App& cmd, bool old_last) {
  add(cmd, old_last, "", "First frame number", "How many frames from --first (0: to the last)");
}

void FrameRangeOption::add(CLI::App& cmd, bool old_last, const std::string& prefix,
                           const std::string& first_doc, const std::string& frames_doc) {
  prefix_ = prefix;
  cmd.add_option("--" + prefix + "first", first, first_doc);
  cmd.add_option("--" + prefix + "frames", frames, frames_doc)->check(CLI::NonNegativeNumber);
  if (!old_last) return;
  const std::string old_name = "--" + prefix + "last";
  cmd.add_option_function<int>(
         old_name,
         [this, old_name, prefix](const int& v) {
           old_last_ = v;
           has_old_last_ = true;
           warnDeprecated(old_name, "--" + prefix + "frames");
         },
         "deprecated: use --" + prefix + "frames")
      ->group("");
}

int FrameRangeOption::last(int stride) const {
  const std::string f = "--" + prefix_ + "first", n = "--" + prefix_ + "frames";
  if (first < 0) throw ConfigError(f + " must be >= 0, got " + std::to_string(first));
  if (has_old_last_) {
    if (frames > 0) throw ConfigError("give " + n + " or --" + prefix_ + "last, not both");
    if (old_last_ >= 0 && old_last_ < first)
      throw ConfigError("--" + prefix_ + "last " + std::to_string(old_last_) + " is before " + f +
                        " " + std::to_string(first));
    return old_last_;
  }
  if (frames <= 0) return -1;
  return first + (frames - 1) * std::max(1, stride);
}

void warnDeprecated(const std::string& old_name, const std::string& new_name) {
  std::cerr << "mapfuse: warning: " << old_name << " is deprecated; use " << new_name << "\n";
}

void nameOutputTypes(CLI::App& app) {
  for (CLI::Option* option : app.get_options()) {
    if (option->check_lname("out")) option->type_name("DIR");
    if (option->check_lname("output")) option->type_name("FILE");
  }
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) nameOutputTypes(*sub);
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
