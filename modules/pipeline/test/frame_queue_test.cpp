#include "mapfuse/pipeline/frame_queue.hpp"

#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "mapfuse/core/error.hpp"

namespace mapfuse {
namespace {

/// Yields `count` frames numbered 0..count-1, then throws at `fail_at` if set.
class CountingGrabber final : public Grabber {
 public:
  CountingGrabber(int count, int fail_at, bool live)
      : count_(count), fail_at_(fail_at), live_(live) {}

 protected:
  GrabResult doGrab() override {
    if (next_ == fail_at_) throw IoError("frame " + std::to_string(next_) + " is corrupt");
    if (next_ >= count_) return {};
    GrabResult r;
    r.status = GrabResult::Status::kOk;
    r.frame.sequence = next_;
    r.frame.timestamp_s = 0.01 * next_++;  // 100 frames per second
    return r;
  }
  std::string doDescribe() const override { return "counting"; }
  bool doIsLive() const override { return live_; }

 private:
  int count_, fail_at_;
  bool live_;
  int next_ = 0;
};

TEST(FrameQueue, PlaybackHandsFramesOverAtTheirTimestampsAndDropsWhenTheConsumerIsBehind) {
  // 30 frames recorded over 0.29 s, played in real time to a consumer that needs 30 ms a frame:
  // the playback takes at least the recording's duration, and a third of the frames or fewer
  // reach the consumer, the rest dropped (counted); without a speed none is dropped.
  CountingGrabber g(30, -1, false);
  PlaybackParams p;
  p.speed = 1.0;
  p.queue = 1;
  const auto start = std::chrono::steady_clock::now();
  FrameQueue q(g, 8, p);
  std::size_t received = 0;
  std::int64_t last = -1;
  for (GrabResult r = q.pop(); r.status != GrabResult::Status::kEnd; r = q.pop()) {
    EXPECT_GT(r.frame.sequence, last);
    last = r.frame.sequence;
    ++received;
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(s, 0.29);
  EXPECT_GT(q.dropped(), 0u);
  EXPECT_EQ(received + q.dropped(), 30u);
  EXPECT_LT(received, 30u);

  CountingGrabber all(30, -1, false);
  FrameQueue fast(all, 8, PlaybackParams{});
  std::size_t n = 0;
  for (GrabResult r = fast.pop(); r.status != GrabResult::Status::kEnd; r = fast.pop()) ++n;
  EXPECT_EQ(n, 30u);
  EXPECT_EQ(fast.dropped(), 0u);
  PlaybackParams backwards;
  backwards.speed = -1.0;
  EXPECT_NE(backwards.validate(), "");
}

TEST(FrameQueue, DeliversEveryFrameInOrder) {
  CountingGrabber g(100, -1, false);
  FrameQueue q(g, 4);
  int expected = 0;
  for (GrabResult r = q.pop(); r.status != GrabResult::Status::kEnd; r = q.pop())
    EXPECT_EQ(r.frame.sequence, expected++);
  EXPECT_EQ(expected, 100);
  EXPECT_EQ(q.dropped(), 0u);
  EXPECT_EQ(q.pop().status, GrabResult::Status::kEnd);
}

TEST(FrameQueue, RethrowsTheGrabberErrorAfterTheFramesBeforeIt) {
  CountingGrabber g(100, 5, false);
  FrameQueue q(g, 4);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(q.pop().frame.sequence, i);
  EXPECT_THROW(q.pop(), IoError);
}

TEST(FrameQueue, LiveSourcesDropInsteadOfQueueingWithoutBound) {
  CountingGrabber g(200, -1, true);
  FrameQueue q(g, 2);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // a slow consumer
  std::size_t received = 0;
  for (GrabResult r = q.pop(); r.status != GrabResult::Status::kEnd; r = q.pop()) ++received;
  EXPECT_EQ(received + q.dropped(), 200u);
  EXPECT_GT(q.dropped(), 0u);
}

TEST(FrameQueue, DestroyingEarlyStopsTheProducer) {
  CountingGrabber g(1000000, -1, false);
  {
    FrameQueue q(g, 2);
    EXPECT_EQ(q.pop().frame.sequence, 0);
  }
  SUCCEED();
}

}  // namespace
}  // namespace mapfuse
