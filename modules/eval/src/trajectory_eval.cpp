#include "mapfuse/eval/trajectory_eval.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <tuple>

#include <nlohmann/json.hpp>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/se3.hpp"

namespace mapfuse::eval {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
// Timestamps such as 1305031102.175304 carry ~1e-7 s of rounding in a double; a pair exactly at
// the tolerance must not depend on it.
constexpr double kToleranceSlackS = 1e-9;

void requireUsable(const Trajectory& t, const std::string& name) {
  if (t.empty()) throw InputError(name + " has no poses");
  for (std::size_t i = 0; i < t.size(); ++i) {
    const auto& p = t[i];
    if (!std::isfinite(p.timestamp_s) || !p.T_world_camera.matrix().allFinite()) {
      throw InputError(name + ": pose " + std::to_string(i) +
                       " (t=" + std::to_string(p.timestamp_s) + ") is not finite");
    }
  }
}

std::string timeSpan(const Trajectory& t, double offset) {
  const auto [lo, hi] = std::minmax_element(
      t.begin(), t.end(),
      [](const StampedPose& a, const StampedPose& b) { return a.timestamp_s < b.timestamp_s; });
  std::ostringstream s;
  s.precision(15);
  s << "[" << lo->timestamp_s + offset << ", " << hi->timestamp_s + offset << "] s";
  return s.str();
}

/// Associates and checks what every metric needs; throws the InputErrors documented in the header.
std::vector<MatchedPair> matchOrThrow(const Trajectory& gt, const Trajectory& est,
                                      const AssociationOptions& o, Alignment alignment) {
  if (!(o.max_time_diff_s >= 0.0)) {
    throw InputError("max time difference must be >= 0 s, got " +
                     std::to_string(o.max_time_diff_s));
  }
  requireUsable(gt, o.gt_name);
  requireUsable(est, o.est_name);
  auto pairs = associate(gt, est, o);
  if (pairs.empty()) {
    std::ostringstream msg;
    msg << "no timestamps of " << o.est_name << " (" << est.size() << " poses, "
        << timeSpan(est, o.est_time_offset_s) << ") match " << o.gt_name << " (" << gt.size()
        << " poses, " << timeSpan(gt, 0.0) << ") within " << o.max_time_diff_s
        << " s; check the files, the time tolerance or the clock offset";
    throw InputError(msg.str());
  }
  if (alignment != Alignment::kNone && pairs.size() < 3) {
    throw InputError(std::string(alignmentName(alignment)) +
                     " alignment needs at least 3 matched poses, but only " +
                     std::to_string(pairs.size()) + " of " + o.est_name + " match " + o.gt_name +
                     " within " + std::to_string(o.max_time_diff_s) + " s");
  }
  return pairs;
}

SimilarityTransform alignPairs(const Trajectory& gt, const Trajectory& est,
                               const std::vector<MatchedPair>& pairs, Alignment mode) {
  std::vector<Eigen::Vector3d> p_est, p_gt;
  p_est.reserve(pairs.size());
  p_gt.reserve(pairs.size());
  for (const auto& m : pairs) {
    p_est.emplace_back(est[m.est_index].T_world_camera.translation());
    p_gt.emplace_back(gt[m.gt_index].T_world_camera.translation());
  }
  return umeyamaAlignment(p_est, p_gt, mode);
}

/// Index pairs (i, j), i < j, into the matched sequence that are `delta` apart.
std::vector<std::pair<std::size_t, std::size_t>> deltaPairs(const std::vector<double>& times,
                                                            const std::vector<double>& path_m,
                                                            double delta, DeltaUnit unit) {
  std::vector<std::pair<std::size_t, std::size_t>> out;
  const std::size_t n = times.size();
  if (unit == DeltaUnit::kFrames) {
    const auto step = static_cast<std::size_t>(delta);
    for (std::size_t i = 0; i + step < n; ++i) out.emplace_back(i, i + step);
    return out;
  }
  const std::vector<double>& key = unit == DeltaUnit::kSeconds ? times : path_m;
  std::size_t j = 0;  // key is non-decreasing, so j only moves forward
  for (std::size_t i = 0; i < n; ++i) {
    j = std::max(j, i + 1);
    while (j < n && key[j] - key[i] < delta) ++j;
    if (j >= n) break;
    out.emplace_back(i, j);
  }
  return out;
}

}  // namespace

