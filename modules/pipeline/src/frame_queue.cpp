#include "mapfuse/pipeline/frame_queue.hpp"

#include <algorithm>

namespace mapfuse {

FrameQueue::FrameQueue(Grabber& grabber, std::size_t capacity)
    : FrameQueue(grabber, capacity, grabber.isLive()) {}

FrameQueue::FrameQueue(Grabber& grabber, std::size_t capacity, bool drop_when_full)
    : grabber_(grabber), capacity_(capacity < 1 ? 1 : capacity), drop_when_full_(drop_when_full) {
  thread_ = std::thread([this] { produce(); });
}

FrameQueue::FrameQueue(Grabber& grabber, std::size_t capacity, const PlaybackParams& playback)
    : grabber_(grabber),
      capacity_(playback.speed > 0 ? static_cast<std::size_t>(std::max(1, playback.queue))
                                   : std::max<std::size_t>(1, capacity)),
      drop_when_full_(playback.speed > 0 || grabber.isLive()),
      speed_(playback.speed) {
  thread_ = std::thread([this] { produce(); });
}

std::string PlaybackParams::validate() const {
  if (!(speed >= 0)) return "speed must be >= 0 (0: as fast as possible)";
  if (queue < 1) return "queue must be >= 1";
  return "";
}

void FrameQueue::waitForTimestamp(double t) {
  if (!started_) {
    started_ = true;
    first_timestamp_s_ = t;
    first_wall_ = std::chrono::steady_clock::now();
    return;
  }
  const auto due =
      first_wall_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                        std::chrono::duration<double>((t - first_timestamp_s_) / speed_));
  std::unique_lock<std::mutex> lock(mutex_);
  not_full_.wait_until(lock, due, [&] { return stop_; });
}

FrameQueue::~FrameQueue() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  not_full_.notify_all();
  thread_.join();
}

void FrameQueue::produce() {
  for (;;) {
    GrabResult result;
    try {
      result = grabber_.grab();
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      error_ = std::current_exception();
      finished_ = true;
      not_empty_.notify_all();
      return;
    }
    const bool end = result.status == GrabResult::Status::kEnd;
    if (speed_ > 0 && result.status == GrabResult::Status::kOk)
      waitForTimestamp(result.frame.timestamp_s);
    std::unique_lock<std::mutex> lock(mutex_);
    if (drop_when_full_) {
      while (queue_.size() >= capacity_) {
        queue_.pop_front();
        ++dropped_;
      }
    } else {
      not_full_.wait(lock, [&] { return stop_ || queue_.size() < capacity_; });
    }
    if (stop_) return;
    queue_.push_back(std::move(result));
    if (end) finished_ = true;
    not_empty_.notify_one();
    if (end) return;
  }
}

GrabResult FrameQueue::pop() {
  std::unique_lock<std::mutex> lock(mutex_);
  not_empty_.wait(lock, [&] { return !queue_.empty() || finished_; });
  if (queue_.empty()) {
    if (error_) std::rethrow_exception(error_);
    return GrabResult{};  // kEnd
  }
  GrabResult r = std::move(queue_.front());
  queue_.pop_front();
  not_full_.notify_one();
  return r;
}

std::size_t FrameQueue::dropped() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return dropped_;
}

}  // namespace mapfuse
