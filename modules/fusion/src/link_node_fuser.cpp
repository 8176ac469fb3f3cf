#include "mapfuse/fusion/link_node_fuser.hpp"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <deque>
#include <limits>
#include <map>
#include <optional>
#include <set>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"

namespace mapfuse::fusion {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
/// Starts the reason of a link the post-check rejected (later rounds keep it rejected).
constexpr const char* kResidualPrefix = "residual after the joint optimization";

std::string format(const char* fmt, ...) {
  char buf[512];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(buf, sizeof(buf), fmt, args);
  va_end(args);
  return buf;
}

std::string pairName(int a, int b) {
  return "r" + std::to_string(a) + "-r" + std::to_string(b);
}

/// The robots' graphs by id, with the distance travelled along each (for drift allowances).
struct Robots {
  std::map<int, const RobotMap*> maps;
  std::map<int, RobotOdometry> odometry;
  explicit Robots(const std::vector<RobotMap>& robots) {
    for (const auto& r : robots) {
      maps[r.robot_id] = &r;
      odometry.emplace(r.robot_id, RobotOdometry(&r.graph));
    }
  }
};

/// All links between robots a < b, oriented from a to b, and what the pairwise check made of them.
struct RobotPair {
  int a = 0, b = 0;
  std::vector<OrientedLink> links;  ///< source = index into the decisions
  std::vector<std::vector<Discrepancy>> d;
  std::vector<std::vector<bool>> consistent;
  CliqueResult clique;
  std::size_t medoid = 0;  ///< index into links of the clique's most central link
  Eigen::Isometry3d T_a_b = Eigen::Isometry3d::Identity();
};

/// An accepted robot pair in the spanning forest: T_self_other and the nodes the estimate used.
struct ForestEdge {
  int other = 0;
  Eigen::Isometry3d T_self_other = Eigen::Isometry3d::Identity();
  NodeId self_node, other_node;
};
using Forest = std::map<int, std::vector<ForestEdge>>;

/// A chain of robots from `from` to `to` through the forest, composed: T_from_to, the robots on
/// it and the distance travelled inside the intermediate robots between the chain's link nodes.
struct Chain {
  bool found = false;
  Eigen::Isometry3d T_from_to = Eigen::Isometry3d::Identity();
  std::vector<int> robots;
  NodeId first_node, last_node;  ///< chain's node in `from` and in `to`
  double travel_m = 0.0;
};

Chain findChain(const Forest& forest, const Robots& robots, int from, int to) {
  std::map<int, std::pair<int, const ForestEdge*>> parent;  // robot -> (previous robot, edge)
  std::deque<int> queue{from};
  parent[from] = {from, nullptr};
  while (!queue.empty() && !parent.count(to)) {
    const int r = queue.front();
    queue.pop_front();
    auto it = forest.find(r);
    if (it == forest.end()) continue;
    for (const auto& e : it->second)
      if (!parent.count(e.other)) {
        parent[e.other] = {r, &e};
        queue.push_back(e.other);
      }
  }
  Chain c;
  if (!parent.count(to)) return c;
  c.found = true;
  std::vector<const ForestEdge*> edges;
  for (int r = to; r != from; r = parent[r].first) edges.push_back(parent[r].second);
  std::reverse(edges.begin(), edges.end());
  c.robots.push_back(from);
  for (std::size_t i = 0; i < edges.size(); ++i) {
    c.T_from_to = c.T_from_to * edges[i]->T_self_other;
    c.robots.push_back(edges[i]->other);
    if (i + 1 < edges.size())
      c.travel_m +=
          robots.odometry.at(edges[i]->other).travel(edges[i]->other_node, edges[i + 1]->self_node);
  }
  c.first_node = edges.front()->self_node;
  c.last_node = edges.back()->other_node;
  return c;
}

std::string chainName(const std::vector<int>& robots) {
  std::string s;
  for (int r : robots) s += (s.empty() ? "r" : "-r") + std::to_string(r);
  return s;
}

/// Gathers the links per robot pair and runs the pairwise check (PCM) inside each pair.
std::vector<RobotPair> pairLinks(const std::vector<LinkDecision>& decisions, const Robots& robots,
                                 const ConsistencyThresholds& th) {
  std::map<std::pair<int, int>, RobotPair> pairs;
  for (std::size_t i = 0; i < decisions.size(); ++i) {
    const LinkNode& l = decisions[i].link;
    const int a = std::min(l.observer.robot, l.observed.robot);
    const int b = std::max(l.observer.robot, l.observed.robot);
    RobotPair& p = pairs[{a, b}];
    p.a = a;
    p.b = b;
    p.links.push_back(orient(l, a, i));
  }
  std::vector<RobotPair> out;
  for (auto& [key, p] : pairs) {
    const std::size_t n = p.links.size();
    const RobotOdometry& oa = robots.odometry.at(p.a);
    const RobotOdometry& ob = robots.odometry.at(p.b);
    p.d.assign(n, std::vector<Discrepancy>(n));
    p.consistent.assign(n, std::vector<bool>(n, false));
    std::vector<std::vector<double>> cost(n, std::vector<double>(n, 0.0));
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = i + 1; j < n; ++j) {
        const Discrepancy d = pairwiseDiscrepancy(p.links[i], p.links[j], oa, ob);
        p.d[i][j] = p.d[j][i] = d;
        p.consistent[i][j] = p.consistent[j][i] = th.accepts(d);
        cost[i][j] = cost[j][i] = d.translation_m / th.maxTranslation(d.travel_m) +
                                  d.rotation_deg / th.maxRotation(d.travel_m);
      }
    p.clique = maximumClique(p.consistent, cost);
    // The clique's most central link carries the pair's T_a_b (paper eq. 5 with one link-node).
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i : p.clique.members) {
      double s = 0.0;
      for (std::size_t j : p.clique.members) s += cost[i][j];
      if (s < best) {
        best = s;
        p.medoid = i;
      }
    }
    p.T_a_b = impliedRobotTransform(p.links[p.medoid], oa, ob);
    out.push_back(std::move(p));
  }
  // Strongest pairs first (most mutually consistent links), then by ids: they build the forest
  // that weaker pairs are checked against.
  std::stable_sort(out.begin(), out.end(), [](const RobotPair& x, const RobotPair& y) {
    return x.clique.members.size() > y.clique.members.size();
  });
  return out;
}

