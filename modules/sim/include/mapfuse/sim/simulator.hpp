#pragma once
// `mapfuse simulate`: renders every robot's RGB-D stream of a scene and writes, under out_dir,
//   <robot>/rgb/*.png, depth/*.png (16-bit, 5000 per metre), rgb.txt, depth.txt,
//   associations.txt, groundtruth.txt (camera-to-world) and visibility.txt (visibility.hpp)
//   -- a TUM RGB-D folder the `tum` grabber reads as it is --
// and scene.yaml (the resolved scene), scene_mesh.ply (static geometry in world coordinates,
// robots excluded) and top_view.png (the scene from above with every path).
#include <cstdint>
#include <functional>
#include <string>

#include "mapfuse/core/timing.hpp"
#include "mapfuse/sim/scene.hpp"

namespace mapfuse::sim {

/// Changes whenever the same scene and seed render to different images (a cache of renderings
/// keys on it). 2: bilinear filtering in the nearest mipmap level, zlib/libdeflate PNGs.
inline constexpr int kRendererVersion = 2;

struct SimulateOptions {
  std::string out_dir;
  int frames = 0;       ///< frames per robot; 0: the scene's (until the last path ends)
  int first_frame = 0;  ///< render frames first_frame, first_frame + stride, ...
  int stride = 1;
  int min_visible_px = 20;  ///< a robot is "in view" with at least this many visible pixels
  bool top_view = true;
  bool progress = true;  ///< progress bar on a terminal
};

struct SimulationSummary {
  int robots = 0;
  int frames_per_robot = 0;
  double render_s = 0.0;  ///< time spent rendering (all robots)
  double total_s = 0.0;   ///< wall time including noise and writing
  /// Time per frame (ms) of the steps: "draw", "readback", "visibility" (rendering, wall time),
  /// "noise" and "png" (CPU time of the writer threads).
  StageTimes stages;
  /// Rendered RGB-D frames per second of rendering, over all robots.
  double renderedFramesPerSecond() const {
    return render_s > 0 ? robots * frames_per_robot / render_s : 0.0;
  }
};

/// Renders and writes a scene (already parsed; the layout is resolved here). Deterministic for
/// the scene's seed. Throws UnavailableError without a display, IoError when writing fails.
SimulationSummary simulate(const Scene& scene, const SimulateOptions& options);

/// File name of frame f's images: "<timestamp with 6 decimals>.png".
std::string frameFileName(double timestamp_s);

}  // namespace mapfuse::sim
