# Orders to pick: per order, the tray it is packed into (layout.yaml) and the
# quantities of each brick type and colour (bricks.yaml). A tray takes as many
# bricks as it has compartments (6); an order is filled in the listed order.
orders:
  - id: order_1
    tray: tray_1
    items:
      - {type: brick_2x2, colour: red, quantity: 2}
      - {type: brick_2x4, colour: blue, quantity: 1}
  - id: order_2
    tray: tray_2
    items:
      - {type: brick_2x4, colour: yellow, quantity: 1}
      - {type: brick_2x2, colour: green, quantity: 1}
