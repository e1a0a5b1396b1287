; Order picking on the LEGO cell as a planning domain (stage 3 of repac).
;
; The actions are the skills pick_brick and place_brick of repac-skills-lego,
; reused unchanged. The domain narrows them for this job: pick_brick only from an
; area (the table), place_brick only into a slot of an open order, and only a
; brick of the slot's type (fits) and colour (same-colour, a precondition the
; skill does not check itself: the order says the colour, the planner keeps to it).
; The predicates mean what symbols.yaml next to this file says on the blackboard.
(define (domain sorting)
  (:requirements :strips :typing)
  (:types
    brick gripper location - object
    area open_slot done_slot - location)
  (:predicates
    (brick-at ?brick - brick ?location - location)
    (brick-in-gripper ?brick - brick ?gripper - gripper)
    (gripper-free ?gripper - gripper)
    (location-free ?location - location)
    (location-filled ?location - location)
    (fits ?brick - brick ?location - location)
    (same-colour ?brick - brick ?location - location))

  (:action pick_brick
    :parameters (?brick - brick ?location - area ?gripper - gripper)
    :precondition (and (brick-at ?brick ?location) (gripper-free ?gripper))
    :effect (and (brick-in-gripper ?brick ?gripper)
                 (not (brick-at ?brick ?location))
                 (not (gripper-free ?gripper))))

  (:action place_brick
    :parameters (?brick - brick ?location - open_slot ?gripper - gripper)
    :precondition (and (brick-in-gripper ?brick ?gripper) (location-free ?location)
                       (fits ?brick ?location) (same-colour ?brick ?location))
    :effect (and (brick-at ?brick ?location)
                 (not (brick-in-gripper ?brick ?gripper))
                 (gripper-free ?gripper)
                 (not (location-free ?location))
                 (location-filled ?location))))
