;;; kb/model_search.clp
;;;
;;; A third search for the learner, loaded after kb/hooke_jeeves.clp (`adaptune learn --strategy model`):
;;; a quadratic model of PI in a trust region, in the family of Powell's derivative-free methods
;;; (UOBYQA, NEWUOA, BOBYQA), for rigs where every experiment costs minutes. It keeps that file's
;;; templates, answers, guards and sensitivity table, and replaces its exploratory and pattern moves:
;;;   1. design: from S0, each parameter is stepped by the initial step (10 % of its scale), then by twice
;;;      that when PI fell, else by the same step the other way: 2n + 1 experiments, the coordinate steps
;;;      of Gao et al.'s exploration, and the first samples of the sensitivity table;
;;;   2. fit: the user function quadratic-model-step (engine/quadratic_model.h) fits a quadratic model to
;;;      the successful experiments nearest the best point (it reads the evaluation facts) and returns
;;;      the point that minimises it within the trust region and the declared bounds, with the decrease
;;;      it predicts; the region's radius is measured in model units, each parameter's the larger of its
;;;      step scale and its current |value| (vec-max-abs);
;;;   3. the rules judge the proposal: a worthwhile predicted decrease is tried; a model that predicts
;;;      none, or whose step failed, is either improved (an experiment one radius along the direction
;;;      the experiments near the best point cover least) when they do not surround it well enough, or
;;;      trusted less (the radius halves after a failed step, and is cut by 10 when the model sees no
;;;      worthwhile decrease anywhere in it);
;;;   4. the ratio of the decrease found to the decrease predicted sets the radius: above 0.7 on a step
;;;      to the edge it doubles (the third such step in a row: x10), below 0.1 the step failed;
;;;   5. the search ends when the radius falls below step-tolerance, or when the budget is spent;
;;;      with restarts (model-settings, `learn --restarts N`), the first N times the radius falls below
;;;      step-tolerance start a new design around the best point instead, at radii 2, 6, 18, ... model
;;;      units, for a better valley than the first (a local method's minimum on a PI with many).
;;; Every decision is one of the rules below; the user function only computes.

(deftemplate model-settings                           ; the trust region's constants
  (slot grow-above (type NUMBER) (default 0.7))       ; ratio above which a step to the edge doubles it
  (slot fail-below (type NUMBER) (default 0.1))       ; ratio below which a step failed
  (slot growth (type NUMBER) (default 2.0))
  (slot shrink (type NUMBER) (default 2.0))           ; after a failed step; by the settings' shrink
                                                      ; (10) when the model predicts nothing worthwhile
  (slot max-radius (type NUMBER) (default 1.0e12))    ; in model units
  (slot min-coverage (type NUMBER) (default 0.5))     ; how well the experiments within two radii must
                                                      ; surround the best point (quadratic-model-step's
                                                      ; coverage) for the model to be trusted
  (slot restarts (type INTEGER) (default 0))          ; new designs after converging (learn --restarts)
  (slot restart-radius (type NUMBER) (default 2.0))   ; the first one's radius, in model units ...
  (slot restart-growth (type NUMBER) (default 3.0)))  ; ... x3 at each further one: 2, 6, 18, 54, ...

(deftemplate model
  (slot state (type SYMBOL))                          ; design, fit, judge, shrink, wait, done
  (slot best (type INTEGER))                          ; evaluation id of the best point
  (slot radius (type NUMBER))                         ; trust-region radius, in model units
  (slot origin (type INTEGER) (default 1))            ; where the pending coordinate step starts
  (slot coordinate (type INTEGER) (default 1))        ; the design's (or geometry step's) parameter
  (slot side (type NUMBER) (default 1.0))             ; the design's step: +1, +2 or -1 initial steps
  (slot purpose (type SYMBOL) (default coordinate))   ; of the pending request: coordinate, model or
                                                      ; geometry
  (slot failed (type SYMBOL) (default FALSE))         ; the last model step failed
  (slot pending (type INTEGER) (default 0))           ; its id; -1: a bound stopped it
  (slot predicted (type NUMBER) (default 0.0))        ; the model's decrease at the pending point
  (slot length (type NUMBER) (default 0.0))           ; its step / radius
  (slot streak (type INTEGER) (default 0))            ; very successful steps to the edge in a row
  (slot shrink-by (type NUMBER) (default 2.0))        ; the factor of the radius's next cut
  (slot restarted (type INTEGER) (default 0)))        ; restarts made so far

