// The server's keyframe store: keyframes stay encoded, a stage decodes one when it needs it, and
// only a few decoded images are alive at any time (docs/scale.md, "Memory").
#include "mapfuse/fusion/keyframe_images.hpp"

#include <gtest/gtest.h>

#include "mapfuse/codec/keyframe_codec.hpp"
#include "mapfuse/core/error.hpp"

namespace mapfuse::fusion {
namespace {

/// A keyframe of robot `robot` with a depth ramp and a colour pattern (w x h pixels).
Keyframe syntheticKeyframe(int robot, std::int64_t index, int w = 64, int h = 48) {
  Keyframe kf;
  kf.robot_id = robot;
  kf.index = index;
  Frame& f = kf.frame;
  f.robot_id = robot;
  f.sequence = index * 3;
  f.timestamp_s = 0.5 * static_cast<double>(index);
  f.intrinsics = {50.0, 50.0, (w - 1) / 2.0, (h - 1) / 2.0, w, h};
  f.depth = DepthImage(w, h);
  f.color = ColorImage(w, h);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      f.depth.at(u, v) = (u + v) % 11 == 0 ? 0.0f : 1.0f + 0.01f * static_cast<float>(u + index);
      for (int c = 0; c < 3; ++c)
        f.color.at(u, v, c) = static_cast<std::uint8_t>((u * 7 + v * 3 + c * 50 + index) % 256);
    }
  return kf;
}

codec::EncodedKeyframe encoded(int robot, std::int64_t index) {
  return codec::encodeKeyframe(syntheticKeyframe(robot, index));
}

TEST(KeyframeStore, DecodesOnDemandAndKeepsOnlyAFewAlive) {
  KeyframeStore store(4);
  for (std::int64_t i = 0; i < 30; ++i) store.add(encoded(2, i));
  EXPECT_EQ(store.size(2), 30u);
  EXPECT_TRUE(store.withDepth(2).empty()) << "nothing checked yet";
  for (std::int64_t i = 0; i < 30; ++i) {
    EXPECT_GE(store.check({2, i}), 0.0);
    EXPECT_TRUE(store.checked({2, i}));
  }
  EXPECT_EQ(store.withDepth(2).size(), 30u);
  KeyframeStoreStats st = store.stats();
  EXPECT_EQ(st.keyframes, 30u);
  EXPECT_EQ(st.decodes, 30u);
  // Every keyframe was decoded once, and only the cache's four are alive.
  EXPECT_EQ(st.decoded_now, 4u);
  EXPECT_LE(st.decoded_peak, 5u);
  EXPECT_GT(st.encoded_bytes, 0u);

  // A walk over all of them holds one at a time: the peak does not grow with the keyframes.
  for (std::int64_t i : store.withDepth(2)) {
    const std::shared_ptr<const Frame> f = store.frame({2, i});
    const Keyframe truth = codec::decodeKeyframe(store.encoded({2, i}));
    ASSERT_EQ(f->depth.pixelCount(), truth.frame.depth.pixelCount());
    EXPECT_TRUE(std::equal(f->depth.data(), f->depth.data() + f->depth.pixelCount(),
                           truth.frame.depth.data()));
    EXPECT_TRUE(std::equal(f->color.data(), f->color.data() + f->color.pixelCount() * 3,
                           truth.frame.color.data()));
    EXPECT_EQ(f->timestamp_s, truth.frame.timestamp_s);
    EXPECT_EQ(f->sequence, truth.frame.sequence);
  }
  st = store.stats();
  EXPECT_LE(st.decoded_peak, 5u);
  EXPECT_EQ(st.decodes, 60u);
  const std::shared_ptr<const Frame> last = store.frame({2, 29});
  EXPECT_EQ(store.stats().cache_hits, 1u);  // the newest decode is cached
  EXPECT_EQ(store.stats().decodes, 60u);
  // Frames held by a stage count until it lets them go.
  {
    std::vector<std::shared_ptr<const Frame>> held;
    for (std::int64_t i = 0; i < 10; ++i) held.push_back(store.frame({2, i}, ImageNeed::kDepth));
    EXPECT_GE(store.stats().decoded_now, 10u);
  }
  EXPECT_LE(store.stats().decoded_now, 4u);
}

TEST(KeyframeStore, ADepthOnlyDecodeIsTheFullDecodesDepth) {
  KeyframeStore store(0);  // no cache: every frame() decodes
  store.add(encoded(1, 0));
  store.check({1, 0});
  const std::shared_ptr<const Frame> depth = store.frame({1, 0}, ImageNeed::kDepth);
  const std::shared_ptr<const Frame> all = store.frame({1, 0}, ImageNeed::kAll);
  EXPECT_TRUE(depth->color.empty());
  EXPECT_FALSE(all->color.empty());
  ASSERT_EQ(depth->depth.pixelCount(), all->depth.pixelCount());
  EXPECT_TRUE(std::equal(depth->depth.data(), depth->depth.data() + depth->depth.pixelCount(),
                         all->depth.data()));
  EXPECT_EQ(depth->intrinsics.fx, all->intrinsics.fx);
  EXPECT_EQ(depth->source, all->source);
  EXPECT_EQ(depth->timestamp_s, all->timestamp_s);
  const KeyframeStoreStats st = store.stats();
  EXPECT_EQ(st.depth_decodes, 1u);
  EXPECT_EQ(st.decodes, 2u);  // check() and the full frame()
  EXPECT_EQ(st.cache_hits, 0u);
}

TEST(KeyframeStore, ACarveMaskClearsItsPixelsInEveryLaterDecode) {
  KeyframeStore store;
  store.add(encoded(1, 0));
  store.check({1, 0});
  const std::shared_ptr<const Frame> before = store.frame({1, 0});  // cached
  ASSERT_GT(before->depth.at(3, 0), 0.0f);
  const std::uint32_t p = 3, q = 64 * 10 + 5;
  store.addMask({1, 0}, {q, p});
  store.addMask({1, 0}, {p});  // again: kept once
  for (ImageNeed need : {ImageNeed::kAll, ImageNeed::kDepth}) {
    const std::shared_ptr<const Frame> after = store.frame({1, 0}, need);
    EXPECT_EQ(after->depth.data()[p], 0.0f);
    EXPECT_EQ(after->depth.data()[q], 0.0f);
    std::size_t changed = 0;
    for (std::size_t i = 0; i < after->depth.pixelCount(); ++i)
      changed += after->depth.data()[i] != before->depth.data()[i];
    EXPECT_EQ(changed, 2u);
  }
  const KeyframeStoreStats st = store.stats();
  EXPECT_EQ(st.masked_keyframes, 1u);
  EXPECT_EQ(st.masked_pixels, 2u);
}

TEST(KeyframeStore, BadKeyframesFailWhenCheckedAndUnknownOnesWhenAsked) {
  KeyframeStore store;
  codec::EncodedKeyframe bad = encoded(1, 0);
  bad.depth.resize(bad.depth.size() / 3);  // truncated
  store.add(bad);
  EXPECT_THROW(store.check({1, 0}), InputError);
  EXPECT_FALSE(store.checked({1, 0}));
  EXPECT_TRUE(store.withDepth(1).empty());
  EXPECT_THROW(store.add(encoded(1, 5)), InputError) << "keyframe 1 is next";
  EXPECT_THROW(store.frame({1, 7}), InputError);
  EXPECT_THROW(store.frame({3, 0}), InputError);
  EXPECT_FALSE(store.hasDepth({3, 0}));
}

TEST(MapImages, PointsIntoTheMapsWithoutCopies) {
  std::vector<RobotMap> maps(2);
  maps[0].robot_id = 1;
  maps[1].robot_id = 2;
  maps[0].keyframes.push_back(syntheticKeyframe(1, 0));
  maps[1].keyframes.push_back(syntheticKeyframe(2, 0));
  maps[1].keyframes.push_back(syntheticKeyframe(2, 1));
  maps[1].keyframes[1].frame.depth = DepthImage();  // graph only
  const MapImages images(maps);
  EXPECT_EQ(images.withDepth(1), std::vector<std::int64_t>{0});
  EXPECT_EQ(images.withDepth(2), std::vector<std::int64_t>{0});
  EXPECT_EQ(images.frame({2, 0}).get(), &maps[1].keyframes[0].frame);
  EXPECT_THROW(images.frame({2, 4}), InputError);
}

}  // namespace
}  // namespace mapfuse::fusion
