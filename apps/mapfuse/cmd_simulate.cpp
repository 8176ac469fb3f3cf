// `mapfuse simulate SCENE.yaml --out DIR`: renders a multi-robot RGB-D data set
// (docs/simulator.md).
#include <iostream>

#include "cli.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/sim/scene.hpp"
#include "mapfuse/sim/simulator.hpp"

namespace mapfuse::cli {

void add_simulate_command(CLI::App& app, Context& /*ctx*/) {
  auto* cmd = app.add_subcommand(
      "simulate", "Render a multi-robot RGB-D data set (TUM folders per robot) from a scene YAML");
  struct Args {
    std::string scene;
    std::vector<std::string> sets;
    sim::SimulateOptions options;
    bool no_noise = false;
    bool no_top_view = false;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("scene", args->scene, "Scene file (e.g. resources/sim/two_robots_room.yaml)")
      ->required();
  cmd->add_option("--out,-o", args->options.out_dir, "Output folder (one sub-folder per robot)")
      ->required();
  cmd->add_option("--set", args->sets, "Override a scene key: key.path=value (e.g. seed=3)");
  cmd->add_option("--frames", args->options.frames,
                  "Frames per robot (default: until the last robot reaches its last waypoint)");
  cmd->add_option("--first", args->options.first_frame, "First frame to render");
  addDeprecatedAlias(*cmd, "--first-frame", "--first", args->options.first_frame);
  cmd->add_option("--stride", args->options.stride, "Render every n-th frame");
  cmd->add_option("--min-visible-px", args->options.min_visible_px,
                  "Visible pixels for another robot to count as in view")
      ->capture_default_str();
  cmd->add_flag("--no-noise", args->no_noise, "Exact depth and colour (same as --set noise=false)");
  cmd->add_flag("--no-top-view", args->no_top_view, "Do not write top_view.png");
  cmd->callback([args] {
    auto sets = args->sets;
    if (args->no_noise) sets.push_back("noise=false");
    sim::Scene scene = sim::loadScene(args->scene, sets);
    args->options.top_view = !args->no_top_view;
    const sim::SimulationSummary s = sim::simulate(scene, args->options);
    std::cout << "simulated " << s.robots << " robots x " << s.frames_per_robot << " frames into "
              << args->options.out_dir << " in " << s.total_s << " s ("
              << s.renderedFramesPerSecond() << " rendered frames/s, "
              << s.robots * s.frames_per_robot / std::max(1e-9, s.total_s)
              << " frames/s written)\n";
  });
}

}  // namespace mapfuse::cli
