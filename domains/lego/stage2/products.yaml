# Stage 2: customised products, each described by an assembly plan: the sequence of
# bricks (type, colour) and where each goes on the baseplate. Built from the buffer
# storage (storage.yaml), not from prepared sets.
#
# "at" is a brick's centre in stud pitches (8 mm) from the baseplate centre along the
# plate's x, y; "layer" counts 9.6 mm brick heights above the plate; "yaw_deg" turns
# the brick about z (0: long axis along the plate's x). Bricks are assembled in the
# order listed. Every product has its own place on the plate (one per quadrant), so
# products built earlier stay where they are.
#
# Each brick's place becomes an assembly location object on the blackboard, numbered
# through the file: assembly_location_1, assembly_location_2, ... The object-centred
# action plans in plans/ are generated from this file:
#     python -m repac_app_lego.stage2_products
products:
  stairs:
    description: A yellow 2x4 with a yellow 2x2 on its left half.
    bricks:
      - {type: brick_2x4, colour: yellow, at: [-4, -4], layer: 0, yaw_deg: 0}
      - {type: brick_2x2, colour: yellow, at: [-5, -4], layer: 1, yaw_deg: 0}
  cross:
    description: A red 2x4 crossed by a green 2x4 on top.
    bricks:
      - {type: brick_2x4, colour: red,   at: [4, -4], layer: 0, yaw_deg: 0}
      - {type: brick_2x4, colour: green, at: [4, -4], layer: 1, yaw_deg: 90}
  pillar:
    description: Two red 2x2 stacked.
    bricks:
      - {type: brick_2x2, colour: red, at: [-4, 4], layer: 0, yaw_deg: 0}
      - {type: brick_2x2, colour: red, at: [-4, 4], layer: 1, yaw_deg: 0}
  tee:
    description: A blue 2x4 balanced on a white 2x2.
    bricks:
      - {type: brick_2x2, colour: white, at: [4, 4], layer: 0, yaw_deg: 0}
      - {type: brick_2x4, colour: blue,  at: [4, 4], layer: 1, yaw_deg: 0}
