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
    r.frame.sequence = next_++;
    return r;
  }
  std::string doDescribe() const override { return "counting"; }
  bool doIsLive() const override { return live_; }

 private:
  int count_, fail_at_;
  bool live_;
  int next_ = 0;
};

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
