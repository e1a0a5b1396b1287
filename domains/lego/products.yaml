# Products assembled on the baseplate, and the predefined sets of parts for them.
# A brick's "at" is its centre in stud pitches (8 mm) from the baseplate centre
# along the plate's x, y; "layer" counts 9.6 mm brick heights above the plate;
# "yaw_deg" turns the brick about z (0: long axis along the plate's x).
# Bricks are placed in the order listed.
products:
  tower:
    description: A 2x4 with two 2x2 stacked on its centre.
    bricks:
      - {type: brick_2x4, colour: red,    at: [0, -3], layer: 0, yaw_deg: 0}
      - {type: brick_2x2, colour: blue,   at: [0, -3], layer: 1, yaw_deg: 0}
      - {type: brick_2x2, colour: yellow, at: [0, -3], layer: 2, yaw_deg: 0}
  bridge:
    description: Two 2x2 pillars bridged by a 2x4.
    bricks:
      - {type: brick_2x2, colour: red,  at: [-2, 4], layer: 0, yaw_deg: 0}
      - {type: brick_2x2, colour: red,  at: [2, 4],  layer: 0, yaw_deg: 0}
      - {type: brick_2x4, colour: blue, at: [0, 4],  layer: 1, yaw_deg: 0}
sets:
  # A set lists the bricks a tray holds; a product names the set it is built from.
  tower_set:
    product: tower
    bricks:
      - {type: brick_2x4, colour: red}
      - {type: brick_2x2, colour: blue}
      - {type: brick_2x2, colour: yellow}
  bridge_set:
    product: bridge
    bricks:
      - {type: brick_2x2, colour: red}
      - {type: brick_2x2, colour: red}
      - {type: brick_2x4, colour: blue}
