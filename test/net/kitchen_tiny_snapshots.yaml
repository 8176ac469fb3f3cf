# A tiny two-robot 7-Scenes pipeline that lists snapshots, for test/net/serve_without_display.sh:
# 60 kitchen frames per robot, 20 in common; the snapshots are what a server without a display
# cannot write.
name: kitchen_tiny_snapshots
robots:
  - id: 1
    grabber:
      type: seven_scenes
      params: {path: "${MAPFUSE_DATA:-../shared/data}/7scenes-redkitchen", first: 0, last: 59}
  - id: 2
    grabber:
      type: seven_scenes
      params: {path: "${MAPFUSE_DATA:-../shared/data}/7scenes-redkitchen", first: 40, last: 99}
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
  snapshots: [top]
