;;; adaptune's online supervisor (Gao et al. section 6): the hand-written control heuristics that sit
;;; beside the rules generated from each frame (engine/rule_generation.h).
;;;
;;; Protocol with C++ (engine/supervisor.cc):
;;; - once: (supervisor-settings ...) and one (parameter (name P) (value V) (low L) (high H)) per
;;;   parameter of S, at its starting value;
;;; - for each frame the supervisor loads: (optimum (region R) (parameter P) (value V)) per parameter,
;;;   and the frame's generated rules;
;;; - at the end of every window k: (window (index k) (t T) (rms ..) (me ..) (st ..) (pi ..) (settled ..))
;;;   and, when the supervisor switches region, (region-entered (window k) (region R) (frame F) (how ..)).
;;; The rules keep the (parameter ...) facts and assert one (change (window k) (parameter P) (old ..)
;;; (new ..) (rule ..) (reason ..) (reason-values ..)) for every value they change; C++ applies each
;;; change to the running controller before the next window, and records which rule firing made it
;;; and the facts it matched.
;;;
;;; Generated rules only propose: (proposal (window k) (metric M) (parameter P) (factor F) (step S)
;;; (excess E) (rule R)). The rules below choose at most one change per window.

(deftemplate supervisor-settings
  (slot range (type NUMBER) (default 4.0))        ; S stays within [S_opt / range, S_opt x range]
  (slot worse-margin (type NUMBER) (default 0.02)) ; a change is undone when PI rose by more than this
  (slot growth (type NUMBER) (default 1.5))       ; RMS x this per window, twice running: error growing
  (slot tabu-windows (type INTEGER) (default 4))  ; an undone direction is not tried again this long
  (slot memory (type INTEGER) (default 2)))       ; windows kept before the newest (the rules look two back)

;; low / high bound the tuning now; floor / ceiling are the safe envelope that no frame may leave (the
;; envelope offline learning kept to).
(deftemplate parameter
  (slot name (type SYMBOL)) (slot value (type NUMBER))
  (slot low (type NUMBER) (default 0.0)) (slot high (type NUMBER) (default 1.0e300))
  (slot floor (type NUMBER) (default 0.0)) (slot ceiling (type NUMBER) (default 1.0e300)))

(deftemplate window
  (slot index (type INTEGER)) (slot t (type NUMBER))
  (slot rms (type NUMBER)) (slot me (type NUMBER)) (slot st (type NUMBER)) (slot pi (type NUMBER))
  (slot settled (type SYMBOL) (allowed-symbols yes no) (default yes)))

(deftemplate region-entered
  (slot window (type INTEGER)) (slot region (type STRING)) (slot frame (type INTEGER) (default 0))
  (slot how (type SYMBOL) (allowed-symbols announced identified nearest)) (slot distance (default 0.0)))

(deftemplate active-region
  (slot name (type STRING)) (slot frame (type INTEGER)) (slot since (type INTEGER)))

(deftemplate optimum
  (slot region (type STRING)) (slot parameter (type SYMBOL)) (slot value (type NUMBER)))

(deftemplate sent
  (slot window (type INTEGER)) (slot parameter (type SYMBOL)))

(deftemplate proposal
  (slot window (type INTEGER)) (slot metric (type SYMBOL)) (slot parameter (type SYMBOL))
  (slot factor (type NUMBER)) (slot step (type NUMBER) (default 0.0)) (slot excess (type NUMBER))
  (slot rule (type SYMBOL)))

;; The reason is a text; with reason-values it is a format that adaptune fills with them as CLIPS's
;; (format nil reason values...) would (%g %f %e %d %s with -, width and precision; %%, %n): the text
;; is made by C++ from the change, not built in CLIPS on every firing.
(deftemplate change
  (slot window (type INTEGER)) (slot parameter (type SYMBOL))
  (slot old (type NUMBER)) (slot new (type NUMBER)) (slot rule (type SYMBOL)) (slot reason (type STRING))
  (multislot reason-values))

(deftemplate tabu
  (slot parameter (type SYMBOL)) (slot direction (type SYMBOL) (allowed-symbols up down))
  (slot until (type INTEGER)))

;;; ---- Entering an operating region -----------------------------------------------------------------

;; The region the supervisor is now in becomes the active one (the announcement is consumed); what was
;; learned elsewhere (tabus) is forgotten.
(defrule enter-the-region
  (declare (salience 100))
  ?e <- (region-entered (window ?k) (region ?r) (frame ?f))
  =>
  (retract ?e)
  (do-for-all-facts ((?a active-region)) TRUE (retract ?a))
  (do-for-all-facts ((?t tabu)) TRUE (retract ?t))
  (do-for-all-facts ((?s sent)) TRUE (retract ?s))  ; the marks of the last frame sent
  (assert (active-region (name ?r) (frame ?f) (since ?k))))

;; Send the frame's S_opt to the controller, and bound later tuning around it (within the envelope).
(defrule send-the-frame-optimum
  (declare (salience 90))
  (active-region (name ?r) (since ?k))
  (optimum (region ?r) (parameter ?p) (value ?v))
  (not (sent (window ?k) (parameter ?p)))
  (supervisor-settings (range ?g))
  ?x <- (parameter (name ?p) (value ?old) (floor ?lo) (ceiling ?hi))
  =>
  (assert (sent (window ?k) (parameter ?p)))
  (modify ?x (value ?v) (low (max ?lo (/ ?v ?g))) (high (min ?hi (* ?v ?g))))
  (if (<> ?old ?v)
   then (assert (change (window ?k) (parameter ?p) (old ?old) (new ?v) (rule send-the-frame-optimum)
                        (reason "S_opt of the frame of %s") (reason-values ?r)))))

