;;; kb/parabolic_line_search.clp
;;;
;;; A second line search for the Hooke-Jeeves rules, loaded after kb/hooke_jeeves.clp (`adaptune learn
;;; --strategy parabolic`). It keeps everything of that file (the exploratory and pattern moves, the
;;; guards, the sensitivity table, the first 10 % step) and replaces its two line-search decisions with a
;;; bracket-and-parabola search, in the spirit of the parabolic line search of Beigi, Li & Longman
;;; section 3.2:
;;;   1. expand: from the origin, step 10 % of the initial value; while PI decreases, double the step
;;;      (a failed first step tries the other side at the same size);
;;;   2. once three points a, b, c bracket the best b (f(b) below f(a) and f(c)), ask for the vertex of
;;;      the parabola through them; the new point replaces one end of the bracket;
;;;   3. stop when the next move would change the parameter by less than step-tolerance x its scale, or
;;;      a vertex improves PI by less than pi-tolerance x |PI(S0)|.
;;; A failed experiment (PI = 1.0e300) at an end of the bracket gives no parabola: the next point is the
;;; midpoint between b and that end instead.
;;; Loading a defrule with the name of an existing one replaces it (CLIPS), which is how the three rules
;;; below take the place of the 10 % / x10 ones; like them, the two that decide a coordinate trial take
;;; its sensitivity samples.

;; Vertex of the parabola through (a, fa), (b, fb), (c, fc), kept strictly inside the bracket.
(deffunction parabola-vertex (?a ?fa ?b ?fb ?c ?fc)
  (if (or (>= ?fa 1.0e299) (>= ?fc 1.0e299)) then
    ;; no parabola through a failed point: bisect towards the failed end
    (if (>= ?fa 1.0e299) then (return (/ (+ ?a ?b) 2.0)) else (return (/ (+ ?b ?c) 2.0))))
  (bind ?num (- (* (** (- ?b ?a) 2) (- ?fb ?fc)) (* (** (- ?b ?c) 2) (- ?fb ?fa))))
  (bind ?den (- (* (- ?b ?a) (- ?fb ?fc)) (* (- ?b ?c) (- ?fb ?fa))))
  (if (= ?den 0) then (return ?b))
  (bind ?v (- ?b (* 0.5 (/ ?num ?den))))
  (bind ?lo (min ?a ?c)) (bind ?hi (max ?a ?c))
  (if (or (<= ?v ?lo) (>= ?v ?hi)) then
    ;; outside the bracket (roundoff, a flat side): the middle of the larger half
    (if (> (abs (- ?a ?b)) (abs (- ?c ?b))) then (return (/ (+ ?a ?b) 2.0)) else (return (/ (+ ?b ?c) 2.0))))
  ?v)

;; True when ?x lies on the same side of ?b as ?a.
(deffunction same-side (?x ?b ?a) (> (* (- ?x ?b) (- ?a ?b)) 0))

(defrule line-accepts-a-better-point
  ?l <- (line (state wait) (pending ?id&:(> ?id 0)) (best ?b) (best-lambda ?bl) (pending-lambda ?lam)
              (trials ?t) (kind ?k) (parameter ?n) (parameter-name ?name) (origin $?o) (direction $?d)
              (bracketed ?br) (lambda-a ?la) (f-a ?fa) (lambda-c ?lc) (f-c ?fc))
  (evaluation (id ?id) (pi ?f) (ok ?ok1) (values $?new) (rms ?r1) (me ?m1) (st ?t1))
  (evaluation (id ?b) (pi ?fb&:(< ?f ?fb)) (ok ?ok0) (values $?old) (rms ?r0) (me ?m0) (st ?t0))
  (bounds (lower $?lo) (upper $?hi) (scale $?scale))
  (pi-reference (value ?pref))
  (settings (pi-tolerance ?pitol) (step-tolerance ?steptol) (max-line-trials ?maxt) (max-evaluations ?max))
  =>
  (if (and (eq ?k coordinate) (eq ?ok1 TRUE) (eq ?ok0 TRUE))
   then (sample-coordinate-step ?id ?name ?n ?old ?new ?scale ?r0 ?r1 ?m0 ?m1 ?t0 ?t1))
  (bind ?pitol (* ?pitol ?pref))
  (if (eq ?br FALSE)
   then ;; still expanding: the old best falls behind, the step doubles
        (bind ?la2 ?bl) (bind ?fa2 ?fb) (bind ?lc2 ?lc) (bind ?fc2 ?fc)
        (bind ?step (* 2.0 (- ?lam ?bl)))
        (bind ?small (and (< (- ?fb ?f) ?pitol) (< (vec-relative-change (abs (- ?lam ?bl)) ?d ?scale) ?steptol)))
   else ;; inside the bracket: the old best becomes the end on the far side, then the next vertex
        (if (same-side ?lam ?bl ?la)
         then (bind ?la2 ?la) (bind ?fa2 ?fa) (bind ?lc2 ?bl) (bind ?fc2 ?fb)
         else (bind ?la2 ?bl) (bind ?fa2 ?fb) (bind ?lc2 ?lc) (bind ?fc2 ?fc))
        (bind ?step (- (parabola-vertex ?la2 ?fa2 ?lam ?f ?lc2 ?fc2) ?lam))
        (bind ?small (or (< (- ?fb ?f) ?pitol) (< (vec-relative-change (abs ?step) ?d ?scale) ?steptol))))
  (bind ?next (next-trial (if (or ?small (>= (+ ?t 1) ?maxt)) then done else propose)
                          ?k ?o ?d ?lam ?step ?lo ?hi ?max))
  (modify ?l (best ?id) (best-lambda ?lam) (step ?step) (improved TRUE) (failures 0) (trials (+ ?t 1))
             (pending (nth$ 1 ?next)) (pending-lambda (nth$ 2 ?next)) (lambda-a ?la2) (f-a ?fa2)
             (lambda-c ?lc2) (f-c ?fc2) (state (nth$ 3 ?next))))

