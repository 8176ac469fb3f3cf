// `mapfuse optimize IN.g2o [IN2.g2o ...] -o OUT.g2o`: reads one or several g2o pose graphs (several
// files = one robot each, GTSAM Symbol ids, merged into one graph), optimizes, writes g2o, and
// prints the costs before and after, the SE-Sync objective, iterations and the time per phase.
#include <chrono>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/graph/optimizer.hpp"
#include "mapfuse/io/g2o.hpp"

namespace mapfuse::cli {
namespace {

struct OptimizeArgs {
  std::vector<std::string> inputs;
  std::string output;
  std::string optimizer = "ceres";
  std::string init, robust;
  int threads = 1;
  int max_iterations = 0;
  std::vector<std::string> params;  ///< extra KEY=VALUE plugin params
  bool symbol_ids = false;
  JsonOption json;  ///< --json [FILE]
  bool allow_disconnected = false;
};

/// Only the options the user gave become params, so a plugin that lacks one says so by name.
std::unique_ptr<graph::Optimizer> makeOptimizer(Context& ctx, const OptimizeArgs& a,
                                                const CLI::App& cmd) {
  YAML::Node params(YAML::NodeType::Map);
  if (!a.init.empty()) params["init"] = a.init;
  if (!a.robust.empty()) params["robust"] = a.robust;
  if (cmd.count("--threads")) params["threads"] = a.threads;
  if (cmd.count("--max-iterations")) params["max_iterations"] = a.max_iterations;
  for (const auto& kv : a.params) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0)
      throw ConfigError("--param expects KEY=VALUE, got '" + kv + "'");
    params[kv.substr(0, eq)] = YAML::Load(kv.substr(eq + 1));
  }
  YAML::Emitter out;
  out << YAML::Flow << params;
  const Config cfg = Config::fromString(out.c_str(), "<command line>");
  return ctx.registry.of<graph::Optimizer>().create(cfg,
                                                    StageSpec{a.optimizer, cfg.root(), cfg.root()});
}

nlohmann::json costJson(const graph::GraphCost& c) {
  return {{"chi2", c.chi2}, {"se_sync", c.se_sync}};
}

/// Milliseconds of the phases `mapfuse optimize` times itself (the optimizer times the rest).
struct PhaseTimes {
  double read_ms = 0, write_ms = 0, total_ms = 0;
};

nlohmann::json resultJson(const OptimizeArgs& a, const io::G2oReadResult& in,
                          const graph::OptimizeResult& r, const PhaseTimes& t) {
  return {{"inputs", a.inputs},
          {"output", r.usable ? a.output : ""},
          {"optimizer", r.optimizer},
          {"init", graph::toString(r.init)},
          {"nodes", r.nodes},
          {"edges", r.edges},
          {"robots", in.graph.robots()},
          {"fixed_nodes", r.fixed_nodes},
          {"duplicate_edges", in.duplicate_edges},
          {"initial", costJson(r.initial)},
          {"after_init", costJson(r.after_init)},
          {"final", costJson(r.final_cost)},
          {"iterations", r.iterations},
          {"converged", r.converged},
          {"usable", r.usable},
          {"reason", r.reason},
          {"termination", r.termination},
          {"time_ms",
           {{"read", t.read_ms},
            {"init", r.init_ms},
            {"optimize", r.solve_ms},
            {"write", t.write_ms},
            {"total", t.total_ms}}}};
}

std::string table(const OptimizeArgs& a, const io::G2oReadResult& in,
                  const graph::OptimizeResult& r, const PhaseTimes& t) {
  std::string s;
  s += strf("graph        %zu nodes, %zu edges, %zu robot(s), %zu fixed\n", r.nodes, r.edges,
            in.graph.robots().size(), r.fixed_nodes);
  s += strf("optimizer    %s, init %s, %d iterations, %s\n", r.optimizer.c_str(),
            graph::toString(r.init), r.iterations, r.converged ? "converged" : "not converged");
  s += strf("chi2         initial %.6g  after init %.6g  final %.6g\n", r.initial.chi2,
            r.after_init.chi2, r.final_cost.chi2);
  s += strf("SE-Sync F    initial %.6g  after init %.6g  final %.6g\n", r.initial.se_sync,
            r.after_init.se_sync, r.final_cost.se_sync);
  s += strf("time [ms]    read %.1f  init %.1f  optimize %.1f  write %.1f  total %.1f\n", t.read_ms,
            r.init_ms, r.solve_ms, t.write_ms, t.total_ms);
  s += "result       " + std::string(r.usable ? "usable" : "NOT usable") + ": " + r.reason + "\n";
  s += "solver       " + r.termination + "\n";
  if (r.usable) s += "wrote        " + a.output + "\n";
  return s;
}

