#include "convert.hpp"

#include <cmath>
#include <string>
#include <utility>

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>

#include "mapfuse/core/error.hpp"

namespace mapfuse::net {

std::string serializeDeterministic(const google::protobuf::MessageLite& m,
                                   const std::string& what) {
  std::string out;
  google::protobuf::io::StringOutputStream stream(&out);
  google::protobuf::io::CodedOutputStream coded(&stream);
  coded.SetSerializationDeterministic(true);  // the same content, the same bytes and ids
  if (!m.SerializeToCodedStream(&coded)) throw InputError(what + ": cannot serialize");
  coded.Trim();
  return out;
}
namespace {

void toProto(const Intrinsics& k, pb::Intrinsics* out) {
  out->set_fx(k.fx);
  out->set_fy(k.fy);
  out->set_cx(k.cx);
  out->set_cy(k.cy);
  out->set_width(k.width);
  out->set_height(k.height);
}

Intrinsics fromProto(const pb::Intrinsics& m) {
  Intrinsics k;
  k.fx = m.fx();
  k.fy = m.fy();
  k.cx = m.cx();
  k.cy = m.cy();
  k.width = m.width();
  k.height = m.height();
  return k;
}

void toProto(const NodeId& id, pb::NodeId* out) {
  out->set_robot(id.robot);
  out->set_index(id.index);
}

NodeId fromProto(const pb::NodeId& m) {
  return NodeId{m.robot(), m.index()};
}

template <class Field>
void informationToProto(const Matrix6d& info, Field* out) {
  out->Reserve(36);
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) out->Add(info(r, c));
}

template <class Field>
Matrix6d informationFromProto(const Field& f, const std::string& what) {
  if (f.size() != 36)
    throw InputError(what + ": information matrix has " + std::to_string(f.size()) +
                     " values, expected 36");
  Matrix6d info;
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) {
      info(r, c) = f.Get(r * 6 + c);
      if (!std::isfinite(info(r, c))) throw InputError(what + ": non-finite information");
    }
  return info;
}

EdgeKind kindFromProto(pb::EdgeKind k) {
  switch (k) {
    case pb::ODOMETRY:
      return EdgeKind::kOdometry;
    case pb::LOOP_CLOSURE:
      return EdgeKind::kLoopClosure;
    case pb::LINK:
      return EdgeKind::kLink;
    case pb::PRIOR:
      return EdgeKind::kPrior;
    default:
      throw InputError("pose edge: unknown kind " + std::to_string(static_cast<int>(k)));
  }
}

pb::EdgeKind kindToProto(EdgeKind k) {
  switch (k) {
    case EdgeKind::kOdometry:
      return pb::ODOMETRY;
    case EdgeKind::kLoopClosure:
      return pb::LOOP_CLOSURE;
    case EdgeKind::kLink:
      return pb::LINK;
    case EdgeKind::kPrior:
      return pb::PRIOR;
  }
  return pb::PRIOR;
}

}  // namespace

void toProto(const Eigen::Isometry3d& T, pb::Pose* out) {
  const Eigen::Quaterniond q(T.rotation());
  out->set_tx(T.translation().x());
  out->set_ty(T.translation().y());
  out->set_tz(T.translation().z());
  out->set_qx(q.x());
  out->set_qy(q.y());
  out->set_qz(q.z());
  out->set_qw(q.w());
}

Eigen::Isometry3d fromProto(const pb::Pose& p) {
  if (p.matrix_size() > 0) {
    if (p.matrix_size() != 12) throw InputError("pose: a matrix of 12 values expected");
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) {
        const double x = p.matrix(4 * r + c);
        if (!std::isfinite(x)) throw InputError("pose: non-finite value");
        T.matrix()(r, c) = x;
      }
    const double err = (T.linear() * T.linear().transpose() - Eigen::Matrix3d::Identity()).norm();
    if (err > 1e-6 || T.linear().determinant() < 0)
      throw InputError("pose: the rotation is not orthonormal");
    return T;
  }
  const double v[7] = {p.tx(), p.ty(), p.tz(), p.qx(), p.qy(), p.qz(), p.qw()};
  for (const double x : v)
    if (!std::isfinite(x)) throw InputError("pose: non-finite value");
  Eigen::Quaterniond q(p.qw(), p.qx(), p.qy(), p.qz());
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > 1e-6) throw InputError("pose: quaternion is not unit length");
  q.normalize();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.tx(), p.ty(), p.tz());
  return T;
}

