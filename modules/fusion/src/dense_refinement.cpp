#include "mapfuse/fusion/dense_refinement.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <map>
#include <set>
#include <thread>

#include <Eigen/Eigenvalues>

#include "mapfuse/core/log.hpp"
#include "mapfuse/core/se3.hpp"
#include "mapfuse/core/timing.hpp"

namespace mapfuse::fusion {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

/// Runs task(i) for i in [0, n) on `threads` threads; each i is done exactly once, so results
/// written by index do not depend on the thread count.
template <class Task>
void parallelFor(std::size_t n, int threads, Task&& task) {
  const std::size_t t = std::max<std::size_t>(1, std::min<std::size_t>(threads, n));
  if (t <= 1) {
    for (std::size_t i = 0; i < n; ++i) task(i);
    return;
  }
  // A task that throws (a keyframe that cannot be decoded, no memory) must reach the caller, not
  // end the process: the first error by index is rethrown once every thread has joined.
  std::atomic<std::size_t> next{0};
  std::vector<std::exception_ptr> errors(n);
  std::vector<std::thread> pool;
  for (std::size_t k = 0; k < t; ++k)
    pool.emplace_back([&] {
      for (std::size_t i = next++; i < n; i = next++) try {
          task(i);
        } catch (...) {
          errors[i] = std::current_exception();
        }
    });
  for (auto& th : pool) th.join();
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
}

/// One keyframe of a group: its node, a sparse sample of its depth (camera frame) and what the
/// refiner prepared of it. Its images are read from the KeyframeImages when needed.
struct View {
  NodeId id;
  std::vector<Eigen::Vector3f> samples;
  RefinerFrame prepared;
};

std::vector<Eigen::Vector3f> depthSamples(const Frame& f, int step) {
  std::vector<Eigen::Vector3f> out;
  const DepthImage& d = f.depth;
  for (int v = step / 2; v < d.height(); v += step)
    for (int u = step / 2; u < d.width(); u += step) {
      const float z = d.at(u, v);
      if (z > 0.0f && std::isfinite(z))
        out.push_back(f.intrinsics.backProject(u, v, z).cast<float>());
    }
  return out;
}

/// Fraction of a's depth samples that b's frame sees at the same depth, with T_b_a at the fused
/// poses.
double seenFraction(const View& a, const Frame& b, const Eigen::Isometry3d& T_b_a, double tol) {
  if (a.samples.empty()) return 0.0;
  const Eigen::Matrix3f R = T_b_a.linear().cast<float>();
  const Eigen::Vector3f t = T_b_a.translation().cast<float>();
  const Intrinsics& K = b.intrinsics;
  const DepthImage& d = b.depth;
  std::size_t seen = 0;
  for (const Eigen::Vector3f& p : a.samples) {
    const Eigen::Vector3f q = R * p + t;
    if (q.z() <= 0.0f) continue;
    const int u = static_cast<int>(std::lround(K.fx * q.x() / q.z() + K.cx));
    const int v = static_cast<int>(std::lround(K.fy * q.y() / q.z() + K.cy));
    if (u < 0 || v < 0 || u >= d.width() || v >= d.height()) continue;
    const float z = d.at(u, v);
    if (z > 0.0f && std::abs(z - q.z()) <= tol) ++seen;
  }
  return static_cast<double>(seen) / static_cast<double>(a.samples.size());
}

struct Pair {
  std::size_t a = 0, b = 0;  ///< indices into the views; a's node is the edge's `from`
  double overlap = 0.0;
};

/// Pairs of one group's views with enough overlap at the current poses, most overlapping first,
/// each view in at most max_pairs_per_keyframe of them. The overlap of a pair reads both views'
/// depth; the pairs are gathered by the view whose depth is read, so each view's depth is
/// decoded once (one per thread at a time), not once per pair.
std::vector<Pair> choosePairs(const std::vector<View>& views, const PoseGraph& graph,
                              const std::set<std::pair<NodeId, NodeId>>& linked,
                              const KeyframeImages& images, const DenseRefinementParams& p) {
  const double cos_max = std::cos(p.max_angle_deg / kRadToDeg);
  struct Candidate {
    std::size_t i, j;
    Eigen::Isometry3d T_b_a;              ///< i's camera into j's
    double seen_ij = 0.0, seen_ji = 0.0;  ///< of i's samples seen by j, and of j's by i
  };
  std::vector<Candidate> candidates;
  std::vector<std::vector<std::size_t>> read_by(views.size());  ///< candidates reading a view
  for (std::size_t i = 0; i < views.size(); ++i)
    for (std::size_t j = i + 1; j < views.size(); ++j) {
      const NodeId &a = views[i].id, &b = views[j].id;
      if (a.robot == b.robot && (!p.within_robot || std::abs(a.index - b.index) < p.min_index_gap))
        continue;
      if (linked.count({a, b}) || linked.count({b, a})) continue;
      const Eigen::Isometry3d& Ta = graph.node(a).T_world_node;
      const Eigen::Isometry3d& Tb = graph.node(b).T_world_node;
      if ((Ta.translation() - Tb.translation()).norm() > p.max_distance_m) continue;
      if (Ta.linear().col(2).dot(Tb.linear().col(2)) < cos_max) continue;
      read_by[i].push_back(candidates.size());
      read_by[j].push_back(candidates.size());
      candidates.push_back({i, j, Tb.inverse() * Ta});
    }
  parallelFor(views.size(), p.threads, [&](std::size_t v) {
    if (read_by[v].empty()) return;
    const std::shared_ptr<const Frame> frame = images.frame(views[v].id, ImageNeed::kDepth);
    for (std::size_t c : read_by[v]) {
      Candidate& q = candidates[c];
      if (q.j == v)
        q.seen_ij = seenFraction(views[q.i], *frame, q.T_b_a, p.overlap_tolerance_m);
      else
        q.seen_ji = seenFraction(views[q.j], *frame, q.T_b_a.inverse(), p.overlap_tolerance_m);
    }
  });
  std::vector<Pair> all;
  for (const Candidate& q : candidates) {
    const double o = std::min(q.seen_ij, q.seen_ji);
    if (o >= p.min_overlap) all.push_back({q.i, q.j, o});
  }
  std::stable_sort(all.begin(), all.end(),
                   [](const Pair& x, const Pair& y) { return x.overlap > y.overlap; });
  std::vector<int> used(views.size(), 0);
  std::vector<Pair> chosen;
  for (const Pair& q : all)
    if (used[q.a] < p.max_pairs_per_keyframe && used[q.b] < p.max_pairs_per_keyframe) {
      ++used[q.a];
      ++used[q.b];
      chosen.push_back(q);
    }
  return chosen;
}

bool isUsableInformation(const Matrix6d& I) {
  if (!I.allFinite()) return false;
  const Eigen::SelfAdjointEigenSolver<Matrix6d> es(0.5 * (I + I.transpose()));
  return es.info() == Eigen::Success && es.eigenvalues().minCoeff() > 0.0;
}

}  // namespace

