#include "mapfuse/core/pose_graph.hpp"

#include <algorithm>
#include <numeric>
#include <unordered_map>

#include "mapfuse/core/error.hpp"

namespace mapfuse {

std::string NodeId::str() const {
  return "r" + std::to_string(robot) + ":" + std::to_string(index);
}

const char* toString(EdgeKind kind) {
  switch (kind) {
    case EdgeKind::kOdometry:
      return "odometry";
    case EdgeKind::kLoopClosure:
      return "loop_closure";
    case EdgeKind::kLink:
      return "link";
    case EdgeKind::kPrior:
      return "prior";
  }
  return "unknown";
}

void PoseGraph::addNode(const PoseNode& node) {
  if (!isValidPose(node.T_world_node, 1e-4))
    throw InputError("pose of node " + node.id.str() + " is not a valid rigid transform (" +
                     describePose(node.T_world_node) + ")");
  nodes_[node.id] = node;
}

void PoseGraph::addEdge(const PoseEdge& edge) {
  if (!hasNode(edge.from) || !hasNode(edge.to))
    throw InputError("edge " + edge.from.str() + " -> " + edge.to.str() +
                     " refers to a node that is not in the graph");
  if (!isValidPose(edge.T_from_to, 1e-4) || !edge.information.allFinite())
    throw InputError("edge " + edge.from.str() + " -> " + edge.to.str() +
                     " has a non-finite measurement or information matrix");
  edges_.push_back(edge);
}

const PoseNode& PoseGraph::node(const NodeId& id) const {
  auto it = nodes_.find(id);
  if (it == nodes_.end()) throw InputError("node " + id.str() + " is not in the graph");
  return it->second;
}

PoseNode& PoseGraph::node(const NodeId& id) {
  auto it = nodes_.find(id);
  if (it == nodes_.end()) throw InputError("node " + id.str() + " is not in the graph");
  return it->second;
}

std::vector<int> PoseGraph::robots() const {
  std::vector<int> out;
  for (const auto& kv : nodes_)
    if (out.empty() || out.back() != kv.first.robot) out.push_back(kv.first.robot);
  return out;
}

std::vector<std::vector<NodeId>> PoseGraph::connectedComponents() const {
  // Union-find over node positions in the (ordered) map.
  std::unordered_map<NodeId, std::size_t> pos;
  std::vector<NodeId> ids;
  for (const auto& kv : nodes_) {
    pos[kv.first] = ids.size();
    ids.push_back(kv.first);
  }
  std::vector<std::size_t> parent(ids.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](std::size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const auto& e : edges_) parent[find(pos.at(e.from))] = find(pos.at(e.to));
  std::map<std::size_t, std::vector<NodeId>> groups;
  for (std::size_t i = 0; i < ids.size(); ++i) groups[find(i)].push_back(ids[i]);
  std::vector<std::vector<NodeId>> out;
  for (auto& kv : groups) out.push_back(std::move(kv.second));
  std::stable_sort(out.begin(), out.end(),
                   [](const auto& a, const auto& b) { return a.size() > b.size(); });
  return out;
}

Vector6d edgeResidual(const PoseEdge& e, const Eigen::Isometry3d& T_world_from,
                      const Eigen::Isometry3d& T_world_to) {
  const Eigen::Isometry3d err = e.T_from_to.inverse() * (T_world_from.inverse() * T_world_to);
  Vector6d r;
  r.head<3>() = err.translation();
  r.tail<3>() = logSO3(err.linear());
  return r;
}

double PoseGraph::chi2() const {
  double sum = 0;
  for (const auto& e : edges_) {
    const Vector6d r = edgeResidual(e, node(e.from).T_world_node, node(e.to).T_world_node);
    sum += r.dot(e.information * r);
  }
  return sum;
}

void PoseGraph::transformNodes(const Eigen::Isometry3d& T_new_old, int robot) {
  for (auto& kv : nodes_)
    if (robot < 0 || kv.first.robot == robot)
      kv.second.T_world_node = T_new_old * kv.second.T_world_node;
}

void PoseGraph::merge(const PoseGraph& other) {
  for (const auto& kv : other.nodes_) nodes_[kv.first] = kv.second;
  edges_.insert(edges_.end(), other.edges_.begin(), other.edges_.end());
}

}  // namespace mapfuse
