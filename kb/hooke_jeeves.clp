;;; kb/hooke_jeeves.clp
;;;
;;; The search of Gao, Peek & Antsaklis (1988), section 4.2, as rules: Hooke-Jeeves with exploratory
;;; line searches along each coordinate, a pattern line search along x(k+1) - x(k) after each
;;; exploratory pass, and the 10 % / x10 line-search heuristic. The rules never run an experiment:
;;; they assert (request (id N) (values ...)) and wait; the session (engine/hooke_jeeves.cc) runs the
;;; experiment and asserts (result (id N) ...). Nothing in C++ decides where to search next.
;;;
;;; The session asserts, before running:
;;;   (settings ...)                           the heuristic's constants (defaults below)
;;;   (parameter (name sigma1) (index 1) (initial 0.5) [(lower ..)] [(upper ..)] [(scale ..)])
;;;                                            one per parameter: hard bounds and step unit
;;;   (start (values 0.5 6.0 50.0 50.0))       the starting point S0, in index order
;;; and answers each request with (result (id N) ... [(cached TRUE)]), cached when the point was
;;; asked for before and the answer is that earlier one (no experiment was run).
;;; The rules end by asserting (search-done (best ID) (outcome converged|budget|start-failed) (reason "...")) and one
;;; (sensitivity (parameter P) (metric M) (magnitude ..) (signed-mean ..) (samples ..)) per cell.
;;; Request ids and the count of experiments are two globals, ?*last-request* and ?*experiments*
;;; (below), not facts.
;;;
;;; Line search along a direction d from an origin x: the points tried are x + lambda d. For the
;;; coordinate search of parameter i, d is the unit vector times the parameter's scale (by default
;;; |initial value of i|), so a step of 0.1 in lambda is "10 % of its initial value" (section 4.2). For the pattern search, d = x(k+1) - x(k)
;;; and lambda starts at 0.1 too (choice: the text applies one heuristic to every line search, and the
;;; x10 growth reaches the classic full pattern move, lambda = 1, within four trials).

;;; ---- Templates -----------------------------------------------------------------------------------

(deftemplate settings
  (slot initial-step (type NUMBER) (default 0.1))     ; first change: 10 % of the initial value
  (slot growth (type NUMBER) (default 10.0))          ; x10 ...
  (slot streak (type INTEGER) (default 3))            ; ... after three consecutive decreases of PI
  (slot shrink (type NUMBER) (default 10.0))          ; /10 on reversal and when both directions fail
  (slot pi-tolerance (type NUMBER) (default 1.0e-4))  ; stop a line when PI changes less than this x |PI(S0)| ...
  (slot step-tolerance (type NUMBER) (default 1.0e-3)); ... and the parameter by less than this x its scale
  (slot max-evaluations (type INTEGER) (default 500)) ; experiment budget of the whole search (cached
                                                      ; answers are free)
  (slot max-line-trials (type INTEGER) (default 60))) ; guard against a line search that never ends

(deftemplate parameter
  (slot name (type SYMBOL))
  (slot index (type INTEGER))                         ; position in every values multislot, from 1
  (slot initial (type NUMBER))                        ; S0 value
  (slot lower (type NUMBER) (default -1.0e300))       ; declared hard bounds: no request outside them
  (slot upper (type NUMBER) (default 1.0e300))
  (slot scale (type NUMBER) (default 0.0)))           ; the unit of its steps; 0: see step-scale

(deftemplate start (multislot values))

(deftemplate request                                  ; asked by the rules, answered by the session
  (slot id (type INTEGER))
  (multislot values)
  (slot purpose (type SYMBOL)))                       ; initial, coordinate or pattern

(deftemplate result                                   ; asserted by the session
  (slot id (type INTEGER))
  (slot status (type SYMBOL) (default ok))            ; ok, or why the experiment failed
  (slot pi (type NUMBER) (default 0.0))
  (slot rms (type NUMBER) (default 0.0))
  (slot me (type NUMBER) (default 0.0))
  (slot st (type NUMBER) (default 0.0))
  (slot cached (type SYMBOL) (default FALSE)))        ; TRUE: an earlier request's answer, no experiment

