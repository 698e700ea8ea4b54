; NAMO interaction planning (paper III-D): the m = 3 abstract actions Nav, Load, Unload.
;
; Poses (type pose) are symbolic: the robot base stands at one of them, a box rests at
; one of them. Their geometry lives outside the planner (A*, the stock-region proposal),
; which decides which facts hold: a grasp-pose fact exists only if a grasp pose for the
; box was found and is reachable, a stock-pose fact only if a stock region was proposed.
;
; Nav is the paper's Nav(P1, P2) as printed: pre atPos(P1), not atPos(P2). While the robot
; is holding a box, the box moves with it, so a nav between load and unload is the pull
; of the box to its stock region; no fourth action is needed.
(define (domain namo-interaction)
  (:requirements :strips :typing :negative-preconditions)
  (:types pose box)
  (:predicates
    (at ?p - pose)                              ; the robot base stands at p (atPos)
    (hand-empty)                                ; nothing is attached to the robot
    (holding ?b - box)                          ; b is attached and moves with the robot
    (box-at ?b - box ?l - pose)                 ; b rests at l
    (grasp-pose ?b - box ?l - pose ?p - pose)   ; standing at p, the robot can load b resting at l
    (stock-pose ?b - box ?l - pose ?p - pose))  ; standing at p, the robot sets b down at l,
                                                ; a pose in b's stock region

  (:action nav
    :parameters (?from - pose ?to - pose)
    :precondition (and (at ?from) (not (at ?to)))
    :effect (and (at ?to) (not (at ?from))))

  (:action load
    :parameters (?b - box ?l - pose ?p - pose)
    :precondition (and (at ?p) (hand-empty) (box-at ?b ?l) (grasp-pose ?b ?l ?p))
    :effect (and (holding ?b) (not (hand-empty)) (not (box-at ?b ?l))))

  (:action unload
    :parameters (?b - box ?l - pose ?p - pose)
    :precondition (and (at ?p) (holding ?b) (stock-pose ?b ?l ?p))
    :effect (and (box-at ?b ?l) (hand-empty) (not (holding ?b)))))
