#include "mapfuse/detection/detection_eval.hpp"

#include <algorithm>
#include <cmath>

namespace mapfuse::detection {

Eigen::Vector3d bodyCentre(const VisibilityRecord& r, double robot_height_m) {
  return r.T_camera_base * Eigen::Vector3d(0, 0, robot_height_m / 2);
}

DetectionScorer::DetectionScorer(DetectionEvalOptions o) : o_(std::move(o)) {
  for (std::size_t i = 0; i + 1 < o_.band_edges_m.size(); ++i)
    s_.bands.push_back({o_.band_edges_m[i], o_.band_edges_m[i + 1], 0, 0, 0, {}});
}

namespace {
double iou(const std::array<int, 4>& a, const Detection& d) {
  const int x0 = std::max(a[0], d.x), y0 = std::max(a[1], d.y);
  const int x1 = std::min(a[0] + a[2], d.x + d.width), y1 = std::min(a[1] + a[3], d.y + d.height);
  if (x1 <= x0 || y1 <= y0) return 0.0;
  const double inter = static_cast<double>(x1 - x0) * (y1 - y0);
  return inter /
         (static_cast<double>(a[2]) * a[3] + static_cast<double>(d.width) * d.height - inter);
}

/// A robot in the frame, as a detection may match it.
struct Gt {
  std::array<int, 4> box;
  bool target;
  double distance;
  Eigen::Vector3d centre;
  const VisibilityRecord* record;
  bool matched = false;
};

/// The distance band holding d (the last band includes its upper edge), or nullptr.
BandScore* bandOf(DetectionScore& s, const DetectionEvalOptions& o, double d) {
  for (auto& b : s.bands)
    if (d >= b.from_m && d < b.to_m + (b.to_m == o.max_distance_m ? 1e-9 : 0)) return &b;
  return nullptr;
}

/// The robots seen in the frame, the targets among them counted into `s`.
std::vector<Gt> groundTruth(const std::vector<VisibilityRecord>& seen,
                            const DetectionEvalOptions& o, DetectionScore& s) {
  std::vector<Gt> gts;
  for (const auto& v : seen) {
    if (v.visible_px <= 0 || v.u_min < 0) continue;
    const Eigen::Vector3d c = bodyCentre(v, o.robot_height_m);
    const double dist = c.norm();
    const bool target = v.in_view && v.visible_fraction >= o.min_visible_fraction &&
                        dist >= o.min_distance_m && dist <= o.max_distance_m;
    gts.push_back({cropForBox(v.u_min, v.v_min, v.u_max, v.v_max, o.box_margin, o.window_width,
                              o.window_height),
                   target, dist, c, &v});
    if (target) {
      ++s.targets;
      if (BandScore* b = bandOf(s, o, dist)) ++b->targets;  // the bands do not overlap
    }
  }
  return gts;
}

/// Best-overlapping robot; targets first so a target is not lost to an ignored neighbour.
Gt* bestMatch(std::vector<Gt>& gts, const Detection& d, double min_iou) {
  Gt* best = nullptr;
  double best_iou = 0;
  for (auto& g : gts) {
    const double v = iou(g.box, d);
    if (v >= min_iou && !(g.target && g.matched) &&
        (!best || (g.target && !best->target) || (g.target == best->target && v > best_iou))) {
      best = &g;
      best_iou = v;
    }
  }
  return best;
}

/// A detection matched to target `best`: its id, rotation and position errors.
void scoreTruePositive(const Detection& d, const Gt& best, const DetectionEvalOptions& o,
                       DetectionScore& s) {
  ++s.tp;
  if (d.robot_id >= 0) {
    ++s.id_checked;
    if (d.robot_id != best.record->robot_id) ++s.id_wrong;
  }
  if (d.T_camera_robot)
    s.rotation_errors_deg.push_back(
        Eigen::AngleAxisd(best.record->T_camera_base.linear().transpose() *
                          d.T_camera_robot->linear())
            .angle() *
        180.0 / M_PI);
  BandScore* b = bandOf(s, o, best.distance);
  if (b) ++b->tp;
  if (d.has_position) {
    const double e = (d.position_camera - best.centre).norm();
    s.position_errors_m.push_back(e);
    if (b) b->position_errors_m.push_back(e);
  }
}

}  // namespace

std::vector<DetectionOutcome> DetectionScorer::add(const std::vector<VisibilityRecord>& seen,
                                                   const DetectionResult& r) {
  std::vector<DetectionOutcome> outcomes;
  ++s_.frames;
  s_.ms.push_back(r.ms);
  std::vector<Gt> gts = groundTruth(seen, o_, s_);
  for (const auto& d : r.detections) {
    Gt* best = bestMatch(gts, d, o_.min_iou);
    if (!best) {
      outcomes.push_back({DetectionOutcome::kFalsePositive, std::nan("")});
      ++s_.fp;
      if (d.has_position)
        if (BandScore* b = bandOf(s_, o_, d.position_camera.norm())) ++b->fp;
      continue;
    }
    if (!best->target) {
      outcomes.push_back({DetectionOutcome::kIgnored, best->distance});
      ++s_.ignored;
      continue;
    }
    best->matched = true;
    outcomes.push_back({DetectionOutcome::kTruePositive, best->distance});
    scoreTruePositive(d, *best, o_, s_);
  }
  return outcomes;
}

double AnnotatedScore::meanIou() const {
  if (ious.empty()) return std::nan("");
  double sum = 0;
  for (double v : ious) sum += v;
  return sum / static_cast<double>(ious.size());
}

AnnotatedScorer::AnnotatedScorer(DetectionEvalOptions o, int min_box_height_px)
    : o_(std::move(o)), min_box_height_px_(min_box_height_px) {}

std::vector<DetectionOutcome> AnnotatedScorer::add(const AnnotatedImage& image,
                                                   const DetectionResult& r) {
  ++s_.images;
  s_.ms.push_back(r.ms);
  struct Gt {
    std::array<int, 4> box;
    bool target;
    bool matched = false;
  };
  std::vector<Gt> gts;
  for (const auto& b : image.boxes) {
    const bool target = b[3] - b[1] + 1 >= min_box_height_px_;
    gts.push_back(
        {cropForBox(b[0], b[1], b[2], b[3], o_.box_margin, o_.window_width, o_.window_height),
         target});
    if (target) ++s_.targets;
  }
  // Greedy matching by IoU over all (detection, box) pairs, best first, so that the result does
  // not depend on the detections' order.
  struct Pair {
    double iou;
    std::size_t d, g;
  };
  std::vector<Pair> pairs;
  for (std::size_t d = 0; d < r.detections.size(); ++d)
    for (std::size_t g = 0; g < gts.size(); ++g) {
      const double v = iou(gts[g].box, r.detections[d]);
      if (v >= o_.min_iou) pairs.push_back({v, d, g});
    }
  std::stable_sort(pairs.begin(), pairs.end(),
                   [](const Pair& a, const Pair& b) { return a.iou > b.iou; });
  std::vector<DetectionOutcome> out(r.detections.size(),
                                    {DetectionOutcome::kFalsePositive, std::nan("")});
  std::vector<bool> decided(r.detections.size(), false);
  for (const Pair& p : pairs) {
    if (decided[p.d]) continue;
    Gt& g = gts[p.g];
    if (!g.target) {  // on a robot too small to be asked for: neither way
      decided[p.d] = true;
      out[p.d].kind = DetectionOutcome::kIgnored;
      continue;
    }
    if (g.matched) continue;
    g.matched = true;
    decided[p.d] = true;
    out[p.d].kind = DetectionOutcome::kTruePositive;
    s_.ious.push_back(p.iou);
  }
  for (const auto& o : out) {
    if (o.kind == DetectionOutcome::kTruePositive) ++s_.tp;
    if (o.kind == DetectionOutcome::kFalsePositive) ++s_.fp;
    if (o.kind == DetectionOutcome::kIgnored) ++s_.ignored;
  }
  return out;
}

}  // namespace mapfuse::detection
