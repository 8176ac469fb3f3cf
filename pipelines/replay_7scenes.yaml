# Replays the 7-Scenes "redkitchen" sequence (1000 real Kinect frames) at its ground-truth poses
# into one coloured 1 cm voxel map. The first pipeline of mapfuse: it checks the data path
# (grabber -> mapper -> exporters -> snapshots -> report) without any estimation.
#
#   build/bin/mapfuse run pipelines/replay_7scenes.yaml --out out/replay
#   build/bin/mapfuse run pipelines/replay_7scenes.yaml --set robots.0.grabber.params.last=99
name: replay_7scenes
robots:
  - id: 1
    grabber:
      type: seven_scenes
      params:
        path: ${MAPFUSE_DATA:-../shared/data}/7scenes-redkitchen
poses: ground_truth
mapper:
  type: voxel
  params:
    leaf_size_m: 0.01
outputs:
  map: {type: ply, params: {binary: true}}
  snapshots: [top, perspective]
