;;; The supervisor's vetoes of proposals made on the wrong windows or in a tabu direction (templates in
;;; kb/supervisor.clp).
;;;
;;; The tuning rules adaptune generates from a frame (engine/rule_generation.h) propose only on windows
;;; after the region's entry and never in a tabu direction, so these rules could never fire beside them
;;; and are not loaded then: each proposal would still pass through their joins. The supervisor loads
;;; this file once it loads a frame's rule text that differs from what adaptune generates from that
;;; frame (rules stored by an earlier version, imported from another knowledge base, or edited by
;;; hand), and says so in its notes.

;; The window in which the region changed, and those before it, ran with other parameters in another
;; region: their metrics say nothing about the new S_opt, so nothing is tuned on them.
(defrule no-tuning-on-windows-before-the-region
  (declare (salience 30))
  ?p <- (proposal (window ?k))
  (active-region (since ?s&:(>= ?s ?k)))
  =>
  (retract ?p))

;; A direction that was undone is not tried again for a while (a factor above 1 moves up, any other
;; down).
(defrule drop-a-tabu-proposal
  (declare (salience 30))
  (or (and ?p <- (proposal (window ?k) (parameter ?x) (factor ?f&:(> ?f 1.0)))
           (tabu (parameter ?x) (direction up) (until ?u&:(<= ?k ?u))))
      (and ?p <- (proposal (window ?k) (parameter ?x) (factor ?f&:(<= ?f 1.0)))
           (tabu (parameter ?x) (direction down) (until ?u&:(<= ?k ?u)))))
  =>
  (retract ?p))