std::vector<MatchedPair> associate(const Trajectory& gt, const Trajectory& est,
                                   const AssociationOptions& o) {
  std::vector<std::size_t> gt_order(gt.size());
  std::iota(gt_order.begin(), gt_order.end(), 0);
  std::stable_sort(gt_order.begin(), gt_order.end(), [&](std::size_t a, std::size_t b) {
    return gt[a].timestamp_s < gt[b].timestamp_s;
  });
  const double tol = o.max_time_diff_s + kToleranceSlackS;

  // Every candidate pair within the tolerance, then greedy by |dt| (associate.py's rule).
  struct Candidate {
    double abs_dt;
    std::size_t gt, est;
    double dt;
  };
  std::vector<Candidate> candidates;
  for (std::size_t e = 0; e < est.size(); ++e) {
    const double t = est[e].timestamp_s + o.est_time_offset_s;
    auto it = std::lower_bound(gt_order.begin(), gt_order.end(), t - tol,
                               [&](std::size_t g, double v) { return gt[g].timestamp_s < v; });
    for (; it != gt_order.end() && gt[*it].timestamp_s <= t + tol; ++it) {
      const double dt = t - gt[*it].timestamp_s;
      if (std::abs(dt) <= tol) candidates.push_back({std::abs(dt), *it, e, dt});
    }
  }
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    return std::tie(a.abs_dt, a.gt, a.est) < std::tie(b.abs_dt, b.gt, b.est);
  });
  std::vector<bool> gt_used(gt.size(), false), est_used(est.size(), false);
  std::vector<MatchedPair> pairs;
  for (const auto& c : candidates) {
    if (gt_used[c.gt] || est_used[c.est]) continue;
    gt_used[c.gt] = est_used[c.est] = true;
    pairs.push_back({c.gt, c.est, c.dt});
  }
  std::sort(pairs.begin(), pairs.end(), [&](const MatchedPair& a, const MatchedPair& b) {
    return std::make_tuple(gt[a.gt_index].timestamp_s, a.gt_index) <
           std::make_tuple(gt[b.gt_index].timestamp_s, b.gt_index);
  });
  return pairs;
}

AteResult computeAte(const Trajectory& gt, const Trajectory& est, const AteOptions& options) {
  const auto pairs = matchOrThrow(gt, est, options.association, options.alignment);
  AteResult r;
  r.alignment = options.alignment;
  r.max_time_diff_s = options.association.max_time_diff_s;
  r.gt_poses = gt.size();
  r.est_poses = est.size();
  r.matched = pairs.size();
  r.transform = alignPairs(gt, est, pairs, options.alignment);

  std::vector<double> rot_deg;
  r.timestamps_s.reserve(pairs.size());
  r.translation_errors_m.reserve(pairs.size());
  rot_deg.reserve(pairs.size());
  for (const auto& m : pairs) {
    const Eigen::Isometry3d& T_gt = gt[m.gt_index].T_world_camera;
    const Eigen::Isometry3d T_est = r.transform.apply(est[m.est_index].T_world_camera);
    r.timestamps_s.push_back(gt[m.gt_index].timestamp_s);
    r.translation_errors_m.push_back((T_gt.translation() - T_est.translation()).norm());
    rot_deg.push_back(rotationAngle(T_gt.inverse() * T_est) * kRadToDeg);
  }
  r.translation_m = computeErrorStats(r.translation_errors_m);
  r.rotation_deg = computeErrorStats(std::move(rot_deg));
  return r;
}

const char* deltaUnitName(DeltaUnit u) {
  switch (u) {
    case DeltaUnit::kFrames:
      return "frames";
    case DeltaUnit::kSeconds:
      return "seconds";
    case DeltaUnit::kMetres:
      return "metres";
  }
  return "?";
}

