#pragma once
// Trajectory accuracy against ground truth (Sturm et al., "A Benchmark for the Evaluation of RGB-D
// SLAM Systems", IROS 2012, §VI): association by timestamp, alignment, absolute trajectory error
// (ATE) and relative pose error (RPE). Works on core Trajectory values; reading files is io's job.
// See docs/evaluation.md for the definitions and the JSON schema.
#include <cstddef>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "mapfuse/core/trajectory.hpp"
#include "mapfuse/eval/alignment.hpp"
#include "mapfuse/eval/stats.hpp"

namespace mapfuse::eval {

struct AssociationOptions {
  /// Pairs whose timestamps differ by more than this are not matched (TUM associate.py default).
  double max_time_diff_s = 0.02;
  /// Added to every estimate timestamp before matching (a known clock offset).
  double est_time_offset_s = 0.0;
  /// Names used in error messages (the CLI passes the file paths).
  std::string gt_name = "ground truth";
  std::string est_name = "estimate";
};

/// One matched pair: indices into the two input trajectories.
struct MatchedPair {
  std::size_t gt_index = 0;
  std::size_t est_index = 0;
  double time_diff_s = 0.0;  ///< est timestamp (+ offset) - gt timestamp
};

/// Nearest-neighbour, one-to-one association like TUM's associate.py: every candidate pair within
/// the tolerance is considered in order of increasing |time difference| and kept when neither pose
/// is used yet. The result is sorted by ground-truth timestamp. Inputs need not be sorted.
/// Returns an empty vector when nothing matches (ATE/RPE turn that into an InputError).
std::vector<MatchedPair> associate(const Trajectory& gt, const Trajectory& est,
                                   const AssociationOptions& options = {});

struct AteOptions {
  AssociationOptions association;
  Alignment alignment = Alignment::kSE3;
};

struct AteResult {
  Alignment alignment = Alignment::kSE3;
  double max_time_diff_s = 0.0;
  std::size_t gt_poses = 0;
  std::size_t est_poses = 0;
  std::size_t matched = 0;
  SimilarityTransform transform;  ///< applied to the estimate (identity for kNone)
  ErrorStats translation_m;       ///< |p_gt - align(p_est)|
  ErrorStats rotation_deg;        ///< angle of R_gt^T * R_align * R_est
  /// Per matched pair, in ground-truth time order (not written to JSON).
  std::vector<double> timestamps_s;
  std::vector<double> translation_errors_m;
};

/// Absolute trajectory error. Throws InputError when a trajectory is empty or has a non-finite
/// pose, when no pair matches within the tolerance (naming both inputs and the tolerance), or when
/// fewer than 3 pairs match for kSE3/kSim3.
AteResult computeAte(const Trajectory& gt, const Trajectory& est, const AteOptions& options = {});

/// What the RPE delta counts.
enum class DeltaUnit {
  kFrames,   ///< matched pairs i -> i + delta
  kSeconds,  ///< i -> first j with t_j - t_i >= delta (ground-truth time)
  kMetres,   ///< i -> first j whose ground-truth path length from i is >= delta
};
/// "frames", "seconds", "metres".
const char* deltaUnitName(DeltaUnit u);
/// Parses a name above (also "f", "s", "m", "meters"); throws ConfigError listing them.
DeltaUnit deltaUnitFromName(const std::string& name);

struct RpeOptions {
  AssociationOptions association;
  double delta = 1.0;
  DeltaUnit delta_unit = DeltaUnit::kFrames;
  /// RPE is invariant to a rigid alignment; kSim3 corrects the estimate's scale first.
  Alignment alignment = Alignment::kNone;
};

struct RpeResult {
  double delta = 1.0;
  DeltaUnit delta_unit = DeltaUnit::kFrames;
  Alignment alignment = Alignment::kNone;
  double max_time_diff_s = 0.0;
  std::size_t gt_poses = 0;
  std::size_t est_poses = 0;
  std::size_t matched = 0;
  SimilarityTransform transform;
  ErrorStats translation_m;  ///< |trans(E_ij)|, E_ij = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j)
  ErrorStats rotation_deg;   ///< angle(E_ij) in degrees
};

/// Relative pose error over the matched pairs. Throws InputError as computeAte does, when delta is
/// not positive (or not an integer for frames), or when no pair is `delta` apart.
RpeResult computeRpe(const Trajectory& gt, const Trajectory& est, const RpeOptions& options = {});

void to_json(nlohmann::json& j, const SimilarityTransform& t);
void to_json(nlohmann::json& j, const AteResult& r);
void to_json(nlohmann::json& j, const RpeResult& r);

}  // namespace mapfuse::eval
