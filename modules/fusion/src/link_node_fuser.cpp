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
  std::vector<std::vector<double>> cost;  ///< of a link pair: its discrepancy over the allowance
  CliqueResult clique;  ///< members: the set in use (the tightest until a tie is decided)
  /// clique.tied grouped by shared links (cliqueHypotheses): more than one group is a contest
  /// between places the robots may have met.
  std::vector<std::vector<std::size_t>> hypotheses;
  std::size_t medoid = 0;  ///< index into links of the clique's most central link
  Eigen::Isometry3d T_a_b = Eigen::Isometry3d::Identity();

  bool contested() const { return hypotheses.size() > 1; }
  /// Makes clique.tied[t] the set in use: its most central link carries the pair's T_a_b (paper
  /// eq. 5 with one link-node).
  void use(std::size_t t, const Robots& robots) {
    clique.members = clique.tied[t];
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i : clique.members) {
      double s = 0.0;
      for (std::size_t j : clique.members) s += cost[i][j];
      if (s < best) {
        best = s;
        medoid = i;
      }
    }
    T_a_b = impliedRobotTransform(links[medoid], robots.odometry.at(a), robots.odometry.at(b));
  }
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
    p.cost.assign(n, std::vector<double>(n, 0.0));
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = i + 1; j < n; ++j) {
        const Discrepancy d = pairwiseDiscrepancy(p.links[i], p.links[j], oa, ob);
        p.d[i][j] = p.d[j][i] = d;
        p.consistent[i][j] = p.consistent[j][i] = th.accepts(d);
        p.cost[i][j] = p.cost[j][i] = d.translation_m / th.maxTranslation(d.travel_m) +
                                      d.rotation_deg / th.maxRotation(d.travel_m);
      }
    p.clique = maximumClique(p.consistent, p.cost);
    p.hypotheses = cliqueHypotheses(p.clique.tied);
    p.use(0, robots);
    out.push_back(std::move(p));
  }
  // Strongest pairs first (most mutually consistent links), then by ids: they build the forest
  // that weaker pairs are checked against. Contested pairs (equally large sets that disagree) go
  // last, so that the chains through the other robots that can decide them exist.
  std::stable_sort(out.begin(), out.end(), [](const RobotPair& x, const RobotPair& y) {
    if (x.contested() != y.contested()) return y.contested();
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

/// Step 2 for one robot pair: the set of mutually consistent links it uses (a contest between
/// equally large sets that disagree decided first), then that set against the chain of robots
/// that already joins the pair, if there is one.
class PairDecider {
 public:
  PairDecider(RobotPair& p, std::vector<LinkDecision>& decisions, const Robots& robots,
              const LinkNodeFuserParams& params, const Forest& forest)
      : p_(p),
        decisions_(decisions),
        robots_(robots),
        params_(params),
        th_(params.thresholds()),
        chain_(findChain(forest, robots, p.a, p.b)),
        name_(pairName(p.a, p.b)) {}

  /// Decides every link of the pair; true when the pair joins two separate groups.
  bool decide() {
    const bool by_chain = chain_.found && params_.cycle_check;
    const bool ambiguous = p_.links.size() >= 2 && p_.clique.members.size() == 1;
    if (p_.contested() && !(by_chain ? chooseByChain() : chooseByDetection(ambiguous)))
      return false;
    rejectOutsideTheSet();
    const std::size_t k = p_.clique.members.size();
    // A single link the chain picked among disagreeing ones is verified by the chain.
    if (static_cast<int>(k) < params_.min_links_per_pair && !(ambiguous && by_chain)) {
      for (std::size_t i : p_.clique.members)
        set(i, false,
            format("%s has only %zu mutually consistent link(s); min_links_per_pair is %d",
                   name_.c_str(), k, params_.min_links_per_pair));
      return false;
    }
    if (by_chain) {
      checkAgainstChain();
      return false;
    }
    acceptTheSet();
    return !chain_.found;
  }

 private:
  void set(std::size_t i, bool accepted, const std::string& reason) {
    decisions_[p_.links[i].source].accepted = accepted;
    decisions_[p_.links[i].source].reason = reason;
  }
  std::vector<std::size_t> allLinks() const {
    std::vector<std::size_t> all(p_.links.size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
    return all;
  }
  /// Link i against the chain's T_a_b, drift allowed along the whole chain.
  Discrepancy toChain(std::size_t i) const {
    const RobotOdometry& oa = robots_.odometry.at(p_.a);
    const RobotOdometry& ob = robots_.odometry.at(p_.b);
    Discrepancy d = discrepancyToEstimate(p_.links[i], chain_.T_from_to, oa, ob);
    d.travel_m = chain_.travel_m + oa.travel(p_.links[i].node_a, chain_.first_node) +
                 ob.travel(chain_.last_node, p_.links[i].node_b);
    return d;
  }
  double cost(const Discrepancy& d) const {
    return d.translation_m / th_.maxTranslation(d.travel_m) +
           d.rotation_deg / th_.maxRotation(d.travel_m);
  }
  std::string chainNumbers(const Discrepancy& d) const {
    return format("the chain %s (%.3f m, %.2f deg; allowed %.3f m, %.2f deg)",
                  chainName(chain_.robots).c_str(), d.translation_m, d.rotation_deg,
                  th_.maxTranslation(d.travel_m), th_.maxRotation(d.travel_m));
  }

  /// A contest with a chain: each equally large set against the chain. A set agrees when most of
  /// its links do (it stands or falls together); the agreeing set closest to the chain is used.
  /// False (every link rejected) when none agrees.
  bool chooseByChain() {
    const auto& tied = p_.clique.tied;
    std::optional<std::size_t> best;
    double best_cost = std::numeric_limits<double>::infinity();
    for (std::size_t t = 0; t < tied.size(); ++t) {
      std::size_t agreeing = 0;
      double sum = 0.0;
      for (std::size_t i : tied[t]) {
        const Discrepancy d = toChain(i);
        agreeing += th_.accepts(d) ? 1 : 0;
        sum += cost(d);
      }
      const double mean = sum / static_cast<double>(tied[t].size());
      if (2 * agreeing >= tied[t].size() && mean < best_cost) {
        best = t;
        best_cost = mean;
      }
    }
    const std::string chain = chainName(chain_.robots);
    if (!best) {
      const bool singles = p_.clique.members.size() == 1;
      for (std::size_t i : allLinks())
        set(i, false,
            (singles ? "no two links of " + name_ + " agree; disagrees with "
                     : format("none of the %zu equally large sets of %s agrees with ",
                              p_.hypotheses.size(), name_.c_str())) +
                chainNumbers(toChain(i)));
      return false;
    }
    p_.use(*best, robots_);
    note_ = format(" (chosen by the chain %s among %zu equally large sets that disagree)",
                   chain.c_str(), tied.size());
    outside_note_ = "; the chain " + chain + " agrees better with another set of as many links";
    return true;
  }

  /// A contest without a chain. A link found when the observer's detector saw the other robot
  /// (and within detection_gate_m of where it saw it) places the meeting where the robots were;
  /// appearance alone can match repeated structure, and the tighter of two disagreeing sets is no
  /// evidence of which is right. The hypothesis with the most such links is used if it is the
  /// only one with that many; otherwise every link is rejected and the robots stay apart.
  bool chooseByDetection(bool ambiguous) {
    const auto& tied = p_.clique.tied;
    std::vector<std::size_t> detections(p_.hypotheses.size(), 0);
    for (std::size_t h = 0; h < p_.hypotheses.size(); ++h) {
      std::set<std::size_t> links;
      for (std::size_t t : p_.hypotheses[h]) links.insert(tied[t].begin(), tied[t].end());
      for (std::size_t i : links)
        detections[h] += decisions_[p_.links[i].source].link.cue == "detection" ? 1 : 0;
    }
    const auto most = std::max_element(detections.begin(), detections.end());
    if (*most > 0 && std::count(detections.begin(), detections.end(), *most) == 1) {
      // The hypothesis's first set is its tightest (tied is ordered by cost).
      p_.use(p_.hypotheses[static_cast<std::size_t>(most - detections.begin())].front(), robots_);
      note_ = format(
          " (chosen among %zu equally large sets that disagree: the only one with a link found at "
          "a detection of the robot)",
          p_.hypotheses.size());
      outside_note_ = "; another set of as many links had a link found at a detection";
      return true;
    }
    const std::vector<std::size_t> all = allLinks();
    for (std::size_t i : all)
      set(i, false,
          (ambiguous ? "no two of the " + std::to_string(all.size()) + " links of " + name_ +
                           " agree and no other chain of robots decides: "
                     : format("%zu equally large sets of %zu mutually consistent links of %s "
                              "disagree and neither a chain of robots nor a detection decides "
                              "between them: ",
                              p_.hypotheses.size(), p_.clique.members.size(), name_.c_str())) +
              disagreement(p_, i, all, th_));
    return false;
  }

  void rejectOutsideTheSet() {
    std::vector<bool> in_set(p_.links.size(), false);
    for (std::size_t i : p_.clique.members) in_set[i] = true;
    for (std::size_t i = 0; i < p_.links.size(); ++i)
      if (!in_set[i]) set(i, false, disagreement(p_, i, p_.clique.members, th_) + outside_note_);
  }

  /// Cycle consistency across robots: the set's links against the chain, by majority.
  void checkAgainstChain() {
    const std::vector<std::size_t>& members = p_.clique.members;
    std::vector<Discrepancy> d;
    std::size_t agreeing = 0;
    for (std::size_t i : members) {
      d.push_back(toChain(i));
      agreeing += th_.accepts(d.back()) ? 1 : 0;
    }
    const bool pair_ok = 2 * agreeing >= members.size();
    for (std::size_t m = 0; m < members.size(); ++m) {
      if (!pair_ok) {
        set(members[m], false, name_ + " disagrees with " + chainNumbers(d[m]));
        continue;
      }
      const std::string a = agreement(p_, members[m]);
      set(members[m], true,
          (a.empty() ? "" : a + "; ") + "agrees with " + chainNumbers(d[m]) + note_);
    }
  }

  void acceptTheSet() {
    for (std::size_t i : p_.clique.members) {
      std::string reason = agreement(p_, i);
      if (reason.empty())
        reason = "only link of " + name_ + ": pairwise consistency cannot check it" +
                 (chain_.found ? " and cycle_check is off; accepted unverified"
                               : ", no other chain of robots either; accepted unverified");
      if (!note_.empty())
        reason += note_;
      else if (p_.clique.tie)
        reason +=
            " (another set of as many links exists, sharing links with this one; kept the "
            "tighter one)";
      set(i, true, reason);
    }
  }

  RobotPair& p_;
  std::vector<LinkDecision>& decisions_;
  const Robots& robots_;
  const LinkNodeFuserParams& params_;
  const ConsistencyThresholds th_;
  const Chain chain_;
  const std::string name_;
  std::string note_;          ///< how a contest was decided, for the accepted links' reasons
  std::string outside_note_;  ///< and for the links outside the chosen set
};

/// Step 2 of the header: per pair the clique, then pairs strongest first into a spanning forest,
/// pairs that close a cycle of robots checked against the chain they close; contested pairs last.
Forest decideLinks(std::vector<LinkDecision>& decisions, const Robots& robots,
                   const LinkNodeFuserParams& params) {
  Forest forest;
  for (RobotPair& p : pairLinks(decisions, robots, params.thresholds())) {
    if (!PairDecider(p, decisions, robots, params, forest).decide()) continue;
    // The pair joins two separate groups: a forest edge.
    const OrientedLink& m = p.links[p.medoid];
    forest[p.a].push_back({p.b, p.T_a_b, m.node_a, m.node_b});
    forest[p.b].push_back({p.a, p.T_a_b.inverse(), m.node_b, m.node_a});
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

/// Steps 1-2, or the previous decisions when they stand (the links did not change and no robot
/// joined or left). Returns the forest of the new decisions (empty when reused).
Forest decideOrReuse(FusionResult& result, const std::vector<RobotMap>& robot_maps,
                     const Robots& robots, const FusionResult* previous, bool links_changed,
                     const LinkNodeFuserParams& params) {
  std::set<int> before, now;
  if (previous)
    for (const RobotGroup& g : previous->groups) before.insert(g.robots.begin(), g.robots.end());
  for (const auto& r : robot_maps) now.insert(r.robot_id);
  const bool reuse = previous && !links_changed && before == now;
  result.regrouped = !reuse;
  if (reuse) {
    result.order = previous->order;
    result.links = previous->links;
    result.groups = previous->groups;
    return {};
  }
  result.order = paperUploadOrder(robot_maps);
  for (int r : result.order)
    for (const LinkNode& l : robots.maps.at(r)->links) result.links.push_back({l, false, ""});
  ScopedTimer t(result.times["reject"]);
  return decideLinks(result.links, robots, params);
}

/// After the post-check rejected links: decides the remaining links again (a rejection may split
/// a pair or a group), keeping the post-check's rejections.
Forest decideAgain(std::vector<LinkDecision>& links, const Robots& robots,
                   const LinkNodeFuserParams& params) {
  std::vector<LinkDecision> remaining;
  std::vector<std::size_t> where;
  for (std::size_t i = 0; i < links.size(); ++i) {
    if (links[i].reason.rfind(kResidualPrefix, 0) == 0) continue;
    remaining.push_back({links[i].link, false, ""});
    where.push_back(i);
  }
  Forest forest = decideLinks(remaining, robots, params);
  for (std::size_t k = 0; k < remaining.size(); ++k) links[where[k]] = remaining[k];
  return forest;
}

/// Steps 3-4: groups, merged graph, joint optimization; with post_check residual, rounds of
/// rejecting the worst link per group, deciding again and optimizing again.
void groupMergeOptimize(FusionResult& result, Forest forest, bool reused, const Robots& robots,
                        graph::Optimizer& optimizer, const FusionResult* previous,
                        const LinkNodeFuserParams& params) {
  const int rounds =
      1 + (params.post_check == LinkPostCheck::kResidual ? params.post_check_rounds : 0);
  for (int round = 0; round < rounds; ++round) {
    bool warm = false;
    {
      ScopedTimer t(result.times["merge"]);
      if (!reused || round > 0) result.groups = buildGroups(forest, result.order);
      result.graph =
          mergeGraphs(result.groups, robots, result.links, params.fix_reference_first_node);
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
    if (rejectLargeResiduals(result.graph, result.groups, result.links, params) == 0) break;
    result.regrouped = true;
    forest = decideAgain(result.links, robots, params);
  }
}

/// Step 5: dense refinement at the fused poses; a failed optimization keeps the fused graph.
void refineStep(FusionResult& result, const std::vector<RobotMap>& robot_maps,
                const KeyframeImages* images, const Refiner& refiner, graph::Optimizer& optimizer,
                const DenseRefinementParams& params) {
  ScopedTimer t(result.times["refine"]);
  PoseGraph fused = result.graph;
  graph::OptimizeResult last;
  std::optional<MapImages> in_maps;
  if (!images) in_maps.emplace(robot_maps);
  result.refinement = refineDense(result.graph, result.groups, images ? *images : *in_maps, refiner,
                                  optimizer, params, last);
  if (result.refinement.tried == 0) return;
  if (last.usable) {
    result.optimizer = last;
  } else {
    result.graph = std::move(fused);
  }
}

/// T_reference_robot from the optimized poses: the robot's own frame into the reference frame,
/// through its first node (T_ref_first · T_own_first⁻¹).
void robotTransformsFromTheGraph(FusionResult& result, const Robots& robots) {
  for (RobotGroup& g : result.groups)
    for (int r : g.robots) {
      const PoseGraph& own = robots.maps.at(r)->graph;
      if (own.empty()) continue;
      const auto& [id, first] = *own.nodes().begin();
      g.T_reference_robot[r] =
          orthonormalized(result.graph.node(id).T_world_node * first.T_world_node.inverse());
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
  Forest forest = decideOrReuse(result, robot_maps, robots, previous, prior.links_changed, p_);
  groupMergeOptimize(result, std::move(forest), !result.regrouped, robots, optimizer, previous, p_);
  if (refiner() != nullptr && p_.refine.passes > 0 && !result.graph.empty())
    refineStep(result, robot_maps, images, *refiner(), optimizer, p_.refine);
  robotTransformsFromTheGraph(result, robots);
  std::size_t accepted = 0;
  for (const auto& d : result.links) accepted += d.accepted ? 1 : 0;
  logger().debug("fuser link_node: {} robots in {} group(s), {} of {} links accepted, chi2 {:.6g}",
                 robot_maps.size(), result.groups.size(), accepted, result.links.size(),
                 result.optimizer.final_cost.chi2);
  return result;
}

}  // namespace mapfuse::fusion
