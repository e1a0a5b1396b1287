# Order picking, first step of stages 2 and 3: look at the working area. The arm
# starts turned out of the overhead camera's view (cell.yaml arm.camera_clear_deg),
# so nothing moves before every order has been checked against what the camera saw.
name: survey
description: 'order picking: detect the bricks lying in the working area'
steps:
- id: detect
  skill: detect_bricks
  # layout.yaml loose.region grown by 20 mm (clear of the order trays and the storage)
  parameters: {camera: overhead, region: {x: [0.32, 0.57], y: [-0.17, 0.17]}, location: table}
  description: every brick lying in the working area, onto the blackboard (location table)
