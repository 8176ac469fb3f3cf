# The real 7-Scenes kitchen split into two robots (paper §III, on real data): robot1 gets frames
# 0–519, robot2 frames 480–999, each starting at identity in its own frame. Each runs its own
# RGB-D SLAM; there are no robots to detect in this data, so the robots link by appearance (beyond
# the paper): a robot compares each new keyframe's ORB descriptors with the summaries of its
# peer's keyframes, requests the best one and verifies it with the registration chain. The
# overlap of frames 480–519 links them early; frames 950–960 revisit 240–270 and link them late.
# The server fuses the two graphs (paper eq. 5, link rejection, joint optimization) and maps the
# keyframes at the fused poses. Ground truth only scores the result (report.json "accuracy").
#
#   build/bin/mapfuse run pipelines/fuse_7scenes_two_robots.yaml --out out/kitchen_split
name: fuse_7scenes_two_robots
robots:
  - id: 1
    grabber:
      type: seven_scenes
      params: {path: "${MAPFUSE_DATA:-../shared/data}/7scenes-redkitchen", first: 0, last: 519,
               color_fx: 525, color_fy: 525}
  - id: 2
    grabber:
      type: seven_scenes
      params: {path: "${MAPFUSE_DATA:-../shared/data}/7scenes-redkitchen", first: 480, last: 999,
               color_fx: 525, color_fy: 525}
poses: slam
# The same sensor settings as slam_7scenes.yaml: the Kinect v1 colour camera's focal length (the
# dataset gives the depth camera's only), the refiner's 3 m cut-off and depth-noise model, and
# the keypoint inliers weighed inside fast_gicp, in tracking and in link verification.
# Measured (docs/fusion.md): joint ATE 0.0476 -> 0.0277 m, robot2->robot1 52.7 mm / 1.72 deg ->
# 53.0 mm / 1.73 deg (before refine_within_robot: false below).
slam:
  keypoints: {type: orb, params: {max_features: 600}}
  refiner:
    type: fast_gicp
    params: {voxel_m: 0.03, pixel_stride: 3, max_depth_m: 3.0, depth_noise: 0.0016,
             feature_weight: 1.0}
  graph: {type: keyframe_graph}
  optimizer: {type: ceres}
links:
  detection: false
  appearance: true
fusion:
  # Only keyframes of different robots are paired in the dense refinement: each robot's own
  # keyframes are already related by its SLAM graph (odometry, keypoint-verified loops), and
  # re-registering them on the server with geometry alone stacks a second set of edges on the
  # same images (docs/fusion.md, "Kitchen split: why the fused graph was worse than the single robot's"). Measured: joint ATE 0.0277 ->
  # 0.0255 m, robot2->robot1 53.0 mm / 1.73 deg -> 46.5 mm / 1.07 deg (target: 50 mm, 2 deg).
  fuser: {type: link_node, params: {refine_within_robot: false}}
  optimizer: {type: ceres}
  # Dense refinement after the fusion (docs/fusion.md): overlapping keyframes of different robots
  # are registered at the fused poses and the graph is optimized again.
  # Measured (pairs of any robots): joint ATE 0.057 -> 0.048 m, robot2->robot1
  # 0.088 m / 2.28 deg -> 0.053 m / 1.72 deg.
  refiner: {type: fast_gicp, params: {voxel_m: 0.03, pixel_stride: 3}}
mapper:
  type: voxel
  params:
    leaf_size_m: 0.01
outputs:
  map: {type: ply, params: {binary: true}}
  snapshots: [top, perspective]
