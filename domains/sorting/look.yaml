# Order picking, execution monitoring: the `refresh` plan of the planner component,
# run when a step failed or the goal does not hold after a plan, before planning
# again. After a missed grasp the arm is down at the grasp pose: straight up first.
name: look
description: 'order picking: look at the working area again'
steps:
- id: up
  skill: move_linear
  parameters: {offset: [0.0, 0.0, 0.05], velocity: 0.1}
  description: straight up, clear of the bricks
- id: clear
  skill: move_joints
  # cell.yaml arm.camera_clear_deg [180, -20, 0, 0, 90, 0] in rad: the arm out of the camera's view
  parameters: {joints: [3.141592653589793, -0.3490658503988659, 0.0, 0.0, 1.5707963267948966, 0.0], velocity: 0.5}
  description: turn the arm out of the overhead camera's view
- id: detect
  skill: detect_bricks
  parameters: {camera: overhead, region: {x: [0.32, 0.57], y: [-0.17, 0.17]}, location: table}
  description: replace the detections in the working area by what the camera sees now
