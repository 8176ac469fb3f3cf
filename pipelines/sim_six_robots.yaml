# Six robots in a hall round a central column (resources/sim/six_robots_hall.yaml): they drive as
# a convoy on a loop round the column, each with the next one 1.6 m ahead in view, then turn out
# to a wider loop near the walls. Robots three or more apart (1-4, 1-5, 1-6, 2-5, 2-6, 3-6) never
# see each other; 1-5, 1-6 and 2-6 are not linked at all (2-5 by two appearance links at most),
# they are joined only through the others (docs/scale.md). Links come from detections (paper §III.C) and from appearance matches
# between keyframes (a robot reaches the places the robot ahead saw 3.6 s earlier); the server
# attaches every robot through a spanning tree of consistent links and optimizes the merged
# graph.
#
#   xvfb-run -a build/bin/mapfuse run pipelines/sim_six_robots.yaml --out out/hall
#
# The ctest sim.six_robots_short runs its first 6 s at 10 frames/s (modules/sim/test/
# six_robots_short.sh): --set simulate.frames=60 --set 'simulate.set=[camera.rate_hz=10]'
name: sim_six_robots
simulate:
  scene: ../resources/sim/six_robots_hall.yaml
poses: slam
slam:
  # The office's settings (pipelines/sim_three_robots.yaml): much of what the robots see is 3-4.5 m
  # away, where the depth test of a keypoint also allows 5 noise sigmas.
  keypoints: {type: orb, params: {max_features: 600, depth_edge_noise_sigmas: 5}}
  refiner: {type: fast_gicp, params: {voxel_m: 0.03, pixel_stride: 3, feature_weight: 1.0}}
  graph: {type: keyframe_graph}
  optimizer: {type: ceres}
# In the convoy a robot sees the next one ahead, at times part of the one after: every robot in
# view is masked out of SLAM's depth.
detector: {type: haar_histogram, params: {max_detections: 3}}
# Robots next to each other on the loop look 40 deg apart, so a pair of their keyframes overlaps by
# about a quarter: links pass at a refiner fitness of 0.2 instead of the default 0.3 (measured on
# the short run: pairs of neighbours with 70-116 keypoint inliers and 1.4 cm RMSE had fitness
# 0.22-0.28, and were refused at 0.3).
links:
  detection: true
  appearance: true
  gate: {min_fitness: 0.2}
fusion:
  fuser: {type: link_node}
  optimizer: {type: ceres}
  refiner: {type: fast_gicp, params: {voxel_m: 0.03, pixel_stride: 3}}
mapper:
  type: voxel
  params:
    leaf_size_m: 0.01
    max_depth_m: 4.5
outputs:
  map: {type: ply, params: {binary: true}}
  snapshots: [top]