void toProto(const codec::EncodedKeyframe& k, pb::EncodedKeyframe* out) {
  out->set_robot_id(k.robot_id);
  out->set_index(k.index);
  out->set_sequence(k.sequence);
  out->set_timestamp_s(k.timestamp_s);
  toProto(k.intrinsics, out->mutable_intrinsics());
  if (k.color_intrinsics) toProto(*k.color_intrinsics, out->mutable_color_intrinsics());
  if (k.T_world_camera_gt) toProto(*k.T_world_camera_gt, out->mutable_t_world_camera_gt());
  out->set_depth_codec(k.depth_codec);
  out->set_depth_units_per_metre(k.depth_units_per_metre);
  out->set_depth_width(k.depth_width);
  out->set_depth_height(k.depth_height);
  out->set_depth(k.depth.data(), k.depth.size());
  out->set_color_codec(k.color_codec);
  out->set_color(k.color.data(), k.color.size());
}

codec::EncodedKeyframe fromProto(const pb::EncodedKeyframe& m) {
  codec::EncodedKeyframe k;
  k.robot_id = m.robot_id();
  k.index = m.index();
  k.sequence = m.sequence();
  k.timestamp_s = m.timestamp_s();
  const std::string what =
      "keyframe r" + std::to_string(k.robot_id) + ":" + std::to_string(k.index);
  if (!std::isfinite(k.timestamp_s)) throw InputError(what + ": non-finite timestamp");
  k.intrinsics = fromProto(m.intrinsics());
  if (m.has_color_intrinsics()) k.color_intrinsics = fromProto(m.color_intrinsics());
  if (m.has_t_world_camera_gt()) k.T_world_camera_gt = fromProto(m.t_world_camera_gt());
  k.depth_codec = m.depth_codec();
  k.depth_units_per_metre = m.depth_units_per_metre();
  k.depth_width = m.depth_width();
  k.depth_height = m.depth_height();
  k.depth.assign(m.depth().begin(), m.depth().end());
  k.color_codec = m.color_codec();
  k.color.assign(m.color().begin(), m.color().end());
  return k;
}

void toProto(const fusion::KeyframeSummary& s, pb::KeyframeSummary* out) {
  out->set_robot_id(s.robot_id);
  out->set_index(s.index);
  out->set_timestamp_s(s.timestamp_s);
  out->set_extractor(s.extractor);
  out->set_descriptor_kind(s.descriptor_kind);
  out->set_descriptor_bytes(s.descriptor_bytes);
  out->set_descriptors(s.descriptors.data(), s.descriptors.size());
}

fusion::KeyframeSummary fromProto(const pb::KeyframeSummary& m) {
  fusion::KeyframeSummary s;
  s.robot_id = m.robot_id();
  s.index = m.index();
  s.timestamp_s = m.timestamp_s();
  s.extractor = m.extractor();
  s.descriptor_kind = m.descriptor_kind();
  s.descriptor_bytes = m.descriptor_bytes();
  s.descriptors.assign(m.descriptors().begin(), m.descriptors().end());
  if (s.descriptor_bytes < 0 ||
      (s.descriptor_bytes > 0 &&
       s.descriptors.size() % static_cast<std::size_t>(s.descriptor_bytes)))
    throw InputError("keyframe summary r" + std::to_string(s.robot_id) + ":" +
                     std::to_string(s.index) + ": descriptors are not whole rows");
  return s;
}

void toProto(const fusion::KeyframeRequest& r, pb::KeyframeRequest* out) {
  out->set_requester(r.requester);
  out->set_target(r.target);
  out->set_up_to_time_s(r.up_to_time_s);
  out->set_latest(r.latest);
  for (const auto i : r.indices) out->add_indices(i);
}

fusion::KeyframeRequest fromProto(const pb::KeyframeRequest& m) {
  fusion::KeyframeRequest r;
  r.requester = m.requester();
  r.target = m.target();
  r.up_to_time_s = m.up_to_time_s();
  r.latest = m.latest();
  r.indices.assign(m.indices().begin(), m.indices().end());
  if (std::isnan(r.up_to_time_s)) throw InputError("keyframe request: time is NaN");
  if (r.latest < 0) throw InputError("keyframe request: negative count");
  return r;
}

void toProto(const fusion::SummaryRequest& r, pb::SummaryRequest* out) {
  out->set_requester(r.requester);
  out->set_target(r.target);
  out->set_up_to_time_s(r.up_to_time_s);
  out->set_first_index(r.first_index);
}

fusion::SummaryRequest fromProto(const pb::SummaryRequest& m) {
  fusion::SummaryRequest r;
  r.requester = m.requester();
  r.target = m.target();
  r.up_to_time_s = m.up_to_time_s();
  r.first_index = m.first_index();
  if (std::isnan(r.up_to_time_s)) throw InputError("summary request: time is NaN");
  return r;
}

