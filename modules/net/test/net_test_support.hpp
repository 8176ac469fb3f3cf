#pragma once
// Synthetic robot uploads for the net tests (no images need decoding on the server), a peer
// that answers with synthetic keyframes, certificates and quick retries.
#include <filesystem>
#include <random>
#include <string>

#include "mapfuse/fusion/transport.hpp"
#include "mapfuse/net/credentials.hpp"
#include "mapfuse/net/grpc_transport.hpp"

namespace mapfuse::net::testing {

inline codec::EncodedKeyframe syntheticKeyframe(int robot, std::int64_t index, std::size_t bytes,
                                                unsigned seed) {
  std::mt19937 rng(seed);
  codec::EncodedKeyframe k;
  k.robot_id = robot;
  k.index = index;
  k.sequence = 10 * index;
  k.timestamp_s = 0.5 * static_cast<double>(index);
  k.intrinsics = Intrinsics{525, 525, 319.5, 239.5, 640, 480};
  k.depth_codec = "palette_rans8";
  k.depth_width = 640;
  k.depth_height = 480;
  k.depth.resize(bytes / 2);
  for (auto& b : k.depth) b = static_cast<std::uint8_t>(rng());
  k.color_codec = "jpeg";
  k.color.resize(bytes - bytes / 2);
  for (auto& b : k.color) b = static_cast<std::uint8_t>(rng());
  return k;
}

inline fusion::RobotUpload syntheticUpload(int robot, int keyframes, std::size_t bytes = 20000) {
  fusion::RobotUpload u;
  u.map.robot_id = robot;
  u.map.name = "robot" + std::to_string(robot);
  for (int i = 0; i < keyframes; ++i) {
    PoseNode n;
    n.id = NodeId{robot, i};
    n.T_world_node.translation() = Eigen::Vector3d(0.1 * i, 0.02 * i * robot, 0.0);
    n.T_world_node.linear() =
        Eigen::AngleAxisd(0.01 * i, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    n.timestamp_s = 0.5 * i;
    n.fixed = i == 0;
    u.map.graph.addNode(n);
    if (i > 0) {
      PoseEdge e;
      e.from = NodeId{robot, i - 1};
      e.to = NodeId{robot, i};
      e.T_from_to = u.map.graph.node(e.from).T_world_node.inverse() * n.T_world_node;
      e.information = Matrix6d::Identity() * (100.0 + i);
      e.information(0, 3) = e.information(3, 0) = 0.5;
      u.map.graph.addEdge(e);
    }
    fusion::FramePose f;
    f.timestamp_s = 0.5 * i;
    f.keyframe = i;
    f.T_keyframe_camera.translation() = Eigen::Vector3d(0.01, 0, 0);
    f.has_ground_truth = i % 2 == 0;
    u.map.frames.push_back(f);
    u.keyframes.push_back(syntheticKeyframe(robot, i, bytes, 1000u * robot + i));
  }
  fusion::LinkNode l;
  l.observer = NodeId{robot, 0};
  l.observed = NodeId{robot % 8 + 1, 1};
  l.T_observer_observed.translation() = Eigen::Vector3d(1, 2, 3);
  l.cue = "detection";
  l.inliers = 77;
  l.rmse_m = 0.011;
  l.timestamp_s = 3.5;
  u.map.links.push_back(l);
  return u;
}

class FakeProvider : public fusion::KeyframeProvider {
 public:
  explicit FakeProvider(int robot) : robot_(robot) {}
  std::vector<codec::EncodedKeyframe> provideKeyframes(const fusion::KeyframeRequest& r) override {
    std::vector<codec::EncodedKeyframe> out;
    for (int i = 0; i < r.latest; ++i)
      out.push_back(syntheticKeyframe(robot_, i, 3000, static_cast<unsigned>(i)));
    return out;
  }
  std::vector<fusion::KeyframeSummary> provideSummaries(const fusion::SummaryRequest& r) override {
    fusion::KeyframeSummary s;
    s.robot_id = robot_;
    s.index = r.first_index;
    s.descriptor_bytes = 32;
    s.descriptors.assign(64, 1);
    return {s};
  }

 private:
  int robot_;
};

/// The files of `name` ("server", "robot-1") made by createDeploymentCertificates(dir, ...).
inline TlsOptions tlsFor(const std::filesystem::path& dir, const std::string& name) {
  TlsOptions t;
  t.ca_file = (dir / "ca.pem").string();
  t.cert_file = (dir / (name + ".pem")).string();
  t.key_file = (dir / (name + ".key")).string();
  return t;
}

inline RetryPolicy quickRetries() {
  RetryPolicy p;
  p.max_attempts = 3;
  p.initial_backoff_s = 0.05;
  p.call_deadline_s = 10;
  return p;
}

}  // namespace mapfuse::net::testing
