# How the blackboard's objects and parameters become the domain's objects and
# facts (and how skill effects become blackboard writes). See repac_core/symbols.py.
objects:
  brick: brick
  gripper: gripper
  location:
    by: kind
    types: {storage: slot, table: area, tray: area, baseplate: area}
predicates:
  brick-at: {link: location}          # (brick-at ?b ?l)        iff  b.location == l
  brick-in-gripper: {link: held_by}   # (brick-in-gripper ?b ?g) iff  b.held_by == g
  gripper-free: {unlinked: held_by}   # (gripper-free ?g)       iff  nothing has held_by == g
  slot-free: {unlinked: location}     # (slot-free ?s)          iff  nothing has location == s
  slot-filled: {linked: location}     # (slot-filled ?s)        iff  something has location == s
  fits: {same: brick_type}            # (fits ?b ?s)            iff  b.brick_type == s.brick_type
