# Two robots in a 7 m x 5 m lab with benches, shelves and cabinets along the walls and an open
# floor in the middle. Made for evaluating the robot detector (docs/detection.md) on a scene that
# was never used in training: other room size, floor and wall textures, furniture, lights, seed and
# robot colours than two_robots_room and three_robots_office. robot1 creeps about the west end
# facing east while robot2 sweeps the rest of the floor in north-south lanes 1-4 m in front of it
# (side views at every range), then comes back west towards robot1 and turns away (head-on and
# rear views; robot2 sees robot1 on those legs). Render with
#   xvfb-run -a mapfuse simulate resources/sim/two_robots_lab.yaml --out sim_lab
seed: 41
layout_jitter_m: 0.05
room:
  size_m: [7.0, 5.0]
  height_m: 3.0
  floor: tiles
  walls: brick
  ceiling: plain
  wall_color: [0.78, 0.8, 0.84]
  floor_color: [0.62, 0.64, 0.6]
lights:
  - {position_m: [-2.2, -1.0, 2.8], intensity: 0.5}
  - {position_m: [0.0, 1.0, 2.8], intensity: 0.5}
  - {position_m: [2.2, -1.0, 2.8], intensity: 0.5}
posters: {count: 10, min_size_m: 0.4, max_size_m: 0.9, center_height_m: 1.5}
furniture:
  # benches along the north and south walls
  - {type: table, center_m: [-2.0, 2.15], size_m: [1.8, 0.7, 0.9], texture: tiles, color: [0.85, 0.85, 0.85]}
  - {type: table, center_m: [1.0, 2.15], size_m: [1.6, 0.7, 0.9], texture: wood, color: [0.65, 0.5, 0.35]}
  - {type: table, center_m: [-1.6, -2.15], size_m: [1.4, 0.7, 0.75], texture: wood, color: [0.7, 0.55, 0.4]}
  # shelves and cabinets
  - {type: shelf, center_m: [-3.3, 0.0], size_m: [1.2, 0.35, 1.6], yaw_deg: 90, texture: wood, color: [0.45, 0.3, 0.2]}
  - {type: shelf, center_m: [1.6, -2.3], size_m: [1.4, 0.35, 1.8], yaw_deg: 180, texture: wood, color: [0.8, 0.78, 0.7]}
  - {type: box, center_m: [3.2, 2.1], size_m: [0.4, 0.6, 1.2], texture: concrete, color: [0.55, 0.6, 0.55]}
  - {type: box, center_m: [3.25, 0.3], size_m: [0.4, 1.0, 0.8], texture: tiles, color: [0.4, 0.5, 0.45]}
  - {type: box, center_m: [3.1, -1.9], size_m: [0.6, 0.5, 0.7], texture: brick, color: [0.6, 0.4, 0.3]}
  - {type: cylinder, center_m: [-3.0, -2.0], size_m: [0.45, 0.45, 1.0], texture: carpet, color: [0.25, 0.4, 0.6]}
robots:
  - name: robot1
    color: [0.2, 0.25, 0.45]
    speed_mps: 0.15
    turn_radius_m: 0.35
    path: [[-2.8, 0.2], [-2.1, 0.0], [-2.6, -0.9], [-2.6, 0.9], [-2.0, 0.4]]
  - name: robot2
    color: [0.8, 0.7, 0.5]
    speed_mps: 0.45
    turn_radius_m: 0.4
    path: [[-1.2, -1.5], [-1.2, 1.6], [-0.2, 1.6], [-0.2, -1.6], [0.8, -1.6], [0.8, 1.6],
           [1.8, 1.6], [1.8, -0.3], [-0.8, -0.3], [-0.8, -1.5], [0.6, -1.5]]
