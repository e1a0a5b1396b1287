# Stage 3, first part (Table 3 of the REpac paper): an action plan that finds out
# what the storage lacks and what lies in the working area. Both write to the
# blackboard, and so into the symbolic knowledge base the mission is planned on.
name: survey
description: 'stage 3: determine the missing parts and detect the bricks in the working area'
steps:
- id: missing
  skill: find_missing_parts
  description: the empty storage slots and the brick type each one takes
- id: clear
  skill: move_joints
  # cell.yaml arm.camera_clear_deg [180, -20, 0, 0, 90, 0] in rad: the arm out of the camera's view
  parameters: {joints: [3.141592653589793, -0.3490658503988659, 0.0, 0.0, 1.5707963267948966, 0.0], velocity: 0.5}
  description: turn the arm out of the overhead camera's view
- id: detect
  skill: detect_bricks
  # layout.yaml loose.region grown by 20 mm (clear of the storage, the trays and the baseplate)
  parameters: {camera: overhead, region: {x: [0.32, 0.42], y: [-0.16, 0.16]}, location: table}
  description: every brick lying in the working area, onto the blackboard (location table)
