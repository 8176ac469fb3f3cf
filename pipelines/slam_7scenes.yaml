# Single-robot RGB-D SLAM on the 1000-frame 7-Scenes kitchen (paper §III.A): ORB features +
# RANSAC against the last keyframe, GICP refinement on the organised depth image (fast_gicp), a keyframe pose graph with loop closures,
# optimized with Ceres. The dataset's poses are used only to score the result (ATE in report.json).
# Kinect v1 depth: the refiner uses depth up to 3 m (the usual cut-off of dense RGB-D SLAM) and
# weighs points by the sensor's depth noise (sigma_z = 1.6e-3 z^2, Khoshelham & Elberink 2012);
# the recent keyframes are loop candidates too, and finish() adds a dense pass of edges between
# every pair of keyframes that overlap at the optimized poses (docs/registration.md).
# The colour camera has its own pinhole (Kinect v1 colour focal 525 px; the dataset gives only the
# depth camera's 585 for both), so keypoints are lifted along their true bearings, and the
# refiner weighs the keypoint inliers (reprojection + inverse depth with the same depth noise)
# beside GICP in one Gauss-Newton cost (feature_weight 1: both terms in their own statistical
# units). Measured: ATE 0.0394 m without the two, 0.0352 m with the colour focal alone, 0.0259 m
# with both (docs/registration.md, "The colour camera's focal length and keypoints inside GICP").
#
#   build/bin/mapfuse run pipelines/slam_7scenes.yaml --out out/slam
name: slam_7scenes
robots:
  - id: 1
    grabber:
      type: seven_scenes
      params:
        path: ${MAPFUSE_DATA:-../shared/data}/7scenes-redkitchen
        color_fx: 525
        color_fy: 525
poses: slam
slam:
  keypoints: {type: orb, params: {max_features: 600}}
  refiner:
    type: fast_gicp
    params: {voxel_m: 0.03, pixel_stride: 3, max_depth_m: 3.0, depth_noise: 0.0016,
             feature_weight: 1.0}
  graph:
    type: keyframe_graph
    params:
      loop_skip_recent: 1
      loop_candidates: 5
      dense_radius_m: 0.8
      dense_max_angle_deg: 30
  optimizer: {type: ceres}
mapper:
  type: voxel
  params:
    leaf_size_m: 0.01
outputs:
  map: {type: ply, params: {binary: true}}
  snapshots: [top, perspective]
