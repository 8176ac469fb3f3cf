// `pcl_elch`: PCL's ELCH closing the loops of a pose graph one at a time (optimizer_pcl.hpp).
#include <algorithm>
#include <chrono>
#include <numeric>

#include <pcl/point_types.h>
#include <pcl/registration/elch.h>

#include "mapfuse/core/timing.hpp"
#include "mapfuse/graph/optimizer_pcl.hpp"
#include "optimizer_index.hpp"

namespace mapfuse::graph {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Elch = pcl::registration::ELCH<pcl::PointXYZ>;

/// Splits the edges into a spanning forest (odometry edges first, then the others, each in graph
/// order) and the rest, the loops.
void splitTreeAndLoops(const detail::IndexedGraph& ig, std::vector<int>& tree,
                       std::vector<int>& loops) {
  std::vector<int> parent(ig.ids.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::vector<int> order(ig.edges.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_partition(order.begin(), order.end(),
                        [&](int n) { return ig.edges[n].edge->kind == EdgeKind::kOdometry; });
  for (int n : order) {
    const int a = find(ig.edges[n].i), b = find(ig.edges[n].j);
    if (a != b) {
      parent[a] = b;
      tree.push_back(n);
    } else {
      loops.push_back(n);
    }
  }
  // Close loops in the order a robot would have found them: by their later node.
  std::stable_sort(loops.begin(), loops.end(), [&](int x, int y) {
    return std::max(ig.edges[x].i, ig.edges[x].j) < std::max(ig.edges[y].i, ig.edges[y].j);
  });
}

}  // namespace

std::string PclElchParams::validate() const {
  if (passes < 1) return "passes must be >= 1";
  if (!(min_loop_correction_m >= 0)) return "min_loop_correction_m must be >= 0";
  return "";
}

void PclElchOptimizer::doOptimize(PoseGraph& graph, OptimizeResult& r) const {
  r.init = InitMode::kOdometry;
  const auto t0 = std::chrono::steady_clock::now();
  const detail::IndexedGraph ig = detail::indexGraph(graph);
  std::vector<Eigen::Isometry3d> T = detail::posesOf(graph, ig);
  const std::vector<Eigen::Isometry3d> T_input = T;
  std::vector<int> tree, loops;
  splitTreeAndLoops(ig, tree, loops);

  Elch elch;
  Elch::LoopGraphPtr lg = elch.getLoopGraph();
  for (std::size_t k = 0; k < ig.ids.size(); ++k) {
    const auto v = boost::add_vertex(*lg);
    (*lg)[v].cloud.reset(new Cloud);  // ELCH transforms the clouds; ours are empty
  }
  for (int n : tree) boost::add_edge(ig.edges[n].i, ig.edges[n].j, *lg);

  int closed = 0, skipped = 0;
  for (int pass = 0; pass < p_.passes; ++pass) {
    for (int n : loops) {
      const auto& e = ig.edges[n];
      // The later node is the loop's end; move it to where the edge puts it.
      const bool forward = e.j > e.i;
      const int start = forward ? e.i : e.j, end = forward ? e.j : e.i;
      const Eigen::Isometry3d T_end_wanted =
          forward ? T[e.i] * e.edge->T_from_to : T[e.j] * e.edge->T_from_to.inverse();
      if ((T_end_wanted.translation() - T[end].translation()).norm() < p_.min_loop_correction_m) {
        ++skipped;
        continue;
      }
      const Eigen::Isometry3d C = orthonormalized(T_end_wanted * T[end].inverse());
      elch.setLoopStart(static_cast<std::size_t>(start));
      elch.setLoopEnd(static_cast<std::size_t>(end));
      elch.setLoopTransform(C.matrix().cast<float>());
      elch.compute();  // also adds the edge start-end to the loop graph
      for (std::size_t k = 0; k < ig.ids.size(); ++k) {
        const Eigen::Isometry3d A((*lg)[k].transform.matrix().cast<double>());
        T[k] = orthonormalized(A * T[k]);
      }
      ++closed;
    }
  }
  // ELCH moves vertices anywhere in the graph; restore the gauge with one rigid motion per
  // component that brings its anchor back (nodes fixed beyond the first one are not honoured).
  std::vector<int> comp_anchor(ig.ids.size(), -1);
  {
    std::vector<int> parent(ig.ids.size());
    std::iota(parent.begin(), parent.end(), 0);
    auto find = [&](int x) {
      while (parent[x] != x) x = parent[x] = parent[parent[x]];
      return x;
    };
    for (const auto& e : ig.edges) parent[find(e.i)] = find(e.j);
    std::vector<int> first(ig.ids.size(), -1);
    for (std::size_t k = 0; k < ig.ids.size(); ++k)
      if (ig.anchor[k] && first[find(static_cast<int>(k))] < 0)
        first[find(static_cast<int>(k))] = static_cast<int>(k);
    for (std::size_t k = 0; k < ig.ids.size(); ++k)
      comp_anchor[k] = first[find(static_cast<int>(k))];
  }
  std::vector<Eigen::Isometry3d> G(ig.ids.size(), Eigen::Isometry3d::Identity());
  for (std::size_t k = 0; k < ig.ids.size(); ++k)
    if (static_cast<int>(k) == comp_anchor[k]) G[k] = T_input[k] * T[k].inverse();
  for (std::size_t k = 0; k < ig.ids.size(); ++k)
    T[k] = ig.anchor[k] ? T_input[k] : orthonormalized(G[comp_anchor[k]] * T[k]);
  detail::setPoses(graph, ig, T);

  r.iterations = closed;
  r.converged = true;
  r.termination = "closed " + std::to_string(closed) + " loops (" + std::to_string(skipped) +
                  " skipped) in " + std::to_string(p_.passes) + " pass(es)";
  r.solve_ms = msSince(t0);
}

}  // namespace mapfuse::graph
