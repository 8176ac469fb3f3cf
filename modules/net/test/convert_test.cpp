#include "convert.hpp"

#include <gtest/gtest.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/net/chunks.hpp"
#include "net_test_support.hpp"

namespace mapfuse::net {
namespace {

void expectSamePose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  EXPECT_LT((a.matrix() - b.matrix()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Convert, KeyframeRoundTripKeepsOptionalFields) {
  codec::EncodedKeyframe k = testing::syntheticKeyframe(3, 5, 1000, 1);
  k.color_intrinsics = Intrinsics{500, 501, 300, 200, 640, 480};
  k.T_world_camera_gt = Eigen::Isometry3d(Eigen::Translation3d(1, 2, 3));
  pb::EncodedKeyframe m;
  toProto(k, &m);
  const auto back = fromProto(m);
  EXPECT_EQ(back.robot_id, 3);
  EXPECT_EQ(back.index, 5);
  EXPECT_EQ(back.sequence, 50);
  EXPECT_EQ(back.depth, k.depth);
  EXPECT_EQ(back.color, k.color);
  EXPECT_EQ(back.depth_codec, "palette_rans8");
  ASSERT_TRUE(back.color_intrinsics.has_value());
  EXPECT_DOUBLE_EQ(back.color_intrinsics->fy, 501);
  ASSERT_TRUE(back.T_world_camera_gt.has_value());
  expectSamePose(*back.T_world_camera_gt, *k.T_world_camera_gt);
  k.color_intrinsics.reset();
  k.T_world_camera_gt.reset();
  m.Clear();
  toProto(k, &m);
  EXPECT_FALSE(fromProto(m).color_intrinsics.has_value());
  EXPECT_FALSE(fromProto(m).T_world_camera_gt.has_value());
}

TEST(Convert, RequestsAndSummaries) {
  fusion::KeyframeRequest r{1, 2, 12.5, 4, {3, 9}};
  pb::KeyframeRequest rm;
  toProto(r, &rm);
  const auto rb = fromProto(rm);
  EXPECT_EQ(rb.requester, 1);
  EXPECT_EQ(rb.target, 2);
  EXPECT_DOUBLE_EQ(rb.up_to_time_s, 12.5);
  EXPECT_EQ(rb.latest, 4);
  EXPECT_EQ(rb.indices, (std::vector<std::int64_t>{3, 9}));
  fusion::SummaryRequest s{2, 1, 3.0, 17};
  pb::SummaryRequest sm;
  toProto(s, &sm);
  EXPECT_EQ(fromProto(sm).first_index, 17);
  fusion::KeyframeSummary sum;
  sum.robot_id = 2;
  sum.index = 4;
  sum.extractor = "orb";
  sum.descriptor_bytes = 32;
  sum.descriptors.assign(64, 7);
  pb::KeyframeSummary summ;
  toProto(sum, &summ);
  EXPECT_EQ(fromProto(summ).descriptors, sum.descriptors);
  summ.set_descriptors(std::string(33, 'x'));
  EXPECT_THROW(fromProto(summ), InputError);
}

TEST(Convert, RobotMapRoundTrip) {
  const auto u = testing::syntheticUpload(2, 6);
  pb::RobotMap m;
  toProto(u.map, &m);
  const fusion::RobotMap back = fromProto(m);
  EXPECT_EQ(back.robot_id, 2);
  EXPECT_EQ(back.name, "robot2");
  ASSERT_EQ(back.graph.nodeCount(), 6u);
  ASSERT_EQ(back.graph.edgeCount(), 5u);
  for (const auto& [id, node] : u.map.graph.nodes()) {
    expectSamePose(back.graph.node(id).T_world_node, node.T_world_node);
    EXPECT_EQ(back.graph.node(id).fixed, node.fixed);
  }
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(back.graph.edges()[i].from, u.map.graph.edges()[i].from);
    EXPECT_EQ(back.graph.edges()[i].information, u.map.graph.edges()[i].information);
    EXPECT_EQ(back.graph.edges()[i].kind, u.map.graph.edges()[i].kind);
  }
  ASSERT_EQ(back.links.size(), 1u);
  EXPECT_EQ(back.links[0].observed, (NodeId{3, 1}));
  EXPECT_EQ(back.links[0].inliers, 77u);
  expectSamePose(back.links[0].T_observer_observed, u.map.links[0].T_observer_observed);
  ASSERT_EQ(back.frames.size(), 6u);
  EXPECT_TRUE(back.frames[0].has_ground_truth);
  EXPECT_FALSE(back.frames[1].has_ground_truth);
}

TEST(Convert, MalformedMapsAreInputErrors) {
  const auto u = testing::syntheticUpload(1, 3);
  pb::RobotMap m;
  toProto(u.map, &m);
  pb::RobotMap bad = m;
  bad.mutable_edges(0)->mutable_information()->RemoveLast();
  EXPECT_THROW(fromProto(bad), InputError);
  bad = m;
  bad.mutable_edges(0)->mutable_to()->set_index(99);  // unknown node
  EXPECT_THROW(fromProto(bad), InputError);
  bad = m;
  bad.mutable_nodes(1)->mutable_t_world_node()->set_qw(3.0);  // not a rotation
  EXPECT_THROW(fromProto(bad), InputError);
  bad = m;
  bad.mutable_nodes(1)->mutable_t_world_node()->set_tx(std::nan(""));
  EXPECT_THROW(fromProto(bad), InputError);
}

TEST(Chunks, SplitAssembleAndContentIds) {
  const auto u = testing::syntheticUpload(4, 5);
  const auto chunks = splitUpload(u);
  ASSERT_EQ(chunks.size(), 6u);
  EXPECT_EQ(chunks[0].kind, ChunkKind::kMap);
  EXPECT_EQ(chunks[5].seq, 5u);
  EXPECT_EQ(chunks[5].total, 6u);
  EXPECT_EQ(chunks[0].upload_id.size(), 32u);
  EXPECT_EQ(splitUpload(u)[3].upload_id, chunks[3].upload_id) << "same content, same id";
  auto changed = u;
  changed.keyframes[2].depth[0] ^= 1;
  EXPECT_NE(splitUpload(changed)[0].upload_id, chunks[0].upload_id);

  std::vector<Chunk> shuffled(chunks.rbegin(), chunks.rend());
  const auto back = assembleUpload(shuffled);
  EXPECT_EQ(back.map.graph.nodeCount(), 5u);
  ASSERT_EQ(back.keyframes.size(), 5u);
  EXPECT_EQ(back.keyframes[4].depth, u.keyframes[4].depth);

  auto missing = chunks;
  missing.pop_back();
  EXPECT_THROW(assembleUpload(missing), InputError);
  auto twice = chunks;
  twice.push_back(chunks[2]);
  EXPECT_THROW(assembleUpload(twice), InputError);
}

TEST(Chunks, CheckRefusesMalformedAndOversized) {
  const auto chunks = splitUpload(testing::syntheticUpload(1, 2));
  EXPECT_EQ(checkChunk(chunks[1]), "");
  Chunk c = chunks[1];
  c.payload = "\xff\xff\xff garbage";
  EXPECT_NE(checkChunk(c), "");
  c = chunks[1];
  c.robot = 2;  // a keyframe of robot 1 in robot 2's upload
  EXPECT_NE(checkChunk(c), "");
  c = chunks[1];
  c.seq = 7;
  EXPECT_NE(checkChunk(c), "");
  c = chunks[1];
  c.payload.resize(kMaxChunkBytes + 1);
  EXPECT_NE(checkChunk(c).find("exceeds"), std::string::npos);

  auto big = testing::syntheticUpload(1, 1);
  big.keyframes[0].depth.resize(kMaxChunkBytes + 10);
  EXPECT_THROW(splitUpload(big), InputError);
}

TEST(Chunks, Crc32KnownValue) {
  EXPECT_EQ(crc32("123456789"), 0xcbf43926u);  // the standard check value
}

}  // namespace
}  // namespace mapfuse::net
