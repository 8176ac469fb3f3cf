# Single-robot RGB-D SLAM on a TUM RGB-D benchmark sequence as the benchmark ships it, a ROS 1 bag
# (rgbd_dataset_freiburg1_xyz.bag, ...): colour /camera/rgb/image_color, depth
# /camera/depth/image (32FC1, metres), intrinsics /camera/rgb/camera_info, ground truth on /tf
# from /world to the colour image's frame (the motion-capture pose of the colour camera's optical
# centre, as in the sequence's groundtruth.txt):
#
#   build/bin/mapfuse run pipelines/slam_tum_bag.yaml --set robots.0.grabber.params.path=BAG --out out/tum
#
# The bag defaults to ${MAPFUSE_TUM_BAG}. Depth is registered to colour in these recordings, so
# the colour camera's CameraInfo serves both images (depth_info_topic ''). The CameraInfo holds
# the ROS default calibration (fx = fy = 525), the same as slam_tum.yaml's default; for the
# benchmark's own calibration set camera: custom and fx, fy, cx, cy (`mapfuse describe rosbag`;
# freiburg1: 517.3 516.5 318.6 255.3). The SLAM stages are slam_tum.yaml's. A ROS 2 recording
# of the same topics runs with type: rosbag2 and the bag folder as path.
name: slam_tum_bag
robots:
  - id: 1
    grabber:
      type: rosbag
      params:
        path: ${MAPFUSE_TUM_BAG:-tum_sequence.bag}
        color_topic: /camera/rgb/image_color
        depth_topic: /camera/depth/image
        color_info_topic: /camera/rgb/camera_info
        depth_info_topic: ''
        gt_topic: /tf
        gt_parent_frame: /world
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
