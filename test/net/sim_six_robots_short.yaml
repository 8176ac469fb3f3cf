# The six-robot hall (pipelines/sim_six_robots.yaml) on its convoy only, for the distributed
# test net.distributed_six: 60 frames per robot at 10 frames/s, the same SLAM, links and fusion as
# the full pipeline (the chain of links 1-2-3-4-5-6 joins all six; robots three apart never see
# each other). The embedded run renders the scene, the six agents read that rendering.
name: sim_six_robots_short
simulate:
  scene: ../../resources/sim/six_robots_hall.yaml
  frames: 60
  set: [camera.rate_hz=10]
poses: slam
slam:
  keypoints: {type: orb, params: {max_features: 600, depth_edge_noise_sigmas: 5}}
  refiner: {type: fast_gicp, params: {voxel_m: 0.03, pixel_stride: 3, feature_weight: 1.0}}
  graph: {type: keyframe_graph}
  optimizer: {type: ceres}
detector: {type: haar_histogram, params: {max_detections: 3}}
links:
  detection: true
  appearance: true
  gate: {min_fitness: 0.2}
fusion:
  fuser: {type: link_node}
  optimizer: {type: ceres}
  refiner: {type: fast_gicp, params: {voxel_m: 0.03, pixel_stride: 3}}
mapper: {type: voxel, params: {leaf_size_m: 0.02, max_depth_m: 4.5}}
outputs:
  map: {type: ply, params: {binary: true}}
  snapshots: []