/// The closest and the count of disagreeing partners of link i among `others` (for reasons).
std::string disagreement(const RobotPair& p, std::size_t i, const std::vector<std::size_t>& others,
                         const ConsistencyThresholds& th) {
  std::size_t bad = 0, compared = 0;
  const Discrepancy* closest = nullptr;
  for (std::size_t j : others) {
    if (j == i) continue;
    ++compared;
    if (!p.consistent[i][j]) ++bad;
    if (closest == nullptr || p.d[i][j].translation_m < closest->translation_m)
      closest = &p.d[i][j];
  }
  if (closest == nullptr) return "";
  return format(
      "inconsistent with %zu of %zu links of %s (closest %.3f m, %.2f deg; allowed %.3f m, "
      "%.2f deg)",
      bad, others.size(), pairName(p.a, p.b).c_str(), closest->translation_m, closest->rotation_deg,
      th.maxTranslation(closest->travel_m), th.maxRotation(closest->travel_m));
}

std::string agreement(const RobotPair& p, std::size_t i) {
  const auto& members = p.clique.members;
  if (members.size() == 1) return "";
  double t = 0.0, r = 0.0;
  for (std::size_t j : members)
    if (j != i) {
      t = std::max(t, p.d[i][j].translation_m);
      r = std::max(r, p.d[i][j].rotation_deg);
    }
  return format("consistent with the other %zu links of %s (worst %.3f m, %.2f deg)",
                members.size() - 1, pairName(p.a, p.b).c_str(), t, r);
}