(deftemplate evaluation                               ; every answered request, as the rules see it
  (slot id (type INTEGER))
  (multislot values)
  (slot ok (type SYMBOL))
  (slot pi (type NUMBER))                             ; a failed experiment counts as 1.0e300 ("infinity")
  (slot rms (type NUMBER)) (slot me (type NUMBER)) (slot st (type NUMBER)))

(deftemplate bounds (multislot lower) (multislot upper) (multislot scale))

(deftemplate pi-reference (slot value (type NUMBER)))  ; |PI(S0)|: the unit of pi-tolerance

(deftemplate search
  (slot phase (type SYMBOL))                          ; initial, exploring, pattern, done
  (slot base (type INTEGER) (default 0))              ; evaluation id of the current point
  (slot previous (type INTEGER) (default 0))          ; x(k): the last exploratory result
  (slot coordinate (type INTEGER) (default 0))        ; parameter of the running exploratory line
  (slot explore-improved (type SYMBOL) (default FALSE))
  (slot line-open (type SYMBOL) (default FALSE)))     ; TRUE while a line fact exists (a slot, not a
                                                      ; (not (line)) pattern: the line changes at every
                                                      ; experiment, the search only when a line ends)

(deftemplate line
  (slot kind (type SYMBOL))                           ; coordinate or pattern
  (slot parameter (type INTEGER) (default 0))
  (slot parameter-name (type SYMBOL) (default nil))   ; a coordinate line's parameter, by name
  (multislot origin)
  (multislot direction)
  (slot best (type INTEGER))                          ; evaluation id at best-lambda
  (slot best-lambda (type NUMBER) (default 0.0))
  (slot step (type NUMBER))                           ; signed, in lambda
  (slot decreases (type INTEGER) (default 0))         ; consecutive decreases at this step size
  (slot failures (type INTEGER) (default 0))          ; consecutive failures
  (slot improved (type SYMBOL) (default FALSE))       ; found a point better than its origin
  (slot trials (type INTEGER) (default 0))
  (slot pending (type INTEGER) (default 0))
  (slot pending-lambda (type NUMBER) (default 0.0))
  (slot state (type SYMBOL))                          ; propose, wait, done
  ;; Used only by the parabolic line search (kb/parabolic_line_search.clp): the bracket around best.
  (slot bracketed (type SYMBOL) (default FALSE))
  (slot lambda-a (type NUMBER) (default 0.0)) (slot f-a (type NUMBER) (default 1.0e300))
  (slot lambda-c (type NUMBER) (default 0.0)) (slot f-c (type NUMBER) (default 1.0e300)))

(deftemplate sensitivity-sample                       ; one coordinate step's normalised changes
  (slot step (type INTEGER))                          ; the step's evaluation id: two equal samples
                                                      ; of two steps are two facts, not one
  (slot parameter (type SYMBOL))
  (slot rms (type NUMBER SYMBOL) (default none))      ; each a number, or none: no sample of that
  (slot me (type NUMBER SYMBOL) (default none))       ; metric at this step
  (slot st (type NUMBER SYMBOL) (default none)))

(deftemplate sensitivity
  (slot parameter (type SYMBOL)) (slot metric (type SYMBOL))
  (slot magnitude (type NUMBER)) (slot signed-mean (type NUMBER)) (slot samples (type INTEGER)))

(deftemplate search-done
  (slot best (type INTEGER))                          ; evaluation id of S_opt
  (slot outcome (type SYMBOL) (allowed-symbols converged budget start-failed))
  (slot reason (type STRING)))                        ; for people

;;; ---- Counters ------------------------------------------------------------------------------------
;;
;; Two counters every strategy shares, changed at every experiment. They are globals rather than slots
;; of a fact because a fact's change is a retraction and a new assertion that every rule naming its
;; template matches again (the search fact is in most rules); nothing pattern-matches a global, so a
;; rule reads them in a test or on its right-hand side, when a fact it matches has just changed.
(defglobal ?*last-request* = 0                        ; the id of the last request asked for
           ?*experiments* = 0)                        ; answers that were not cached

