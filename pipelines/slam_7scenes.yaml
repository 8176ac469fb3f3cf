# Single-robot RGB-D SLAM on the 1000-frame 7-Scenes kitchen (paper §III.A): ORB features +
# RANSAC against the last keyframe, GICP refinement on the organised depth image (fast_gicp), a keyframe pose graph with loop closures,
# optimized with Ceres. The dataset's poses are used only to score the result (ATE in report.json).
#
#   build/bin/mapfuse run pipelines/slam_7scenes.yaml --out out/slam
name: slam_7scenes
robots:
  - id: 1
    grabber:
      type: seven_scenes
      params:
        path: ${MAPFUSE_DATA:-../shared/data}/7scenes-redkitchen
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