/// Step 2 of the header: per pair the clique, then pairs strongest first into a spanning forest,
/// pairs that close a cycle of robots checked against the chain they close.
Forest decideLinks(std::vector<LinkDecision>& decisions, const Robots& robots,
                   const LinkNodeFuserParams& params) {
  const ConsistencyThresholds th = params.thresholds();
  Forest forest;
  for (RobotPair& p : pairLinks(decisions, robots, th)) {
    const std::string name = pairName(p.a, p.b);
    const std::size_t n = p.links.size(), k = p.clique.members.size();
    std::vector<std::size_t> all(n);
    for (std::size_t i = 0; i < n; ++i) all[i] = i;
    auto decide = [&](std::size_t i, bool accepted, const std::string& reason) {
      decisions[p.links[i].source].accepted = accepted;
      decisions[p.links[i].source].reason = reason;
    };
    std::vector<bool> in_clique(n, false);
    for (std::size_t i : p.clique.members) in_clique[i] = true;
    for (std::size_t i = 0; i < n; ++i)
      if (!in_clique[i]) decide(i, false, disagreement(p, i, p.clique.members, th));

    const bool ambiguous = n >= 2 && k == 1;
    if (!ambiguous && static_cast<int>(k) < params.min_links_per_pair) {
      for (std::size_t i : p.clique.members)
        decide(i, false,
               format("%s has only %zu mutually consistent link(s); min_links_per_pair is %d",
                      name.c_str(), k, params.min_links_per_pair));
      continue;
    }
    const Chain chain = findChain(forest, robots, p.a, p.b);
    const bool connected = chain.found;
    if (connected && params.cycle_check) {
      // Cycle consistency across robots: each candidate link against the chain's T_a_b.
      const RobotOdometry& oa = robots.odometry.at(p.a);
      const RobotOdometry& ob = robots.odometry.at(p.b);
      const std::vector<std::size_t>& candidates = ambiguous ? all : p.clique.members;
      std::size_t agreeing = 0, closest = candidates.front();
      double closest_cost = std::numeric_limits<double>::infinity();
      std::vector<std::pair<std::size_t, Discrepancy>> checked;
      for (std::size_t i : candidates) {
        Discrepancy d = discrepancyToEstimate(p.links[i], chain.T_from_to, oa, ob);
        d.travel_m = chain.travel_m + oa.travel(p.links[i].node_a, chain.first_node) +
                     ob.travel(chain.last_node, p.links[i].node_b);
        checked.emplace_back(i, d);
        if (th.accepts(d)) ++agreeing;
        const double cost = d.translation_m / th.maxTranslation(d.travel_m) +
                            d.rotation_deg / th.maxRotation(d.travel_m);
        if (cost < closest_cost) {
          closest_cost = cost;
          closest = i;
        }
      }
      // A clique stands or falls together (its links agree with each other); an ambiguous pair
      // keeps only the link closest to the chain.
      const bool pair_ok = ambiguous ? agreeing >= 1 : 2 * agreeing >= candidates.size();
      for (const auto& [i, d] : checked) {
        const std::string numbers =
            format("the chain %s (%.3f m, %.2f deg; allowed %.3f m, %.2f deg)",
                   chainName(chain.robots).c_str(), d.translation_m, d.rotation_deg,
                   th.maxTranslation(d.travel_m), th.maxRotation(d.travel_m));
        const bool keep = pair_ok && (!ambiguous || (i == closest && th.accepts(d)));
        if (keep) {
          const std::string a = agreement(p, i);
          decide(i, true, (a.empty() ? "" : a + "; ") + "agrees with " + numbers);
        } else if (ambiguous) {
          decide(i, false,
                 "no two links of " + name + " agree; " +
                     (th.accepts(d) ? "another is closer to " : "disagrees with ") + numbers);
        } else {
          decide(i, false, name + " disagrees with " + numbers);
        }
      }
      continue;
    }
    if (ambiguous) {
      for (std::size_t i = 0; i < n; ++i)
        decide(i, false,
               "no two of the " + std::to_string(n) + " links of " + name +
                   " agree and no other chain of robots decides: " + disagreement(p, i, all, th));
      continue;
    }
    for (std::size_t i : p.clique.members) {
      std::string reason = agreement(p, i);
      if (reason.empty())
        reason = "only link of " + name + ": pairwise consistency cannot check it" +
                 (connected ? " and cycle_check is off; accepted unverified"
                            : ", no other chain of robots either; accepted unverified");
      if (p.clique.tie) reason += " (another set of as many links exists; kept the tighter one)";
      decide(i, true, reason);
    }
    // A pair that joins two separate groups becomes a forest edge.
    if (!connected) {
      const OrientedLink& m = p.links[p.medoid];
      forest[p.a].push_back({p.b, p.T_a_b, m.node_a, m.node_b});
      forest[p.b].push_back({p.a, p.T_a_b.inverse(), m.node_b, m.node_a});
    }
  }
  return forest;
}

