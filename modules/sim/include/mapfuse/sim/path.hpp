#pragma once
// A robot's path: straight segments between waypoints with the corners rounded by circular arcs
// (radius turn_radius_m, shrunk where segments are short), driven at constant speed. Turns
// sharper than 150 degrees become a turn on the spot at the same angular speed as the arcs.
#include <vector>

#include <Eigen/Core>

namespace mapfuse::sim {

/// A pose on the floor: position and heading (yaw about +z, 0 = +x).
struct PlanarPose {
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();
  double yaw_rad = 0.0;
};

class Path {
 public:
  /// Throws InputError with fewer than two waypoints, coincident consecutive waypoints,
  /// or a non-positive speed or radius.
  Path(const std::vector<Eigen::Vector2d>& waypoints, double speed_mps, double turn_radius_m,
       double start_delay_s = 0.0);

  /// Pose at time t (s); before the start delay the first pose, after the end the last.
  PlanarPose at(double t_s) const;
  /// Time at which the robot reaches the last waypoint.
  double duration() const { return delay_s_ + length_ / speed_; }
  /// Arc length (spins count |angle| * radius), metres.
  double length() const { return length_; }

 private:
  struct Piece {
    enum Kind { kLine, kArc, kSpin } kind = kLine;
    double s0 = 0, len = 0;                            ///< start along the path, length
    Eigen::Vector2d p0 = Eigen::Vector2d::Zero();      ///< line: start
    Eigen::Vector2d dir = Eigen::Vector2d::UnitX();    ///< line: unit direction
    Eigen::Vector2d center = Eigen::Vector2d::Zero();  ///< arc: centre; spin: position
    double radius = 0, a0 = 0, dtheta = 0;  ///< arc: start angle around centre, signed sweep
    double yaw0 = 0;                        ///< arc, spin: start heading
  };
  PlanarPose evaluate(const Piece& p, double s) const;

  std::vector<Piece> pieces_;
  double speed_, delay_s_, length_ = 0.0;
};

}  // namespace mapfuse::sim
