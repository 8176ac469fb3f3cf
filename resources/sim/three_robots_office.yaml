# Three robots in a 9 m x 6 m office with desks, shelves and pillars. robot1 maps the west part,
# robot2 the east part, robot3 the middle; robot1 and robot2 meet at the start in the central
# corridor, robot3 meets robot2 half way and robot1 near the end. Render with
#   xvfb-run -a mapfuse simulate resources/sim/three_robots_office.yaml --out sim_office
seed: 11
layout_jitter_m: 0.05
room:
  size_m: [9.0, 6.0]
  height_m: 2.8
  floor: carpet
  walls: concrete
  ceiling: plain
  wall_color: [0.8, 0.79, 0.74]
  floor_color: [0.45, 0.5, 0.55]
lights:
  - {position_m: [-3.0, 0.0, 2.6], intensity: 0.45}
  - {position_m: [0.0, 0.0, 2.6], intensity: 0.45}
  - {position_m: [3.0, 0.0, 2.6], intensity: 0.45}
posters: {count: 16, min_size_m: 0.5, max_size_m: 1.2, center_height_m: 1.3}
furniture:
  - {type: table, center_m: [-3.2, 2.4], size_m: [1.4, 0.7, 0.74], texture: wood, color: [0.75, 0.6, 0.4]}
  - {type: table, center_m: [-1.2, 2.4], size_m: [1.4, 0.7, 0.74], texture: wood, color: [0.7, 0.55, 0.35]}
  - {type: shelf, center_m: [1.2, 2.78], size_m: [1.6, 0.4, 1.9], texture: wood, color: [0.85, 0.85, 0.82]}
  - {type: table, center_m: [3.4, 2.4], size_m: [1.4, 0.7, 0.74], texture: tiles, color: [0.8, 0.8, 0.8]}
  - {type: table, center_m: [-3.2, -2.4], size_m: [1.4, 0.7, 0.74], texture: wood, color: [0.6, 0.45, 0.3]}
  - {type: shelf, center_m: [-0.8, -2.78], size_m: [1.6, 0.4, 1.9], yaw_deg: 180, texture: wood, color: [0.55, 0.38, 0.22]}
  - {type: table, center_m: [1.6, -2.4], size_m: [1.4, 0.7, 0.74], texture: wood, color: [0.8, 0.65, 0.45]}
  - {type: box, center_m: [3.9, -2.5], size_m: [0.8, 0.6, 1.2], texture: brick, color: [0.65, 0.3, 0.25]}
  - {type: cylinder, center_m: [-1.5, 0.0], size_m: [0.35, 0.35, 2.8], texture: concrete, color: [0.8, 0.78, 0.75]}
  - {type: cylinder, center_m: [1.5, 0.0], size_m: [0.35, 0.35, 2.8], texture: concrete, color: [0.8, 0.78, 0.75]}
  - {type: box, center_m: [-4.25, 0.0], size_m: [0.4, 1.2, 1.0], texture: tiles, color: [0.4, 0.55, 0.7]}
  - {type: shelf, center_m: [4.28, 0.2], size_m: [1.4, 0.35, 1.6], yaw_deg: -90, texture: wood, color: [0.7, 0.5, 0.3]}
  - {type: box, center_m: [0.0, 1.2], size_m: [0.6, 0.6, 0.8], texture: carpet, color: [0.3, 0.45, 0.3]}
robots:
  - name: robot1
    color: [0.15, 0.15, 0.15]
    speed_mps: 0.45
    path: [[-3.6, -0.7], [-0.5, -0.7], [-0.5, -1.6], [-3.8, -1.6], [-3.8, 1.5], [-0.6, 1.5],
           [-0.6, 0.6], [-2.8, 0.6]]
  - name: robot2
    color: [0.75, 0.75, 0.78]
    speed_mps: 0.45
    path: [[3.6, -0.4], [0.6, -0.4], [0.6, 1.6], [3.8, 1.6], [3.8, -1.5], [0.8, -1.5]]
  - name: robot3
    color: [0.7, 0.2, 0.15]
    texture: carpet
    speed_mps: 0.4
    start_delay_s: 3.0
    path: [[0.0, -2.2], [0.0, -1.0], [2.8, -1.0], [2.8, 0.6], [0.0, 0.6], [-2.0, 0.4], [-3.6, -0.2]]
