#include <gtest/gtest.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/fusion/transport.hpp"

namespace mapfuse::fusion {
namespace {

Keyframe syntheticKeyframe(int robot, std::int64_t index) {
  Keyframe kf;
  kf.robot_id = robot;
  kf.index = index;
  kf.frame.intrinsics = Intrinsics::kinectV1();
  kf.frame.timestamp_s = static_cast<double>(index);
  kf.frame.depth = DepthImage(640, 480);
  kf.frame.color = ColorImage(640, 480);
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      kf.frame.depth.at(u, v) = (u % 7 == 0) ? 0.0f : 1.0f + 0.0002f * static_cast<float>(u + v);
      for (int c = 0; c < 3; ++c) kf.frame.color.at(u, v, c) = static_cast<std::uint8_t>(u + v * c);
    }
  return kf;
}

class FakeProvider : public KeyframeProvider {
 public:
  explicit FakeProvider(int robot) : robot_(robot) {}
  std::vector<codec::EncodedKeyframe> provideKeyframes(const KeyframeRequest& r) override {
    last_ = r;
    std::vector<codec::EncodedKeyframe> out;
    for (int i = 0; i < r.latest; ++i)
      out.push_back(codec::encodeKeyframe(syntheticKeyframe(robot_, i)));
    return out;
  }
  std::vector<KeyframeSummary> provideSummaries(const SummaryRequest&) override {
    KeyframeSummary s;
    s.robot_id = robot_;
    s.descriptor_bytes = 32;
    s.descriptors.assign(32 * 10, 7);
    return {s};
  }
  KeyframeRequest last_;

 private:
  int robot_;
};

TEST(InProcessTransport, CountsBytesOfRequestsRepliesAndUploads) {
  InProcessTransport t;
  FakeProvider b(2);
  t.registerRobot(2, &b);
  KeyframeRequest r;
  r.requester = 1;
  r.target = 2;
  r.up_to_time_s = 4.5;
  r.latest = 2;
  const auto reply = t.requestKeyframes(r);
  ASSERT_EQ(reply.size(), 2u);
  EXPECT_DOUBLE_EQ(b.last_.up_to_time_s, 4.5);
  const auto stats = t.traffic();
  EXPECT_EQ(stats.by_robot.at(1).at("requests").messages, 1u);
  EXPECT_EQ(stats.by_robot.at(2).at("keyframes").bytes, reply[0].bytes() + reply[1].bytes());
  EXPECT_GT(reply[0].bytes(), 1000u);

  RobotUpload up;
  up.map.robot_id = 1;
  up.keyframes = reply;
  t.upload(up);
  EXPECT_EQ(t.traffic().bytes(1),
            stats.bytes(1) + serializedBytes(up.map) + reply[0].bytes() + reply[1].bytes());
  EXPECT_EQ(t.takeUploads().size(), 1u);
  EXPECT_TRUE(t.takeUploads().empty());
}

TEST(InProcessTransport, UnknownRobotIsUnavailable) {
  InProcessTransport t;
  KeyframeRequest r;
  r.requester = 1;
  r.target = 9;
  EXPECT_THROW(t.requestKeyframes(r), UnavailableError);
}

TEST(KeyframeCodec, DepthIsLosslessAtItsUnitsAndColourDecodes) {
  const Keyframe kf = syntheticKeyframe(3, 5);
  const codec::EncodedKeyframe e = codec::encodeKeyframe(kf);
  const Keyframe back = codec::decodeKeyframe(e);
  EXPECT_EQ(back.robot_id, 3);
  EXPECT_EQ(back.index, 5);
  ASSERT_EQ(back.frame.depth.width(), 640);
  double max_err = 0.0;
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u)
      max_err = std::max(max_err, std::abs(static_cast<double>(back.frame.depth.at(u, v)) -
                                           kf.frame.depth.at(u, v)));
  EXPECT_LE(max_err, 0.5 / 5000.0 + 1e-6);
  EXPECT_EQ(back.frame.color.width(), 640);
}

TEST(KeyframeCodec, CorruptDepthIsAnInputError) {
  codec::EncodedKeyframe e = codec::encodeKeyframe(syntheticKeyframe(1, 0));
  e.depth.resize(e.depth.size() / 3);
  EXPECT_THROW(codec::decodeKeyframe(e), InputError);
  e.depth.clear();
  e.depth_codec = "nope";
  e.depth.assign(10, 0);
  EXPECT_THROW(codec::decodeKeyframe(e), InputError);
}

}  // namespace
}  // namespace mapfuse::fusion
