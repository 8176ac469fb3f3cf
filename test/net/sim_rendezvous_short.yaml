# The simulated rendezvous (pipelines/sim_rendezvous.yaml) on its first meeting only, for the
# distributed test: the embedded run renders the scene, the agents read that rendering.
name: sim_rendezvous_short
simulate:
  scene: ../../resources/sim/two_robots_room.yaml
  frames: 200
poses: slam
slam:
  keypoints: {type: orb, params: {max_features: 600}}
  refiner: {type: fast_gicp, params: {voxel_m: 0.03, pixel_stride: 3}}
  graph: {type: keyframe_graph}
  optimizer: {type: ceres}
detector: {type: haar_histogram}
links: {detection: true, appearance: false}
fusion:
  fuser: {type: link_node}
  optimizer: {type: ceres}
mapper: {type: voxel, params: {leaf_size_m: 0.02}}
outputs:
  map: {type: ply, params: {binary: true}}
  snapshots: []
