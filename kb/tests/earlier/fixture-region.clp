;;; The fixture region's rules in the form adaptune generated before its rules checked the region's
;;; entry and the tabus themselves (two of generated/fixture-region.clp's rules, otherwise the same):
;;; the kind of stored or hand-written text that needs kb/supervisor_vetoes.clp beside it.

(defrule fixture-region/rms-above-1.25x-raise-L
  (active-region (name "fixture region"))
  (window (index ?k) (rms ?v&:(> ?v 0.00125)))
  =>
  (assert (proposal (window ?k) (metric rms) (parameter L) (factor 1.1) (step 0.09531017980432487)
                    (excess (* 100.0 (- ?v 0.001))) (rule fixture-region/rms-above-1.25x-raise-L))))
(defrule fixture-region/rms-above-1.25x-lower-Ltilde
  (active-region (name "fixture region"))
  (window (index ?k) (rms ?v&:(> ?v 0.00125)))
  =>
  (assert (proposal (window ?k) (metric rms) (parameter Ltilde) (factor 0.9090909090909091) (step 0.09531017980432487)
                    (excess (* 50.0 (- ?v 0.001))) (rule fixture-region/rms-above-1.25x-lower-Ltilde))))
