#include "mapfuse/fusion/link_consistency.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>

namespace mapfuse::fusion {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

Discrepancy discrepancyOf(const Eigen::Isometry3d& E) {
  Discrepancy d;
  d.translation_m = E.translation().norm();
  d.rotation_deg = rotationAngle(E) * kRadToDeg;
  return d;
}

}  // namespace

OrientedLink orient(const LinkNode& link, int robot_a, std::size_t source) {
  OrientedLink o;
  o.source = source;
  if (link.observer.robot == robot_a) {
    o.node_a = link.observer;
    o.node_b = link.observed;
    o.T_a_b = link.T_observer_observed;
  } else {
    o.node_a = link.observed;
    o.node_b = link.observer;
    o.T_a_b = link.T_observer_observed.inverse();
  }
  return o;
}

bool ConsistencyThresholds::accepts(const Discrepancy& d) const {
  return d.translation_m <= maxTranslation(d.travel_m) && d.rotation_deg <= maxRotation(d.travel_m);
}

RobotOdometry::RobotOdometry(const PoseGraph* graph) : graph_(graph) {
  double total = 0.0;
  const Eigen::Isometry3d* previous = nullptr;
  for (const auto& [id, node] : graph->nodes()) {  // ordered by (robot, index)
    if (previous != nullptr)
      total += (node.T_world_node.translation() - previous->translation()).norm();
    travelled_m_[id.index] = total;
    previous = &node.T_world_node;
  }
}

double RobotOdometry::travel(const NodeId& a, const NodeId& b) const {
  const auto ia = travelled_m_.find(a.index), ib = travelled_m_.find(b.index);
  if (ia == travelled_m_.end() || ib == travelled_m_.end()) return 0.0;
  return std::abs(ia->second - ib->second);
}

Eigen::Isometry3d impliedRobotTransform(const OrientedLink& l, const RobotOdometry& a,
                                        const RobotOdometry& b) {
  // Eq. 5 for the identity of B's frame: T_l = T_A_a · Z (the link-node in A's frame), T_c = T_B_b.
  return transformNodeToGraph1(a.pose(l.node_a) * l.T_a_b, b.pose(l.node_b),
                               Eigen::Isometry3d::Identity());
}

Discrepancy pairwiseDiscrepancy(const OrientedLink& l1, const OrientedLink& l2,
                                const RobotOdometry& a, const RobotOdometry& b) {
  const Eigen::Isometry3d T_a1_a2 = a.pose(l1.node_a).inverse() * a.pose(l2.node_a);
  const Eigen::Isometry3d T_b2_b1 = b.pose(l2.node_b).inverse() * b.pose(l1.node_b);
  Discrepancy d = discrepancyOf(l1.T_a_b.inverse() * T_a1_a2 * l2.T_a_b * T_b2_b1);
  d.travel_m = a.travel(l1.node_a, l2.node_a) + b.travel(l1.node_b, l2.node_b);
  return d;
}

Discrepancy discrepancyToEstimate(const OrientedLink& l, const Eigen::Isometry3d& T_A_B,
                                  const RobotOdometry& a, const RobotOdometry& b) {
  const Eigen::Isometry3d predicted = a.pose(l.node_a).inverse() * T_A_B * b.pose(l.node_b);
  return discrepancyOf(l.T_a_b.inverse() * predicted);
}

namespace {

/// The maximal cliques of the largest size seen so far, with their costs, in the order found
/// (at most kMaxTiedCliques: the cheapest, the first found among equal costs).
class LargestCliques {
 public:
  explicit LargestCliques(const std::vector<std::vector<double>>& cost) : cost_(cost) {}
  std::size_t size() const { return size_; }
  void report(const std::vector<std::size_t>& clique) {
    if (clique.size() < size_) return;
    std::vector<std::size_t> sorted = clique;
    std::sort(sorted.begin(), sorted.end());
    if (sorted.size() > size_) {
      found_.clear();
      size_ = sorted.size();
      count_ = 0;
    }
    ++count_;
    const double c = costOf(sorted);
    if (found_.size() < kMaxTiedCliques) {
      found_.emplace_back(c, std::move(sorted));
      return;
    }
    auto worst = std::max_element(found_.begin(), found_.end(),
                                  [](const auto& x, const auto& y) { return x.first < y.first; });
    if (c < worst->first) {
      found_.erase(worst);
      found_.emplace_back(c, std::move(sorted));
    }
  }
  /// Into `result`: every clique found, cheapest first; members the cheapest.
  void into(CliqueResult& result) {
    std::stable_sort(found_.begin(), found_.end(),
                     [](const auto& x, const auto& y) { return x.first < y.first; });
    for (auto& [c, members] : found_) result.tied.push_back(std::move(members));
    if (!result.tied.empty()) result.members = result.tied.front();
    result.tie = count_ > 1;
  }

