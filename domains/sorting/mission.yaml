# Order picking at stage 3: only the goal. The order slots of open orders are typed
# open_slot (planning/symbols.yaml); the planner finds the picks and places.
name: fill-orders
description: every open order is complete
goal: "(forall (?s - open_slot) (location-filled ?s))"
