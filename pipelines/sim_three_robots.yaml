# Three robots in the simulated office (resources/sim/three_robots_office.yaml): robot1 maps the
# west, robot2 the east, robot3 crosses the middle. Links come from detections (paper §III.C) and
# from appearance matches between keyframes (beyond the paper); the server attaches every robot
# through a spanning tree of consistent links and optimizes the merged graph of all three.
#
#   xvfb-run -a build/bin/mapfuse run pipelines/sim_three_robots.yaml --out out/office
name: sim_three_robots
simulate:
  scene: ../resources/sim/three_robots_office.yaml
poses: slam
slam:
  keypoints: {type: orb, params: {max_features: 600}}
  refiner: {type: fast_gicp, params: {voxel_m: 0.03, pixel_stride: 3}}
  graph: {type: keyframe_graph}
  optimizer: {type: ceres}
detector: {type: haar_histogram}
links:
  detection: true
  appearance: true
fusion:
  fuser: {type: link_node}
  optimizer: {type: ceres}
mapper:
  type: voxel
  params:
    leaf_size_m: 0.01
outputs:
  map: {type: ply, params: {binary: true}}
  snapshots: [top, perspective]
