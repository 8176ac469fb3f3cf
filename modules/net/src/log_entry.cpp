#include "mapfuse/net/log_entry.hpp"

#include <algorithm>

#include "convert.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/net/chunks.hpp"

namespace mapfuse::net {

WireEntry LaneCounter::encode(const fusion::StreamEntry& e) {
  WireEntry w;
  w.robot = e.robot;
  w.seq = e.seq;
  w.made_ns = e.made_ns;
  const std::string who = "entry " + std::to_string(e.seq) + " of robot " + std::to_string(e.robot);
  switch (e.kind) {
    case fusion::StreamEntry::Kind::kKeyframe: {
      pb::EncodedKeyframe m;
      toProto(e.keyframe, &m);
      w.kind = EntryKind::kKeyframe;
      w.lane_seq = keyframes_++;
      w.payload = serializeDeterministic(m, who);
      break;
    }
    case fusion::StreamEntry::Kind::kGraph: {
      pb::GraphChange m;
      toProto(e.delta, &m);
      w.kind = EntryKind::kGraph;
      w.lane_seq = graph_++;
      w.payload = serializeDeterministic(m, who);
      break;
    }
    case fusion::StreamEntry::Kind::kEnd: {
      pb::LogEnd m;
      m.set_keyframes(keyframes_);
      m.set_graph_entries(graph_);
      w.kind = EntryKind::kEnd;
      w.lane_seq = graph_;
      w.payload = serializeDeterministic(m, who);
      break;
    }
  }
  if (w.payload.size() > kMaxChunkBytes)
    throw InputError(who + ": " + std::to_string(w.payload.size()) +
                     " bytes exceed the message limit of " + std::to_string(kMaxChunkBytes));
  return w;
}

fusion::StreamEntry decodeEntry(const WireEntry& w) {
  fusion::StreamEntry e;
  e.robot = w.robot;
  e.seq = w.seq;
  e.made_ns = w.made_ns;
  const std::string who = "entry " + std::to_string(w.seq) + " of robot " + std::to_string(w.robot);
  switch (w.kind) {
    case EntryKind::kKeyframe: {
      pb::EncodedKeyframe m;
      if (!m.ParseFromString(w.payload)) throw InputError(who + ": not a keyframe");
      e.kind = fusion::StreamEntry::Kind::kKeyframe;
      e.keyframe = fromProto(m);
      if (e.keyframe.robot_id != w.robot)
        throw InputError(who + " holds a keyframe of robot " + std::to_string(e.keyframe.robot_id));
      if (e.keyframe.index != static_cast<std::int64_t>(w.lane_seq))
        throw InputError(who + ": keyframe " + std::to_string(e.keyframe.index) +
                         " numbered as keyframe " + std::to_string(w.lane_seq) + " of its lane");
      break;
    }
    case EntryKind::kGraph: {
      pb::GraphChange m;
      if (!m.ParseFromString(w.payload)) throw InputError(who + ": not a graph change");
      e.kind = fusion::StreamEntry::Kind::kGraph;
      e.delta = fromProto(m);
      for (const PoseNode& n : e.delta.nodes)
        if (n.id.robot != w.robot)
          throw InputError(who + " changes node " + n.id.str() + " of another robot");
      break;
    }
    case EntryKind::kEnd: {
      pb::LogEnd m;
      if (!m.ParseFromString(w.payload)) throw InputError(who + ": not an end entry");
      if (m.graph_entries() != w.lane_seq)
        throw InputError(who + ": an end after " + std::to_string(m.graph_entries()) +
                         " graph entries numbered " + std::to_string(w.lane_seq) + " in its lane");
      e.kind = fusion::StreamEntry::Kind::kEnd;
      break;
    }
    default:
      throw InputError(who + ": unknown kind " + std::to_string(static_cast<int>(w.kind)));
  }
  return e;
}

std::string checkEntry(const WireEntry& w) {
  try {
    decodeEntry(w);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

std::size_t LogSequencer::add(const WireEntry& w) {
  Robot& r = robots_[w.robot];
  if (!r.seen.insert(w.seq).second) return 0;  // resent
  if (w.kind == EntryKind::kKeyframe) {
    r.keyframes.emplace(w.lane_seq, w);
  } else {
    if (w.kind == EntryKind::kEnd) {
      pb::LogEnd m;
      if (!m.ParseFromString(w.payload))
        throw InputError("entry " + std::to_string(w.seq) + " of robot " + std::to_string(w.robot) +
                         ": not an end entry");
      r.have_end = true;
      r.end_keyframes = m.keyframes();
      r.end_graph = m.graph_entries();
    }
    r.graph.emplace(w.lane_seq, w);
  }
  return drain(r);
}

void LogSequencer::hand(Robot& r, const WireEntry& w) {
  fusion::StreamEntry e = decodeEntry(w);
  e.seq = r.s.delivered++;
  if (e.kind == fusion::StreamEntry::Kind::kGraph) {
    const auto count = [](std::size_t n, std::size_t removed, std::size_t added) {
      return n - std::min(n, removed) + added;
    };
    r.s.frames = count(r.s.frames, e.delta.removed_frames.size(), e.delta.frames.size());
    r.s.links = count(r.s.links, e.delta.removed_links.size(), e.delta.links.size());
  }
  deliver_(std::move(e));
}

std::size_t LogSequencer::drain(Robot& r) {
  std::size_t n = 0;
  for (;;) {
    // The next entry of each lane, if held. Both held: the robot's own order (as the embedded
    // run sees it); one only (the other's next is still on its way): that one, so a graph
    // change is not held up behind a keyframe that a bad link delays.
    auto g = r.s.ended ? r.graph.end() : r.graph.find(r.s.graph_entries);
    if (g != r.graph.end() && g->second.kind == EntryKind::kEnd && r.s.keyframes < r.end_keyframes)
      g = r.graph.end();  // the end comes after its last keyframe
    const auto k = r.keyframes.find(r.s.keyframes);
    const bool take_graph =
        g != r.graph.end() && (k == r.keyframes.end() || g->second.seq < k->second.seq);
    if (take_graph) {
      hand(r, g->second);
      if (g->second.kind == EntryKind::kEnd)
        r.s.ended = true;
      else
        ++r.s.graph_entries;
      r.graph.erase(g);
    } else if (k != r.keyframes.end()) {
      hand(r, k->second);
      ++r.s.keyframes;
      r.keyframes.erase(k);
    } else {
      break;
    }
    ++n;
  }
  r.s.waiting = r.graph.size() + r.keyframes.size();
  return n;
}

std::map<int, LogSequencer::RobotState> LogSequencer::state() const {
  std::map<int, RobotState> out;
  for (const auto& [id, r] : robots_) out[id] = r.s;
  return out;
}

}  // namespace mapfuse::net
