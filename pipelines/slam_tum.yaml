# Single-robot RGB-D SLAM on any TUM RGB-D folder (rgb.txt, depth.txt, optional groundtruth.txt):
#
#   build/bin/mapfuse run pipelines/slam_tum.yaml --set robots.0.grabber.params.path=DIR --out out/tum
#
# The folder defaults to ${MAPFUSE_TUM}; intrinsics default to the Kinect v1 values (see
# `mapfuse describe tum` for the freiburg presets).
name: slam_tum
robots:
  - id: 1
    grabber:
      type: tum
      params:
        path: ${MAPFUSE_TUM:-tum_sequence}
poses: slam
slam:
  keypoints: {type: orb, params: {max_features: 600}}
  refiner: {type: fast_gicp, params: {voxel_m: 0.03, pixel_stride: 3}}
  graph: {type: keyframe_graph}
  optimizer: {type: ceres}
mapper:
  type: voxel
  params:
    leaf_size_m: 0.01
outputs:
  map: {type: ply, params: {binary: true}}
  snapshots: [top, perspective]
