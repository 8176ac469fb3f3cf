# Template: two robots, each recorded on its own into a ROS 1 bag, fused into one map
# (docs/own-robots.md walks through it). Copy it, then set per robot the bag, its topics and,
# when the robots' clocks disagree, clock_offset_s:
#
#   build/bin/mapfuse run pipelines/fuse_two_robots_bag.yaml \
#     --set robots.0.grabber.params.path=robot1.bag --set robots.1.grabber.params.path=robot2.bag \
#     --out out/two_robots
#
# ROS 2 recordings: type: rosbag2 and the bag folders as path. Intrinsics and lens distortion come
# from each bag's CameraInfo (removed before SLAM). The robots link by appearance (each compares
# its new keyframes with the peer's keyframe summaries and verifies the best match by
# registration), which needs the robots to see some of the same place; to link by seeing each
# other instead, put AprilTags on the robots and use the `detector:` block below
# (docs/own-robots.md, "Markers or the trained detector").
name: fuse_two_robots_bag
robots:
  - id: 1
    grabber:
      type: rosbag
      params:
        path: ${MAPFUSE_BAG_ROBOT1:-robot1.bag}
        color_topic: /camera/rgb/image_color
        depth_topic: /camera/depth/image
        color_info_topic: /camera/rgb/camera_info
        depth_info_topic: /camera/depth/camera_info
        clock_offset_s: 0.0
  - id: 2
    grabber:
      type: rosbag
      params:
        path: ${MAPFUSE_BAG_ROBOT2:-robot2.bag}
        color_topic: /camera/rgb/image_color
        depth_topic: /camera/depth/image
        color_info_topic: /camera/rgb/camera_info
        depth_info_topic: /camera/depth/camera_info
        clock_offset_s: 0.0
poses: slam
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
# Robots carrying AprilTags (tag36h11, id = robot id): uncomment, and set links.detection: true.
# detector:
#   type: apriltag
#   params: {tag_size_m: 0.16}
fusion:
  fuser: {type: link_node, params: {refine_within_robot: false}}
  optimizer: {type: ceres}
  refiner: {type: fast_gicp, params: {voxel_m: 0.03, pixel_stride: 3}}
mapper:
  type: voxel
  params:
    leaf_size_m: 0.01
outputs:
  map: {type: ply, params: {binary: true}}
  snapshots: [top, perspective]
