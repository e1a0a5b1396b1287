; Reverse a tower of four blocks and put a fifth on top: d c b a on the table -> a b c d e.
(define (problem blocks-5)
  (:domain blocksworld)
  (:objects a b c d e - block)
  (:init
    (ontable a) (on b a) (on c b) (on d c) (clear d)
    (ontable e) (clear e)
    (handempty))
  (:goal (and (on e a) (on a b) (on b c) (on c d))))
