# LEGO brick types and colours.
# Real LEGO: 8.0 mm stud pitch, 9.6 mm body height, 0.1 mm play on each side, so a
# 2x2 is 15.8 x 15.8 x 9.6 mm. Bricks are modelled as flat boxes without studs
# (CELL_FACTS: stacking worked 100/100 with flat boxes; studs cost 2.5x the time).
pitch: 0.008
body_height: 0.0096
friction: [0.8, 0.005, 0.0001]
# Stiff contacts like the finger pads (CELL_FACTS): with MuJoCo's defaults a 1 g
# brick sinks ~0.2 mm into what it rests on, and a stack sinks a layer at a time.
solref: [0.004, 1]
solimp: [0.99, 0.999, 0.001]
types:
  brick_2x2:
    studs: [2, 2]
    half_size: [0.0079, 0.0079, 0.0048]
    mass: 0.0011          # kg (real 2x2: 1.1 g)
    grip_opening: 0.032   # m: finger opening to approach with (width + 2 x 8 mm)
    # m: opening of the stage-1 plans, which squeeze twice (90 deg apart) to
    # centre a brick lying up to 5 mm / 10 deg off: 15.8 mm + 2 x 5 mm + 2 x 5 mm.
    centring_opening: 0.036
  brick_2x4:
    studs: [4, 2]         # long axis along the brick's x
    half_size: [0.0159, 0.0079, 0.0048]
    mass: 0.0023          # kg (real 2x4: 2.3 g)
    grip_opening: 0.032   # squeezed across its 15.8 mm side
    # squeezed along its 31.8 mm side too (centring): 31.8 + 2 x 5 + 2 x 3 mm,
    # narrow enough that the pads (5 mm thick) miss the next compartment's brick.
    centring_opening: 0.048
colours:
  red:    [0.79, 0.10, 0.09, 1.0]
  blue:   [0.05, 0.34, 0.75, 1.0]
  yellow: [0.98, 0.80, 0.18, 1.0]
  green:  [0.15, 0.55, 0.22, 1.0]
  white:  [0.95, 0.95, 0.95, 1.0]
  black:  [0.10, 0.10, 0.10, 1.0]