/// Parts of a graph without an edge between them keep whatever relative placement the input
/// had; that is rarely what the user meant (a missing inter-robot edge, a cut file).
void requireConnected(const OptimizeArgs& a, const PoseGraph& graph) {
  const auto parts = graph.connectedComponents();
  if (parts.size() <= 1 || a.allow_disconnected) return;
  throw InputError("the pose graph of " + joinNames(a.inputs) + " has " +
                   std::to_string(parts.size()) +
                   " disconnected parts (the second starts at node " + parts[1].front().str() +
                   ", " + std::to_string(parts[1].size()) +
                   " nodes); nothing written. --allow-disconnected optimizes each part on its "
                   "own, anchored at its first node");
}

void run(Context& ctx, OptimizeArgs& a, const CLI::App& cmd) {
  const auto t_start = std::chrono::steady_clock::now();
  auto optimizer = makeOptimizer(ctx, a, cmd);
  PhaseTimes t;
  auto t0 = std::chrono::steady_clock::now();
  io::G2oReadOptions ropt;
  ropt.ids = a.symbol_ids ? io::G2oIds::kSymbol : io::G2oIds::kAuto;
  io::G2oReadResult in = io::readG2oDetailed(a.inputs, ropt);
  t.read_ms = msSince(t0);
  requireConnected(a, in.graph);

  const graph::OptimizeResult r = optimizer->optimize(in.graph);
  if (r.usable) {
    t0 = std::chrono::steady_clock::now();
    io::G2oWriteOptions wopt;
    wopt.ids =
        a.symbol_ids || in.ids == io::G2oIds::kSymbol ? io::G2oIds::kSymbol : io::G2oIds::kAuto;
    io::writeG2o(in.graph, a.output, wopt);
    t.write_ms = msSince(t0);
  } else {
    ctx.exit_code = kExitUnusable;
  }
  t.total_ms = msSince(t_start);
  a.json.emit(resultJson(a, in, r, t).dump(2) + "\n", table(a, in, r, t));
  if (!r.usable)
    std::cerr << "mapfuse: optimize: result not usable, nothing written: " << r.reason << "\n";
}

}  // namespace

void add_optimize_command(CLI::App& app, Context& ctx) {
  auto* cmd = app.add_subcommand(
      "optimize", "Optimize g2o pose graph(s); several files (one per robot) are merged");
  auto a = std::make_shared<OptimizeArgs>();
  cmd->add_option("inputs", a->inputs, "Input g2o file(s)")->required()->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", a->output, "Output g2o file (written atomically)")->required();
  cmd->add_option("--optimizer", a->optimizer, "Optimizer type (ceres, pcl_lum, pcl_elch)")
      ->capture_default_str();
  cmd->add_option("--init", a->init, "auto, odometry, chordal or spanning_tree (default auto)");
  cmd->add_option("--robust", a->robust, "none, huber, cauchy, soft_l1, arctan, tukey");
  cmd->add_option("--threads", a->threads, "Solver threads")->check(CLI::PositiveNumber);
  cmd->add_option("--max-iterations", a->max_iterations, "Solver iterations")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--param", a->params, "Any other optimizer parameter, KEY=VALUE (repeatable)");
  cmd->add_flag("--symbol-ids", a->symbol_ids,
                "Read and write GTSAM Symbol ids (robot letter in the top 8 bits); read "
                "detects them by default");
  a->json.add(*cmd);
  cmd->add_flag("--allow-disconnected", a->allow_disconnected,
                "Accept a graph of several disconnected parts (each anchored at its first node)");
  cmd->callback([&ctx, a, cmd] { run(ctx, *a, *cmd); });
}

}  // namespace mapfuse::cli
