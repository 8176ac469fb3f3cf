# The paper's experiment in the simulator (Chen et al., §III–IV): two robots map complementary
# halves of a room and meet twice. Each runs its own RGB-D SLAM; when robot1 sees robot2 (Haar
# cascade + grey-histogram check, paper §III.B) it asks robot2 for its latest keyframes, registers
# them against its own, and adds a link-node (§III.C). The server fuses both graphs (eq. 1–5),
# rejects inconsistent links, optimizes jointly and maps the keyframes at the fused poses (§III.D).
# The scene is rendered into OUT/sim first (needs an X server: run under xvfb-run -a) and reused by
# later runs; OUT/sim/scene_mesh.ply is the ground-truth geometry.
#
#   xvfb-run -a build/bin/mapfuse run pipelines/sim_rendezvous.yaml --out out/rendezvous
name: sim_rendezvous
simulate:
  scene: ../resources/sim/two_robots_room.yaml
poses: slam
slam:
  # 1200 ORB features, not the 600 of the kitchen: the far half of this room is beyond the 4.5 m
  # depth range and the other robot hides the middle of the view at each meeting, so fewer
  # features have depth. Measured on this scene (fused ATE of both robots): 600 features 0.050 m,
  # 900 0.034 m, 1200 0.022 m, 1500 0.021 m.
  keypoints: {type: orb, params: {max_features: 1200}}
  refiner: {type: fast_gicp, params: {voxel_m: 0.03, pixel_stride: 3}}
  graph: {type: keyframe_graph}
  optimizer: {type: ceres}
detector: {type: haar_histogram}
links:
  detection: true
  appearance: false
fusion:
  fuser: {type: link_node}
  optimizer: {type: ceres}
  # Dense refinement after the fusion (docs/fusion.md): overlapping keyframes of any robots
  # are registered at the fused poses and the graph is optimized again.
  # Measured: fused voxel map median 16.1 -> 10.5 mm, completeness 77.6 -> 87.4 %,
  # ATE 0.025 -> 0.012 m.
  refiner: {type: fast_gicp, params: {voxel_m: 0.03, pixel_stride: 3}}
# The TSDF mesh instead (map_mesh.ply): --set 'mapper={type: tsdf, params: {max_depth_m: 4.5}}'.
# The simulated Kinect sees to 4.5 m and the room is 6 m across; the tsdf default of 3 m (for real
# Kinect data, whose noise reaches the 4 cm truncation beyond that) leaves out a sixth of what the
# robots saw (completeness at ground-truth poses 72.7 % at 3 m, 84.9 % at 4.5 m).
# The voxel map takes depth up to the simulated sensor's 4.5 m range, not the mapper's 4.0 m
# default (for real Kinect noise): the robots saw that far, and the fused map covers 90.7 %
# instead of 87.4 % of what they saw, at a median distance to the room's surface of 8.6 instead
# of 7.7 mm (far readings are noisier; docs/evaluation.md §7).
mapper:
  type: voxel
  params:
    leaf_size_m: 0.01
    max_depth_m: 4.5
outputs:
  map: {type: ply, params: {binary: true}}
  snapshots: [top, perspective]
