# Where things are on the table. Positions are x, y on the table top (m, world
# frame); yaw in degrees about +z. Everything is inside the arm's comfortable
# reach with the tool pointing down (0.30 to 0.60 m from the base axis).

baseplate:
  name: baseplate
  pos: [0.50, 0.0]
  yaw_deg: 0
  studs: [16, 16]
  thickness: 0.0032       # m (a LEGO plate)
  rgba: [0.3, 0.6, 0.3, 1.0]

trays:
  # A parts tray holds the bricks of one predefined set (see products.yaml) in a
  # grid of compartments, filled in order; the rim is low enough for the fingers.
  - name: tray_a
    pos: [0.34, 0.26]
    yaw_deg: 0
    grid: [3, 2]          # compartments along x, y
    pitch: [0.045, 0.05]  # m
    set: tower_set
  - name: tray_b
    pos: [0.51, 0.26]
    yaw_deg: 0
    grid: [3, 2]
    pitch: [0.045, 0.05]
    set: bridge_set
  - name: tray_c
    pos: [0.215, -0.40]
    yaw_deg: 0
    grid: [3, 2]
    pitch: [0.06, 0.05]   # wider along x: three 2x4 end to end, squeezed along their length
    set: pyramid_set
tray_geometry:
  floor_thickness: 0.003
  rim_height: 0.006
  rim_thickness: 0.004
  margin: 0.036           # m from the outer compartments to the rim (open fingers fit)
  rgba: [0.55, 0.55, 0.6, 1.0]

storage:
  # Buffer storage: a plate with a grid of typed slots (a slot takes one brick of
  # its type, long axis along the slot's x). Rows are listed from -y to +y.
  name: storage
  pos: [0.40, -0.27]
  yaw_deg: 0
  pitch: [0.045, 0.055]
  thickness: 0.003
  rgba: [0.35, 0.35, 0.4, 1.0]
  rows:
    - [brick_2x4, brick_2x4, brick_2x4, brick_2x4]
    - [brick_2x2, brick_2x2, brick_2x2, brick_2x2]

loose:
  # Bricks lying loose on the table at the start, scattered (seeded) in the region.
  # Tool-down grasps need 0.34 m or more from the base axis (axis 3 reaches its
  # +50 deg limit closer in) and the fingers must stay clear of the baseplate.
  region: {x: [0.34, 0.40], y: [-0.14, 0.14]}
  min_distance: 0.04      # m between brick centres
  bricks:
    - {type: brick_2x2, colour: red, count: 2}
    - {type: brick_2x4, colour: blue, count: 2}
