// `pcl_lum`: PCL's LUM driven by synthetic correspondences (see optimizer_pcl.hpp for the idea).
#include <chrono>
#include <map>

#include <pcl/common/eigen.h>
#include <pcl/point_types.h>
#include <pcl/registration/lum.h>

#include "mapfuse/core/timing.hpp"
#include "mapfuse/graph/optimizer_init.hpp"
#include "mapfuse/graph/optimizer_pcl.hpp"
#include "optimizer_index.hpp"

namespace mapfuse::graph {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Lum = pcl::registration::LUM<pcl::PointXYZ>;

Eigen::Vector6f lumPose(const Eigen::Isometry3d& T) {
  Eigen::Vector6f p;
  pcl::getTranslationAndEulerAngles(Eigen::Affine3f(T.matrix().cast<float>()), p(0), p(1), p(2),
                                    p(3), p(4), p(5));
  return p;
}

Eigen::Isometry3d fromLumPose(const Eigen::Vector6f& p) {
  const Eigen::Affine3f A = pcl::getTransformation(p(0), p(1), p(2), p(3), p(4), p(5));
  return orthonormalized(Eigen::Isometry3d(A.matrix().cast<double>()));
}

/// Six point pairs that make LUM reproduce T_st with the edge's mean information (header comment):
/// target points q = ±a e_k in t's frame, source points T_st (1+ε) q in s's frame, with
/// ε a = 1/sqrt(ω_t) (translation information 6/s² = ω_t) and a² = 1.5 ω_R/ω_t
/// (rotation information 4a²/s² = ω_R).
void addSyntheticPairs(const Eigen::Isometry3d& T_st, const Matrix6d& information, Cloud& source,
                       Cloud& target, pcl::Correspondences& corrs) {
  const double w_t = std::max(information.topLeftCorner<3, 3>().trace() / 3.0, 1e-12);
  const double w_r = std::max(information.bottomRightCorner<3, 3>().trace() / 3.0, 1e-12);
  const double a = std::sqrt(1.5 * w_r / w_t);
  const double eps = 1.0 / (std::sqrt(w_t) * a);
  for (int axis = 0; axis < 3; ++axis)
    for (double sign : {-1.0, 1.0}) {
      Eigen::Vector3d q = Eigen::Vector3d::Zero();
      q(axis) = sign * a;
      const Eigen::Vector3d s = T_st * ((1.0 + eps) * q);
      corrs.emplace_back(static_cast<int>(source.size()), static_cast<int>(target.size()), 0.0f);
      source.push_back(pcl::PointXYZ(static_cast<float>(s.x()), static_cast<float>(s.y()),
                                     static_cast<float>(s.z())));
      target.push_back(pcl::PointXYZ(static_cast<float>(q.x()), static_cast<float>(q.y()),
                                     static_cast<float>(q.z())));
    }
}

/// Why LUM cannot solve this graph, "" when it can.
std::string lumRefusal(const detail::IndexedGraph& ig, int max_nodes) {
  const int n = static_cast<int>(ig.ids.size());
  if (n > max_nodes)
    return "graph has " + std::to_string(n) + " nodes, more than max_nodes " +
           std::to_string(max_nodes) + " (LUM solves a dense 6(n-1) system)";
  if (ig.anchorCount() != 1)
    return "LUM holds exactly one node fixed; this graph has " + std::to_string(ig.anchorCount()) +
           " fixed nodes or components (use the ceres optimizer)";
  return "";
}

/// LUM vertex 0 is the reference at the origin (the anchor node); the others follow in node
/// order.
struct LumVertices {
  int anchor = 0;
  std::vector<int> vertex;   // node index -> LUM vertex
  std::vector<int> node_of;  // LUM vertex -> node index
};

LumVertices lumVertices(const detail::IndexedGraph& ig) {
  const int n = static_cast<int>(ig.ids.size());
  LumVertices lv;
  while (!ig.anchor[lv.anchor]) ++lv.anchor;
  lv.vertex.resize(n);
  lv.node_of.resize(n);
  lv.vertex[lv.anchor] = 0;
  lv.node_of[0] = lv.anchor;
  for (int k = 0, v = 1; k < n; ++k)
    if (k != lv.anchor) {
      lv.vertex[k] = v;
      lv.node_of[v++] = k;
    }
  return lv;
}

/// The clouds (poses relative to the anchor) and the synthetic correspondences of every edge.
void loadLum(const detail::IndexedGraph& ig, const LumVertices& lv,
             const std::vector<Eigen::Isometry3d>& T, Lum& lum) {
  const int n = static_cast<int>(ig.ids.size());
  const Eigen::Isometry3d T_anchor_inv = T[lv.anchor].inverse();
  std::vector<Cloud::Ptr> clouds(n);
  for (auto& c : clouds) c.reset(new Cloud);
  // One LUM edge per unordered vertex pair (LUM keeps one); parallel edges share its pairs.
  std::map<std::pair<int, int>, pcl::CorrespondencesPtr> pairs;
  for (const auto& e : ig.edges) {
    int s = lv.vertex[e.i], t = lv.vertex[e.j];
    Eigen::Isometry3d T_st = e.edge->T_from_to;
    if (s > t) {
      std::swap(s, t);
      T_st = T_st.inverse();
    }
    auto& corrs = pairs[{s, t}];
    if (!corrs) corrs.reset(new pcl::Correspondences);
    addSyntheticPairs(T_st, e.edge->information, *clouds[s], *clouds[t], *corrs);
  }
  for (int v = 0; v < n; ++v)
    lum.addPointCloud(clouds[v], v == 0 ? Eigen::Vector6f::Zero().eval()
                                        : lumPose(T_anchor_inv * T[lv.node_of[v]]));
  for (const auto& [st, corrs] : pairs) lum.setCorrespondences(st.first, st.second, corrs);
  lum.setMaxIterations(1);
  lum.setConvergenceThreshold(0.0f);
}

// Our own loop, one LUM iteration at a time, to count iterations, test convergence and guard
// the step: PCL's 6D incidence correction (lum.hpp, incidenceCorrection) is only exact for small
// angles, and with large yaw combined with roll/pitch a full LUM step can increase the error or
// diverge. A step that raises chi2 is halved (in LUM's Euler coordinates) up to 6 times; if none
// helps, we stop (returns true).
template <class Write>
bool iterateGuarded(Lum& lum, int n, const Write& write, const PoseGraph& graph,
                    const PclLumParams& p, OptimizeResult& r) {
  PoseGraph trial = graph;
  double cost = trial.chi2();
  for (r.iterations = 0; r.iterations < p.max_iterations;) {
    std::vector<Eigen::Vector6f> before(n);
    for (int v = 1; v < n; ++v) before[v] = lum.getPose(v);
    lum.compute();
    ++r.iterations;
    std::vector<Eigen::Vector6f> step(n, Eigen::Vector6f::Zero());
    for (int v = 1; v < n; ++v) step[v] = lum.getPose(v) - before[v];
    bool accepted = false;
    for (int halving = 0; halving <= 6 && !accepted; ++halving) {
      const float scale = 1.0f / static_cast<float>(1 << halving);
      for (int v = 1; v < n; ++v) lum.setPose(v, before[v] + scale * step[v]);
      write(trial);
      const double c = trial.chi2();
      if (std::isfinite(c) && c <= cost) {
        cost = c;
        accepted = true;
      }
    }
    if (!accepted) {
      for (int v = 1; v < n; ++v) lum.setPose(v, before[v]);
      return true;
    }
    double sum = 0.0;
    for (int v = 1; v < n; ++v) sum += (lum.getPose(v) - before[v]).norm();
    if (sum <= p.convergence_threshold * (n - 1)) {
      r.converged = true;
      break;
    }
  }
  return false;
}

}  // namespace

