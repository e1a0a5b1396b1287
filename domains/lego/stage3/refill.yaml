# Stage 3 mission: the storage layout is complete. Only the goal state; the task
# planner finds the actions (pick_brick, place_brick) on the knowledge base.
name: refill
description: every storage slot holds a brick of its type
goal: "(forall (?s - storage_slot) (location-filled ?s))"
