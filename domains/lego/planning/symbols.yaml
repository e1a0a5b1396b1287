# How the blackboard's objects and parameters become the domain's objects and
# facts, and how skill effects become blackboard writes (repac_core/symbols.py).
# The convention is the LEGO skills' own (repac_skills_lego/skills.py), the same in
# stages 2 and 3: a brick's `location` is the id of what holds it (a storage
# slot, the table area, an assembly location or the gripper); a holder's `holds`
# is the brick's id (written by the skills; the KB reads `location` only).
objects:                      # blackboard type -> PDDL type
  brick: brick
  gripper: gripper
  area: area                  # the table (holds any number of bricks)
  storage_slot: storage_slot
  assembly_location: assembly_location
predicates:
  brick-at: {link: location}          # (brick-at ?b ?l)         iff b.location == l and l is a location
  brick-in-gripper: {link: location}  # (brick-in-gripper ?b ?g) iff b.location == g and g is a gripper
  gripper-free: {unlinked: location}  # (gripper-free ?g)        iff no object has location == g
  location-free: {unlinked: location} # (location-free ?l)       iff no object has location == l
  location-filled: {linked: location} # (location-filled ?l)     iff some object has location == l
  fits: {same: brick_type}            # (fits ?b ?l)             iff b.brick_type == l.brick_type
  brick-assembled: {flag: assembled}  # (brick-assembled ?b)     iff b.assembled is true
