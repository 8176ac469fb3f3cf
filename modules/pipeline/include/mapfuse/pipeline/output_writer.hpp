#pragma once
// One writer for every runner's outputs (single-robot runs, the embedded multi-robot run, the
// server, live snapshots). Each output is written on its own: a failing one (no display for a
// snapshot, a full disk, a folder where a file should be) is logged and recorded under its name
// with the reason, and the others are still written. report.json comes last and lists both:
//
//   "outputs":        every file written,
//   "outputs_failed": {"snapshot_top": "cannot render ...: no X display", ...}
//
// Every file is written atomically by the function that writes it (temporary name, rename).
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace mapfuse {

class OutputWriter {
 public:
  /// Creates `out_dir` (and its parents); throws IoError when that fails, since then no output
  /// could be written at all.
  explicit OutputWriter(std::string out_dir);

  const std::string& dir() const { return dir_; }
  /// `file` inside the output folder.
  std::string path(const std::string& file) const;

  /// Writes the output `name` to `file` (inside the folder) by calling write(path). On success
  /// the path joins files(); an exception is caught, logged and kept in failures(). Returns
  /// whether it was written.
  bool write(const std::string& name, const std::string& file,
             const std::function<void(const std::string& path)>& write);

  const std::vector<std::string>& files() const { return files_; }
  /// Output name → why it was not written.
  const std::map<std::string, std::string>& failures() const { return failures_; }

  /// Adds "outputs" (files written, report.json last) and "outputs_failed" to `report` and writes
  /// it as report.json. Throws IoError when report.json itself cannot be written (the other
  /// outputs are on disk by then).
  void writeReport(nlohmann::json& report);

 private:
  std::string dir_;
  std::vector<std::string> files_;
  std::map<std::string, std::string> failures_;
};

}  // namespace mapfuse