;; Asks the session for an experiment at ?values; returns the request's id.
(deffunction ask (?values ?purpose)
  (bind ?*last-request* (+ ?*last-request* 1))
  (assert (request (id ?*last-request*) (values ?values) (purpose ?purpose)))
  ?*last-request*)

;;; ---- Vector arithmetic ---------------------------------------------------------------------------
;;
;; adaptune's numerical helpers, defined in C++ in every environment (kb/README.md): each computes
;; what it says, field by field, and is an evaluation error when its arguments are not numbers of one
;; length. They are not deffunctions because the interpreted loops cost more than the rest of the
;; rules together (BENCHMARKS.md, "Learning session").
;;   (vec-point-at ORIGIN$ DIRECTION$ LAMBDA)     ORIGIN + LAMBDA x DIRECTION
;;   (vec-difference A$ B$)                        A - B
;;   (vec-all-zero V$)                             TRUE when every field is 0
;;   (vec-max-abs X$ FLOOR$)                       field by field max(FLOOR_i, |X_i|), as CLIPS's max
;;   (vec-relative-change DLAMBDA DIRECTION$ SCALE$)
;;        the largest relative parameter change of a move of DLAMBDA along DIRECTION:
;;        max_i |DLAMBDA d_i| / scale_i
;;   (vec-clamp-lambda ORIGIN$ DIRECTION$ FROM TO LOWER$ UPPER$)
;;        Guard: the lambda actually tried when the rules ask for TO from FROM. A coordinate that
;;        would cross a declared bound stops on it: coordinate by coordinate in index order, each at
;;        the lambda the ones before it left, lambda is cut back to the value that puts that
;;        coordinate on its bound, so no request ever leaves the bounds. (FROM is not used.)
;;   (coordinate-sensitivity N OLD$ NEW$ SCALE$ R0 R1 M0 M1 T0 T1)
;;        a coordinate step's three samples, (RMS ME ST), each a number or none (sample-coordinate-step)
;;   (sensitivity-sums P)
;;        over the sensitivity-sample facts of parameter P: per metric the count of its numeric samples,
;;        their sum and the sum of their magnitudes (the table's rule, at the end)

;;; ---- Start ---------------------------------------------------------------------------------------

;; The unit of a parameter's steps: the declared scale; else |initial|; else, for a zero start between
;; two declared bounds, a tenth of their distance; else 1 (config/tuning.h, StepScale, says the same).
(deffunction step-scale (?declared ?init ?lo ?hi)
  (if (> ?declared 0) then (return ?declared))
  (if (<> ?init 0) then (return (abs ?init)))
  (if (and (> ?lo -1.0e300) (< ?hi 1.0e300)) then (return (/ (- ?hi ?lo) 10.0)))
  1.0)

;; Bounds and scales in index order. Choice: a parameter is bounded only by what its declaration says;
;; it crosses zero freely otherwise (the paper's parameters, which must stay nonnegative, declare
;; lower = 0; Gao et al.'s "pushed through zero" is then a stop at that bound).
(defrule make-bounds
  (declare (salience 100))
  (start (values $?v))
  (not (bounds))
  =>
  (bind ?lower (create$)) (bind ?upper (create$)) (bind ?scale (create$))
  (loop-for-count (?i 1 (length$ ?v)) do
    (bind ?lo -1.0e300) (bind ?hi 1.0e300) (bind ?init (nth$ ?i ?v)) (bind ?sc 0.0)
    (do-for-fact ((?p parameter)) (= ?p:index ?i)
      (bind ?lo ?p:lower) (bind ?hi ?p:upper) (bind ?init ?p:initial) (bind ?sc ?p:scale))
    (bind ?lower (create$ ?lower ?lo))
    (bind ?upper (create$ ?upper ?hi))
    (bind ?scale (create$ ?scale (step-scale ?sc ?init ?lo ?hi))))
  (assert (bounds (lower ?lower) (upper ?upper) (scale ?scale))))

(defrule request-the-starting-point
  (start (values $?v))
  (bounds)
  (not (search))
  =>
  (ask ?v initial)
  (assert (search (phase initial))))

;;; ---- Answers -------------------------------------------------------------------------------------

;; Guard: a failed or diverged experiment counts as PI = +infinity (1.0e300) and the search goes on.
(defrule record-an-answer
  (declare (salience 50))
  (request (id ?id) (values $?v))
  (result (id ?id) (status ?status) (pi ?pi) (rms ?rms) (me ?me) (st ?st) (cached ?cached))
  (not (evaluation (id ?id)))
  =>
  (if (eq ?cached FALSE) then (bind ?*experiments* (+ ?*experiments* 1)))
  (if (eq ?status ok)
   then (assert (evaluation (id ?id) (values ?v) (ok TRUE) (pi ?pi) (rms ?rms) (me ?me) (st ?st)))
   else (assert (evaluation (id ?id) (values ?v) (ok FALSE) (pi 1.0e300) (rms 0.0) (me 0.0) (st 0.0)))))

(defrule the-starting-point-failed
  ?s <- (search (phase initial))
  (evaluation (id 1) (ok FALSE))
  =>
  (modify ?s (phase done))
  (assert (search-done (best 1) (outcome start-failed)
                       (reason "the starting point failed: the search needs a finite PI to start"))))

(defrule begin-exploring
  ?s <- (search (phase initial))
  (evaluation (id 1) (ok TRUE) (pi ?pi))
  =>
  (assert (pi-reference (value (abs ?pi))))
  (modify ?s (phase exploring) (base 1) (previous 1) (coordinate 0) (explore-improved FALSE)))

;;; ---- Hooke-Jeeves: exploratory passes and pattern moves ------------------------------------------

(defrule explore-the-next-coordinate
  ?s <- (search (phase exploring) (line-open FALSE) (coordinate ?c) (base ?b))
  (parameter (index ?n&:(= ?n (+ ?c 1))) (name ?name))
  (evaluation (id ?b) (values $?x))
  (bounds (scale $?scale))
  (settings (initial-step ?h))
  =>
  (bind ?d (create$))
  (loop-for-count (?i 1 (length$ ?x)) do
    (bind ?d (create$ ?d (if (= ?i ?n) then (nth$ ?n ?scale) else 0.0))))
  (modify ?s (coordinate ?n) (line-open TRUE))
  (assert (line (kind coordinate) (parameter ?n) (parameter-name ?name) (origin ?x) (direction ?d)
                (best ?b) (step ?h) (state propose))))

;; End of an exploratory pass: the pattern direction is x(k+1) - x(k).
(defrule exploratory-pass-ends-with-a-pattern-move
  ?s <- (search (phase exploring) (line-open FALSE) (coordinate ?c) (base ?b) (previous ?p))
  (not (parameter (index ?n&:(= ?n (+ ?c 1)))))
  (evaluation (id ?b) (values $?x1))
  (evaluation (id ?p) (values $?x0))
  (test (not (vec-all-zero (vec-difference ?x1 ?x0))))
  (settings (initial-step ?h))
  =>
  (modify ?s (phase pattern) (previous ?b) (line-open TRUE))
  (assert (line (kind pattern) (origin ?x1) (direction (vec-difference ?x1 ?x0)) (best ?b) (step ?h) (state propose))))

;; No coordinate improved PI, and there is no pattern to follow: no move improves PI.
(defrule exploratory-pass-without-progress-ends-the-search
  ?s <- (search (phase exploring) (line-open FALSE) (coordinate ?c) (base ?b) (previous ?p))
  (not (parameter (index ?n&:(= ?n (+ ?c 1)))))
  (evaluation (id ?b) (values $?x1))
  (evaluation (id ?p) (values $?x0))
  (test (vec-all-zero (vec-difference ?x1 ?x0)))
  =>
  (modify ?s (phase done))
  (assert (search-done (best ?b) (outcome converged) (reason "converged: no coordinate or pattern move improves PI"))))

(defrule coordinate-line-done
  ?s <- (search (phase exploring) (explore-improved ?e))
  ?l <- (line (kind coordinate) (state done) (best ?best) (improved ?imp))
  =>
  (retract ?l)
  (modify ?s (base ?best) (line-open FALSE) (explore-improved (if (or (eq ?e TRUE) (eq ?imp TRUE)) then TRUE else FALSE))))

;; After the pattern line: explore again from the point it reached (y). Choice: when neither the last
;; exploratory pass nor this pattern line improved PI, the next pass would repeat the last one, so the
;; search ends here.
(defrule pattern-line-done
  ?s <- (search (phase pattern) (explore-improved ?e))
  ?l <- (line (kind pattern) (state done) (best ?best) (improved ?imp))
  =>
  (retract ?l)
  (if (and (eq ?e FALSE) (eq ?imp FALSE))
   then (modify ?s (phase done) (base ?best) (line-open FALSE))
        (assert (search-done (best ?best) (outcome converged)
                             (reason "converged: no coordinate or pattern move improves PI")))
   else (modify ?s (phase exploring) (base ?best) (coordinate 0) (explore-improved FALSE) (line-open FALSE))))

;;; ---- The line search (section 4.2) ---------------------------------------------------------------

(defrule budget-spent
  (declare (salience 10))
  ?s <- (search (phase ?ph&~done) (base ?b))
  (settings (max-evaluations ?max))
  (line (state propose))
  (test (>= ?*experiments* ?max))
  =>
  (bind ?best ?b)
  (bind ?fbest 1.0e301)
  (do-for-all-facts ((?e evaluation)) TRUE
    (if (< ?e:pi ?fbest) then (bind ?best ?e:id) (bind ?fbest ?e:pi)))
  (modify ?s (phase done) (base ?best))
  (assert (search-done (best ?best) (outcome budget) (reason "stopped: the evaluation budget is spent"))))

;; The next trial of a line, as (PENDING PENDING-LAMBDA STATE) for the line's modify: a line that goes
;; on (?state propose) asks for ORIGIN + (FROM + STEP) DIRECTION at once, cut back at a declared bound
;; (vec-clamp-lambda). Guard: already on a bound in this direction, the trial counts as a failed one
;; without an experiment (pending -1). A line that is done, or whose budget is spent, asks nothing and
;; keeps its state (budget-spent then ends the search). The rule that decides a trial asks for the
;; next one itself, so a trial costs one change of the line fact, not two.
(deffunction next-trial (?state ?kind ?o ?d ?from ?step ?lo ?hi ?max)
  (if (or (neq ?state propose) (>= ?*experiments* ?max)) then (return (create$ 0 ?from ?state)))
  (bind ?lam (vec-clamp-lambda ?o ?d ?from (+ ?from ?step) ?lo ?hi))
  (if (= ?lam ?from)
   then (create$ -1 ?from wait)
   else (create$ (ask (vec-point-at ?o ?d ?lam) ?kind) ?lam wait)))

;; A new line's first trial.
(defrule line-proposes-a-point
  (search (phase ?ph&~done))
  (settings (max-evaluations ?max))
  ?l <- (line (state propose) (kind ?k) (origin $?o) (direction $?d) (best-lambda ?bl) (step ?h))
  (test (< ?*experiments* ?max))
  (bounds (lower $?lo) (upper $?hi))
  =>
  (bind ?next (next-trial propose ?k ?o ?d ?bl ?h ?lo ?hi ?max))
  (modify ?l (pending (nth$ 1 ?next)) (pending-lambda (nth$ 2 ?next)) (state (nth$ 3 ?next))))

;; The samples of coordinate step ?id, of parameter ?n (named ?name) from ?old to ?new, whose metrics
;; were ?r0 ?m0 ?t0 and are ?r1 ?m1 ?t1 (the formula below), as one fact; it is asserted when the
;; parameter did not move too (no samples), and then marks the step as sampled all the same. The
;; numbers are (coordinate-sensitivity ...) (kb/README.md): each metric's ((M1 - M0) / M0) / DP, or none
;; when M0 is 0 or the quotient overflows (an evaluator's rms = 4.9e-324), so the table stays finite
;; and the frame can be stored.
(deffunction sample-coordinate-step (?id ?name ?n ?old ?new ?scale ?r0 ?r1 ?m0 ?m1 ?t0 ?t1)
  (bind ?s (coordinate-sensitivity ?n ?old ?new ?scale ?r0 ?r1 ?m0 ?m1 ?t0 ?t1))
  (assert (sensitivity-sample (step ?id) (parameter ?name) (rms (nth$ 1 ?s)) (me (nth$ 2 ?s))
                              (st (nth$ 3 ?s)))))

;; Sensitivity at every coordinate step: for each metric m of RMS, ME, ST and the parameter p moved,
;;   s = ((m_new - m_old) / m_old) / ((p_new - p_old) / p_old)
;; the relative change of the metric per relative change of the parameter, "old" being the point the
;; step started from (the line's best point). p_old = 0 uses the parameter's scale instead; a metric
;; that is 0 at the old point, or a failed experiment at either end, gives no sample for that metric.
;; The rules that accept or reject a coordinate trial take its samples (below): they already match
;; both ends of the step, and a rule of its own for the samples cost a quarter of the rules' run.

;; PI decreased: keep the point. Three decreases in a row: the direction is right, step x10.
;; A decrease smaller than pi-tolerance x |PI(S0)| over a move smaller than step-tolerance ends the line
;; (relative, so that PI in other units makes the same decisions).
(defrule line-accepts-a-better-point
  ?l <- (line (state wait) (pending ?id&:(> ?id 0)) (best ?b) (best-lambda ?bl) (pending-lambda ?lam)
              (step ?h) (decreases ?dec) (trials ?t) (kind ?k) (parameter ?n) (parameter-name ?name)
              (origin $?o) (direction $?d))
  (evaluation (id ?id) (pi ?f) (ok ?ok1) (values $?new) (rms ?r1) (me ?m1) (st ?t1))
  (evaluation (id ?b) (pi ?fb&:(< ?f ?fb)) (ok ?ok0) (values $?old) (rms ?r0) (me ?m0) (st ?t0))
  (bounds (lower $?lo) (upper $?hi) (scale $?scale))
  (pi-reference (value ?pref))
  (settings (streak ?streak) (growth ?growth) (pi-tolerance ?pitol) (step-tolerance ?steptol)
            (max-line-trials ?maxt) (max-evaluations ?max))
  =>
  (if (and (eq ?k coordinate) (eq ?ok1 TRUE) (eq ?ok0 TRUE))
   then (sample-coordinate-step ?id ?name ?n ?old ?new ?scale ?r0 ?r1 ?m0 ?m1 ?t0 ?t1))
  (bind ?dec (+ ?dec 1))
  (bind ?step ?h)
  (if (>= ?dec ?streak) then (bind ?step (* ?h ?growth)) (bind ?dec 0))
  (bind ?small (and (< (- ?fb ?f) (* ?pitol ?pref))
                    (< (vec-relative-change (abs (- ?lam ?bl)) ?d ?scale) ?steptol)))
  (bind ?next (next-trial (if (or ?small (>= (+ ?t 1) ?maxt)) then done else propose)
                          ?k ?o ?d ?lam ?step ?lo ?hi ?max))
  (modify ?l (best ?id) (best-lambda ?lam) (step ?step) (decreases ?dec) (failures 0) (improved TRUE)
             (trials (+ ?t 1)) (pending (nth$ 1 ?next)) (pending-lambda (nth$ 2 ?next))
             (state (nth$ 3 ?next))))

;; PI did not decrease (or the trial failed, or a bound stopped it). Choices where the text is terse:
;; - the first failure of a line before any improvement tries the other direction with the same
;;   10 % step ("a parameter is either increased or decreased by 10 %");
;; - after an improvement, a failure means the minimum was passed: go back to the best value and step
;;   ten times smaller in the reversed direction;
;; - a failure right after a failure means PI increased in both directions: the step is divided by ten
;;   again (and turned back to the side tried first);
;; - the line ends when the next step would change the parameter by less than step-tolerance x its scale
;;   (the change in PI is then zero: no move was accepted).
(deffunction reject-trial (?l ?k ?o ?d ?bl ?h ?fails ?imp ?t ?lo ?hi ?scale ?shrink ?steptol ?maxt ?max)
  (if (= ?fails 0)
   then (if (eq ?imp TRUE)
         then (bind ?step (/ (- 0 ?h) ?shrink))
         else (bind ?step (- 0 ?h)))
        (bind ?fails 1)
   else (bind ?step (/ (- 0 ?h) ?shrink))
        (bind ?fails 0))
  (bind ?next (next-trial (if (or (< (vec-relative-change (abs ?step) ?d ?scale) ?steptol)
                                  (>= (+ ?t 1) ?maxt))
                           then done else propose)
                          ?k ?o ?d ?bl ?step ?lo ?hi ?max))
  (modify ?l (step ?step) (decreases 0) (failures ?fails) (trials (+ ?t 1)) (pending (nth$ 1 ?next))
             (pending-lambda (nth$ 2 ?next)) (state (nth$ 3 ?next))))

(defrule line-rejects-a-worse-point
  ?l <- (line (state wait) (pending ?id&:(> ?id 0)) (best ?b) (best-lambda ?bl) (step ?h) (failures ?fails)
              (improved ?imp) (trials ?t) (kind ?k) (parameter ?n) (parameter-name ?name) (origin $?o)
              (direction $?d))
  (evaluation (id ?id) (pi ?f) (ok ?ok1) (values $?new) (rms ?r1) (me ?m1) (st ?t1))
  (evaluation (id ?b) (pi ?fb&:(>= ?f ?fb)) (ok ?ok0) (values $?old) (rms ?r0) (me ?m0) (st ?t0))
  (bounds (lower $?lo) (upper $?hi) (scale $?scale))
  (settings (shrink ?shrink) (step-tolerance ?steptol) (max-line-trials ?maxt) (max-evaluations ?max))
  =>
  (if (and (eq ?k coordinate) (eq ?ok1 TRUE) (eq ?ok0 TRUE))
   then (sample-coordinate-step ?id ?name ?n ?old ?new ?scale ?r0 ?r1 ?m0 ?m1 ?t0 ?t1))
  (reject-trial ?l ?k ?o ?d ?bl ?h ?fails ?imp ?t ?lo ?hi ?scale ?shrink ?steptol ?maxt ?max))

;; Guard: a bound stopped the move before any experiment (pending -1); it counts as a failed trial.
(defrule line-is-stopped-by-a-bound
  ?l <- (line (state wait) (pending -1) (best-lambda ?bl) (step ?h) (failures ?fails) (improved ?imp)
              (trials ?t) (kind ?k) (origin $?o) (direction $?d))
  (bounds (lower $?lo) (upper $?hi) (scale $?scale))
  (settings (shrink ?shrink) (step-tolerance ?steptol) (max-line-trials ?maxt) (max-evaluations ?max))
  =>
  (reject-trial ?l ?k ?o ?d ?bl ?h ?fails ?imp ?t ?lo ?hi ?scale ?shrink ?steptol ?maxt ?max))

;;; ---- The sensitivity table -----------------------------------------------------------------------

;; When the search ends: average the samples of each (parameter, metric) cell into the table, as
;; magnitude = mean |s| (nonnegative, Gao et al. Table 2) and signed-mean = mean s (the direction).
(deffunction assert-sensitivity (?p ?m ?n ?sum ?sum-abs)
  (assert (sensitivity (parameter ?p) (metric ?m) (samples ?n)
                       (magnitude (if (> ?n 0) then (/ ?sum-abs ?n) else 0.0))
                       (signed-mean (if (> ?n 0) then (/ ?sum ?n) else 0.0)))))

;; Each parameter's samples summed by (sensitivity-sums P) (kb/README.md): per metric the count of
;; its numeric samples, their sum and the sum of their magnitudes.
(defrule tabulate-the-sensitivity
  (search-done)
  (parameter (name ?p))
  (not (sensitivity (parameter ?p)))
  =>
  (bind ?s (sensitivity-sums ?p))
  (assert-sensitivity ?p rms (nth$ 1 ?s) (nth$ 2 ?s) (nth$ 3 ?s))
  (assert-sensitivity ?p me (nth$ 4 ?s) (nth$ 5 ?s) (nth$ 6 ?s))
  (assert-sensitivity ?p st (nth$ 7 ?s) (nth$ 8 ?s) (nth$ 9 ?s)))