std::string PclLumParams::validate() const {
  if (max_iterations < 1) return "max_iterations must be >= 1";
  if (!(convergence_threshold >= 0)) return "convergence_threshold must be >= 0";
  if (max_nodes < 2) return "max_nodes must be >= 2";
  return "";
}

void PclLumOptimizer::doOptimize(PoseGraph& graph, OptimizeResult& r) const {
  auto t0 = std::chrono::steady_clock::now();
  const InitResult init = initialisePoses(graph, p_.init);
  r.init = init.ok ? init.mode : InitMode::kOdometry;
  if (!init.ok) r.termination = "initialisation failed (" + init.message + "). ";
  r.after_init = evaluateCost(graph);
  r.init_ms = msSince(t0);

  t0 = std::chrono::steady_clock::now();
  const detail::IndexedGraph ig = detail::indexGraph(graph);
  if (const std::string why = lumRefusal(ig, p_.max_nodes); !why.empty()) {
    r.solver_failed = true;
    r.termination += why;
    return;
  }
  const int n = static_cast<int>(ig.ids.size());
  const LumVertices lv = lumVertices(ig);
  const std::vector<Eigen::Isometry3d> T = detail::posesOf(graph, ig);
  Lum lum;
  loadLum(ig, lv, T, lum);
  auto write = [&](PoseGraph& g) {
    for (int v = 1; v < n; ++v)
      g.node(ig.ids[lv.node_of[v]]).T_world_node = T[lv.anchor] * fromLumPose(lum.getPose(v));
  };
  const bool stalled = iterateGuarded(lum, n, write, graph, p_, r);
  write(graph);
  r.termination += r.converged ? "LUM pose updates below convergence_threshold"
                   : stalled   ? "LUM step no longer reduces the error (stopped)"
                               : "LUM reached max_iterations";
  r.solve_ms = msSince(t0);
}

}  // namespace mapfuse::graph
