"""repac-app-sorting: order picking, a second application on the same simulated cell.

Bricks of mixed types and colours lie on the table; an order (YAML: per order tray,
quantities of type + colour) is filled at stage 2 from a plan naming objects
(``assign_item``, ``pick_brick``, ``place_brick`` per ordered brick) and at stage 3
from the mission "every open order is complete", planned over this application's
own PDDL domain and symbol map. The camera (``detect_bricks``) finds the bricks in
both. Judged in the simulation: every ordered brick in its tray, no other brick moved.
"""
