# Order picking: how the blackboard's objects and parameters become the domain's
# objects and facts (repac_core/symbols.py). The convention is the LEGO skills'
# (pick_brick and place_brick are reused unchanged): a brick's `location` names what
# holds it (the table area, an order slot or the gripper).
objects:
  brick: brick
  gripper: gripper
  area: area                          # the table (holds any number of bricks)
  order_slot: {by: status, types: {open: open_slot, complete: done_slot}}   # a slot of an open order is open
predicates:
  brick-at: {link: location}          # (brick-at ?b ?l)         iff b.location == l
  brick-in-gripper: {link: location}  # (brick-in-gripper ?b ?g) iff b.location == g
  gripper-free: {unlinked: location}  # (gripper-free ?g)        iff no object has location == g
  location-free: {unlinked: location} # (location-free ?l)       iff no object has location == l
  location-filled: {linked: location} # (location-filled ?l)     iff some object has location == l
  fits: {same: brick_type}            # (fits ?b ?l)             iff b.brick_type == l.brick_type
  same-colour: {same: colour}         # (same-colour ?b ?l)      iff b.colour == l.colour
