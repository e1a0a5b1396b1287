# The example LEGO cell: arm, gripper, table, physics and camera.
# SI units: metres, radians (given here in degrees where marked *_deg), kilograms,
# seconds, newtons. World frame: z up, x away from the robot towards the work area.
#
# Read by repac_cell_mujoco.data.load_cell_data(); the scene is built from it with
# dm_control.mjcf.

physics:
  timestep: 0.002          # s; stiff pads (solref 0.004) need dt <= 2 ms
  control_substeps: 4      # physics steps per control cycle -> 8 ms cycle
  integrator: implicitfast # implicit in the actuator damping: stiff PD gains stay stable
  cone: elliptic           # needed for the pads' own friction damping (solreffriction)
  sleep: true              # resting bricks fall asleep (CELL_FACTS: ~10x faster)

table:
  size: [1.2, 1.2]         # m, top surface x, y
  height: 0.75             # m, z of the table top
  centre: [0.3, 0.0]       # m, x, y of the table centre

arm:
  name: irb140
  base: [0.0, 0.0]         # m, x, y of the base on the table top
  # ABB IRB 140 kinematics (product specification 3HAC041346 / data sheet
  # ROB0013EN): reach 810 mm to the wrist centre = a1 + a2 + d4 = 70 + 360 + 380;
  # axis 2 at 352 mm above the base plate, wrist centre to flange 65 mm.
  # Zero position: upper arm vertical, forearm horizontal pointing +x, flange
  # facing +x (ABB convention). Axes 2, 3 and 5 turn about +y so that positive
  # angles lean the upper arm forward and tilt forearm and tool downwards.
  base_height: 0.352
  a1: 0.070
  a2: 0.360
  d4: 0.380
  d6: 0.065
  joints:
    # name, axis limits (deg, data sheet), max speed (deg/s, data sheet), acceleration
    # (deg/s^2) and jerk (deg/s^3), armature (kg m^2: ASSUMED reflected rotor inertia,
    # gear ratios ~100), position gain kp (N m/rad) and velocity gain kv (N m s/rad),
    # tuned in the cell for ~10 Hz stiff tracking.
    # Accelerations and jerks are ASSUMED: ABB publishes none for the IRB 140. They are
    # sized from the data sheet's standard cycle (25 x 300 x 25 mm in 0.85 s, below):
    # a 300 mm leg at 1 m/s needs about 10 m/s^2 at the TCP, i.e. about 1600 deg/s^2
    # on axis 1 at 0.4 m radius, which is then about 0.13 s to full speed on axes 1-3
    # and 0.1 s on the wrist; jerk reaches that acceleration in 20 ms (axes 1-3) and
    # 15 ms (wrist); the motions feed the torque of their accelerations forward, so the
    # servos track them and stop without overshoot.
    - {name: j1, range_deg: [-180, 180], speed_deg: 200, accel_deg: 1600, jerk_deg: 80000,  armature: 2.0, kp: 25000, kv: 800}
    - {name: j2, range_deg: [-90, 110],  speed_deg: 200, accel_deg: 1600, jerk_deg: 80000,  armature: 2.0, kp: 25000, kv: 800}
    - {name: j3, range_deg: [-230, 50],  speed_deg: 260, accel_deg: 2000, jerk_deg: 100000, armature: 1.0, kp: 10000, kv: 300}
    - {name: j4, range_deg: [-200, 200], speed_deg: 360, accel_deg: 3600, jerk_deg: 240000, armature: 0.3, kp: 3000,  kv: 60}
    - {name: j5, range_deg: [-115, 115], speed_deg: 360, accel_deg: 3600, jerk_deg: 240000, armature: 0.3, kp: 3000,  kv: 60}
    - {name: j6, range_deg: [-400, 400], speed_deg: 450, accel_deg: 4400, jerk_deg: 290000, armature: 0.1, kp: 1000,  kv: 20}
  # Link masses (kg): ASSUMED split of the 98 kg robot (the base is fixed).
  link_masses: [25.0, 15.0, 12.0, 4.0, 2.0, 0.3]
  home_deg: [0, 0, 0, 0, 90, 0]   # tool pointing down over the work area
  # Arm turned away so the overhead camera sees the whole work area (at home the
  # forearm, 0.3 m below the camera, hides a band across the image).
  camera_clear_deg: [180, -20, 0, 0, 90, 0]
  max_tcp_speed: 2.5       # m/s, the IRB 140 data sheet's TCP speed
  # Standard cycle of the ABB IRB 140 data sheet (ROB0013EN): "25 x 300 x 25 mm
  # cycle with 1 kg: 0.85 s" (up 25 mm, 300 mm across, down 25 mm, and back). The
  # figure is as quoted in issue 3; it was not re-checked against the PDF offline.
  # bench/bench_stage1_cycle.py compares the cell with it.
  standard_cycle: {up: 0.025, across: 0.300, payload: 1.0, time: 0.85}
  # Settling at the end of a motion: done when every joint is within
  # settle_tolerance (rad) of the target and slower than settle_speed (rad/s),
  # or after settle_timeout (s).
  settle_tolerance: 2.0e-5
  settle_speed: 2.0e-3
  settle_timeout: 0.5

gripper:
  # Robotiq 2F-85 like: 85 mm stroke, two slide fingers (0 to 42.5 mm each)
  # coupled by an equality so the jaws self-centre, one force-limited position
  # actuator on their sum (the opening width). 2F-85: 0.9 kg, grip force 20-235 N.
  mass: 0.9
  finger_mass: 0.05
  stroke: 0.085
  tcp_offset: 0.150        # m, flange to TCP (centre between the pads)
  palm_length: 0.095       # m, flange to the finger roots
  pad: {half_thickness: 0.0025, half_width: 0.007, half_height: 0.007}
  pad_friction: [1.0, 0.01, 0.0001]
  pad_solref: [0.004, 1]           # CELL_FACTS: stiff pads or bricks are squeezed through
  pad_solimp: [0.99, 0.999, 0.001]
  pad_friction_damping: 1.8  # b * timestep of the pad friction rows (see scene._pad_pairs)
  kp: 1500                 # N/m on the width
  finger_damping: 4.0      # N s/m per finger
  # Finger speeds: the 2F-85 data sheet gives 20-150 mm/s (speed_range, per finger;
  # grip() refuses others). The squeeze itself runs at close_speed (CELL_FACTS: 25 mm/s
  # had no failures in 400 trials, 75 mm/s popped ~1 %); a close that names the object's
  # width travels faster up to contact_margin per pad before it.
  speed_range: [0.020, 0.150]
  close_speed: 0.025       # m/s per finger: the squeeze, and closes that name no width
  open_speed: 0.05         # m/s per finger: the default opening speed
  contact_margin: 0.002    # m per pad: where a fast close slows down to close_speed
  force_range: [1.0, 100.0]  # N allowed for grip(); 2F-85 goes to 235 N
  default_force: 20.0
  contact_force_threshold: 0.5  # N per pad for "holding"

camera:
  name: overhead
  pos: [0.42, 0.0, 1.75]   # m, 1 m above the table top, looking straight down
  fovy_deg: 50
  resolution: [640, 480]   # width, height (at 320 x 240 a 2x2 brick is 4 x 4 pixels: yaw errors up to 13.6 deg;
                           # at 640 x 480 detect_bricks meets its targets, repac-skills-vision README)
  # The camera looks straight down (MuJoCo default orientation). Its optical frame
  # (x right, y down, z forward) is the world frame turned 180 deg about x: image
  # right = world +x, image down = world -y, forward = world -z.
