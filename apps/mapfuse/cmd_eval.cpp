// `mapfuse eval <metric>`: accuracy of results against ground truth. Each metric is one function
// that adds a sub-command of `eval` (ate and rpe here; detection and map metrics add theirs the
// same way).
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "mapfuse/eval/report.hpp"
#include "mapfuse/eval/trajectory_eval.hpp"
#include "mapfuse/io/trajectory_io.hpp"
#include "mapfuse/pipeline/ate_plot.hpp"

namespace mapfuse::cli {
namespace {

/// What every trajectory metric reads from the command line.
struct TrajectoryArgs {
  std::string gt_path;
  std::string est_path;
  double max_time_diff_s = 0.02;
  double est_time_offset_s = 0.0;
  std::string alignment;
  JsonOption json;  ///< --json [FILE]

  eval::AssociationOptions association() const {
    eval::AssociationOptions o;
    o.max_time_diff_s = max_time_diff_s;
    o.est_time_offset_s = est_time_offset_s;
    o.gt_name = gt_path;
    o.est_name = est_path;
    return o;
  }
};

void addTrajectoryOptions(CLI::App& cmd, TrajectoryArgs& args) {
  cmd.add_option("--gt", args.gt_path, "Ground-truth trajectory (TUM format)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd.add_option("--est", args.est_path, "Estimated trajectory (TUM format)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd.add_option("--align", args.alignment, "Alignment of the estimate to the ground truth")
      ->check(CLI::IsMember({"none", "se3", "sim3"}))
      ->capture_default_str();
  cmd.add_option("--max-time-diff", args.max_time_diff_s,
                 "Largest timestamp difference of a matched pair, seconds")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd.add_option("--est-time-offset", args.est_time_offset_s,
                 "Seconds added to every estimated timestamp before matching")
      ->capture_default_str();
  args.json.add(cmd);
}

/// `text` left-aligned in a column of `width` characters (at least one space after it).
std::string column(const std::string& text, std::size_t width) {
  return text + std::string(text.size() < width ? width - text.size() : 1, ' ');
}

/// The readable table: one row per statistic, translation and rotation side by side.
std::string statsTable(const eval::ErrorStats& t, const eval::ErrorStats& r) {
  std::ostringstream s;
  s << "  " << column("", 11) << column("translation [m]", 18) << "rotation [deg]\n";
  const auto row = [&](const char* name, double a, double b) {
    s << "  " << column(name, 11) << column(fixed(a, 6), 18) << fixed(b, 4) << "\n";
  };
  row("rmse", t.rmse, r.rmse);
  row("mean", t.mean, r.mean);
  row("median", t.median, r.median);
  row("std", t.stddev, r.stddev);
  row("min", t.min, r.min);
  row("max", t.max, r.max);
  return s.str();
}

std::string alignmentLine(eval::Alignment a, const eval::SimilarityTransform& T) {
  std::string line = std::string("  alignment  ") + eval::alignmentName(a);
  if (a == eval::Alignment::kSim3) line += " (scale " + fixed(T.scale, 6) + ")";
  return line + "\n";
}

/// Table to stdout (unless JSON goes there), JSON to stdout or atomically to a file.
void emit(const TrajectoryArgs& args, nlohmann::json j, const std::string& table) {
  j["gt"] = args.gt_path;
  j["est"] = args.est_path;
  args.json.emit(j.dump(2) + "\n", table);
}

void add_eval_ate(CLI::App& eval_cmd, Context& /*ctx*/) {
  auto args = std::make_shared<TrajectoryArgs>();
  args->alignment = "se3";
  auto* cmd = eval_cmd.add_subcommand(
      "ate", "Absolute trajectory error: RMSE of positions after alignment (TUM RGB-D benchmark)");
  addTrajectoryOptions(*cmd, *args);
  auto png = std::make_shared<std::string>();
  cmd->add_option("--png", *png,
                  "Also write a top-down plot: the aligned estimate coloured by its error over "
                  "the ground truth, the ATE in the title");
  cmd->callback([args, png] {
    eval::AteOptions o;
    o.association = args->association();
    o.alignment = eval::alignmentFromName(args->alignment);
    const Trajectory gt = io::readTumTrajectory(args->gt_path);
    const Trajectory est = io::readTumTrajectory(args->est_path);
    const auto r = eval::computeAte(gt, est, o);
    if (!png->empty())
      writeAtePlot(gt, est, o, r, std::filesystem::path(args->est_path).filename().string(), *png);
    std::ostringstream t;
    t << "ATE  " << args->est_path << "  vs  " << args->gt_path << "\n"
      << alignmentLine(r.alignment, r.transform) << "  matched    " << r.matched << " pairs ("
      << r.est_poses << " estimated, " << r.gt_poses << " ground-truth poses, max dt "
      << r.max_time_diff_s << " s)\n"
      << statsTable(r.translation_m, r.rotation_deg);
    if (!png->empty()) t << "  plot       " << *png << "\n";
    emit(*args, r, t.str());
  });
}

void add_eval_rpe(CLI::App& eval_cmd, Context& /*ctx*/) {
  auto args = std::make_shared<TrajectoryArgs>();
  args->alignment = "none";
  auto delta = std::make_shared<double>(1.0);
  auto unit = std::make_shared<std::string>("frames");
  auto* cmd = eval_cmd.add_subcommand(
      "rpe", "Relative pose error over a fixed delta: drift per frame, second or metre");
  addTrajectoryOptions(*cmd, *args);
  cmd->add_option("--delta", *delta, "Distance between the two poses of a pair, in --delta-unit")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--delta-unit", *unit, "What --delta counts")
      ->check(CLI::IsMember({"frames", "seconds", "metres"}))
      ->capture_default_str();
  cmd->callback([args, delta, unit] {
    eval::RpeOptions o;
    o.association = args->association();
    o.alignment = eval::alignmentFromName(args->alignment);
    o.delta = *delta;
    o.delta_unit = eval::deltaUnitFromName(*unit);
    const auto r = eval::computeRpe(io::readTumTrajectory(args->gt_path),
                                    io::readTumTrajectory(args->est_path), o);
    std::ostringstream t;
    t << "RPE  " << args->est_path << "  vs  " << args->gt_path << "\n"
      << "  delta      " << r.delta << " " << eval::deltaUnitName(r.delta_unit) << "\n"
      << alignmentLine(r.alignment, r.transform) << "  matched    " << r.matched << " poses, "
      << r.translation_m.count << " pairs (max dt " << r.max_time_diff_s << " s)\n"
      << statsTable(r.translation_m, r.rotation_deg);
    emit(*args, r, t.str());
  });
}

}  // namespace

void add_eval_command(CLI::App& app, Context& ctx) {
  auto* eval_cmd = app.add_subcommand("eval", "Evaluate results against ground truth");
  eval_cmd->require_subcommand(1);
  add_eval_ate(*eval_cmd, ctx);
  add_eval_rpe(*eval_cmd, ctx);
#define MAPFUSE_EVAL(name) add_eval_##name(*eval_cmd, ctx);
#include "evals.inc"
#undef MAPFUSE_EVAL
}

}  // namespace mapfuse::cli