std::string DenseRefinementParams::validate() const {
  if (passes < 0) return "refine_passes must be >= 0";
  if (!(max_distance_m > 0.0) || !(max_angle_deg > 0.0))
    return "refine_max_distance_m and refine_max_angle_deg must be > 0";
  if (!(min_overlap >= 0.0 && min_overlap <= 1.0)) return "refine_min_overlap must be in [0, 1]";
  if (!(overlap_tolerance_m > 0.0)) return "refine_overlap_tolerance_m must be > 0";
  if (overlap_step_px < 1) return "refine_overlap_step_px must be >= 1";
  if (max_pairs_per_keyframe < 1) return "refine_max_pairs_per_keyframe must be >= 1";
  if (min_index_gap < 1) return "refine_min_index_gap must be >= 1";
  if (const std::string why = gate.validate(); !why.empty()) return "refine_gate." + why;
  if (!(residual_translation_m > 0.0) || !(residual_rotation_deg > 0.0))
    return "refine_residual_translation_m and refine_residual_rotation_deg must be > 0";
  if (threads < 1) return "refine_threads must be >= 1";
  if (robust_rounds < 0) return "refine_robust_rounds must be >= 0";
  if (!(robust_translation_m > 0.0) || !(robust_rotation_deg > 0.0))
    return "refine_robust_translation_m and refine_robust_rotation_deg must be > 0";
  return "";
}

