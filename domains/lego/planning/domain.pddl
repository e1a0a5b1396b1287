; The LEGO cell as a planning domain (stage 3 of repac).
;
; The actions are the skills pick_brick, place_brick and assemble_brick of the
; repac-skills-lego plugin, with exactly the preconditions and effects of their
; descriptions (`repac domain check domains/lego/planning/domain.pddl` compares:
; 0 mismatches). The predicates mean what symbols.yaml (next to this file) says
; on the blackboard, at stage 2 and 3 (the skills read their preconditions and
; effects through it): a brick's `location` names the slot, area, assembly
; location or gripper holding it.
;
; Typed refill encoding (planning time, issue 5): the skills take any location,
; the domain narrows them -- pick_brick only from an area (the table), place_brick
; only into a storage_slot, and only one that fits (the brick's type) -- so bricks
; never go back to the table or into a slot of another type, and the goal of a
; refill mission is that every storage slot is filled. The narrowing is the
; application's: the action table of ../stage3/repac.toml says it
; ([components.planner.actions.pick_brick] types = { location = "area" }), and
; the skills give this domain back from it:
; `repac domain generate --name lego --config domains/lego/stage3/repac.toml`
; (`repac domain diff` with this file: equivalent).
(define (domain lego)
  (:requirements :strips :typing)
  (:types
    brick gripper location - object
    area storage_slot assembly_location - location)
  (:predicates
    (brick-at ?brick - brick ?location - location)
    (brick-in-gripper ?brick - brick ?gripper - gripper)
    (gripper-free ?gripper - gripper)
    (location-free ?location - location)
    (location-filled ?location - location)
    (fits ?brick - brick ?location - location)
    (brick-assembled ?brick - brick))

  (:action pick_brick
    :parameters (?brick - brick ?location - area ?gripper - gripper)
    :precondition (and (brick-at ?brick ?location) (gripper-free ?gripper))
    :effect (and (brick-in-gripper ?brick ?gripper)
                 (not (brick-at ?brick ?location))
                 (not (gripper-free ?gripper))))

  (:action place_brick
    :parameters (?brick - brick ?location - storage_slot ?gripper - gripper)
    :precondition (and (brick-in-gripper ?brick ?gripper) (location-free ?location) (fits ?brick ?location))
    :effect (and (brick-at ?brick ?location)
                 (not (brick-in-gripper ?brick ?gripper))
                 (gripper-free ?gripper)
                 (not (location-free ?location))
                 (location-filled ?location)))

  (:action assemble_brick
    :parameters (?brick - brick ?location - assembly_location ?gripper - gripper)
    :precondition (and (brick-in-gripper ?brick ?gripper) (location-free ?location) (fits ?brick ?location))
    :effect (and (brick-at ?brick ?location)
                 (brick-assembled ?brick)
                 (not (brick-in-gripper ?brick ?gripper))
                 (gripper-free ?gripper)
                 (not (location-free ?location))
                 (location-filled ?location))))
