; The LEGO cell as a planning domain (stage 3 of repac).
; Typed refill encoding: bricks are picked from an area (the table) and stored
; into a free slot of their type; the goal of a refill mission is that every
; slot is filled. The actions are the skills pick_brick and place_brick, with the
; preconditions and effects of their descriptions (`repac domain check` compares).
(define (domain lego)
  (:requirements :strips :typing)
  (:types
    brick gripper location - object
    slot area - location)
  (:predicates
    (brick-at ?brick - brick ?location - location)
    (brick-in-gripper ?brick - brick ?gripper - gripper)
    (gripper-free ?gripper - gripper)
    (slot-free ?slot - slot)
    (slot-filled ?slot - slot)
    (fits ?brick - brick ?slot - slot))

  (:action pick_brick
    :parameters (?brick - brick ?location - area ?gripper - gripper)
    :precondition (and (brick-at ?brick ?location) (gripper-free ?gripper))
    :effect (and (brick-in-gripper ?brick ?gripper)
                 (not (brick-at ?brick ?location))
                 (not (gripper-free ?gripper))))

  (:action place_brick
    :parameters (?brick - brick ?location - slot ?gripper - gripper)
    :precondition (and (brick-in-gripper ?brick ?gripper) (slot-free ?location) (fits ?brick ?location))
    :effect (and (brick-at ?brick ?location)
                 (gripper-free ?gripper)
                 (slot-filled ?location)
                 (not (brick-in-gripper ?brick ?gripper))
                 (not (slot-free ?location)))))
