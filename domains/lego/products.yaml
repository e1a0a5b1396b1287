# Products assembled on the baseplate, and the predefined sets of parts for them.
# A brick's "at" is its centre in stud pitches (8 mm) from the baseplate centre
# along the plate's x, y; "layer" counts 9.6 mm brick heights above the plate;
# "yaw_deg" turns the brick about z (0: long axis along the plate's x).
# Bricks are placed in the order listed. "tray" names the tray (layout.yaml) the
# product's parts are taken from; its set must hold every brick of the product.
# The stage-1 action plans in products/ are generated from this file:
#     python -m repac_app_lego.products
products:
  tower:
    description: A 2x4 with two 2x2 stacked on its centre.
    tray: tray_a
    bricks:
      - {type: brick_2x4, colour: red,    at: [0, -3], layer: 0, yaw_deg: 0}
      - {type: brick_2x2, colour: blue,   at: [0, -3], layer: 1, yaw_deg: 0}
      - {type: brick_2x2, colour: yellow, at: [0, -3], layer: 2, yaw_deg: 0}
  bridge:
    description: Two 2x2 pillars bridged by a 2x4.
    tray: tray_b
    bricks:
      - {type: brick_2x2, colour: red,  at: [-2, 4], layer: 0, yaw_deg: 0}
      - {type: brick_2x2, colour: red,  at: [2, 4],  layer: 0, yaw_deg: 0}
      - {type: brick_2x4, colour: blue, at: [0, 4],  layer: 1, yaw_deg: 0}
  pyramid:
    description: Two 2x4 end to end, a 2x4 over their joint, a 2x2 on top.
    tray: tray_c
    bricks:
      - {type: brick_2x4, colour: yellow, at: [6, -2], layer: 0, yaw_deg: 90}
      - {type: brick_2x4, colour: yellow, at: [6, 2],  layer: 0, yaw_deg: 90}
      - {type: brick_2x4, colour: green,  at: [6, 0],  layer: 1, yaw_deg: 90}
      - {type: brick_2x2, colour: white,  at: [6, 0],  layer: 2, yaw_deg: 0}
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
  pyramid_set:
    product: pyramid
    bricks:
      - {type: brick_2x4, colour: yellow}
      - {type: brick_2x4, colour: yellow}
      - {type: brick_2x4, colour: green}
      - {type: brick_2x2, colour: white}
