# Six robots in a 9.6 m x 9.6 m hall around a central column (1.8 m across, floor to ceiling).
# They start as a convoy on a nine-sided loop round the column (edges of 1.6 m, corners 2.34 m
# from the centre), one robot per corner, and drive it anticlockwise: each robot has the next one
# 1.6 m ahead, about 20 deg to its left, and the one after that at the edge of its view. After two
# edges every robot turns outwards and drives two edges of a wider loop (corners 3.6 m from the
# centre), inside a ring of posts. All paths are one path turned by 40 deg per robot, driven at
# the same speed, so the convoy keeps its shape: robots k and k+1 meet most of the time, robots
# three or more apart (robot1 and robot4, 5, 6; robot2 and 5, 6; robot3 and 6) are never in
# each other's view. Some of them see places the other saw (robot1-robot4 and robot3-robot6 get
# appearance links); robot1-robot5, 1-6, 2-5 and 2-6 do not, and are joined only through the
# others (docs/scale.md). Render with
#   xvfb-run -a mapfuse simulate resources/sim/six_robots_hall.yaml --out sim_hall
seed: 31
room:
  size_m: [9.6, 9.6]
  height_m: 2.8
  floor: tiles
  walls: concrete
  ceiling: plain
  wall_color: [0.82, 0.8, 0.74]
  floor_color: [0.55, 0.52, 0.48]
lights:
  - {position_m: [-2.5, -2.5, 2.6], intensity: 0.4}
  - {position_m: [2.5, -2.5, 2.6], intensity: 0.4}
  - {position_m: [2.5, 2.5, 2.6], intensity: 0.4}
  - {position_m: [-2.5, 2.5, 2.6], intensity: 0.4}
posters: {count: 28, min_size_m: 0.5, max_size_m: 1.2, center_height_m: 1.3}
furniture:
  - {type: cylinder, center_m: [0.0, 0.0], size_m: [1.8, 1.8, 2.8], texture: brick, color: [0.72, 0.45, 0.35]}
  # A ring of posts 4.3 m from the centre, each one different: a robot on the inner loop looks
  # along a tangent, across the hall, and the walls there are 5-6 m away, beyond the sensor; the
  # posts are within 3.6 m of every such view.
  - {type: cylinder, center_m: [4.153, 1.113], size_m: [0.35, 0.35, 2.8], texture: wood, color: [0.75, 0.6, 0.4]}
  - {type: cylinder, center_m: [3.041, 3.041], size_m: [0.45, 0.45, 1.4], texture: tiles, color: [0.4, 0.55, 0.7]}
  - {type: cylinder, center_m: [1.113, 4.153], size_m: [0.30, 0.30, 2.8], texture: concrete, color: [0.7, 0.72, 0.75]}
  - {type: cylinder, center_m: [-1.113, 4.153], size_m: [0.40, 0.40, 2.8], texture: carpet, color: [0.3, 0.45, 0.3]}
  - {type: cylinder, center_m: [-3.041, 3.041], size_m: [0.35, 0.35, 1.8], texture: brick, color: [0.65, 0.3, 0.25]}
  - {type: cylinder, center_m: [-4.153, 1.113], size_m: [0.50, 0.50, 2.8], texture: wood, color: [0.55, 0.38, 0.22]}
  - {type: cylinder, center_m: [-4.153, -1.113], size_m: [0.30, 0.30, 1.2], texture: tiles, color: [0.85, 0.8, 0.6]}
  - {type: cylinder, center_m: [-3.041, -3.041], size_m: [0.45, 0.45, 2.8], texture: carpet, color: [0.6, 0.3, 0.5]}
  - {type: cylinder, center_m: [-1.113, -4.153], size_m: [0.40, 0.40, 2.8], texture: concrete, color: [0.5, 0.5, 0.55]}
  - {type: cylinder, center_m: [1.113, -4.153], size_m: [0.35, 0.35, 1.6], texture: brick, color: [0.75, 0.5, 0.4]}
  - {type: cylinder, center_m: [3.041, -3.041], size_m: [0.50, 0.50, 2.8], texture: tiles, color: [0.5, 0.7, 0.5]}
  - {type: cylinder, center_m: [4.153, -1.113], size_m: [0.30, 0.30, 2.8], texture: wood, color: [0.8, 0.65, 0.45]}
  - {type: shelf, center_m: [-2.4, 4.58], size_m: [1.6, 0.4, 1.9], texture: wood, color: [0.75, 0.6, 0.4]}
  - {type: shelf, center_m: [4.58, 2.5], size_m: [1.4, 0.4, 1.7], yaw_deg: -90, texture: wood, color: [0.55, 0.38, 0.22]}
  - {type: shelf, center_m: [2.2, -4.58], size_m: [1.6, 0.4, 1.9], yaw_deg: 180, texture: wood, color: [0.85, 0.85, 0.82]}
  - {type: shelf, center_m: [-4.58, -2.3], size_m: [1.4, 0.4, 1.7], yaw_deg: 90, texture: wood, color: [0.7, 0.5, 0.3]}
  - {type: table, center_m: [-3.9, 3.9], size_m: [1.2, 0.7, 0.74], texture: wood, color: [0.6, 0.45, 0.3]}
  - {type: table, center_m: [3.9, -3.9], size_m: [1.2, 0.7, 0.74], yaw_deg: 90, texture: tiles, color: [0.8, 0.8, 0.8]}
  - {type: box, center_m: [3.9, 3.9], size_m: [0.8, 0.6, 1.2], texture: brick, color: [0.65, 0.3, 0.25]}
  - {type: cylinder, center_m: [-3.9, -3.9], size_m: [0.5, 0.5, 1.0], texture: carpet, color: [0.3, 0.45, 0.3]}
# The three looks of the office's robots (dark, light grey, red carpet), each twice: the robot
# detector was trained on them.
robots:
  - name: robot1
    color: [0.15, 0.15, 0.15]
    speed_mps: 0.45
    path: [[-0.406, -2.304], [1.17, -2.026], [2.199, -0.8], [3.383, -1.231], [3.383, 1.231], [1.8, 3.118]]
  - name: robot2
    color: [0.75, 0.75, 0.78]
    speed_mps: 0.45
    path: [[1.17, -2.026], [2.199, -0.8], [2.199, 0.8], [3.383, 1.231], [1.8, 3.118], [-0.625, 3.545]]
  - name: robot3
    color: [0.7, 0.2, 0.15]
    texture: carpet
    speed_mps: 0.45
    path: [[2.199, -0.8], [2.199, 0.8], [1.17, 2.026], [1.8, 3.118], [-0.625, 3.545], [-2.758, 2.314]]
  - name: robot4
    color: [0.3, 0.3, 0.32]
    speed_mps: 0.45
    path: [[2.199, 0.8], [1.17, 2.026], [-0.406, 2.304], [-0.625, 3.545], [-2.758, 2.314], [-3.6, 0.0]]
  - name: robot5
    color: [0.85, 0.85, 0.82]
    speed_mps: 0.45
    path: [[1.17, 2.026], [-0.406, 2.304], [-1.793, 1.504], [-2.758, 2.314], [-3.6, 0.0], [-2.758, -2.314]]
  - name: robot6
    color: [0.65, 0.22, 0.18]
    texture: carpet
    speed_mps: 0.45
    path: [[-0.406, 2.304], [-1.793, 1.504], [-2.34, 0.0], [-3.6, 0.0], [-2.758, -2.314], [-0.625, -3.545]]
