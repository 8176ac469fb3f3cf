#include "mapfuse/pipeline/frame_queue.hpp"

namespace mapfuse {

FrameQueue::FrameQueue(Grabber& grabber, std::size_t capacity)
    : FrameQueue(grabber, capacity, grabber.isLive()) {}

FrameQueue::FrameQueue(Grabber& grabber, std::size_t capacity, bool drop_when_full)
    : grabber_(grabber), capacity_(capacity < 1 ? 1 : capacity), drop_when_full_(drop_when_full) {
  thread_ = std::thread([this] { produce(); });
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
