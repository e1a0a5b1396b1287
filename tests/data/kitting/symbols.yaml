# The kitting cell's blackboard as planning facts (repac_core/symbols.py).
# A part's `location` is the id of the conveyor or kit slot it lies on, or the
# text "hand" while the robot holds it; a tool's `location` is "rack" or "flange";
# the robot's `tool` is the mounted tool's id; parts, slots and tools carry
# `part_kind` / `grip` classes.
objects:                               # blackboard type -> PDDL type
  part: part
  tool: tool
  tray: kit-tray
  location: {by: kind, types: {conveyor: conveyor, kit: kit-slot}}
predicates:
  part-at: {link: location}              # (part-at ?p ?l)    iff p.location == l
  holding: {is: {location: hand}}        # (holding ?p)       iff p.location is "hand"
  hand-empty: {object: hand, unlinked: location}   # 0-ary: nothing's location is "hand"
  tool-mounted: {object: robot, link: tool}        # (tool-mounted ?t) iff robot.tool == t
  tool-in-rack: {is: {location: rack}}   # (tool-in-rack ?t)  iff t.location is "rack"
  grasps: {same: grip}                   # (grasps ?t ?p)     iff t.grip == p.grip
  accepts: {same: part_kind}             # (accepts ?s ?p)    iff s.part_kind == p.part_kind
  slot-free: {unlinked: location}        # (slot-free ?s)     iff nothing's location is s
  slot-filled: {linked: location}        # (slot-filled ?s)   iff something's location is s
  slot-in: {link: tray}                  # (slot-in ?s ?k)    iff s.tray == k
