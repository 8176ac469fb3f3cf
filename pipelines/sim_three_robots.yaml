# Three robots in the simulated office (resources/sim/three_robots_office.yaml): robot1 maps the
# west, robot2 the east, robot3 crosses the middle. Links come from detections (paper §III.C) and
# from appearance matches between keyframes (beyond the paper); the server attaches every robot
# through a spanning tree of consistent links and optimizes the merged graph of all three.
#
#   xvfb-run -a build/bin/mapfuse run pipelines/sim_three_robots.yaml --out out/office
name: sim_three_robots
simulate:
  scene: ../resources/sim/three_robots_office.yaml
poses: slam
slam:
  # The office's walls are often 3-4.5 m away, where the simulated sensor's per-pixel noise
  # alone spreads a keypoint's 3x3 depth window over more than the fixed 4 cm edge test: the
  # test also allows 5 noise sigmas at the keypoint's depth (docs/registration.md, "Lifting").
  # Measured: joint ATE of the fused robots 0.545 -> 0.292 m.
  # Turning past a panel closer than the sensor's 0.5 m (robot1, frames 855-859), FAST at 20
  # grey levels finds 11-15 corners where there is depth: low-contrast frames are detected again
  # at 7 (about 500 lifted, 200-250 inliers). docs/scale.md, "Tracking where there is little depth".
  keypoints:
    type: orb
    params: {max_features: 600, depth_edge_noise_sigmas: 5, low_fast_threshold: 7}
  # fast_gicp also weighs the keypoint inliers, as in the kitchen pipeline (docs/registration.md):
  # measured here 0.292 -> 0.258 m joint ATE (robot1 alone 0.421 -> 0.359 m).
  refiner: {type: fast_gicp, params: {voxel_m: 0.03, pixel_stride: 3, feature_weight: 1.0}}
  # Those frames' keypoint estimate overlaps too little for the tracking gate, and the motion
  # model's geometry-only refinement, 5-7 cm off along a strip of floor, was taken instead: an
  # estimate that contradicts the agreeing keypoints by more than 3 cm or 1 deg is refused.
  # With both: own-graph keyframe ATE robot1 0.164 -> 0.070 m, robot2 0.061 -> 0.032 m; joint
  # ATE 0.203 -> 0.029 m (docs/scale.md).
  graph:
    type: keyframe_graph
    params: {motion_max_disagreement_m: 0.03, motion_max_disagreement_deg: 1}
  optimizer: {type: ceres}
# Up to 3 robots per frame, not the paper's single target: every robot in view is masked out of
# SLAM's depth. With one box, robot1 masked robot2 while robot3 (1.1 m away, 11 % of the view)
# drove through frames 171-185 unmasked and its odometry jumped 7 deg; robot1's own ATE
# 0.406 -> 0.176 m (docs/scale.md).
detector: {type: haar_histogram, params: {max_detections: 3}}
links:
  detection: true
  appearance: true
fusion:
  fuser: {type: link_node}
  optimizer: {type: ceres}
  # Dense refinement after the fusion (docs/fusion.md): overlapping keyframes of any robots
  # are registered at the fused poses and the graph is optimized again.
  refiner: {type: fast_gicp, params: {voxel_m: 0.03, pixel_stride: 3}}
# The TSDF mesh instead (map_mesh.ply): --set 'mapper={type: tsdf, params: {max_depth_m: 4.5}}'.
# The simulated Kinect sees to 4.5 m and the office's views reach beyond that; the tsdf default of
# 3 m (for real Kinect data, whose noise reaches the 4 cm truncation beyond that) would leave out
# a large part of what the robots saw (docs/mapping.md, tsdf).
mapper:
  type: voxel
  params:
    leaf_size_m: 0.01
outputs:
  map: {type: ply, params: {binary: true}}
  snapshots: [top, perspective]