namespace {

/// The views of each group (a robot alone gets its own group: its revisits pair up too).
std::vector<std::vector<View>> groupViews(const PoseGraph& graph,
                                          const std::vector<RobotGroup>& groups,
                                          const KeyframeImages& images) {
  std::vector<std::vector<View>> group_views;
  for (const RobotGroup& g : groups) {
    std::vector<View> views;
    for (int r : g.robots)
      for (std::int64_t index : images.withDepth(r)) {
        const NodeId id{r, index};
        if (graph.hasNode(id)) views.push_back({id, {}, {}});
      }
    group_views.push_back(std::move(views));
  }
  return group_views;
}

struct Job {
  const View* a;
  const View* b;
  Eigen::Isometry3d guess;  ///< the fused relative pose, the registration's seed
  RegistrationResult r;
};

/// Pass step 1: the overlapping pairs of every group at the current poses, both prepared.
std::vector<Job> chooseJobs(const std::vector<std::vector<View>>& group_views,
                            const PoseGraph& graph,
                            const std::set<std::pair<NodeId, NodeId>>& linked,
                            const KeyframeImages& images, const DenseRefinementParams& p,
                            RefinementStats& st) {
  std::vector<Job> jobs;
  std::size_t candidates = 0;
  for (const auto& views : group_views) {
    const std::vector<Pair> pairs = choosePairs(views, graph, linked, images, p);
    candidates += pairs.size();
    for (const Pair& q : pairs) {
      const View &a = views[q.a], &b = views[q.b];
      if (a.prepared.status() != RegistrationStatus::kOk ||
          b.prepared.status() != RegistrationStatus::kOk)
        continue;
      jobs.push_back(
          {&a, &b, graph.node(a.id).T_world_node.inverse() * graph.node(b.id).T_world_node, {}});
    }
  }
  st.candidates = candidates;
  return jobs;
}

/// Pass step 3: the registrations that pass the gate (refine_gate), as edges.
std::vector<PoseEdge> acceptedEdges(const std::vector<Job>& jobs, const DenseRefinementParams& p,
                                    RefinementStats& st) {
  std::vector<PoseEdge> added;
  for (const Job& j : jobs) {
    const GateCheck check = verifyRefinement(j.guess, j.r, p.gate);
    if (check.verdict == GateVerdict::kRefinerFailed || !isUsableInformation(j.r.information)) {
      ++st.not_converged;
      continue;
    }
    if (!check.accepted()) {
      ++(check.verdict == GateVerdict::kLowOverlap ? st.low_fitness : st.large_correction);
      continue;
    }
    PoseEdge e;
    e.from = j.a->id;
    e.to = j.b->id;
    e.T_from_to = orthonormalized(j.r.T_target_source);
    e.information = 0.5 * (j.r.information + j.r.information.transpose());
    e.kind = e.from.robot == e.to.robot ? EdgeKind::kLoopClosure : EdgeKind::kLink;
    added.push_back(e);
  }
  return added;
}

/// Pass step 4: the fusion's edges plus `added`, optimized; then robust re-weighting rounds and
/// the removal of edges still far from the optimum. Returns how many refinement edges stay.
std::size_t reoptimize(PoseGraph& graph, const std::vector<PoseEdge>& base_edges,
                       const std::vector<PoseEdge>& added, const graph::Optimizer& optimizer,
                       const DenseRefinementParams& p, RefinementStats& st,
                       graph::OptimizeResult& last) {
  auto rebuild = [&](const std::vector<PoseEdge>& extra) {
    graph.mutableEdges() = base_edges;
    for (const PoseEdge& e : extra) graph.addEdge(e);
  };
  rebuild(added);
  last = optimizer.optimize(graph);
  // Iteratively re-weighted least squares with Cauchy weights on the refinement edges only:
  // their errors are heavy-tailed (a few pairs converge a centimetre off) while their
  // information says a tenth of a millimetre for all of them.
  std::vector<PoseEdge> in_graph = added;  // as they are in the graph (weighted or not)
  for (int round = 0; round < p.robust_rounds && last.usable; ++round) {
    in_graph = added;
    for (PoseEdge& e : in_graph) {
      const Vector6d r =
          edgeResidual(e, graph.node(e.from).T_world_node, graph.node(e.to).T_world_node);
      const double ut = r.head<3>().norm() / p.robust_translation_m;
      const double ur = r.tail<3>().norm() * kRadToDeg / p.robust_rotation_deg;
      e.information *= 1.0 / (1.0 + ut * ut + ur * ur);
    }
    rebuild(in_graph);
    last = optimizer.optimize(graph);
  }
  // A registration that converged to a wrong surface strains its neighbours less than it is
  // strained itself: drop the edges still far from the optimum, optimize once more.
  std::vector<PoseEdge> kept;
  for (const PoseEdge& e : in_graph) {
    const Vector6d r =
        edgeResidual(e, graph.node(e.from).T_world_node, graph.node(e.to).T_world_node);
    if (r.head<3>().norm() > p.residual_translation_m ||
        r.tail<3>().norm() * kRadToDeg > p.residual_rotation_deg)
      ++st.large_residual;
    else
      kept.push_back(e);
  }
  if (kept.size() != in_graph.size()) {
    rebuild(kept);
    last = optimizer.optimize(graph);
  }
  return kept.size();
}

}  // namespace

