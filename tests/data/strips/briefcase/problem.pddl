; Take the paycheck and the dictionary to the office, the keys stay home;
; the office is locked: the briefcase goes in only with something in it.
(define (problem briefcase-office)
  (:domain briefcase)
  (:objects home office - place paycheck dictionary keys - portable)
  (:init
    (briefcase-at home)
    (at paycheck home) (at dictionary home) (at keys home)
    (locked office))
  (:goal (and (at paycheck office) (at dictionary office) (at keys home)
              (forall (?o - portable) (not (in ?o)))
              (briefcase-at home))))
