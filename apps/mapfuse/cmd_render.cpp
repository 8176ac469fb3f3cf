// `mapfuse render MAP.ply -o out.png`: an off-screen snapshot of a map with trajectories drawn
// over it (estimated in saturated colours, ground truth darker; one hue per robot).
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/io/point_cloud_io.hpp"
#include "mapfuse/io/trajectory_io.hpp"
#include "mapfuse/render/snapshot.hpp"

namespace mapfuse::cli {
namespace {

struct RenderArgs {
  std::string map_path;
  std::string out_path;
  std::string view = "perspective";
  std::vector<std::string> trajectories;
  std::vector<std::string> ground_truths;
  int width_px = 1280;
  int height_px = 960;
  float point_size_px = 2.0f;
  std::string up = "auto";
  std::string background = "1,1,1";
  double azimuth_deg = 45.0;
  double elevation_deg = 35.0;
};

/// "a,b,c" → three finite numbers, or ConfigError naming the option.
std::array<double, 3> parseTriple(const std::string& text, const std::string& option) {
  std::array<double, 3> v{};
  std::istringstream in(text);
  char comma = 0;
  in >> v[0] >> comma;
  bool ok = static_cast<bool>(in) && comma == ',';
  in >> v[1] >> comma;
  ok = ok && static_cast<bool>(in) && comma == ',';
  in >> v[2];
  ok = ok && !in.fail() && (in >> std::ws).eof();
  for (double x : v) ok = ok && std::isfinite(x);
  if (!ok) throw ConfigError(option + " expects three numbers like 0,-1,0; got '" + text + "'");
  return v;
}

void run(const RenderArgs& args) {
  render::SnapshotOptions options;
  options.view = render::parseView(args.view);
  options.width_px = args.width_px;
  options.height_px = args.height_px;
  options.point_size_px = args.point_size_px;
  options.azimuth_deg = args.azimuth_deg;
  options.elevation_deg = args.elevation_deg;
  options.background = parseTriple(args.background, "--background");
  if (args.up != "auto") {
    const auto up = parseTriple(args.up, "--up");
    options.up = Eigen::Vector3d(up[0], up[1], up[2]);
  }
  const std::string problem = options.validate();
  if (!problem.empty()) throw ConfigError("render: " + problem);

  const PointCloudRGB map = io::readPointCloud(args.map_path);
  std::vector<render::TrajectoryOverlay> overlays;
  auto add = [&](const std::string& path, int robot, bool gt) {
    render::TrajectoryOverlay t;
    t.poses = io::readTumTrajectory(path);
    t.color = render::trajectoryColor(robot, gt);
    t.label = path;
    overlays.push_back(std::move(t));
  };
  // Ground truth first, so the estimate is drawn over it.
  for (std::size_t i = 0; i < args.ground_truths.size(); ++i)
    add(args.ground_truths[i], static_cast<int>(i), true);
  for (std::size_t i = 0; i < args.trajectories.size(); ++i)
    add(args.trajectories[i], static_cast<int>(i), false);

  const auto start = std::chrono::steady_clock::now();
  render::renderSnapshot(map, overlays, options, args.out_path);
  const double ms = msSince(start);
  const Eigen::Vector3d up = render::resolveUpAxis(map, overlays, options.up);
  char up_text[96];
  std::snprintf(up_text, sizeof(up_text), "%.3f,%.3f,%.3f", up.x(), up.y(), up.z());
  std::cout << "wrote " << args.out_path << " (" << args.view << ", " << options.width_px << "x"
            << options.height_px << ", " << map.size() << " points, " << overlays.size()
            << " trajectories, up " << up_text << ", " << static_cast<long>(ms + 0.5) << " ms)\n";
}

}  // namespace

void add_render_command(CLI::App& app, Context& /*ctx*/) {
  auto* cmd = app.add_subcommand(
      "render",
      "Off-screen snapshot (PNG) of a map with trajectories (needs X: without a display, mapfuse "
      "starts Xvfb)");
  auto args = std::make_shared<RenderArgs>();
  cmd->add_option("map", args->map_path, "Map to draw (PLY or PCD)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", args->out_path, "PNG to write (atomically)")->required();
  cmd->add_option("--view", args->view, "top (orthographic from above) or perspective (oblique)")
      ->check(CLI::IsMember({"top", "perspective"}))
      ->capture_default_str();
  cmd->add_option("--trajectory", args->trajectories,
                  "Estimated trajectory (TUM); repeat for several robots")
      ->check(CLI::ExistingFile);
  cmd->add_option("--gt", args->ground_truths,
                  "Ground-truth trajectory (TUM); the i-th pairs with the i-th --trajectory")
      ->check(CLI::ExistingFile);
  cmd->add_option("--width", args->width_px, "Image width, px")->capture_default_str();
  cmd->add_option("--height", args->height_px, "Image height, px")->capture_default_str();
  cmd->add_option("--point-size", args->point_size_px, "Point size, px")->capture_default_str();
  cmd->add_option("--up", args->up,
                  "Up axis of the map as x,y,z (e.g. 0,-1,0), or auto: from the cameras' level "
                  "image rows and the map's floor plane")
      ->capture_default_str();
  cmd->add_option("--background", args->background, "Background colour r,g,b in [0, 1]")
      ->capture_default_str();
  cmd->add_option("--azimuth", args->azimuth_deg, "Perspective view: degrees about the up axis")
      ->capture_default_str();
  cmd->add_option("--elevation", args->elevation_deg,
                  "Perspective view: degrees above the horizontal")
      ->capture_default_str();
  cmd->callback([args] { run(*args); });
}

}  // namespace mapfuse::cli