/// Step 3: groups of robots joined by the forest, each with its reference robot (first in the
/// upload order) and every member's frame in the reference frame, chained along the forest.
std::vector<RobotGroup> buildGroups(const Forest& forest, const std::vector<int>& order) {
  std::map<int, std::size_t> rank;
  for (std::size_t i = 0; i < order.size(); ++i) rank[order[i]] = i;
  std::vector<RobotGroup> groups;
  std::set<int> done;
  for (int reference : order) {
    if (done.count(reference)) continue;
    RobotGroup g;
    g.T_reference_robot[reference] = Eigen::Isometry3d::Identity();
    std::deque<int> queue{reference};
    done.insert(reference);
    while (!queue.empty()) {
      const int r = queue.front();
      queue.pop_front();
      g.robots.push_back(r);
      auto it = forest.find(r);
      if (it == forest.end()) continue;
      std::vector<const ForestEdge*> next;
      for (const auto& e : it->second)
        if (!done.count(e.other)) next.push_back(&e);
      std::sort(next.begin(), next.end(), [&](const ForestEdge* x, const ForestEdge* y) {
        return rank.at(x->other) < rank.at(y->other);
      });
      for (const ForestEdge* e : next) {
        // Eq. 5 along the tree: T_ref_other = T_ref_r · T_r_other.
        g.T_reference_robot[e->other] = g.T_reference_robot.at(r) * e->T_self_other;
        done.insert(e->other);
        queue.push_back(e->other);
      }
    }
    groups.push_back(std::move(g));
  }
  std::stable_sort(groups.begin(), groups.end(), [](const RobotGroup& x, const RobotGroup& y) {
    return x.robots.size() > y.robots.size();
  });
  return groups;
}

/// Step 4a: one graph of all robots, each group in its reference frame, accepted links as edges.
PoseGraph mergeGraphs(const std::vector<RobotGroup>& groups, const Robots& robots,
                      const std::vector<LinkDecision>& decisions, bool fix_reference) {
  PoseGraph merged;
  for (const RobotGroup& g : groups)
    for (int r : g.robots) {
      const PoseGraph& own = robots.maps.at(r)->graph;
      const Eigen::Isometry3d& T_ref_r = g.T_reference_robot.at(r);
      bool first = true;
      for (const auto& [id, node] : own.nodes()) {
        PoseNode n = node;
        n.T_world_node = orthonormalized(T_ref_r * node.T_world_node);
        n.fixed = fix_reference && first && r == g.robots.front();
        first = false;
        merged.addNode(n);
      }
    }
  for (const RobotGroup& g : groups)
    for (int r : g.robots)
      for (const PoseEdge& e : robots.maps.at(r)->graph.edges()) merged.addEdge(e);
  for (const LinkDecision& d : decisions)
    if (d.accepted) merged.addEdge(d.link.edge());
  return merged;
}

/// Residual of an accepted link at the optimized poses, in metres and degrees.
Discrepancy linkResidual(const PoseGraph& g, const LinkNode& l) {
  const Vector6d r =
      edgeResidual(l.edge(), g.node(l.observer).T_world_node, g.node(l.observed).T_world_node);
  Discrepancy d;
  d.translation_m = r.head<3>().norm();
  d.rotation_deg = r.tail<3>().norm() * kRadToDeg;
  return d;
}

/// Step 4b (post_check residual): per group of robots (the groups are independent problems), the
/// accepted link with the largest residual above the thresholds is rejected; one per group and
/// round, since one bad link also strains the good ones around it. Returns how many were.
std::size_t rejectLargeResiduals(const PoseGraph& g, const std::vector<RobotGroup>& groups,
                                 std::vector<LinkDecision>& decisions,
                                 const LinkNodeFuserParams& p) {
  std::map<int, std::size_t> group_of;
  for (std::size_t k = 0; k < groups.size(); ++k)
    for (int r : groups[k].robots) group_of[r] = k;
  std::map<std::size_t, std::pair<double, std::size_t>> worst;  // group -> (excess, link)
  std::map<std::size_t, Discrepancy> residuals;
  for (std::size_t i = 0; i < decisions.size(); ++i) {
    if (!decisions[i].accepted) continue;
    const LinkNode& l = decisions[i].link;
    const Discrepancy d = linkResidual(g, l);
    const double excess = std::max(d.translation_m / p.residual_translation_m,
                                   d.rotation_deg / p.residual_rotation_deg);
    if (excess <= 1.0) continue;
    residuals[i] = d;
    const std::size_t key = group_of.at(l.observer.robot);
    auto it = worst.find(key);
    if (it == worst.end() || excess > it->second.first) worst[key] = {excess, i};
  }
  for (const auto& [key, w] : worst) {
    const Discrepancy& d = residuals.at(w.second);
    decisions[w.second].accepted = false;
    decisions[w.second].reason = format(
        "%s %.3f m, %.2f deg exceeds %.3f m, %.2f deg "
        "(was: %s)",
        kResidualPrefix, d.translation_m, d.rotation_deg, p.residual_translation_m,
        p.residual_rotation_deg, decisions[w.second].reason.c_str());
  }
  return worst.size();
}