;;; ---- Heuristics that veto proposals ---------------------------------------------------------------

;; Two vetoes live in kb/supervisor_vetoes.clp: no tuning on the windows before the region's entry, none
;; in a tabu direction. The rules adaptune generates check both themselves, so the supervisor loads
;; that file only beside a frame's rule text that is not what adaptune generates from the frame
;; (stored by an earlier version, imported, or edited by hand).

;; A gain: the MRAC's adaptation rates L and Ltilde (not its leaks), or any gain of a PID (kp, ki,
;; kd, kp_1, ...).
(deffunction gain-parameter (?name)
  (bind ?text (str-cat ?name))
  (or (eq ?name L) (eq ?name Ltilde)
      (eq (str-index "kp" ?text) 1) (eq (str-index "ki" ?text) 1) (eq (str-index "kd" ?text) 1)))

;; Never raise a gain while the error grows without bound (RMS up by the growth factor in each of the
;; last two windows): more gain feeds the growth.
;; (The windows come first, so that a proposal is looked at, and its parameter's name tested, only
;; while the error grows.)
(defrule never-raise-a-gain-while-the-error-grows
  (declare (salience 30))
  (supervisor-settings (growth ?g))
  (window (index ?k) (rms ?r2))
  (window (index ?k1&:(= ?k1 (- ?k 1))) (rms ?r1&:(> ?r2 (* ?g ?r1))))
  (window (index ?k0&:(= ?k0 (- ?k 2))) (rms ?r0&:(> ?r1 (* ?g ?r0))))
  ?p <- (proposal (window ?k) (parameter ?x) (factor ?f&:(> ?f 1.0)))
  (test (gain-parameter ?x))
  =>
  (retract ?p))

;;; ---- Undo ---------------------------------------------------------------------------------------

;; A tuning change made at the end of window j is judged by window j + 1, the first run with it: when
;; its PI is worse than window j's by more than the margin, the old value comes back, that direction
;; becomes tabu, and nothing else changes in this window.
(defrule undo-a-change-that-made-pi-worse
  (declare (salience 40))
  (change (window ?j) (parameter ?p) (old ?o) (new ?n)
          (rule ?r&~send-the-frame-optimum&~undo-a-change-that-made-pi-worse))
  (window (index ?k&:(= ?k (+ ?j 1))) (pi ?after))
  (supervisor-settings (worse-margin ?m) (tabu-windows ?tw))
  (window (index ?j) (pi ?before&:(> ?after (* ?before (+ 1.0 ?m)))))
  (not (change (window ?k)))
  ?x <- (parameter (name ?p) (value ?n))
  =>
  (modify ?x (value ?o))
  ;; The direction's earlier tabu, if any, is replaced (it ends sooner): one tabu per parameter and
  ;; direction at most, and none retracted as it expires, which would let the generated rules propose
  ;; again on the windows it covered (still in memory).
  (bind ?d (if (> ?n ?o) then up else down))
  (do-for-all-facts ((?t tabu)) (and (eq ?t:parameter ?p) (eq ?t:direction ?d)) (retract ?t))
  (assert (tabu (parameter ?p) (direction ?d) (until (+ ?k ?tw))))
  (assert (change (window ?k) (parameter ?p) (old ?n) (new ?o) (rule undo-a-change-that-made-pi-worse)
                  (reason "PI rose from %.4g to %.4g after %s") (reason-values ?before ?after ?r))))

;;; ---- Choosing the change ------------------------------------------------------------------------

;; Of the newest window's proposals, apply the one whose metric costs the most PI above its optimum (ties:
;; the larger step), within the bounds around S_opt. A proposal the bounds leave without effect is
;; dropped, and the next one gets its turn.
(defrule apply-the-most-intolerable-proposal
  (declare (salience -10))
  (window (index ?k) (pi ?pi))
  (not (window (index ?later&:(> ?later ?k))))
  ?q <- (proposal (window ?k) (metric ?m) (parameter ?p) (factor ?f) (step ?s) (excess ?e) (rule ?why))
  (not (proposal (window ?k) (excess ?e2) (step ?s2&:(or (> ?e2 ?e) (and (= ?e2 ?e) (> ?s2 ?s))))))
  (not (change (window ?k)))
  ?x <- (parameter (name ?p) (value ?v) (low ?lo) (high ?hi))
  =>
  (retract ?q)
  (bind ?new (min ?hi (max ?lo (* ?v ?f))))
  (if (<> ?new ?v)
   then (modify ?x (value ?new))
        (assert (change (window ?k) (parameter ?p) (old ?v) (new ?new) (rule ?why)
                        (reason "%s costs %.3g of PI above its optimum") (reason-values ?m ?e)))))

;;; ---- Housekeeping -------------------------------------------------------------------------------

;; (exists: one activation however many proposals there are, not one made and dropped for each.)
(defrule forget-the-window-proposals
  (declare (salience -20))
  (exists (proposal))
  =>
  (do-for-all-facts ((?q proposal)) TRUE (retract ?q)))

;; What the rules no longer need once a window is older than the memory: that window and the changes of
;; windows as old. One firing a window once the memory is full. (Tabus are bounded by their
;; replacement, one per parameter and direction, and forgotten on entering a region.)
(defrule forget-the-past
  (declare (salience -30))
  (supervisor-settings (memory ?n))
  (window (index ?k))
  ?w <- (window (index ?j&:(> (- ?k ?j) ?n)))
  =>
  (retract ?w)
  (do-for-all-facts ((?c change)) (> (- ?k ?c:window) ?n) (retract ?c)))
