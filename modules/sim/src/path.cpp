#include "mapfuse/sim/path.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "mapfuse/core/error.hpp"

namespace mapfuse::sim {
namespace {

constexpr double kSpinAboveRad = 150.0 * M_PI / 180.0;

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}
double headingOf(const Eigen::Vector2d& d) {
  return std::atan2(d.y(), d.x());
}

}  // namespace

Path::Path(const std::vector<Eigen::Vector2d>& w, double speed_mps, double turn_radius_m,
           double start_delay_s)
    : speed_(speed_mps), delay_s_(start_delay_s) {
  if (w.size() < 2)
    throw InputError("a path needs at least two waypoints, got " + std::to_string(w.size()));
  if (!(speed_mps > 0) || !(turn_radius_m > 0) || !(start_delay_s >= 0))
    throw InputError("a path needs speed > 0, turn radius > 0 and start delay >= 0");
  const std::size_t n = w.size();
  std::vector<Eigen::Vector2d> dir(n - 1);
  std::vector<double> seg(n - 1);
  for (std::size_t i = 0; i + 1 < n; ++i) {
    seg[i] = (w[i + 1] - w[i]).norm();
    if (!(seg[i] > 1e-6))
      throw InputError("waypoints " + std::to_string(i) + " and " + std::to_string(i + 1) +
                       " of a path coincide");
    dir[i] = (w[i + 1] - w[i]) / seg[i];
  }
  // Corner i (at waypoint i, 1 <= i <= n-2): turn angle and the tangent length it trims from
  // both adjacent segments (at most half of an inner segment, all of an end segment).
  std::vector<double> theta(n, 0.0), trim(n, 0.0), radius(n, 0.0);
  std::vector<bool> spin(n, false);
  for (std::size_t i = 1; i + 1 < n; ++i) {
    theta[i] = std::atan2(cross2(dir[i - 1], dir[i]), dir[i - 1].dot(dir[i]));
    const double a = std::abs(theta[i]);
    if (a < 1e-9) continue;
    if (a > kSpinAboveRad) {
      spin[i] = true;
      continue;
    }
    const double avail_in = i - 1 == 0 ? seg[i - 1] : 0.5 * seg[i - 1];
    const double avail_out = i + 1 == n - 1 ? seg[i] : 0.5 * seg[i];
    const double t_max = std::min(avail_in, avail_out);
    radius[i] = std::min(turn_radius_m, t_max / std::tan(0.5 * a));
    trim[i] = radius[i] * std::tan(0.5 * a);
  }
  auto push = [&](Piece p) {
    p.s0 = length_;
    length_ += p.len;
    pieces_.push_back(p);
  };
  for (std::size_t i = 0; i + 1 < n; ++i) {
    Piece line;
    line.kind = Piece::kLine;
    line.p0 = w[i] + dir[i] * trim[i];
    line.dir = dir[i];
    line.len = std::max(0.0, seg[i] - trim[i] - trim[i + 1]);
    push(line);
    const std::size_t c = i + 1;
    if (c + 1 >= n || std::abs(theta[c]) < 1e-9) continue;
    Piece corner;
    if (spin[c]) {
      corner.kind = Piece::kSpin;
      corner.center = w[c];
      corner.yaw0 = headingOf(dir[i]);
      corner.dtheta = theta[c];
      corner.len = std::abs(theta[c]) * turn_radius_m;
    } else {
      corner.kind = Piece::kArc;
      const Eigen::Vector2d start = w[c] - dir[i] * trim[c];
      const Eigen::Vector2d left(-dir[i].y(), dir[i].x());
      corner.radius = radius[c];
      corner.center = start + (theta[c] > 0 ? 1.0 : -1.0) * radius[c] * left;
      const Eigen::Vector2d r0 = start - corner.center;
      corner.a0 = std::atan2(r0.y(), r0.x());
      corner.yaw0 = headingOf(dir[i]);
      corner.dtheta = theta[c];
      corner.len = radius[c] * std::abs(theta[c]);
    }
    push(corner);
  }
}

PlanarPose Path::evaluate(const Piece& p, double s) const {
  const double f = p.len > 0 ? std::clamp((s - p.s0) / p.len, 0.0, 1.0) : 1.0;
  PlanarPose out;
  switch (p.kind) {
    case Piece::kLine:
      out.xy = p.p0 + p.dir * (f * p.len);
      out.yaw_rad = headingOf(p.dir);
      break;
    case Piece::kArc: {
      const double a = p.a0 + f * p.dtheta;
      out.xy = p.center + p.radius * Eigen::Vector2d(std::cos(a), std::sin(a));
      out.yaw_rad = p.yaw0 + f * p.dtheta;
      break;
    }
    case Piece::kSpin:
      out.xy = p.center;
      out.yaw_rad = p.yaw0 + f * p.dtheta;
      break;
  }
  out.yaw_rad = std::atan2(std::sin(out.yaw_rad), std::cos(out.yaw_rad));
  return out;
}

PlanarPose Path::at(double t_s) const {
  const double s = std::clamp((t_s - delay_s_) * speed_, 0.0, length_);
  // Pieces are few (one line and one corner per waypoint): a linear scan is fine.
  const Piece* piece = &pieces_.front();
  for (const auto& p : pieces_) {
    if (p.s0 > s) break;
    piece = &p;
  }
  return evaluate(*piece, s);
}

}  // namespace mapfuse::sim
