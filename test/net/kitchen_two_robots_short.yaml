# A short two-robot 7-Scenes pipeline for the distributed integration test (test/net/distributed.sh):
# the kitchen split like pipelines/fuse_7scenes_two_robots.yaml, 160 frames per robot with 40 in
# common, so the robots link by appearance early and the run takes a minute, not ten.
name: kitchen_two_robots_short
robots:
  - id: 1
    grabber:
      type: seven_scenes
      params: {path: "${MAPFUSE_DATA:-../shared/data}/7scenes-redkitchen", first: 0, last: 159}
  - id: 2
    grabber:
      type: seven_scenes
      params: {path: "${MAPFUSE_DATA:-../shared/data}/7scenes-redkitchen", first: 120, last: 279}
poses: slam
slam:
  keypoints: {type: orb, params: {max_features: 600}}
  refiner: {type: fast_gicp, params: {voxel_m: 0.03, pixel_stride: 3}}
  graph: {type: keyframe_graph}
  optimizer: {type: ceres}
links:
  detection: false
  appearance: true
fusion:
  fuser: {type: link_node}
  optimizer: {type: ceres}
mapper:
  type: voxel
  params:
    leaf_size_m: 0.02
outputs:
  map: {type: ply, params: {binary: true}}
  snapshots: []
