#pragma once
// C++ types ↔ protobuf messages (proto/mapfuse.proto). fromProto() checks what a peer could get
// wrong (sizes, non-finite poses, edges to unknown nodes) and throws InputError naming it.
#include "mapfuse.pb.h"
#include "mapfuse/codec/encoded_keyframe.hpp"
#include "mapfuse/fusion/robot_map.hpp"
#include "mapfuse/fusion/transport.hpp"
#include "mapfuse/net/chunks.hpp"
#include "mapfuse/net/log_entry.hpp"

namespace mapfuse::net {

/// Serializes with a deterministic field order (the same content gives the same bytes: upload
/// ids, CRCs). Throws InputError naming `what`.
std::string serializeDeterministic(const google::protobuf::MessageLite& m, const std::string& what);

void toProto(const Eigen::Isometry3d& T, pb::Pose* out);
Eigen::Isometry3d fromProto(const pb::Pose& p);

void toProto(const codec::EncodedKeyframe& k, pb::EncodedKeyframe* out);
codec::EncodedKeyframe fromProto(const pb::EncodedKeyframe& m);

void toProto(const fusion::KeyframeSummary& s, pb::KeyframeSummary* out);
fusion::KeyframeSummary fromProto(const pb::KeyframeSummary& m);

void toProto(const fusion::KeyframeRequest& r, pb::KeyframeRequest* out);
fusion::KeyframeRequest fromProto(const pb::KeyframeRequest& m);

void toProto(const fusion::SummaryRequest& r, pb::SummaryRequest* out);
fusion::SummaryRequest fromProto(const pb::SummaryRequest& m);

/// A graph change with its poses exact (12 doubles each).
void toProto(const fusion::GraphDelta& d, pb::GraphChange* out);
fusion::GraphDelta fromProto(const pb::GraphChange& m);

void toProto(const SharedFrame& f, pb::SharedFrame* out);
SharedFrame fromProto(const pb::SharedFrame& m);

/// The map without its keyframe images (those travel as EncodedKeyframe chunks).
void toProto(const fusion::RobotMap& map, pb::RobotMap* out);
fusion::RobotMap fromProto(const pb::RobotMap& m);

/// An upload chunk as sent and as kept in the outbox (without its CRC, which the sender adds).
void toProto(const Chunk& c, pb::UploadChunk* out);

/// A live log entry as sent and as kept in the outbox (with the CRC of its payload).
pb::LogEntry toProto(const WireEntry& w, bool refinement);
/// The entry a LogEntry message carries; its payload is moved out of `m` (the other fields,
/// refinement and crc32 included, stay readable).
WireEntry entryFromProto(pb::LogEntry& m);

}  // namespace mapfuse::net
