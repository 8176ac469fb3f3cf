# Single-robot RGB-D SLAM on any TUM RGB-D folder (rgb.txt, depth.txt, optional groundtruth.txt):
#
#   build/bin/mapfuse run pipelines/slam_tum.yaml --set robots.0.grabber.params.path=DIR --out out/tum
#
# The folder defaults to ${MAPFUSE_TUM}; intrinsics default to the Kinect v1 values (see
# `mapfuse describe tum` for the freiburg presets).
# fast_gicp weighs the keypoint inliers (reprojection + inverse depth) beside GICP
# (feature_weight 1, docs/registration.md, "The colour camera's focal length and
# keypoints inside GICP"); TUM colour is registered to depth, so the
# keypoints' bearings use the depth camera's intrinsics. Measured with this pipeline on the
# simulator's two TUM-format sequences (sim_rendezvous's robot1 / robot2, their ground truth):
# ATE 0.0284 / 0.0243 m at weight 0, 0.0234 / 0.0208 m at weight 1.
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
  refiner: {type: fast_gicp, params: {voxel_m: 0.03, pixel_stride: 3, feature_weight: 1.0}}
  graph: {type: keyframe_graph}
  optimizer: {type: ceres}
mapper:
  type: voxel
  params:
    leaf_size_m: 0.01
outputs:
  map: {type: ply, params: {binary: true}}
  snapshots: [top, perspective]
