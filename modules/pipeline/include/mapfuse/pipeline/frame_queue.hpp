#pragma once
// Runs a grabber on its own thread and hands frames over through a bounded queue, so decoding
// overlaps with registration and mapping. For live sources the queue drops the oldest frame when
// the consumer is behind (and counts it) instead of growing without bound (issue: live mode).
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <mutex>
#include <string>
#include <thread>

#include "mapfuse/io/grabber.hpp"

namespace mapfuse {

/// Real-time playback of a recording (the pipeline's `playback:` section): frames are handed over
/// at their timestamps, and when the consumer is behind the oldest waiting frame is dropped, as a
/// camera would.
struct PlaybackParams {
  double speed = 0.0;  ///< 0: as fast as the consumer takes them; 1: real time; 2: twice as fast
  int queue = 2;       ///< frames waiting at most while playing at a speed (then the oldest drops)

  template <class V>
  void visit(V& v) {
    v.param("speed", speed, "x",
            "Play recordings at their timestamps times this speed (0: as fast as possible).");
    v.param(
        "queue", queue, "frames",
        "With a speed: frames waiting at most; when the robot is behind the oldest is dropped.");
  }
  std::string validate() const;
};

class FrameQueue {
 public:
  /// Starts the producer thread. `drop_when_full` defaults to grabber.isLive().
  FrameQueue(Grabber& grabber, std::size_t capacity);
  FrameQueue(Grabber& grabber, std::size_t capacity, bool drop_when_full);
  /// With playback.speed > 0: frames at their timestamps, capacity playback.queue, dropping.
  FrameQueue(Grabber& grabber, std::size_t capacity, const PlaybackParams& playback);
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
  void waitForTimestamp(double timestamp_s);

  Grabber& grabber_;
  const std::size_t capacity_;
  const bool drop_when_full_;
  const double speed_ = 0.0;
  bool started_ = false;
  double first_timestamp_s_ = 0.0;
  std::chrono::steady_clock::time_point first_wall_;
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