// Per-element conversions of a robot map and a graph change (file scope: inside an unnamed
// namespace they would hide the overloads above).
/// A pose exactly as held (12 doubles): what the receiver decodes is bit for bit the sender's.
static void toProtoExact(const Eigen::Isometry3d& T, pb::Pose* out) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) out->add_matrix(T.matrix()(r, c));
}

static void toProto(const PoseNode& node, pb::PoseNode* n, bool exact) {
  toProto(node.id, n->mutable_id());
  if (exact)
    toProtoExact(node.T_world_node, n->mutable_t_world_node());
  else
    toProto(node.T_world_node, n->mutable_t_world_node());
  n->set_timestamp_s(node.timestamp_s);
  n->set_fixed(node.fixed);
}

static PoseNode fromProto(const pb::PoseNode& n) {
  PoseNode node;
  node.id = fromProto(n.id());
  node.T_world_node = fromProto(n.t_world_node());
  node.timestamp_s = n.timestamp_s();
  node.fixed = n.fixed();
  return node;
}

static void toProto(const PoseEdge& e, pb::PoseEdge* m, bool exact) {
  toProto(e.from, m->mutable_from());
  toProto(e.to, m->mutable_to());
  if (exact)
    toProtoExact(e.T_from_to, m->mutable_t_from_to());
  else
    toProto(e.T_from_to, m->mutable_t_from_to());
  informationToProto(e.information, m->mutable_information());
  m->set_kind(kindToProto(e.kind));
}

static PoseEdge fromProto(const pb::PoseEdge& e, const std::string& what) {
  PoseEdge edge;
  edge.from = fromProto(e.from());
  edge.to = fromProto(e.to());
  edge.T_from_to = fromProto(e.t_from_to());
  edge.information = informationFromProto(e.information(), what + " edge");
  edge.kind = kindFromProto(e.kind());
  return edge;
}

static void toProto(const fusion::LinkNode& l, pb::LinkNode* m, bool exact) {
  toProto(l.observer, m->mutable_observer());
  toProto(l.observed, m->mutable_observed());
  if (exact)
    toProtoExact(l.T_observer_observed, m->mutable_t_observer_observed());
  else
    toProto(l.T_observer_observed, m->mutable_t_observer_observed());
  informationToProto(l.information, m->mutable_information());
  m->set_cue(l.cue);
  m->set_timestamp_s(l.timestamp_s);
  m->set_inliers(l.inliers);
  m->set_rmse_m(l.rmse_m);
}

static fusion::LinkNode fromProto(const pb::LinkNode& l, const std::string& what) {
  fusion::LinkNode link;
  link.observer = fromProto(l.observer());
  link.observed = fromProto(l.observed());
  link.T_observer_observed = fromProto(l.t_observer_observed());
  link.information = informationFromProto(l.information(), what + " link");
  link.cue = l.cue();
  link.timestamp_s = l.timestamp_s();
  link.inliers = l.inliers();
  link.rmse_m = l.rmse_m();
  return link;
}

static void toProto(const fusion::FramePose& f, pb::FramePose* m, bool exact) {
  m->set_timestamp_s(f.timestamp_s);
  m->set_keyframe(f.keyframe);
  if (exact)
    toProtoExact(f.T_keyframe_camera, m->mutable_t_keyframe_camera());
  else
    toProto(f.T_keyframe_camera, m->mutable_t_keyframe_camera());
  if (f.has_ground_truth) {
    if (exact)
      toProtoExact(f.T_world_camera_gt, m->mutable_t_world_camera_gt());
    else
      toProto(f.T_world_camera_gt, m->mutable_t_world_camera_gt());
  }
}

static fusion::FramePose fromProto(const pb::FramePose& f) {
  fusion::FramePose frame;
  frame.timestamp_s = f.timestamp_s();
  frame.keyframe = f.keyframe();
  frame.T_keyframe_camera = fromProto(f.t_keyframe_camera());
  frame.has_ground_truth = f.has_t_world_camera_gt();
  if (frame.has_ground_truth) frame.T_world_camera_gt = fromProto(f.t_world_camera_gt());
  return frame;
}

void toProto(const fusion::RobotMap& map, pb::RobotMap* out) {
  out->set_robot_id(map.robot_id);
  out->set_name(map.name);
  for (const auto& [id, node] : map.graph.nodes()) toProto(node, out->add_nodes(), false);
  for (const auto& e : map.graph.edges()) toProto(e, out->add_edges(), false);
  for (const auto& l : map.links) toProto(l, out->add_links(), false);
  for (const auto& f : map.frames) toProto(f, out->add_frames(), false);
}