(deftemplate model-proposal                           ; what quadratic-model-step returned
  (multislot point) (slot predicted (type NUMBER)) (slot length (type NUMBER))
  (slot points (type NUMBER)) (slot near (type NUMBER)) (slot coverage (type NUMBER))
  (multislot thinnest))

;; ?x with its ?c-th value moved by ?delta, stopped on the declared bounds.
(deffunction coordinate-point (?x ?c ?delta ?lower ?upper)
  (replace$ ?x ?c ?c (max (nth$ ?c ?lower) (min (nth$ ?c ?upper) (+ (nth$ ?c ?x) ?delta)))))

;; The model's unit of each parameter at the point ?x, (vec-max-abs ?x ?scale) (kb/README.md): the
;; larger of its step scale and |x_i|, so that the trust region is relative to the parameter's size
;; as it grows (a parameter that must go from 1 to 1e6 takes steps that grow with it) and never finer
;; than the scale near zero. (A C++ helper: as a deffunction its loop was 6.7 to 8.5 % of the run
;; in CLIPS.)

;; One radius from ?x along the unit direction ?v (in the model units ?scale), or the other way when a
;; bound is in the way; FALSE when both are.
(deffunction geometry-point (?x ?v ?r ?scale ?lower ?upper)
  (foreach ?sign (create$ 1.0 -1.0)
    (bind ?ok TRUE)
    (bind ?p (create$))
    (loop-for-count (?i 1 (length$ ?x)) do
      (bind ?xi (+ (nth$ ?i ?x) (* ?sign ?r (nth$ ?i ?v) (nth$ ?i ?scale))))
      (if (or (< ?xi (nth$ ?i ?lower)) (> ?xi (nth$ ?i ?upper))) then (bind ?ok FALSE))
      (bind ?p (create$ ?p ?xi)))
    (if ?ok then (return ?p)))
  FALSE)

;; A model's proposal is worth an experiment when it predicts a decrease, and either the decrease
;; exceeds pi-tolerance x |PI(S0)| or the move is at least step-tolerance model units (as a line of
;; kb/hooke_jeeves.clp ends only when PI and the parameter both barely change: a PI far below PI(S0)
;; keeps being refined while the steps are not negligible).
(deffunction worth-trying (?predicted ?length ?radius ?pitol ?pref ?steptol)
  (and (> ?predicted 0)
       (or (> ?predicted (* ?pitol ?pref)) (>= (* ?length ?radius) ?steptol))))

(deffunction model-ends (?s ?m ?best ?outcome ?reason)
  (modify ?s (phase done) (base ?best))
  (modify ?m (state done))
  (assert (search-done (best ?best) (outcome ?outcome) (reason ?reason))))

;;; ---- Start: replaces kb/hooke_jeeves.clp's exploration ------------------------------------------

(defrule begin-exploring
  ?s <- (search (phase initial))
  (evaluation (id 1) (ok TRUE) (pi ?pi))
  (settings (initial-step ?h))
  =>
  (assert (pi-reference (value (abs ?pi))))
  (if (not (any-factp ((?ms model-settings)) TRUE)) then (assert (model-settings)))
  (modify ?s (phase model) (base 1) (previous 1))
  (assert (model (state design) (best 1) (radius ?h) (origin 1) (coordinate 1) (side 1.0))))

(defrule model-budget-spent
  (declare (salience 10))
  ?s <- (search (phase model))
  ?m <- (model (state design|fit) (pending 0) (best ?b))
  (settings (max-evaluations ?max))
  (test (>= ?*experiments* ?max))
  =>
  (model-ends ?s ?m ?b budget "stopped: the evaluation budget is spent"))

