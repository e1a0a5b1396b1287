# The cell's table arranged for order picking (read by repac-cell-mujoco when the
# sorting application's robot config names this file as `layout`). The hardware is
# the LEGO cell's (domains/lego/cell.yaml, bricks.yaml); the table differs: no
# baseplate, three empty order trays, and mixed bricks lying loose in a larger
# working area. Positions are x, y on the table top (m, world frame); yaw in
# degrees about +z.

trays:
  # An order tray: a grid of compartments, one ordered brick each, filled in
  # index order (<tray>_0, <tray>_1, ...). No `set`: the trays start empty.
  - name: tray_1
    pos: [0.34, 0.26]
    yaw_deg: 0
    grid: [3, 2]
    pitch: [0.045, 0.05]
  - name: tray_2
    pos: [0.51, 0.26]
    yaw_deg: 0
    grid: [3, 2]
    pitch: [0.045, 0.05]
  - name: tray_3
    pos: [0.51, -0.26]
    yaw_deg: 0
    grid: [3, 2]
    pitch: [0.045, 0.05]
tray_geometry:
  floor_thickness: 0.003
  rim_height: 0.006
  rim_thickness: 0.004
  margin: 0.036
  rgba: [0.55, 0.55, 0.6, 1.0]

storage:
  # The cell's buffer storage stays where it is (empty: order picking does not use it).
  name: storage
  pos: [0.30, -0.27]
  yaw_deg: 0
  pitch: [0.045, 0.055]
  thickness: 0.003
  rgba: [0.35, 0.35, 0.4, 1.0]
  rows:
    - [brick_2x4, brick_2x4]
    - [brick_2x2, brick_2x2]

loose:
  # The mixed bricks an order is picked from, scattered (seeded) in the working area
  # where the baseplate stands in the LEGO layout. Tool-down grasps need 0.34 m or
  # more from the base axis; 0.58 m is inside the comfortable reach.
  region: {x: [0.34, 0.55], y: [-0.15, 0.15]}
  min_distance: 0.04      # m between brick centres: detect_bricks tells every brick apart
  bricks:
    - {type: brick_2x2, colour: red, count: 3}
    - {type: brick_2x2, colour: blue, count: 3}
    - {type: brick_2x2, colour: yellow, count: 3}
    - {type: brick_2x2, colour: green, count: 3}
    - {type: brick_2x4, colour: red, count: 3}
    - {type: brick_2x4, colour: blue, count: 3}
    - {type: brick_2x4, colour: yellow, count: 3}
    - {type: brick_2x4, colour: green, count: 3}