/// Whether `groups` and `previous` hold the same groups (same robots, same reference robot).
bool sameGroups(const std::vector<RobotGroup>& groups, const std::vector<RobotGroup>& previous) {
  if (groups.size() != previous.size()) return false;
  const auto key = [](const RobotGroup& g) {
    std::vector<int> r = g.robots;
    if (!r.empty()) std::sort(r.begin() + 1, r.end());  // reference first
    return r;
  };
  std::set<std::vector<int>> a, b;
  for (const auto& g : groups) a.insert(key(g));
  for (const auto& g : previous) b.insert(key(g));
  return a == b;
}

/// Warm start (incremental fusion): every node of `merged` fused before starts at its fused pose
/// in `previous`; a new node where its robot's own graph places it relative to the robot's
/// latest node fused before (the correction of that node carried over). Fixed nodes (the gauge)
/// stay where the merge put them. Nodes of a robot with no node fused before keep their pose.
void warmStart(PoseGraph& merged, const PoseGraph& previous, const Robots& robots) {
  for (const auto& [robot, map] : robots.maps) {
    bool have = false;
    Eigen::Isometry3d correction = Eigen::Isometry3d::Identity();  // fused · own⁻¹
    for (const auto& [id, own] : map->graph.nodes()) {
      PoseNode& n = merged.node(id);
      if (previous.hasNode(id)) {
        const Eigen::Isometry3d& fused = previous.node(id).T_world_node;
        correction = fused * own.T_world_node.inverse();
        have = true;
        if (!n.fixed) n.T_world_node = fused;
      } else if (have && !n.fixed) {
        n.T_world_node = orthonormalized(correction * own.T_world_node);
      }
    }
  }
}

}  // namespace

std::string LinkNodeFuserParams::validate() const {
  if (!(consistency_translation_m > 0.0) || !(consistency_rotation_deg > 0.0))
    return "consistency_translation_m and consistency_rotation_deg must be > 0";
  if (!(consistency_translation_per_m >= 0.0) || !(consistency_rotation_deg_per_m >= 0.0))
    return "consistency_translation_per_m and consistency_rotation_deg_per_m must be >= 0";
  if (min_links_per_pair < 1) return "min_links_per_pair must be >= 1";
  if (post_check_rounds < 1) return "post_check_rounds must be >= 1";
  if (!(residual_translation_m > 0.0) || !(residual_rotation_deg > 0.0))
    return "residual_translation_m and residual_rotation_deg must be > 0";
  return refine.validate();
}

std::vector<int> paperUploadOrder(const std::vector<RobotMap>& robots) {
  std::vector<int> order;
  std::set<int> placed;
  auto place = [&](int r) {
    if (placed.insert(r).second) order.push_back(r);
  };
  std::vector<const RobotMap*> sorted;
  for (const auto& r : robots) sorted.push_back(&r);
  std::sort(sorted.begin(), sorted.end(),
            [](const RobotMap* x, const RobotMap* y) { return x->robot_id < y->robot_id; });
  for (const RobotMap* r : sorted)
    if (!r->links.empty()) place(r->robot_id);
  // Then the robots holding the nodes the link-nodes correspond to (paper: "the node in the
  // second robot corresponding to the link-node should be sent first").
  for (std::size_t i = 0; i < order.size(); ++i) {
    const int observer = order[i];
    for (const RobotMap* r : sorted)
      if (r->robot_id == observer)
        for (const auto& l : r->links) place(l.observed.robot);
  }
  for (const RobotMap* r : sorted) place(r->robot_id);
  return order;
}

LinkNodeFuser::LinkNodeFuser(Params p) : p_(p) {
  if (const std::string e = p_.validate(); !e.empty()) throw ConfigError("fuser 'link_node': " + e);
}

