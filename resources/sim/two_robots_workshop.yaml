# Two robots in a 6.5 m x 5.5 m workshop. The validation scene of the robot detector
# (docs/detection.md): detector settings are chosen on it, never on the evaluation scene
# two_robots_lab, and neither is used in training. Other room size, textures, furniture, seed and
# robot colours than the training scenes (two_robots_room, three_robots_office) and the lab.
# robot2 patrols the room in a loop while robot1 crosses it and turns back, so they see each other
# head-on, from behind and from the side at 1-4 m, often at 3-4 m. Render with
#   xvfb-run -a mapfuse simulate resources/sim/two_robots_workshop.yaml --out sim_workshop
seed: 57
layout_jitter_m: 0.05
room:
  size_m: [6.5, 5.5]
  height_m: 2.6
  floor: concrete
  walls: plain
  ceiling: plain
  wall_color: [0.9, 0.88, 0.8]
  floor_color: [0.5, 0.5, 0.52]
lights:
  - {position_m: [-1.6, 1.2, 2.4], intensity: 0.6}
  - {position_m: [1.6, -1.2, 2.4], intensity: 0.6}
posters: {count: 8, min_size_m: 0.5, max_size_m: 1.2, center_height_m: 1.4}
furniture:
  - {type: table, center_m: [-1.8, 2.35], size_m: [2.0, 0.7, 0.85], texture: concrete, color: [0.6, 0.6, 0.62]}
  - {type: shelf, center_m: [1.3, 2.55], size_m: [1.6, 0.35, 2.0], texture: wood, color: [0.5, 0.35, 0.25]}
  - {type: box, center_m: [2.9, 1.9], size_m: [0.6, 0.6, 0.6], texture: carpet, color: [0.7, 0.2, 0.2]}
  - {type: shelf, center_m: [3.05, -0.4], size_m: [1.4, 0.35, 1.5], yaw_deg: -90, texture: wood, color: [0.75, 0.7, 0.6]}
  - {type: table, center_m: [0.6, -2.4], size_m: [1.6, 0.6, 0.8], texture: wood, color: [0.45, 0.3, 0.2]}
  - {type: box, center_m: [-2.7, -2.2], size_m: [0.8, 0.8, 1.4], texture: tiles, color: [0.3, 0.4, 0.3]}
  - {type: cylinder, center_m: [-2.9, 0.4], size_m: [0.5, 0.5, 0.9], texture: brick, color: [0.7, 0.5, 0.4]}
  - {type: cylinder, center_m: [0.0, 0.0], size_m: [0.3, 0.3, 2.6], texture: concrete, color: [0.85, 0.85, 0.8]}
robots:
  - name: robot1
    color: [0.25, 0.45, 0.25]
    speed_mps: 0.3
    turn_radius_m: 0.35
    path: [[-2.5, -0.8], [2.0, -0.8], [-2.0, -0.5], [-1.6, 1.0], [2.0, 0.8]]
  - name: robot2
    color: [0.9, 0.9, 0.86]
    speed_mps: 0.4
    turn_radius_m: 0.4
    path: [[2.2, 1.5], [-2.2, 1.5], [-2.2, -1.6], [2.2, -1.6], [2.2, 1.5], [-1.0, 1.5]]
