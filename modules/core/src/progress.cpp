#include "mapfuse/core/progress.hpp"

#include <unistd.h>

#include <cstdio>

namespace mapfuse {

bool Progress::stderrIsTerminal() {
  return isatty(STDERR_FILENO) != 0;
}

Progress::Progress(std::string label, std::size_t total)
    : Progress(std::move(label), total, stderrIsTerminal()) {}

Progress::Progress(std::string label, std::size_t total, bool enabled)
    : label_(std::move(label)),
      total_(total),
      enabled_(enabled),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

Progress::~Progress() {
  finish();
}

void Progress::tick(std::size_t n) {
  done_ += n;
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_draw_ < std::chrono::milliseconds(100) && done_ != total_) return;
  last_draw_ = now;
  draw();
}

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  if (!enabled_) return;
  draw();
  std::fputc('\n', stderr);
}

std::string Progress::line() const {
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double rate = secs > 0 ? static_cast<double>(done_) / secs : 0.0;
  char buf[256];
  if (total_ == 0) {
    std::snprintf(buf, sizeof(buf), "%s %zu %.1f/s", label_.c_str(), done_, rate);
    return buf;
  }
  const double frac = std::min(1.0, static_cast<double>(done_) / static_cast<double>(total_));
  constexpr int kWidth = 30;
  std::string bar(kWidth, ' ');
  const int filled = static_cast<int>(frac * kWidth);
  for (int i = 0; i < filled; ++i) bar[i] = '=';
  if (filled < kWidth) bar[filled] = '>';
  const double eta = rate > 0 ? static_cast<double>(total_ - std::min(done_, total_)) / rate : 0.0;
  std::snprintf(buf, sizeof(buf), "%s [%s] %zu/%zu %3.0f%% %.1f/s ETA %.0fs", label_.c_str(),
                bar.c_str(), done_, total_, frac * 100.0, rate, eta);
  return buf;
}

void Progress::draw() {
  std::fprintf(stderr, "\r%s\x1b[K", line().c_str());
  std::fflush(stderr);
}

}  // namespace mapfuse