 private:
  double costOf(const std::vector<std::size_t>& c) const {
    double s = 0.0;
    for (std::size_t i = 0; i < c.size(); ++i)
      for (std::size_t j = i + 1; j < c.size(); ++j) s += cost_[c[i]][c[j]];
    return s;
  }
  const std::vector<std::vector<double>>& cost_;
  std::vector<std::pair<double, std::vector<std::size_t>>> found_;
  std::size_t size_ = 0, count_ = 0;
};

}  // namespace

CliqueResult maximumClique(const std::vector<std::vector<bool>>& consistent,
                           const std::vector<std::vector<double>>& cost, std::size_t max_steps) {
  const std::size_t n = consistent.size();
  CliqueResult best;
  best.exact = true;
  if (n == 0) return best;
  std::size_t steps = 0;
  std::vector<std::size_t> r;
  LargestCliques largest(cost);
  // Bron–Kerbosch with pivoting (Tomita et al.), pruned when R ∪ P cannot reach the best size.
  std::function<void(std::vector<std::size_t>, std::vector<std::size_t>)> expand =
      [&](std::vector<std::size_t> p, std::vector<std::size_t> x) {
        if (++steps > max_steps) {
          best.exact = false;
          return;
        }
        if (p.empty()) {
          if (x.empty()) largest.report(r);
          return;
        }
        if (r.size() + p.size() < largest.size()) return;
        std::size_t pivot = p.front(), pivot_degree = 0;
        for (const auto* set : {&p, &x})
          for (std::size_t u : *set) {
            std::size_t deg = 0;
            for (std::size_t v : p) deg += consistent[u][v] ? 1 : 0;
            if (deg > pivot_degree || (deg == pivot_degree && u < pivot)) {
              pivot = u;
              pivot_degree = deg;
            }
          }
        const std::vector<std::size_t> candidates = [&] {
          std::vector<std::size_t> c;
          for (std::size_t v : p)
            if (!consistent[pivot][v]) c.push_back(v);
          return c;
        }();
        for (std::size_t v : candidates) {
          std::vector<std::size_t> p2, x2;
          for (std::size_t u : p)
            if (u != v && consistent[v][u]) p2.push_back(u);
          for (std::size_t u : x)
            if (consistent[v][u]) x2.push_back(u);
          r.push_back(v);
          expand(std::move(p2), std::move(x2));
          r.pop_back();
          p.erase(std::find(p.begin(), p.end(), v));
          x.push_back(v);
        }
      };
  std::vector<std::size_t> all(n);
  for (std::size_t i = 0; i < n; ++i) all[i] = i;
  expand(all, {});
  largest.into(best);
  return best;
}

std::vector<std::vector<std::size_t>> cliqueHypotheses(
    const std::vector<std::vector<std::size_t>>& cliques) {
  // Union-find over the cliques, joined when two share a member.
  std::vector<std::size_t> parent(cliques.size());
  for (std::size_t i = 0; i < parent.size(); ++i) parent[i] = i;
  const std::function<std::size_t(std::size_t)> root = [&](std::size_t i) {
    return parent[i] == i ? i : parent[i] = root(parent[i]);
  };
  std::map<std::size_t, std::size_t> first_clique_of;  // member -> a clique holding it
  for (std::size_t c = 0; c < cliques.size(); ++c)
    for (std::size_t m : cliques[c]) {
      const auto [it, inserted] = first_clique_of.emplace(m, c);
      if (!inserted) parent[root(c)] = root(it->second);
    }
  std::map<std::size_t, std::vector<std::size_t>> by_root;
  for (std::size_t c = 0; c < cliques.size(); ++c) by_root[root(c)].push_back(c);
  std::vector<std::vector<std::size_t>> groups;
  for (auto& [r, g] : by_root) groups.push_back(std::move(g));
  std::sort(groups.begin(), groups.end());
  return groups;
}

}  // namespace mapfuse::fusion