RefinementStats refineDense(PoseGraph& graph, const std::vector<RobotGroup>& groups,
                            const std::vector<RobotMap>& robots, const Refiner& refiner,
                            const graph::Optimizer& optimizer, const DenseRefinementParams& p,
                            graph::OptimizeResult& last) {
  return refineDense(graph, groups, MapImages(robots), refiner, optimizer, p, last);
}

RefinementStats refineDense(PoseGraph& graph, const std::vector<RobotGroup>& groups,
                            const KeyframeImages& images, const Refiner& refiner,
                            const graph::Optimizer& optimizer, const DenseRefinementParams& p,
                            graph::OptimizeResult& last) {
  RefinementStats st;
  if (p.passes < 1) return st;
  std::vector<std::vector<View>> group_views = groupViews(graph, groups, images);
  std::vector<View*> flat;
  for (auto& views : group_views)
    for (View& v : views) flat.push_back(&v);
  {
    // Each keyframe decoded once, its samples and the refiner's data kept, its images let go.
    const auto start = std::chrono::steady_clock::now();
    parallelFor(flat.size(), p.threads, [&](std::size_t i) {
      const std::shared_ptr<const Frame> frame = images.frame(flat[i]->id, ImageNeed::kAll);
      flat[i]->samples = depthSamples(*frame, p.overlap_step_px);
      flat[i]->prepared = refiner.prepare(*frame);
    });
    st.prepare_ms = msSince(start);
  }
  st.keyframes = flat.size();

  // The fusion's own edges stay; each pass replaces the previous pass's refinement edges.
  const std::vector<PoseEdge> base_edges = graph.edges();
  std::set<std::pair<NodeId, NodeId>> linked;
  for (const PoseEdge& e : base_edges) linked.insert({e.from, e.to});

  for (int pass = 0; pass < p.passes; ++pass) {
    auto start = std::chrono::steady_clock::now();
    std::vector<Job> jobs = chooseJobs(group_views, graph, linked, images, p, st);
    st.pairs_ms += msSince(start);

    start = std::chrono::steady_clock::now();
    parallelFor(jobs.size(), p.threads, [&](std::size_t i) {
      jobs[i].r = refiner.refine(jobs[i].a->prepared, jobs[i].b->prepared, jobs[i].guess);
    });
    st.register_ms += msSince(start);
    st.tried += jobs.size();

    const std::vector<PoseEdge> added = acceptedEdges(jobs, p, st);
    start = std::chrono::steady_clock::now();
    st.accepted = reoptimize(graph, base_edges, added, optimizer, p, st, last);
    st.optimize_ms += msSince(start);
    st.passes = pass + 1;
    logger().info(
        "fuser refinement pass {}: {} keyframes, {} pairs registered, {} edges kept (chi2 {:.6g})",
        pass + 1, flat.size(), jobs.size(), st.accepted, last.final_cost.chi2);
    if (!last.usable) {
      logger().warn("fuser refinement: optimization not usable: {}", last.reason);
      break;
    }
  }
  return st;
}

}  // namespace mapfuse::fusion
