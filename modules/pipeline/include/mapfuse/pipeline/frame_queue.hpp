#pragma once
// Runs a grabber on its own thread and hands frames over through a bounded queue, so decoding
// overlaps with registration and mapping. For live sources the queue drops the oldest frame when
// the consumer is behind (and counts it) instead of growing without bound (issue: live mode).
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>

#include "mapfuse/io/grabber.hpp"

namespace mapfuse {

class FrameQueue {
 public:
  /// Starts the producer thread. `drop_when_full` defaults to grabber.isLive().
  FrameQueue(Grabber& grabber, std::size_t capacity);
  FrameQueue(Grabber& grabber, std::size_t capacity, bool drop_when_full);
  ~FrameQueue();  ///< stops and joins the producer
  FrameQueue(const FrameQueue&) = delete;
  FrameQueue& operator=(const FrameQueue&) = delete;

  /// Next result in source order (kEnd once the source is exhausted). Rethrows the grabber's
  /// exception (IoError on a corrupt file, ...) at the point in the stream where it happened.
  GrabResult pop();
  /// Frames dropped because the consumer was behind (live sources only).
  std::size_t dropped() const;

 private:
  void produce();

  Grabber& grabber_;
  const std::size_t capacity_;
  const bool drop_when_full_;
  mutable std::mutex mutex_;
  std::condition_variable not_empty_, not_full_;
  std::deque<GrabResult> queue_;
  std::exception_ptr error_;
  bool finished_ = false;
  bool stop_ = false;
  std::size_t dropped_ = 0;
  std::thread thread_;
};

}  // namespace mapfuse