;; Sensitivity at every coordinate step (design and geometry), as in kb/hooke_jeeves.clp.
(defrule model-samples-the-sensitivity
  (declare (salience 20))
  (model (purpose coordinate) (pending ?id&:(> ?id 0)) (coordinate ?n) (origin ?o))
  (evaluation (id ?id) (ok TRUE) (values $?new) (rms ?r1) (me ?m1) (st ?t1))
  (evaluation (id ?o) (ok TRUE) (values $?old) (rms ?r0) (me ?m0) (st ?t0))
  (parameter (index ?n) (name ?name))
  (bounds (scale $?scale))
  (not (sensitivity-sample (step ?id)))
  =>
  (sample-coordinate-step ?id ?name ?n ?old ?new ?scale ?r0 ?r1 ?m0 ?m1 ?t0 ?t1))

;;; ---- 1. The design -------------------------------------------------------------------------------

(defrule model-proposes-a-design-point
  (search (phase model))
  ?m <- (model (state design) (pending 0) (origin ?o) (coordinate ?c) (side ?side) (restarted ?k)
               (radius ?r))
  (evaluation (id ?o) (values $?x))
  (bounds (lower $?lo) (upper $?hi) (scale $?scale))
  (settings (initial-step ?h) (max-evaluations ?max))
  (test (< ?*experiments* ?max))
  =>
  ;; The first design steps by the initial step x the scale; a restart's by its radius in model units.
  (bind ?unit (if (= ?k 0) then (* ?h (nth$ ?c ?scale)) else (* ?r (nth$ ?c (vec-max-abs ?x ?scale)))))
  (bind ?p (coordinate-point ?x ?c (* ?side ?unit) ?lo ?hi))
  (if (= (nth$ ?c ?p) (nth$ ?c ?x))
   then ;; Guard: a bound stops this side without an experiment
        (modify ?m (pending -1))
   else (modify ?m (pending (ask ?p coordinate)) (purpose coordinate))))

;; The design's next step: after +1, +2 if PI fell, else -1; after +2 or -1, the next parameter; after
;; the last parameter, the first model. ?f is PI at the step (1.0e300: failed, or stopped by a bound).
(deffunction design-next (?m ?id ?f ?fo ?fb ?b ?c ?side ?n)
  (bind ?best (if (< ?f ?fb) then ?id else ?b))
  (if (and (= ?side 1.0) (< ?f ?fo))
   then (modify ?m (pending 0) (best ?best) (side 2.0))
   else (if (= ?side 1.0)
         then (modify ?m (pending 0) (best ?best) (side -1.0))
         else (if (>= ?c ?n)
               then (modify ?m (pending 0) (best ?best) (state fit))
               else (modify ?m (pending 0) (best ?best) (coordinate (+ ?c 1)) (side 1.0))))))

(defrule model-takes-a-design-answer
  ?m <- (model (state design) (pending ?id&:(> ?id 0)) (origin ?o) (coordinate ?c) (side ?side) (best ?b))
  (evaluation (id ?id) (pi ?f))
  (evaluation (id ?o) (pi ?fo) (values $?x))
  (evaluation (id ?b) (pi ?fb))
  =>
  (design-next ?m ?id ?f ?fo ?fb ?b ?c ?side (length$ ?x)))

;; Guard: a bound stopped the design step before any experiment; it counts as a failed one.
(defrule model-design-step-is-stopped-by-a-bound
  ?m <- (model (state design) (pending -1) (origin ?o) (coordinate ?c) (side ?side) (best ?b))
  (evaluation (id ?o) (pi ?fo) (values $?x))
  (evaluation (id ?b) (pi ?fb))
  =>
  (design-next ?m -1 1.0e300 ?fo ?fb ?b ?c ?side (length$ ?x)))

;;; ---- 2. The model --------------------------------------------------------------------------------

(defrule model-fits-a-quadratic
  (search (phase model))
  ?m <- (model (state fit) (best ?b) (radius ?r))
  (evaluation (id ?b) (values $?x))
  (bounds (lower $?lo) (upper $?hi) (scale $?scale))
  (settings (max-evaluations ?max))
  (test (< ?*experiments* ?max))
  =>
  (bind ?k (length$ ?x))
  ;; no DATA: the helper reads the successful evaluations themselves (kb/README.md)
  (bind ?out (quadratic-model-step ?k ?r ?x (vec-max-abs ?x ?scale) ?lo ?hi))
  (assert (model-proposal (point (subseq$ ?out 1 ?k)) (predicted (nth$ (+ ?k 1) ?out))
                          (length (nth$ (+ ?k 2) ?out)) (points (nth$ (+ ?k 3) ?out))
                          (near (nth$ (+ ?k 4) ?out)) (coverage (nth$ (+ ?k 5) ?out))
                          (thinnest (subseq$ ?out (+ ?k 6) (+ ?k ?k 5)))))
  (modify ?m (state judge)))

