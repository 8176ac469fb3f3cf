#pragma once
// Off-screen VTK snapshots of a coloured map with trajectories drawn over it (DESIGN §1.10),
// written as PNG: a top view (orthographic, looking down the map's up axis) and an oblique
// perspective view like the paper's Fig. 8-14.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/point_cloud.hpp"
#include "mapfuse/core/trajectory.hpp"

namespace mapfuse::render {

/// Rendering needs an X display and there is none (no $DISPLAY, no Xvfb to start, or the server
/// refuses). Its own type so that the program exits with its own code (docs/troubleshooting.md).
class NoDisplayError : public UnavailableError {
 public:
  using UnavailableError::UnavailableError;
};

enum class View { kTop, kPerspective };

/// Parses "top" / "perspective"; throws ConfigError listing the valid names otherwise.
View parseView(const std::string& name);

using Rgb = std::array<std::uint8_t, 3>;

/// One trajectory drawn as a polyline through its camera positions.
struct TrajectoryOverlay {
  Trajectory poses;
  Rgb color{230, 40, 40};
  float line_width_px = 3.0f;
  std::string label;  ///< for messages (and a legend later)
};

/// Distinct colours for several robots: estimated trajectories in saturated colours, ground truth
/// in a darker shade of the same hue, so robot i's pair is recognisable at a glance.
Rgb trajectoryColor(int robot_index, bool ground_truth);

struct SnapshotOptions {
  View view = View::kPerspective;
  int width_px = 1280;
  int height_px = 960;
  float point_size_px = 2.0f;
  std::array<double, 3> background{1.0, 1.0, 1.0};  ///< RGB in [0, 1]
  /// The map's up direction in its own frame, e.g. {0, -1, 0}. Unset, with trajectories: a rough
  /// up from the cameras (perpendicular to their level image rows, signed by their -y axes), made
  /// precise by the normal of the map's largest plane within 30 degrees of it (the floor or a
  /// table top); without such a plane, the normal of the trajectories' best-fit plane when it
  /// agrees with the cameras to 30 degrees, else the cameras' estimate. Without trajectories: the
  /// map's axis-aligned axis of least extent.
  std::optional<Eigen::Vector3d> up;
  double azimuth_deg = 45.0;     ///< perspective view: rotation about the up axis
  double elevation_deg = 35.0;   ///< perspective view: angle above the horizontal plane
  double view_angle_deg = 30.0;  ///< perspective view: vertical field of view

  /// "" when usable, otherwise what is wrong.
  std::string validate() const;
};

/// The up direction renderSnapshot() uses for these inputs (unit length).
Eigen::Vector3d resolveUpAxis(const PointCloudRGB& map, const std::vector<TrajectoryOverlay>& trajs,
                              const std::optional<Eigen::Vector3d>& up);

/// "" when this process can render off-screen, else why not (e.g. no X display). VTK on Debian
/// renders through X (no EGL or OSMesa build), and aborts the process without a display, so
/// callers check first.
std::string offscreenUnavailableReason();

/// Renders `map` and `trajs` off-screen and writes a PNG atomically to `png_path`.
/// Throws UnavailableError without a display, ConfigError on bad options, InputError when there
/// is nothing to draw, IoError when the PNG cannot be written.
void renderSnapshot(const PointCloudRGB& map, const std::vector<TrajectoryOverlay>& trajs,
                    const SnapshotOptions& options, const std::string& png_path);

}  // namespace mapfuse::render
