# Two TurtleBot-like robots map complementary halves of a 6 m x 4.5 m room (robot1 the north
# half, y > 0; robot2 the south half) and meet twice, as in the paper's experiment (Chen et al.,
# §IV): at the start robot1 follows robot2 east along the central aisle, 1.4 m behind and 0.5 m
# to the side (both within the 4.5 m depth range of the east end; every turn keeps at least
# about 0.6 m to what the camera faces, above the Kinect's 0.5 m minimum), so robot1 sees robot2 while both cameras look at the same end of the room; then each
# loops through its half, and at the end they come back into the aisle in the same order, robot2
# again ahead of robot1. (Robots facing each other would see each other too, but not a common
# view, and a link-node needs both: detection, then registration of the two robots' images.)
# Render with
#   xvfb-run -a mapfuse simulate resources/sim/two_robots_room.yaml --out sim_out
seed: 1
layout_jitter_m: 0.05
room:
  size_m: [6.0, 4.5]
  height_m: 2.7
  floor: wood
  walls: concrete
  ceiling: plain
  wall_color: [0.86, 0.83, 0.76]
  floor_color: [0.72, 0.52, 0.33]
lights:
  - {position_m: [-1.5, 0.0, 2.5], intensity: 0.55}
  - {position_m: [1.5, 0.0, 2.5], intensity: 0.55}
posters: {count: 12, min_size_m: 0.45, max_size_m: 1.0, center_height_m: 1.2}
furniture:
  # north half (robot1)
  - {type: shelf, center_m: [-1.0, 2.03], size_m: [1.2, 0.4, 1.8], yaw_deg: 0, texture: wood, color: [0.6, 0.42, 0.25]}
  - {type: shelf, center_m: [1.3, 2.03], size_m: [1.0, 0.4, 1.5], yaw_deg: 0, texture: wood, color: [0.8, 0.8, 0.78]}
  - {type: box, center_m: [2.65, 2.0], size_m: [0.6, 0.4, 1.0], texture: brick, color: [0.7, 0.35, 0.25]}
  - {type: box, center_m: [2.72, 1.1], size_m: [0.5, 0.7, 0.9], texture: tiles, color: [0.35, 0.5, 0.7]}
  - {type: cylinder, center_m: [-1.4, 0.95], size_m: [0.4, 0.4, 0.65], texture: carpet, color: [0.3, 0.6, 0.35]}
  # south half (robot2)
  - {type: table, center_m: [0.2, -1.9], size_m: [1.4, 0.6, 0.75], yaw_deg: 0, texture: wood, color: [0.55, 0.35, 0.2]}
  - {type: shelf, center_m: [-1.9, -2.03], size_m: [1.1, 0.4, 1.7], yaw_deg: 180, texture: wood, color: [0.75, 0.6, 0.4]}
  - {type: box, center_m: [2.0, -2.0], size_m: [0.8, 0.4, 0.6], texture: carpet, color: [0.6, 0.25, 0.3]}
  - {type: cylinder, center_m: [-2.7, -1.3], size_m: [0.3, 0.3, 1.1], texture: tiles, color: [0.8, 0.8, 0.5]}
  - {type: box, center_m: [1.3, -0.95], size_m: [0.45, 0.45, 0.5], texture: brick, color: [0.5, 0.45, 0.4]}
  # the ends of the aisle, seen at both meetings
  - {type: box, center_m: [2.78, -0.1], size_m: [0.4, 0.9, 1.1], texture: tiles, color: [0.8, 0.75, 0.6]}
  - {type: shelf, center_m: [-2.8, 0.0], size_m: [1.0, 0.35, 1.4], yaw_deg: 90, texture: wood, color: [0.5, 0.32, 0.2]}
camera:
  mount_height_m: 0.45
robots:
  - name: robot1
    color: [0.15, 0.15, 0.15]
    speed_mps: 0.45
    turn_radius_m: 0.35
    path: [[-1.5, 0.25], [-0.2, 0.25], [0.6, 0.8], [0.6, 1.3], [-2.0, 1.3], [-2.0, 0.8],
           [-1.5, 0.25], [0.2, 0.25]]
  - name: robot2
    color: [0.75, 0.75, 0.78]
    speed_mps: 0.45
    turn_radius_m: 0.35
    path: [[-0.1, -0.25], [1.0, -0.25], [1.9, -0.5], [1.9, -1.4], [-0.3, -1.4], [-0.3, -0.25],
           [1.2, -0.25]]