;; A point no better than the best (?fx = 1.0e300 for a failed one or one a bound stopped).
(deffunction reject-point (?l ?fx ?fb ?lo ?hi ?scale ?steptol ?maxt ?max)
  (bind ?bl (fact-slot-value ?l best-lambda)) (bind ?lam (fact-slot-value ?l pending-lambda))
  (bind ?h (fact-slot-value ?l step)) (bind ?t (fact-slot-value ?l trials))
  (bind ?d (fact-slot-value ?l direction)) (bind ?br (fact-slot-value ?l bracketed))
  (bind ?la2 (fact-slot-value ?l lambda-a)) (bind ?fa2 (fact-slot-value ?l f-a))
  (bind ?lc2 (fact-slot-value ?l lambda-c)) (bind ?fc2 (fact-slot-value ?l f-c))
  (bind ?br2 ?br) (bind ?fails2 0)
  (if (eq ?br TRUE)
   then ;; the trial replaces the end of the bracket on its side
        (if (same-side ?lam ?bl ?la2) then (bind ?la2 ?lam) (bind ?fa2 ?fx) else (bind ?lc2 ?lam) (bind ?fc2 ?fx))
        (bind ?step (- (parabola-vertex ?la2 ?fa2 ?bl ?fb ?lc2 ?fc2) ?bl))
   else (if (eq (fact-slot-value ?l improved) TRUE)
         then ;; expanding overshot: the previous best, the best and this point bracket the minimum
              (bind ?lc2 ?lam) (bind ?fc2 ?fx) (bind ?br2 TRUE)
              (bind ?step (- (parabola-vertex ?la2 ?fa2 ?bl ?fb ?lc2 ?fc2) ?bl))
         else (if (= (fact-slot-value ?l failures) 0)
               then ;; the first step failed: remember it and try the other side at the same size
                    (bind ?lc2 ?lam) (bind ?fc2 ?fx) (bind ?fails2 1)
                    (bind ?step (- 0 ?h))
               else ;; both sides failed: they bracket the origin
                    (bind ?la2 ?lam) (bind ?fa2 ?fx) (bind ?br2 TRUE)
                    (bind ?step (- (parabola-vertex ?la2 ?fa2 ?bl ?fb ?lc2 ?fc2) ?bl)))))
  (bind ?next (next-trial (if (or (< (vec-relative-change (abs ?step) ?d ?scale) ?steptol)
                                  (>= (+ ?t 1) ?maxt))
                           then done else propose)
                          (fact-slot-value ?l kind) (fact-slot-value ?l origin) ?d ?bl ?step ?lo ?hi ?max))
  (modify ?l (step ?step) (failures ?fails2) (trials (+ ?t 1)) (pending (nth$ 1 ?next))
             (pending-lambda (nth$ 2 ?next)) (bracketed ?br2) (lambda-a ?la2) (f-a ?fa2) (lambda-c ?lc2)
             (f-c ?fc2) (state (nth$ 3 ?next))))

(defrule line-rejects-a-worse-point
  ?l <- (line (state wait) (pending ?id&:(> ?id 0)) (best ?b) (kind ?k) (parameter ?n)
              (parameter-name ?name))
  (evaluation (id ?id) (pi ?f) (ok ?ok1) (values $?new) (rms ?r1) (me ?m1) (st ?t1))
  (evaluation (id ?b) (pi ?fb&:(>= ?f ?fb)) (ok ?ok0) (values $?old) (rms ?r0) (me ?m0) (st ?t0))
  (bounds (lower $?lo) (upper $?hi) (scale $?scale))
  (settings (step-tolerance ?steptol) (max-line-trials ?maxt) (max-evaluations ?max))
  =>
  (if (and (eq ?k coordinate) (eq ?ok1 TRUE) (eq ?ok0 TRUE))
   then (sample-coordinate-step ?id ?name ?n ?old ?new ?scale ?r0 ?r1 ?m0 ?m1 ?t0 ?t1))
  (reject-point ?l ?f ?fb ?lo ?hi ?scale ?steptol ?maxt ?max))

;; Guard: a bound stopped the move before any experiment; it counts as a failed point at the bound.
(defrule line-is-stopped-by-a-bound
  ?l <- (line (state wait) (pending -1) (best ?b))
  (evaluation (id ?b) (pi ?fb))
  (bounds (lower $?lo) (upper $?hi) (scale $?scale))
  (settings (step-tolerance ?steptol) (max-line-trials ?maxt) (max-evaluations ?max))
  =>
  (reject-point ?l 1.0e300 ?fb ?lo ?hi ?scale ?steptol ?maxt ?max))
