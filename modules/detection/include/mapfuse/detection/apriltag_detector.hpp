#pragma once
// Detector `apriltag`: the marker baseline (issue 7). Each robot wears a tag36h11 AprilTag whose
// id is the robot id (the simulator's `tag: true`: a panel on the back of the body). libapriltag
// finds the tags in the grey image and estimates each tag's pose from its corners
// (estimate_tag_pose, tag size in metres); the robot's pose follows from where the tag sits on the
// body, so a detection carries the robot id, the full T_camera_robot and the body centre.
//
//   detector: {type: apriltag, params: {tag_size_m: 0.16}}
//
// Tag frame (libapriltag): origin at the tag centre, x right, y down, z into the tag. The tag
// faces the robot's -x axis (its back): tag x = -y_robot, tag y = -z_robot, tag z = +x_robot.
#include <memory>
#include <string>

#include "mapfuse/core/params.hpp"
#include "mapfuse/detection/detector.hpp"

namespace mapfuse::detection {

struct AprilTagParams {
  double tag_size_m = 0.16;  ///< black square's side (the simulator's kTagSizeM)
  double tag_x_m = -0.177;   ///< tag centre in the robot base frame (simulator's model)
  double tag_z_m = 0.24;
  double body_centre_z_m = 0.235;  ///< body centre above the base (half the 0.47 m robot)
  double body_radius_m = 0.175;    ///< for the robot's box in the image
  double body_height_m = 0.47;
  double quad_decimate = 2.0;
  double quad_sigma = 0.0;
  double decode_sharpening = 0.25;
  bool refine_edges = true;
  int max_hamming = 1;
  double min_decision_margin = 20.0;
  double position_sigma_m = 0.02;  ///< at 1 m; grows with the square of the distance
  int max_detections = 0;          ///< 0: every robot seen

  template <class V>
  void visit(V& v) {
    v.param("tag_size_m", tag_size_m, "m",
            "Side of the tag's black square (apriltag's tagsize; simulator: 0.16).");
    v.param("tag_x_m", tag_x_m, "m",
            "Tag centre along the robot's x axis (forward) in its base frame; the tag faces -x.");
    v.param("tag_z_m", tag_z_m, "m", "Tag centre above the floor in the robot's base frame.");
    v.param("body_centre_z_m", body_centre_z_m, "m",
            "Body centre above the base origin (position_camera is this point).");
    v.param("body_radius_m", body_radius_m, "m", "Robot radius, for its box in the image.");
    v.param("body_height_m", body_height_m, "m", "Robot height, for its box in the image.");
    v.param("quad_decimate", quad_decimate, "",
            "libapriltag quad_decimate: quads are searched on the image reduced by this factor "
            "(decoding uses the full image).");
    v.param("quad_sigma", quad_sigma, "px", "libapriltag quad_sigma: Gaussian blur (0: none).");
    v.param("decode_sharpening", decode_sharpening, "", "libapriltag decode_sharpening.");
    v.param("refine_edges", refine_edges, "", "libapriltag refine_edges.");
    v.param("max_hamming", max_hamming, "", "Bit errors corrected (0..2).");
    v.param("min_decision_margin", min_decision_margin, "",
            "Tags whose decision margin is below this are rejected.");
    v.param("position_sigma_m", position_sigma_m, "m",
            "Std. dev. of the body centre at 1 m; scaled by the squared distance.");
    v.param("max_detections", max_detections, "", "Detections kept, best first (0: all).");
  }
  std::string validate() const;
};

class AprilTagDetector final : public Detector {
 public:
  using Params = AprilTagParams;
  explicit AprilTagDetector(Params params);
  ~AprilTagDetector() override;
  const Params& params() const { return p_; }

 protected:
  DetectionResult doDetect(const Frame& frame) const override;

 private:
  struct Impl;
  Params p_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mapfuse::detection