FusionResult LinkNodeFuser::doFuse(const std::vector<RobotMap>& robot_maps,
                                   graph::Optimizer& optimizer, const FusionPrior& prior,
                                   const KeyframeImages* images) {
  FusionResult result;
  const Robots robots(robot_maps);
  const FusionResult* previous = prior.previous;
  // The previous decisions stand when the links did not change and no robot joined or left.
  std::set<int> before, now;
  if (previous)
    for (const RobotGroup& g : previous->groups) before.insert(g.robots.begin(), g.robots.end());
  for (const auto& r : robot_maps) now.insert(r.robot_id);
  const bool reuse = previous && !prior.links_changed && before == now;
  result.regrouped = !reuse;
  Forest forest;
  if (reuse) {
    result.order = previous->order;
    result.links = previous->links;
    result.groups = previous->groups;
  } else {
    result.order = paperUploadOrder(robot_maps);
    for (int r : result.order)
      for (const LinkNode& l : robots.maps.at(r)->links) result.links.push_back({l, false, ""});
    ScopedTimer t(result.times["reject"]);
    forest = decideLinks(result.links, robots, p_);
  }
  const int rounds = 1 + (p_.post_check == LinkPostCheck::kResidual ? p_.post_check_rounds : 0);
  for (int round = 0; round < rounds; ++round) {
    bool warm = false;
    {
      ScopedTimer t(result.times["merge"]);
      if (!reuse || round > 0) result.groups = buildGroups(forest, result.order);
      result.graph = mergeGraphs(result.groups, robots, result.links, p_.fix_reference_first_node);
      // Warm only when every group is the one fused before: a robot that joined a group is
      // placed by eq. 5 and the optimizer initialises the whole graph.
      warm = previous && sameGroups(result.groups, previous->groups);
      if (warm) warmStart(result.graph, previous->graph, robots);
    }
    result.warm_started = warm;
    {
      ScopedTimer t(result.times["optimize"]);
      result.optimizer = optimizer.optimize(result.graph, warm);
    }
    if (result.graph.empty()) break;
    if (!result.optimizer.usable)
      logger().warn("fuser link_node: joint optimization not usable: {}", result.optimizer.reason);
    if (round + 1 == rounds) break;
    ScopedTimer t(result.times["reject"]);
    if (rejectLargeResiduals(result.graph, result.groups, result.links, p_) == 0) break;
    // Rejections may split a pair or a group: decide the remaining links again, keeping the
    // post-check's rejections.
    result.regrouped = true;
    std::vector<LinkDecision> remaining;
    std::vector<std::size_t> where;
    for (std::size_t i = 0; i < result.links.size(); ++i) {
      if (result.links[i].reason.rfind(kResidualPrefix, 0) == 0) continue;
      remaining.push_back({result.links[i].link, false, ""});
      where.push_back(i);
    }
    forest = decideLinks(remaining, robots, p_);
    for (std::size_t k = 0; k < remaining.size(); ++k) result.links[where[k]] = remaining[k];
  }
  if (refiner() != nullptr && p_.refine.passes > 0 && !result.graph.empty()) {
    // Step 5: dense refinement at the fused poses; a failed optimization keeps the fused graph.
    ScopedTimer t(result.times["refine"]);
    PoseGraph fused = result.graph;
    graph::OptimizeResult last;
    std::optional<MapImages> in_maps;
    if (!images) in_maps.emplace(robot_maps);
    result.refinement = refineDense(result.graph, result.groups, images ? *images : *in_maps,
                                    *refiner(), optimizer, p_.refine, last);
    if (result.refinement.tried > 0) {
      if (last.usable) {
        result.optimizer = last;
      } else {
        result.graph = std::move(fused);
      }
    }
  }
  // T_reference_robot from the optimized poses: the robot's own frame into the reference frame,
  // through its first node (T_ref_first · T_own_first⁻¹).
  for (RobotGroup& g : result.groups)
    for (int r : g.robots) {
      const PoseGraph& own = robots.maps.at(r)->graph;
      if (own.empty()) continue;
      const auto& [id, first] = *own.nodes().begin();
      g.T_reference_robot[r] =
          orthonormalized(result.graph.node(id).T_world_node * first.T_world_node.inverse());
    }
  std::size_t accepted = 0;
  for (const auto& d : result.links) accepted += d.accepted ? 1 : 0;
  logger().debug("fuser link_node: {} robots in {} group(s), {} of {} links accepted, chi2 {:.6g}",
                 robot_maps.size(), result.groups.size(), accepted, result.links.size(),
                 result.optimizer.final_cost.chi2);
  return result;
}

}  // namespace mapfuse::fusion