DeltaUnit deltaUnitFromName(const std::string& name) {
  if (name == "frames" || name == "f") return DeltaUnit::kFrames;
  if (name == "seconds" || name == "s") return DeltaUnit::kSeconds;
  if (name == "metres" || name == "meters" || name == "m") return DeltaUnit::kMetres;
  throw ConfigError("unknown RPE delta unit '" + name + "' (valid: frames, seconds, metres)");
}

RpeResult computeRpe(const Trajectory& gt, const Trajectory& est, const RpeOptions& options) {
  const bool frames = options.delta_unit == DeltaUnit::kFrames;
  if (!(options.delta > 0.0) || (frames && options.delta != std::floor(options.delta))) {
    throw InputError("RPE delta must be " +
                     std::string(frames ? "a positive whole number of frames" : "> 0") + ", got " +
                     std::to_string(options.delta));
  }
  const auto pairs = matchOrThrow(gt, est, options.association, options.alignment);
  RpeResult r;
  r.delta = options.delta;
  r.delta_unit = options.delta_unit;
  r.alignment = options.alignment;
  r.max_time_diff_s = options.association.max_time_diff_s;
  r.gt_poses = gt.size();
  r.est_poses = est.size();
  r.matched = pairs.size();
  r.transform = alignPairs(gt, est, pairs, options.alignment);

  std::vector<Eigen::Isometry3d> Q, P;  // ground truth and (aligned) estimate, matched order
  std::vector<double> times, path_m;
  Q.reserve(pairs.size());
  P.reserve(pairs.size());
  for (const auto& m : pairs) {
    Q.push_back(gt[m.gt_index].T_world_camera);
    P.push_back(r.transform.apply(est[m.est_index].T_world_camera));
    times.push_back(gt[m.gt_index].timestamp_s);
    path_m.push_back(path_m.empty()
                         ? 0.0
                         : path_m.back() +
                               (Q.back().translation() - Q[Q.size() - 2].translation()).norm());
  }
  std::vector<double> trans, rot;
  for (const auto& [i, j] : deltaPairs(times, path_m, options.delta, options.delta_unit)) {
    // Sturm et al. 2012, eq. 1: E_ij = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j).
    const Eigen::Isometry3d E = (Q[i].inverse() * Q[j]).inverse() * (P[i].inverse() * P[j]);
    trans.push_back(E.translation().norm());
    rot.push_back(rotationAngle(E) * kRadToDeg);
  }
  if (trans.empty()) {
    std::ostringstream msg;
    msg << "RPE: no two of the " << pairs.size() << " matched poses of "
        << options.association.est_name << " are " << options.delta << " "
        << deltaUnitName(options.delta_unit) << " apart; use a smaller delta";
    throw InputError(msg.str());
  }
  r.translation_m = computeErrorStats(std::move(trans));
  r.rotation_deg = computeErrorStats(std::move(rot));
  return r;
}

void to_json(nlohmann::json& j, const SimilarityTransform& t) {
  j = nlohmann::json{{"scale", t.scale}, {"T_gt_est", toRowMajor(t.T_gt_est)}};
}

namespace {

/// The fields ATE and RPE results share, under the same names.
template <class Result>
nlohmann::json resultJson(const char* metric, const Result& r) {
  return nlohmann::json{{"metric", metric},
                        {"alignment", alignmentName(r.alignment)},
                        {"max_time_diff_s", r.max_time_diff_s},
                        {"gt_poses", r.gt_poses},
                        {"est_poses", r.est_poses},
                        {"matched", r.matched},
                        {"translation_m", r.translation_m},
                        {"rotation_deg", r.rotation_deg},
                        {"transform", r.transform}};
}

}  // namespace

void to_json(nlohmann::json& j, const AteResult& r) {
  j = resultJson("ate", r);
}

void to_json(nlohmann::json& j, const RpeResult& r) {
  j = resultJson("rpe", r);
  j["delta"] = r.delta;
  j["delta_unit"] = deltaUnitName(r.delta_unit);
}

}  // namespace mapfuse::eval
