; The briefcase world (Pednault's ADL example): moving the briefcase moves
; everything in it -- a universally quantified conditional effect. Also `or`,
; equality, negative preconditions and `exists`: Fast Downward plans it;
; pyperplan (STRIPS and typing only) is refused before it runs.
(define (domain briefcase)
  (:requirements :strips :typing :negative-preconditions :equality
                 :disjunctive-preconditions :existential-preconditions :universal-preconditions
                 :conditional-effects)
  (:types place portable - object)
  (:predicates
    (at ?o - portable ?p - place)
    (briefcase-at ?p - place)
    (in ?o - portable)
    (locked ?p - place))

  (:action move
    :parameters (?from ?to - place)
    :precondition (and (briefcase-at ?from) (not (= ?from ?to))
                       (or (not (locked ?to)) (exists (?o - portable) (in ?o))))
    :effect (and (briefcase-at ?to) (not (briefcase-at ?from))
                 (forall (?o - portable)
                   (when (in ?o) (and (at ?o ?to) (not (at ?o ?from)))))))

  (:action put-in
    :parameters (?o - portable ?p - place)
    :precondition (and (at ?o ?p) (briefcase-at ?p) (not (in ?o)))
    :effect (in ?o))

  (:action take-out
    :parameters (?o - portable)
    :precondition (in ?o)
    :effect (not (in ?o))))