;;; ---- 3. Judging the model ------------------------------------------------------------------------

;; The model's minimum is tried when it predicts a worthwhile decrease, unless the last step failed.
(defrule model-tries-its-minimum
  (search (phase model))
  ?m <- (model (state judge) (radius ?r) (failed FALSE))
  ?p <- (model-proposal (point $?point) (predicted ?pred) (length ?len))
  (pi-reference (value ?pref))
  (settings (pi-tolerance ?pitol) (step-tolerance ?steptol))
  (test (worth-trying ?pred ?len ?r ?pitol ?pref ?steptol))
  =>
  (retract ?p)
  (modify ?m (state wait) (purpose model) (pending (ask ?point model)) (predicted ?pred) (length ?len)))

;; A model the experiments near the best point do not support in every direction (after a failed
;; step, or when it predicts nothing worthwhile): an experiment one radius along the direction they
;; cover least.
(defrule model-on-thin-ground-improves-its-geometry
  (search (phase model))
  ?m <- (model (state judge) (radius ?r) (failed ?failed) (best ?b))
  ?p <- (model-proposal (predicted ?pred) (length ?len) (coverage ?cov) (thinnest $?v))
  (evaluation (id ?b) (values $?x))
  (pi-reference (value ?pref))
  (bounds (lower $?lo) (upper $?hi) (scale $?scale))
  (settings (pi-tolerance ?pitol) (step-tolerance ?steptol))
  (model-settings (min-coverage ?mincov))
  (test (or (eq ?failed TRUE) (not (worth-trying ?pred ?len ?r ?pitol ?pref ?steptol))))
  (test (< ?cov ?mincov))
  =>
  (retract ?p)
  (bind ?q (geometry-point ?x ?v ?r (vec-max-abs ?x ?scale) ?lo ?hi))
  (if (eq ?q FALSE)
   then ;; Guard: the bounds hold the point on both sides: the radius is what is left to change
        (modify ?m (state shrink) (failed FALSE) (shrink-by 2.0))
   else (modify ?m (state wait) (purpose geometry) (pending (ask ?q geometry)) (failed FALSE))))

;; A well supported model whose step failed, or that predicts nothing worthwhile: the minimum is
;; nearer than the radius. The radius halves after a failed step; a model that sees no worthwhile
;; decrease anywhere in it cuts it by the line search's shrink (10, Gao et al.'s /10).
(defrule model-on-firm-ground-is-trusted-less
  ?m <- (model (state judge) (radius ?r) (failed ?failed))
  ?p <- (model-proposal (predicted ?pred) (length ?len) (coverage ?cov))
  (pi-reference (value ?pref))
  (settings (pi-tolerance ?pitol) (step-tolerance ?steptol) (shrink ?cut))
  (model-settings (min-coverage ?mincov) (shrink ?halve))
  (test (or (eq ?failed TRUE) (not (worth-trying ?pred ?len ?r ?pitol ?pref ?steptol))))
  (test (>= ?cov ?mincov))
  =>
  (retract ?p)
  (modify ?m (state shrink) (failed FALSE) (shrink-by (if (eq ?failed TRUE) then ?halve else ?cut))))

;; The radius is cut while it stays above step-tolerance.
(defrule model-shrinks-the-trust-region
  ?m <- (model (state shrink) (radius ?r) (shrink-by ?shrink))
  (settings (step-tolerance ?steptol))
  (test (>= (/ ?r ?shrink) ?steptol))
  =>
  (modify ?m (state fit) (radius (/ ?r ?shrink)) (streak 0)))

