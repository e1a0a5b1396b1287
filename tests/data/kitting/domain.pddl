; A kitting cell (a second application domain, not LEGO): parts arrive on a
; conveyor, a robot with a tool changer takes them with the tool that grasps them
; (a vacuum cup or fingers) and puts each into a kit-tray slot that accepts its
; kind. The hand holds one part at a time: (hand-empty) is a 0-ary fact.
; Action names are hyphenated PDDL names; the planner component's action table
; binds them to the skills that carry them out (tests/test_domains_kitting.py).
(define (domain kitting)
  (:requirements :strips :typing)
  (:types
    part tool location kit-tray - object
    conveyor kit-slot - location)
  (:predicates
    (part-at ?p - part ?l - location)
    (holding ?p - part)
    (hand-empty)
    (tool-mounted ?t - tool)
    (tool-in-rack ?t - tool)
    (grasps ?t - tool ?p - part)
    (accepts ?s - kit-slot ?p - part)
    (slot-free ?s - kit-slot)
    (slot-filled ?s - kit-slot)
    (slot-in ?s - kit-slot ?k - kit-tray))

  (:action change-tool
    :parameters (?old - tool ?new - tool)
    :precondition (and (hand-empty) (tool-mounted ?old) (tool-in-rack ?new))
    :effect (and (tool-mounted ?new) (tool-in-rack ?old)
                 (not (tool-mounted ?old)) (not (tool-in-rack ?new))))

  (:action take-from-conveyor
    :parameters (?p - part ?c - conveyor ?t - tool)
    :precondition (and (part-at ?p ?c) (hand-empty) (tool-mounted ?t) (grasps ?t ?p))
    :effect (and (holding ?p) (not (hand-empty)) (not (part-at ?p ?c))))

  (:action put-in-kit
    :parameters (?p - part ?s - kit-slot)
    :precondition (and (holding ?p) (slot-free ?s) (accepts ?s ?p))
    :effect (and (part-at ?p ?s) (hand-empty) (slot-filled ?s)
                 (not (holding ?p)) (not (slot-free ?s)))))