fusion::RobotMap fromProto(const pb::RobotMap& m) {
  fusion::RobotMap map;
  map.robot_id = m.robot_id();
  map.name = m.name();
  const std::string what = "robot map " + std::to_string(map.robot_id);
  for (const auto& n : m.nodes()) map.graph.addNode(fromProto(n));
  for (const auto& e : m.edges())
    map.graph.addEdge(fromProto(e, what));  // InputError: unknown nodes
  for (const auto& l : m.links()) map.links.push_back(fromProto(l, what));
  for (const auto& f : m.frames()) map.frames.push_back(fromProto(f));
  return map;
}

void toProto(const fusion::GraphDelta& d, pb::GraphChange* out) {
  out->set_name(d.name);
  for (const auto& n : d.nodes) toProto(n, out->add_nodes(), true);
  for (const auto& id : d.removed_nodes) toProto(id, out->add_removed_nodes());
  for (const auto i : d.removed_edges) out->add_removed_edges(i);
  for (const auto& e : d.edges) toProto(e, out->add_edges(), true);
  for (const auto i : d.removed_links) out->add_removed_links(i);
  for (const auto& l : d.links) toProto(l, out->add_links(), true);
  for (const auto i : d.removed_frames) out->add_removed_frames(i);
  for (const auto& f : d.frames) toProto(f, out->add_frames(), true);
  if (d.frames_lost >= 0) out->set_frames_lost(static_cast<std::uint64_t>(d.frames_lost));
}

fusion::GraphDelta fromProto(const pb::GraphChange& m) {
  fusion::GraphDelta d;
  d.name = m.name();
  const std::string what = "graph change";
  for (const auto& n : m.nodes()) d.nodes.push_back(fromProto(n));
  for (const auto& id : m.removed_nodes()) d.removed_nodes.push_back(fromProto(id));
  d.removed_edges.assign(m.removed_edges().begin(), m.removed_edges().end());
  for (const auto& e : m.edges()) d.edges.push_back(fromProto(e, what));
  d.removed_links.assign(m.removed_links().begin(), m.removed_links().end());
  for (const auto& l : m.links()) d.links.push_back(fromProto(l, what));
  d.removed_frames.assign(m.removed_frames().begin(), m.removed_frames().end());
  for (const auto& f : m.frames()) d.frames.push_back(fromProto(f));
  if (m.has_frames_lost()) d.frames_lost = static_cast<std::int64_t>(m.frames_lost());
  return d;
}

void toProto(const SharedFrame& f, pb::SharedFrame* out) {
  out->set_reference_robot(f.reference_robot);
  for (const int r : f.members) out->add_members(r);
  toProto(f.T_group_robot, out->mutable_t_group_robot());
  out->set_version(f.version);
}

SharedFrame fromProto(const pb::SharedFrame& m) {
  SharedFrame f;
  f.reference_robot = m.reference_robot();
  f.members.assign(m.members().begin(), m.members().end());
  f.T_group_robot = fromProto(m.t_group_robot());
  f.version = m.version();
  return f;
}

void toProto(const Chunk& c, pb::UploadChunk* out) {
  out->set_robot(c.robot);
  out->set_upload_id(c.upload_id);
  out->set_seq(c.seq);
  out->set_total(c.total);
  out->set_kind(static_cast<pb::ChunkKind>(c.kind));
  out->set_payload(c.payload);
}

pb::LogEntry toProto(const WireEntry& w, bool refinement) {
  pb::LogEntry m;
  m.set_refinement(refinement);
  m.set_robot(w.robot);
  m.set_seq(w.seq);
  m.set_kind(static_cast<pb::EntryKind>(w.kind));
  m.set_lane_seq(w.lane_seq);
  m.set_payload(w.payload);
  m.set_crc32(crc32(w.payload));
  m.set_made_ns(w.made_ns);
  m.set_made_unix_ns(w.made_unix_ns);
  m.set_made_total(w.made_total);
  return m;
}

WireEntry entryFromProto(pb::LogEntry& m) {
  WireEntry w;
  w.robot = m.robot();
  w.seq = m.seq();
  w.kind = static_cast<EntryKind>(m.kind());
  w.lane_seq = m.lane_seq();
  w.payload = std::move(*m.mutable_payload());
  w.made_ns = m.made_ns();
  w.made_unix_ns = m.made_unix_ns();
  w.made_total = m.made_total();
  return w;
}

}  // namespace mapfuse::net