;; Converged, with restarts left: a new design around the best point, each parameter stepped by the
;; restart's radius in model units (2, then 6, 18, ...: x restart-growth each time), so that a minimum
;; in another valley than the first one's can be found. Its experiments join the model's data and
;; the sensitivity table, and the search goes on from whatever it finds.
(defrule model-restarts-around-the-best-point
  (search (phase model))
  ?m <- (model (state shrink) (radius ?r) (best ?b) (shrink-by ?shrink) (restarted ?k))
  (settings (step-tolerance ?steptol))
  (model-settings (restarts ?n&:(< ?k ?n)) (restart-radius ?r0) (restart-growth ?g))
  (test (< (/ ?r ?shrink) ?steptol))
  =>
  (modify ?m (state design) (origin ?b) (coordinate 1) (side 1.0) (pending 0) (failed FALSE)
             (streak 0) (radius (* ?r0 (** ?g ?k))) (restarted (+ ?k 1))))

;; Converged, with no restart left: the search ends.
(defrule model-converges
  ?s <- (search (phase model))
  ?m <- (model (state shrink) (radius ?r) (best ?b) (shrink-by ?shrink) (restarted ?k))
  (settings (step-tolerance ?steptol))
  (model-settings (restarts ?n&:(>= ?k ?n)))
  (test (< (/ ?r ?shrink) ?steptol))
  =>
  (model-ends ?s ?m ?b converged
              (if (= ?k 0)
               then "converged: the model predicts no decrease of PI within the step tolerance"
               else (str-cat "converged: the model predicts no decrease of PI within the step "
                             "tolerance, after " ?k (if (= ?k 1) then " restart" else " restarts")))))

;;; ---- 4. The ratio of actual to predicted decrease ------------------------------------------------

;; A step to the edge whose ratio is above grow-above doubles the radius; the streak-th such step in a
;; row multiplies it by the growth of the line search (10, after 3: Gao et al.'s x10 rule), so that a
;; minimum far from S0 is reached in few experiments.
(defrule model-step-succeeds
  ?m <- (model (state wait) (purpose model) (pending ?id&:(> ?id 0)) (best ?b) (radius ?r)
               (predicted ?pred) (length ?len) (streak ?k))
  (evaluation (id ?id) (pi ?f))
  (evaluation (id ?b) (pi ?fb))
  (model-settings (fail-below ?low) (grow-above ?high) (growth ?growth) (max-radius ?rmax))
  (settings (streak ?streak) (growth ?leap))
  (test (>= (/ (- ?fb ?f) ?pred) ?low))
  =>
  (bind ?edge (and (>= (/ (- ?fb ?f) ?pred) ?high) (>= ?len 0.9)))
  (bind ?k2 (if ?edge then (+ ?k 1) else 0))
  (bind ?r2 ?r)
  (if ?edge then
    (if (>= ?k2 ?streak)
     then (bind ?r2 (min ?rmax (* ?r ?leap))) (bind ?k2 0)
     else (bind ?r2 (min ?rmax (* ?r ?growth)))))
  (modify ?m (state fit) (pending 0) (best ?id) (radius ?r2) (streak ?k2)))

;; A failed step: the model is fitted again with it, then judged as a failure.
(defrule model-step-fails
  ?m <- (model (state wait) (purpose model) (pending ?id&:(> ?id 0)) (best ?b) (predicted ?pred))
  (evaluation (id ?id) (pi ?f))
  (evaluation (id ?b) (pi ?fb))
  (model-settings (fail-below ?low))
  (test (< (/ (- ?fb ?f) ?pred) ?low))
  =>
  (modify ?m (state fit) (pending 0) (failed TRUE) (streak 0) (best (if (< ?f ?fb) then ?id else ?b))))

(defrule model-takes-a-geometry-answer
  ?m <- (model (state wait) (purpose geometry) (pending ?id&:(> ?id 0)) (best ?b))
  (evaluation (id ?id) (pi ?f))
  (evaluation (id ?b) (pi ?fb))
  (result (id ?id) (cached FALSE))
  =>
  (modify ?m (state fit) (pending 0) (best (if (< ?f ?fb) then ?id else ?b))))

;; Guard: the geometry point had been tried before (the cache answered it), so the model learns nothing
;; new there and would propose the same again: the radius halves instead.
(defrule model-geometry-point-was-known
  ?m <- (model (state wait) (purpose geometry) (pending ?id&:(> ?id 0)))
  (evaluation (id ?id))
  (result (id ?id) (cached TRUE))
  (model-settings (shrink ?halve))
  =>
  (modify ?m (state shrink) (pending 0) (shrink-by ?halve)))
