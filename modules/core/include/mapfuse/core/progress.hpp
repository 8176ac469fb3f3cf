#pragma once
// A progress bar for long runs: drawn on stderr when it is a terminal, silent otherwise.
#include <chrono>
#include <cstddef>
#include <string>

namespace mapfuse {

class Progress {
 public:
  /// total = 0 means unknown (counts only). enabled defaults to "stderr is a terminal".
  Progress(std::string label, std::size_t total);
  Progress(std::string label, std::size_t total, bool enabled);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  /// True when stderr is a terminal (where a bar can be redrawn in place).
  static bool stderrIsTerminal();

  void tick(std::size_t n = 1);
  void finish();  ///< draws 100 % and a newline; called by the destructor if not before
  bool enabled() const { return enabled_; }
  /// The line that would be drawn now, e.g. "replay [=====>    ] 512/1000 51% 34.1/s ETA 14s".
  std::string line() const;

 private:
  void draw();
  std::string label_;
  std::size_t total_;
  std::size_t done_ = 0;
  bool enabled_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace mapfuse
