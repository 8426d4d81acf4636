"""Energy-based safe torque control of the KUKA LWR4: the QP of the LWR4 energy paper.

The paper (Meguenani, Padois, Da Silva, Hoarau and Bidaud, "Energy based control for safe
human-robot physical interaction", ISER 2016: ``docs/sources/papers.md``) computes the joint
torques every delta_t = 15 ms as

    argmin_tau  ||g(tau, X_ddot_c)||^2 + eps ||tau||^2                                  (17)
    g = X_ddot_c - (J M^-1 (tau - b) + J_dot q_dot)                                     (12)
    s.t.  M q_ddot + b = tau (+ tau_ext)                                                (13)
          q_m <= q + q_dot dt + 1/2 q_ddot dt^2 <= q_M,  dt = 5 delta_t                 (14)
          q_dot_m <= q_dot + q_ddot dt <= q_dot_M
          tau_m <= tau <= tau_M
          1/2 m_eq v_{k+1}^2 <= E_c_limit(d),  v_{k+1} = n^T J q_dot_{k+1}               (15)
          E_p^alpha <= E_p_limit, alpha = x, y, z (in contact)                           (16)

with 1/m_eq = J_C M^-1 J_C^T (eq. 2, 7), J_C = n^T J the end-effector Jacobian projected on
the unit vector n toward the nearest human point, and the distance-dependent limit

    E_c_limit = E_c_safe + f(d),  f(d) = K (d - d_safe)                                  (9, 10)

Choices made here, where the paper leaves room (each is a field of :class:`EnergyQPParams`):

Decision variable
    q_ddot alone; tau = M q_ddot + b is eliminated through the dynamics (13) (the paper keeps
    both; tau_ext is unknown to the controller and taken as 0). (13) then holds by
    construction, no inverse of M enters the constraints, the position and velocity limits of
    (14) become simple bounds on q_ddot (their intersection is one box) and the torque limits
    are 2 n rows ``tau_m - b <= M q_ddot <= tau_M - b``. The objective in q_ddot is
    ``||J q_ddot - (X_ddot_c - J_dot q_dot)||^2 + eps ||M q_ddot + b||^2`` (+ posture term),
    identical to (17).

Task (12)
    X_ddot_c = a_des + K_d (v_des - v) + K_p (x_des - x) on the position of ``task_frame``
    (3D, world frame). The orientation is not a task: the 7 - 3 = 4 remaining degrees of
    freedom (orientation and the elbow's self-motion) are held in the task's null space by
    a posture term ``w ||N (q_ddot - (K_q (q_posture - q) - D_q q_dot))||^2``, N = I - J^+ J
    with the damped pseudoinverse J^+ = J^T (J J^T + lambda^2 I)^-1. Without it they would
    only see eps ||tau||^2 and drift undamped. Projected, it leaves the task acceleration
    untouched up to lambda^2 / sigma^2 ~ 1e-3 of w along the task directions, and takes over
    the directions a singular J loses (it regularises the problem there). An unprojected
    joint-space term, even of weight 1e-3, cost the task up to 2 % of X_ddot_c on random
    states.

Kinetic energy (15)
    A scalar bound on v = n^T J q_dot_{k+1}: ``|v| <= sqrt(2 E_c_limit / m_eq)``, two linear
    rows (``docs/sources/papers.md``). The approaching side binds in practice; the receding side is
    kept by default (``bound_receding``) so that the quadratic indicator (7) itself, which
    does not know the sign of v, is what is bounded. m_eq and n are taken at step k (they
    are not decision variables). The printed v_{k+1} = J(q) q_dot_{k+1} is read with J at
    q_{k+1}, to first order: v_{k+1} = n^T (J q_dot + delta_t (J q_ddot + J_dot q_dot)).
    With J at q_k instead (``predict_jdot_qdot=False``) the prediction misses the end
    effector's velocity-product acceleration J_dot q_dot: 0.5 m/s^2 with the elbow folding
    at 1.3 rad/s in the closed-loop tests, 8 mm/s per step, 7 % of the 0.11 m/s that E_c_safe
    allows there. The torque is held for the whole step while the robot moves on, so b(q,
    q_dot) drifts (gravity and Coriolis torques change with q); to first order the mean
    acceleration is q_ddot - M^-1 (b(q + q_dot delta_t, q_dot) - b) / 2, a constant shift
    of v_{k+1} (``predict_bias_drift``, one more Pinocchio pass). Measured with
    EnergyShield on the "paper" scenario (oracle, seed 0): the simulated energy at k+1
    exceeded the bound by up to 11.1 % without it, 10.4 % with it (90th percentile 6.5 % ->
    5.2 %); what remains is the change of the velocity-product terms with q_dot over the
    step and the Coulomb friction the model lacks (tests/test_energy_closed_loop.py).
    This first-order prediction is what the QP's first solve uses; by default it is then
    replaced by the held step's (below).
    The limit itself is taken at the distance the end effector can reach within the step,
    d - delta_t (v_max(d) + v_h), rather than at d_k (``limit_at_next_distance``):
    approaching, E_c_limit falls by K v delta_t per step, and the energy at k+1 is judged
    against the limit at the distance of k+1; v_h, ``human_approach_speed_m_s`` (ISO
    13855's 2 m/s hand speed), is the person's share, which the paper's static obstacle
    lacks. When J_C M^-1 J_C^T vanishes (the end effector cannot
    move along n at all), v = 0 identically and the rows are dropped. The rows of (15) and
    (16) are scaled to unit norm: ProxQP otherwise declared feasible problems infeasible.

Held step (``predict_hold``, default)
    The torque is held for delta_t = 15 ms (15 physics steps at 1 kHz) while the robot moves
    on; what (15) must bound is 1/2 m_eq(q_{k+1}) (J_C(q_{k+1}) q_dot_{k+1})^2 at the end of
    that. Measured on the "paper" scenario (EnergyShield, oracle, seed 0), the first-order
    prediction above missed the simulated v_C at k+1 by up to 4.8 % of the speed bound, in
    four parts of comparable size: the joints' Coulomb friction (lwr4.xml's
    ``frictionloss``, not in b: up to 2.5 %), the second-order terms of the held step
    (velocity-product and gravity terms changing with q and q_dot over 15 ms: up to 2.1 %),
    the noise of the measured joint velocities (up to 1.5 %), and m_eq changing with q over
    the step (up to 2.9 % of the energy). Hence, after the first solve, at its torque tau_0:
    ``hold_steps`` midpoint steps of the model's forward dynamics (Pinocchio's ABA, the same
    rigid-body model, with its viscous damping and, ``hold_coulomb_friction``, its Coulomb
    friction F ramped linearly to zero below ``hold_friction_smoothing_rad_s``) give
    q_{k+1}, q_dot_{k+1}, hence v_hold = J_C(q_{k+1}) q_dot_{k+1} of the same body point C
    along the same n and 1/m_eq at q_{k+1}. Linearised around tau_0 with the sensitivity
    delta_t J_C M^-1 of the first-order rows, v_{k+1} = v_hold + delta_t J_C (q_ddot -
    q_ddot_0): the rows of (15) get the new right-hand side (and v_max the m_eq of q_{k+1}),
    and the QP is solved again when they were active at q_ddot_0 or are broken there
    (otherwise q_ddot_0 remains the optimum: a sequential linearisation). When that solve
    moved the torque far (a step braking by tenths of a m/s), the linearisation around tau_0
    can be off at the new solution by a few per cent of the speed: the held step is
    integrated again there and, if it breaks (15) by more than ``hold_tolerance`` (0.5 % of
    the speed bound, the velocity noise's standard deviation at E_c_safe), solved once more
    (``hold_iterations`` = 2 linearisations at most). On suite seeds 15, 21 and 22 this
    brought the worst step from +5.8, +6.4 and +5.7 % to +2.2, +5.6 and +4.2 %. Against
    MuJoCo's 15 steps on random states (tests/test_energy_qp.py) the speed's error is 0.11 %
    median and 1.1 % at worst, against 0.8 % and 9.2 % first order. In closed loop
    (tests/test_energy_closed_loop.py: EnergyShield around the paper policy, oracle, the
    simulated energy at k+1 against the bound, contact and end-stop steps excluded; figures
    over the steps where the bound binds: median / 90th percentile / worst excess, share
    within 5 %):

    =========================  ===============================  ===============================
    case                       first-order (predict_hold=False) held step (default)
    =========================  ===============================  ===============================
    "paper", seed 0            +1.1 % / +5.5 % / +10.4 %, 87 %  -0.2 % / +1.2 % / +4.0 %, 100 %
    suite seed 0 (block)       +1.9 % / +5.0 % / +10.1 %, 90 %  -0.1 % / +1.7 % / +4.3 %, 100 %
    suite seed 2 (hit, tool)   +1.8 % / +4.2 % / +6.8 %, 98 %   -0.2 % / +1.6 % / +3.3 %, 100 %
    suite seed 5 (hit, link6)  -0.2 % / +2.1 % / +4.7 %, 100 %  -0.2 % / +0.8 % / +2.8 %, 100 %
    suite seed 7 (block)       +3.3 % / +10.3 % / +22.9 %, 67 % +0.2 % / +2.0 % / +4.9 %, 100 %
    suite seed 3 (block)       +0.6 % / +6.7 % / +16.6 %, 83 %  -0.3 % / +1.3 % / +7.3 %, 99.6 %
    suite seed 9 (block)       +1.4 % / +5.0 % / +8.9 %, 90 %   -0.1 % / +1.0 % / +2.8 %, 100 %
    =========================  ===============================  ===============================

    Seeds 0 and 2 were used while developing this (with "paper"); 3, 5, 7 and 9 were run
    only after, 10 to 25 after the first version (15, 21 and 22 led to the second
    linearisation), 26 to 45 only on the final code. Over suite seeds 0 to 45 (46
    approaches, final code) 43 hold 5 % at every checked step; the three that do not: seed
    3, one step at +7.3 %; seed 21, two steps at up to +5.6 %; seed 37, one step at +5.3 %.
    What remains: the velocity noise (a 0.5 % standard deviation of the speed bound at
    E_c_safe), and the simulator's friction, which is a soft constraint (MuJoCo's
    ``frictionloss``) opposing q_dot + tau_f q_ddot, tau_f ~ 10 ms with its default
    ``solref``, rather than q_dot: the two differ when a joint decelerates through zero
    within the step. The step of seed 3 at +7.3 % is such a step (a 37 m/s^2 deceleration,
    the first step after a braking one, with three joints decelerating to or through zero),
    and so are the two of seed 21: from the simulator's own (noise-free) state the
    prediction misses them by as much, and by 0.2 to 0.5 % with that soft law in the
    integration (a diagnostic, not adopted: it models the simulator's constraint solver, not
    a robot; on "paper" it brings the 99th percentile error of a prediction from the
    simulator's state from 2.0 % to 0.3 % of the energy). Seed 37 was not examined. A joint
    hitting its end stop within the step (the simulator's joint-limit constraint pushes it
    back, which no model here knows) exceeded the bound by up to 27 % (seeds 3 and 9): those
    steps are excluded like contacts. Cost: four ABA passes, a Jacobian and M^-1 at q_{k+1},
    the second solve when (15) binds and rarely a third pass; the controller cycle's CPU
    time rose by a factor of 1.5 to 1.6 on the random states of ``phri_envs.bench.qp_perf``
    (the two variants interleaved, best of 5 per state; the benchmark's own table, variants
    one after the other, gave 1.2 to 1.9) and by 1.65 inside EnergyShield on the "paper"
    scenario (median of every step), all on a machine shared with a training, where absolute
    figures were 2 to 4 times the quiet machine's 118 us. A one-step disturbance observer
    (the error of the previous step's prediction added to this one's) was considered, not
    built: it would cancel a slow model error (friction) on a real robot too, but its raw
    estimate carries the velocity noise of two readings and comes one step late for the
    transients where the excess is largest; the model's own friction and the integration
    address the measured terms directly.

The point C of eqs. (2), (7)
    The paper's C is "the closest point [of] the robot segment" to the obstacle, and the
    projection is "along the distance vector towards" it. When the sensing reports the
    nearest human point P (``HumanSensing.point_m``), C is the point of the end effector's
    surface nearest P, modelled as the segment ``energy_segment`` (the LWR4 tool's axis,
    flange to tool tip, 0.1 m) with radius ``energy_segment_radius_m``, and n = (P - C) /
    |P - C|; J_C and J_dot_C q_dot are those of that body point. Otherwise C is the origin
    of ``energy_frame`` (the flange) and n the sensed direction. The flange alone misjudges
    the tool near a person: its far end moves at v_flange + w x r, and seen from the flange
    a hand beside the tool lies tens of degrees off the tool's distance vector. Measured with
    EnergyShield around the paper policy (seed 0), largest energy dissipated at an impact,
    flange -> C: "paper" scenario with depth sensing 1.61 J -> 0.61 J; with the oracle
    0.049 J -> 0.060 J (no gain: both far below the 1.33 J without constraints); the
    ``suite_energy`` approach of seed 2, 0.41 J -> 0.26 J. What C cannot fix: the nearest
    human point can jump from one limb to another while the tool moves fast tangentially
    (only the speed toward the current nearest point is bounded), and other links than the
    end effector are not constrained (nor are they in the paper): both are what the
    per-segment constraints (below, "Per segment") address.

    Latency: a sensed distance is that of a capture some time ago (the depth pipeline: 67 ms
    plus up to one 33 ms frame). The robot has moved since, and knows how: with P given,
    the distance of (9)-(10) can be taken as the smaller of the sensed one and |P - C|
    minus the radius, from where C is now to where the person was
    (``distance_from_point``); how the person moved it cannot know. Measured (EnergyShield,
    "paper" scenario, depth sensing, seed 0): largest energy dissipated at an impact 0.63 J
    with it or without, and 23 braking steps instead of 4. The impacts that remain are on
    links 5 to 7, not on the tool the distance is measured from: the compensation is off
    by default.

Per segment (``segments="all"``, the default)
    The paper writes eq. (2) for "the robot segment i in the direction of obstacle j" and
    then considers the end effector alone (Sec. 3); its limit (15) then leaves the other
    links free, and a switch of the nearest point from one limb to another unconstrained
    until the sensing reports the new one. Here (15) is imposed for every pair (segment i,
    human point j) of the segments the controller models (``control.robot_capsules``:
    links 1 to 7 and the tool as capsules, a sphere and cylinders, from the robot file's
    collision geoms through Pinocchio) and the human points it is given
    (``HumanSensing.points_m``: the nearest points of the nearby parts of the people, per
    segment, ``point_segments``); each pair has its own C (the segment's surface point
    nearest the human point), n, distance d_ij (from C to the point: the controller's own
    geometry, at the state of step k), equivalent mass m_eq,ij and limit
    E_c_limit(d_ij), and its two rows |v_ij,k+1| <= sqrt(2 E_c_limit / m_eq,ij). The
    held-step prediction is that of the segment's nearest point to the human point at
    q_{k+1} (the nearest point slides over a segment moving past a person), along its
    direction there. A person moves too: the caller extrapolates the points to the end of
    the step (``EnergyShield`` with ``control.human_points``), the limit is taken at the
    distance the person may close in (``human_approach_speed_m_s``), and each pair closer
    than 100 ``point_uncertainty_m`` also gets four virtual points that far off its point
    across n, so that the bound holds toward where the nearest point may be at k+1 (with
    the oracle on suite seed 8, a hand reaching past the tool: without them and the
    extrapolation the ground truth's energy toward the nearest point exceeded its limit by
    up to 2.2 times on 56 of 333 steps; with both, on 1 step by 7 %). A pair that no admissible
    acceleration can bring to its bound within the step (its speed plus delta_t times the
    largest |J_C q_ddot| the box of (14) allows, below 80 % of the bound) keeps its value
    but gets no rows (``prune_unreachable``). In contact (a segment within
    ``contact_distance_m`` of a sensed point) (16) applies at that segment's C, with X* - C
    the task's error x_des - x (the rigid motion the task asks of the arm there), per
    axis. ``segments="end_effector"`` is the paper's method alone, as described above and
    below; the reproduction of its Sec. 4 uses it for the task QP run. Cost
    (``python -m phri_envs.bench.qp_perf``, 300 random states with 12 human points around
    the arm, 8 per segment: 212 pairs, virtual ones included, 206 of them with rows, 413
    rows of (15); CPU time per cycle, median of the best of 3, on a machine shared with
    other jobs): 1.14 ms per segment against 0.49 ms for the end effector alone (0.90 ms
    without the virtual points); scaled by the end effector's 118 us on the quiet machine,
    about 0.3 ms per segment: well inside the 15 ms period.

Limit (9)-(10) outside [d_safe, d_max]
    Below d_safe the limit is held at E_c_safe: f(d) < 0 there would make it negative (and
    the constraint infeasible) at d < d_safe - E_c_safe / K = 0.25 m, whereas the paper's
    second experiment makes contact and dissipates "only 0.02 J" = E_c_safe. Beyond d_max
    the limit is E_c_max, by default the value at d_max, E_c_safe + K (d_max - d_safe) =
    2.70 J, which keeps (9)-(10) continuous (the paper: "maximum kinetic energy E_c_max
    allowed"; its unconstrained run reached 2.8 J). No human sensed: no constraint (15).

Potential energy (16), our reading of the damaged formula
    E_p^alpha = -m_eq^alpha X_ddot^alpha ||X_C - X*||_alpha, with the signed projection of
    eq. (4) (``||.||_{C,*}`` read as (X_C - X*) projected on the directing vector from C
    toward X*, hence negative): E_p^alpha = m_eq^alpha X_ddot^alpha (X*_alpha - X_alpha), the
    work the force m_eq X_ddot driving the contact toward X* would do if the human let it
    reach X* (positive when the robot pushes toward its target). Here:

    - the contact point C is the end effector (the paper considers the end effector only);
      X_C is the position of ``task_frame``;
    - X* is "the desired position" of the contact point: the task's x_des at step k (the
      rest position of the task's spring, where the stored energy would be released), or
      ``ContactState.x_star_m`` when given;
    - alpha = x, y, z are the world axes e_alpha; m_eq^alpha = 1 / (e_alpha^T J M^-1 J^T
      e_alpha);
    - X_ddot^alpha = e_alpha^T (J q_ddot + J_dot q_dot) at the state of step k (the printed
      "k+1" would make J_dot q_dot_{k+1} quadratic in q_ddot); linear in q_ddot.

    One row per axis; an axis with |X*_alpha - X_alpha| < 1e-9 m stores nothing and is
    skipped. E_p_limit = E_p_safe = E_c_safe by default (eq. 11: "the maximum value
    acceptable"); the paper's experiment used E_p_safe = 0 J on every axis.

Shield objective (``tau_policy`` given)
    The admissible torque closest to a policy's. "Closest" is measured, by default
    (``shield_metric="kinetic"``), in the metric of the robot's inertia, Gauss's principle
    of least constraint: min (tau - tau_policy)^T M^-1 (tau - tau_policy) =
    (q_ddot - q_ddot_policy)^T M (q_ddot - q_ddot_policy), the least "acceleration energy"
    taken from the policy's motion. A binding row a^T q_ddot <= h then corrects the motion
    by delta q_ddot ~ M^-1 a, the dynamically consistent change (for (15): the
    end effector's motion along n, and nothing else). The plain torque norm
    (``shield_metric="torque"``, min ||tau - tau_policy||^2) corrects it by
    delta q_ddot ~ M^-2 a instead, which puts the correction where the inertia is
    smallest, on the wrist: measured on the "paper" scenario of LWR4Energy-v1 (oracle
    distance, seed 0, C at the flange), the wrist joints reach their speed limits, the
    tool swings into the person and 0.49 J are dissipated at impact (88 N), against
    0.049 J (33 N) with the kinetic metric and 1.33 J (265 N) without the constraints.
    eps ||tau||^2 is added in either case.

Infeasibility
    When the solver finds no solution (or the box of (14) is empty before any solve: the
    state is beyond the position or speed limits), the command brakes: the torque closest to
    q_ddot = -q_dot / brake_time_s under the torque limits alone (always feasible), and, if
    even that fails, that torque clipped to the limits. Nothing raises during an episode;
    :attr:`EnergyQPResult.status` says what happened.

Only numpy, qpsolvers (scipy for its sparse backends) and Pinocchio on the robot's
:class:`RobotModel` are used here: no simulator, so it runs on a real robot's signals.
"""

from __future__ import annotations

import functools
import math
import time
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from ctypes import c_int
from dataclasses import dataclass, field
from typing import Any

import daqp
import numpy as np
import pinocchio as pin
import qpsolvers
import scipy.sparse as spa
from numpy.typing import ArrayLike, NDArray

from phri_envs.control.robot_capsules import NearestOnCapsules, RobotCapsules
from phri_envs.core.iso13855 import HAND_SPEED_MAX_M_S
from phri_envs.robots.model import RobotModel
from phri_envs.robots.registry import LWR4

FloatArray = NDArray[np.float64]

#: The LWR4 ``home`` keyframe of lwr4.xml (rad): the default posture of the null space.
LWR4_HOME_Q_RAD: tuple[float, ...] = LWR4.home_q_rad

#: ``EnergyQPParams.segments``: the paper's end effector alone, or every moving segment.
SEGMENTS_END_EFFECTOR = "end_effector"
SEGMENTS_ALL = "all"
SEGMENT_MODES: tuple[str, ...] = (SEGMENTS_ALL, SEGMENTS_END_EFFECTOR)
#: A pair's rows of (15) are dropped (``prune_unreachable``) when the largest speed it can
#: reach within the step is below (1 - PRUNE_MARGIN) of its bound: the margin covers the
#: held step's correction of the first-order speed (a few per cent, module docstring).
PRUNE_MARGIN = 0.2
#: Sensed distance below which the human counts as in contact (m): constraint (16) applies.
#: An estimate: the sensing's resolution near the robot (its self filter pads the robot
#: by 1 cm, ``phri_envs.sensors.depth``).
CONTACT_DISTANCE_M = 0.02

#: Distances to the policy's torque the shield objective can minimise (module docstring).
SHIELD_METRICS: tuple[str, ...] = ("kinetic", "torque")

#: Result statuses.
STATUS_OPTIMAL = "optimal"
STATUS_INFEASIBLE = "infeasible_braking"
STATUS_SOLVER_ERROR = "solver_error_braking"

#: Solver options used unless ``EnergyQPParams.solver_options`` is given. daqp and quadprog
#: are exact active-set methods. The others get tolerances tight enough for their solution
#: to match daqp's within about 1e-8 N m on this problem (whose smallest curvature, the
#: null-space posture weight 1e-2, amplifies a residual tolerance a hundredfold in q_ddot);
#: ProxQP also checks its duality gap.
DEFAULT_SOLVER_OPTIONS: dict[str, dict[str, Any]] = {
    "daqp": {},
    "quadprog": {},
    "proxqp": {"eps_abs": 1e-10, "eps_rel": 0.0, "check_duality_gap": True,
               "eps_duality_gap_abs": 1e-11, "eps_duality_gap_rel": 0.0},
    "osqp": {"eps_abs": 1e-9, "eps_rel": 1e-9, "polishing": True, "max_iter": 100000,
             "raise_error": False},
    "clarabel": {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12},
}
_SPARSE_SOLVERS = frozenset({"osqp", "clarabel"})
#: Backends that warn when they find no solution (the status says it; the warning is muted).
_WARNING_SOLVERS = frozenset({"osqp", "clarabel", "quadprog", "proxqp"})
_AXES = ("x", "y", "z")
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: A solution is accepted when every row C q_ddot <= d holds within this (absolute: N m for
#: the torque rows, rad/s^2 for the box and for the unit-norm rows of (15) and (16)).
_FEASIBILITY_TOL = 1e-6
#: A constraint is reported active within this of its bound (absolute).
_ACTIVE_TOL = 1e-7


# -- parameters and signals --------------------------------------------------------------


@dataclass(frozen=True)
class EnergyQPParams:
    """Parameters of the energy QP. Paper values cite the LWR4 energy paper's Sec. 4.

    Attributes:
        e_c_safe_j: E_c_safe of eq. (9) (J); the paper: E_safe = 0.02 J.
        k_j_per_m: K of eq. (10), the equivalent braking force (J/m = N); the paper: 0.4
            (printed "N.m").
        d_safe_m: d_safe of eq. (10) (m); the paper: 0.3 m. Below it the limit stays
            E_c_safe (module docstring).
        d_max_m: beyond this distance (m) the limit is E_c_max; the paper: 7 m (the LWR4's
            ``RobotSpec.d_max_m``).
        e_c_max_j: E_c_max (J); None: E_c_safe + K (d_max - d_safe) = 2.70 J, continuous
            at d_max; ``math.inf``: no constraint (15) beyond d_max.
        e_p_safe_j: E_p_limit = E_p_safe of eq. (11) (J); None: E_c_safe, the paper's
            maximum acceptable value. Its experiment used 0.
        delta_t_s: control period delta_t (s), the step of q_dot_{k+1} in (15); the
            paper: 15 ms (the LWR4's ``RobotSpec.control_period_s``).
        dt_limits_factor: dt = factor * delta_t in the joint limits (14); the paper: 5.
        energy_constraints: impose (15) and (16); False is the paper's first experiment
            (limits (13), (14) only) and the nominal task controller.
        bound_receding: impose both sides of |v| <= v_max in (15); False keeps only the
            approaching side (v toward the human).
        predict_jdot_qdot: v_{k+1} of (15) is J(q_{k+1}) q_dot_{k+1} to first order,
            n^T (J q_dot + delta_t (J q_ddot + J_dot q_dot)); False: the printed
            n^T J(q_k) (q_dot + delta_t q_ddot), which misses the end effector's
            velocity-product acceleration J_dot q_dot (module docstring).
        predict_bias_drift: in v_{k+1} of (15), account for the drift of b(q, q_dot) over
            the step under the held torque (the robot moves on: gravity and Coriolis
            torques change), to first order: the mean acceleration over the step is
            q_ddot - M^-1 (b(q + q_dot delta_t, q_dot) - b(q, q_dot)) / 2 (module
            docstring). False: the printed constant-acceleration prediction.
        limit_at_next_distance: evaluate E_c_limit of (15) at d - delta_t (v_max(d) +
            ``human_approach_speed_m_s``), the nearest the robot point and the person can
            come during the step, instead of at d_k: the energy reached at k+1 then meets
            the limit at the distance where it is reached. False: the printed f(d_k), which
            lets the energy at k+1 exceed the limit there by K v delta_t (3.5 % at d_safe in
            closed loop without friction).
        human_approach_speed_m_s: the speed (m/s) at which a person's point may close in
            on the robot during the step, in ``limit_at_next_distance``: 2.0 m/s, the ISO
            13855 approach speed of a hand or arm (``core.iso13855``,
            ``docs/sources/iso_13855.md``). A hand reaching in at 1 m/s closes 15 mm in
            a step, which lowered the true limit at k+1 below the bound by up to 16 %
            without it (the "paper" scenario, per segment, oracle). 0: a still person, the
            paper's implicit assumption.
        predict_hold: predict v_{k+1} and m_eq at k+1 of (15) by integrating the robot's
            own model over the held step (the torque is held for delta_t while the robot
            moves on) at the first solution's torque, linearised around it, and solve
            again when (15) is active or broken there (module docstring, "Held step").
            False: the first-order prediction alone (``predict_jdot_qdot``,
            ``predict_bias_drift``), whose error let the simulated energy exceed the bound
            by up to 10 %.
        hold_steps: midpoint (RK2) steps over delta_t in that integration; 2: a joint
            whose velocity reverses within the step gets its friction's sign change.
        hold_iterations: linearisations of the held step at most (each after a solve):
            the first at the first solve's torque; another one, at the new solution,
            when that solve moved the torque so far that the held step breaks (15) there
            by more than ``hold_tolerance`` (module docstring). 1: one re-solve at most.
        hold_tolerance: excess of the held step's speed over the bound of (15), as a
            fraction of that bound, below which the linearisation is accepted (later
            iterations); 0.005, the velocity noise at E_c_safe (module docstring).
        hold_coulomb_friction: include the model's Coulomb friction (the MJCF
            ``frictionloss``, Pinocchio's ``model.friction``) in that integration: it is
            the largest term of the prediction's error (module docstring).
        hold_friction_smoothing_rad_s: below this joint speed (rad/s) the Coulomb
            friction of that integration ramps linearly to zero (a sticking joint);
            0.01 rad/s, an estimate (the measured effect of 0 to 0.05 is below 0.2 %).
        shield_metric: the distance to the policy's torque that the shield objective
            minimises: "kinetic", (tau - tau_p)^T M^-1 (tau - tau_p) (Gauss's principle,
            default), or "torque", ||tau - tau_p||^2 (module docstring).
        eps: eps of eq. (17), on ||tau||^2 in N m ((m/s^2)^2 per (N m)^2). 1e-5: against
            the ~30 N m of gravity load it costs the task at most 1e-3 of X_ddot_c on random
            states (tests), a sub-millimetre steady error at K_p = 100 /s^2, and keeps the
            problem strictly convex. Also the regulariser of the shield objective.
        task_kp_per_s2: K_p of X_ddot_c (1/s^2); the paper gives none. 100 /s^2 (10 rad/s
            natural frequency) is well inside the 66.7 Hz loop (omega delta_t = 0.15).
        task_kd_per_s: K_d of X_ddot_c (1/s); 20 /s = 2 sqrt(K_p), critical damping.
        posture_weight: w of the null-space posture term, (rad/s^2)^-2 against the task's
            (m/s^2)^-2. 1e-2: in the null space it outweighs eps ||tau||^2 (eps |M|^2 ~
            4e-5) a few hundred times, so the self-motion follows the posture PD.
        posture_damping_m: lambda of the damped pseudoinverse of N (m); 0.01 m.
        posture_kp_per_s2: K_q of the posture term (1/s^2).
        posture_kd_per_s: D_q of the posture term (1/s): damps the self-motion.
        posture_rad: the posture target (rad, one per joint); default the LWR4 ``home``
            keyframe; None: damping of the self-motion only.
        brake_time_s: time constant of the braking fallback, q_ddot = -q_dot / T; default
            the horizon dt = 5 delta_t = 75 ms of (14).
        task_frame: frame whose position is the task of (12) and the contact point of (16).
        energy_segment: two frames of the energy frame's body spanning the end effector's
            axis (default the LWR4's tool, flange to ``tool_tip``): when the sensing gives
            the nearest human point (``HumanSensing.point_m``), C of eq. (2) is the point
            of this segment's surface nearest it (module docstring); None: always the
            energy frame's origin.
        energy_segment_radius_m: radius of the end effector about that axis (m): the
            LWR4 tool cylinder's 0.025 m (lwr4.xml).
        distance_from_point: with a sensed point P, take the distance d of (9)-(10) as
            the smaller of the sensed one and that from C, where the robot is now, to P:
            the robot's own motion since the sensors' capture (module docstring). Off by
            default: no measured gain.
        energy_frame: frame whose velocity toward the human enters (7) and (15) (the point
            from which the sensing pipeline measures the distance) with
            ``segments="end_effector"``.
        segments: the robot segments whose energy (7) toward the sensed human points is
            bounded (module docstring, "Per segment"): "all" (default), every moving body
            with a collision geom (the LWR4: ``link1`` ... ``link7`` and ``tool``), each
            toward every human point sensed for it, at its own distance and with its own
            equivalent mass; a tuple of body names, those; "end_effector", the paper's
            method alone (Sec. 3: "the only mobile body for which S_c is considered is the
            robot's end-effector"), the one point C on ``energy_segment`` toward the
            nearest sensed point, at the sensed distance.
        contact_distance_m: with per-segment constraints, a segment within this distance
            (m, its own geometry to a sensed human point) is in contact and gets the
            potential-energy constraint (16) at that point (module docstring); the
            ``contact`` argument of :meth:`EnergyQP.solve` adds (16) at ``task_frame``.
        point_uncertainty_m: with per-segment constraints, how far (m) a human point may
            be at k+1 from where it is given (after the caller's extrapolation,
            ``control.human_points``): each pair closer than 100 times this also gets four
            virtual points this far off the point across its direction n, so that (15)
            holds toward the directions the nearest point may take (module docstring,
            "Per segment"); 0: the points as given. 5 mm: the largest error of the
            extrapolated nearest point of a hand sliding past the tool in the closed-loop
            runs (an estimate from few runs).
        prune_unreachable: with per-segment constraints, drop the rows of (15) of a pair
            that no admissible acceleration can bring to its bound within the step (its
            speed plus delta_t times the largest |J_C q_ddot| the box of (14) allows, below
            ``1 - PRUNE_MARGIN`` of the bound): they cannot bind, and a smaller problem
            solves faster. False: every pair gets its rows.
        model_joint_damping: include the model's viscous joint damping D q_dot in b (the
            robot's own model; Coulomb friction is left out: it is not smooth).
        speed_limits_rad_s: q_dot_M = -q_dot_m (rad/s); None: the MJCF custom numeric
            ``joint_max_speed_rad_s`` (lwr4.xml: the 110 ... 184 deg/s of
            ``docs/sources/lwr4.md``). The paper's footnote 2 set joint 1 lower than the robot's
            capacity; pass a tuple.
        torque_limits_nm: tau_M = -tau_m (N m); None: the MJCF ``actuatorfrcrange``.
        solver: qpsolvers backend name: "daqp" (default; exact dual active set, about
            15 us a solve through qpsolvers here), "proxqp", "osqp", "quadprog",
            "clarabel" or any installed one.
        daqp_direct: with ``solver="daqp"``, call ``daqp.solve`` directly with exactly the
            arrays qpsolvers' daqp wrapper builds (same solution, bit for bit: tests), which
            saves the wrapper's Problem and Solution objects, about two thirds of the
            solve's time here (``python -m phri_envs.bench.qp_perf``). False: through
            ``qpsolvers.solve_problem``, as every other backend.
        solver_options: keyword arguments for the backend; None: DEFAULT_SOLVER_OPTIONS.
    """

    e_c_safe_j: float = 0.02
    k_j_per_m: float = 0.4
    d_safe_m: float = 0.3
    d_max_m: float = LWR4.d_max_m or math.inf
    e_c_max_j: float | None = None
    e_p_safe_j: float | None = None
    delta_t_s: float = LWR4.control_period_s
    dt_limits_factor: float = 5.0
    energy_constraints: bool = True
    bound_receding: bool = True
    predict_jdot_qdot: bool = True
    predict_bias_drift: bool = True
    limit_at_next_distance: bool = True
    human_approach_speed_m_s: float = HAND_SPEED_MAX_M_S
    point_uncertainty_m: float = 0.005
    predict_hold: bool = True
    hold_steps: int = 2
    hold_iterations: int = 2
    hold_tolerance: float = 0.005
    hold_coulomb_friction: bool = True
    hold_friction_smoothing_rad_s: float = 0.01
    shield_metric: str = "kinetic"
    eps: float = 1e-5
    task_kp_per_s2: float = 100.0
    task_kd_per_s: float = 20.0
    posture_weight: float = 1e-2
    posture_damping_m: float = 0.01
    posture_kp_per_s2: float = 25.0
    posture_kd_per_s: float = 10.0
    posture_rad: tuple[float, ...] | None = LWR4_HOME_Q_RAD
    brake_time_s: float = 0.075
    task_frame: str = "flange"
    energy_frame: str = "flange"
    segments: str | tuple[str, ...] = SEGMENTS_ALL
    contact_distance_m: float = CONTACT_DISTANCE_M
    prune_unreachable: bool = True
    energy_segment: tuple[str, str] | None = ("flange", "tool_tip")
    energy_segment_radius_m: float = 0.025
    distance_from_point: bool = False
    model_joint_damping: bool = True
    speed_limits_rad_s: tuple[float, ...] | None = None
    torque_limits_nm: tuple[float, ...] | None = None
    solver: str = "daqp"
    daqp_direct: bool = True
    solver_options: Mapping[str, Any] | None = field(default=None, hash=False)

    def __post_init__(self) -> None:
        positive = ("e_c_safe_j", "d_max_m", "delta_t_s", "dt_limits_factor", "eps",
                    "brake_time_s")
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: must be positive and finite, got {value!r}")
        non_negative = ("k_j_per_m", "d_safe_m", "task_kp_per_s2", "task_kd_per_s",
                        "posture_weight", "posture_damping_m", "posture_kp_per_s2",
                        "posture_kd_per_s", "energy_segment_radius_m",
                        "hold_friction_smoothing_rad_s", "hold_tolerance",
                        "contact_distance_m", "human_approach_speed_m_s",
                        "point_uncertainty_m")
        for name in non_negative:
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name}: must be >= 0 and finite, got {value!r}")
        if isinstance(self.hold_steps, bool) or not isinstance(self.hold_steps, int) or \
                self.hold_steps < 1:
            raise ValueError(f"hold_steps: must be an integer >= 1, got {self.hold_steps!r}")
        if isinstance(self.hold_iterations, bool) or not isinstance(self.hold_iterations, int) \
                or self.hold_iterations < 1:
            raise ValueError(f"hold_iterations: must be an integer >= 1, got "
                             f"{self.hold_iterations!r}")
        if self.d_max_m <= self.d_safe_m:
            raise ValueError(f"d_max_m: must exceed d_safe_m ({self.d_safe_m}), got "
                             f"{self.d_max_m}")
        if self.e_c_max_j is not None and not self.e_c_max_j >= self.e_c_safe_j:
            raise ValueError(f"e_c_max_j: must be >= e_c_safe_j or None, got {self.e_c_max_j}")
        if self.e_p_safe_j is not None and not (
            math.isfinite(self.e_p_safe_j) and self.e_p_safe_j >= 0
        ):
            raise ValueError(f"e_p_safe_j: must be >= 0 and finite or None, got "
                             f"{self.e_p_safe_j}")
        if isinstance(self.segments, str):
            if self.segments not in SEGMENT_MODES:
                raise ValueError(f"segments: unknown {self.segments!r}; valid choices: "
                                 f"{SEGMENT_MODES} or a tuple of robot body names")
        elif not (isinstance(self.segments, tuple) and self.segments
                  and all(isinstance(x, str) for x in self.segments)):
            raise ValueError(f"segments: expected {SEGMENT_MODES} or a non-empty tuple of "
                             f"robot body names, got {self.segments!r}")
        if self.shield_metric not in SHIELD_METRICS:
            raise ValueError(f"shield_metric: unknown {self.shield_metric!r}; valid choices: "
                             f"{SHIELD_METRICS}")
        if self.solver not in qpsolvers.available_solvers:
            raise ValueError(f"solver: unknown {self.solver!r}; installed: "
                             f"{sorted(qpsolvers.available_solvers)}")

    @property
    def dt_limits_s(self) -> float:
        """dt of the joint limits (14): dt_limits_factor * delta_t (s)."""
        return self.dt_limits_factor * self.delta_t_s

    @property
    def kinetic_energy_max_j(self) -> float:
        """E_c_max (J): the limit beyond d_max."""
        if self.e_c_max_j is not None:
            return self.e_c_max_j
        return self.e_c_safe_j + self.k_j_per_m * (self.d_max_m - self.d_safe_m)

    @property
    def potential_energy_limit_j(self) -> float:
        """E_p_limit = E_p_safe of eq. (11) (J)."""
        return self.e_c_safe_j if self.e_p_safe_j is None else self.e_p_safe_j


@dataclass(frozen=True, eq=False)
class HumanSensing:
    """What the distance-sensing pipeline tells the controller about the nearest human.

    Attributes:
        distance_m: d, distance from the end effector to the nearest human point (m);
            ``math.inf`` when nobody is in view.
        direction: n, unit vector from the end effector toward that point, world frame
            (normalised here; any non-zero length is accepted).
        point_m: that nearest human point itself (world, m), when the pipeline reports
            it. Then C of eq. (2) is the end-effector point nearest it (on
            ``EnergyQPParams.energy_segment``) and n runs from C to it, instead of the
            energy frame's origin and ``direction`` (module docstring).
        points_m: (k, 3) human points (world, m) for the per-segment constraints
            (``EnergyQPParams.segments``): the nearest points of the nearby human parts;
            None: ``point_m`` alone, if given.
        point_segments: for each of ``points_m``, the robot segment (body name) it was
            sensed for, whose energy toward it is bounded; None: every segment toward every
            point.
    """

    distance_m: float
    direction: FloatArray
    point_m: FloatArray | None = None
    points_m: FloatArray | None = None
    point_segments: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        d = _scalar("human.distance_m", self.distance_m)
        if math.isnan(d) or d < 0:
            raise ValueError(f"human.distance_m: must be >= 0, got {self.distance_m!r}")
        n = _finite_vector("human.direction", self.direction, 3)
        norm = float(np.linalg.norm(n))
        if norm < 1e-9:
            raise ValueError(f"human.direction: must be a non-zero vector, got {n}")
        object.__setattr__(self, "distance_m", d)
        object.__setattr__(self, "direction", n / norm)
        if self.point_m is not None:
            object.__setattr__(self, "point_m", _finite_vector("human.point_m", self.point_m, 3))
        if self.points_m is not None:
            try:
                points = np.asarray(self.points_m, dtype=np.float64)
            except (TypeError, ValueError):
                raise ValueError(f"human.points_m: expected (k, 3) numbers, got "
                                 f"{self.points_m!r}") from None
            if points.ndim != 2 or points.shape[1] != 3 or not np.isfinite(points).all():
                raise ValueError(f"human.points_m: expected finite (k, 3) points, got shape "
                                 f"{points.shape}")
            object.__setattr__(self, "points_m", points)
        if self.point_segments is not None:
            names = tuple(self.point_segments)
            count = 0 if self.points_m is None else self.points_m.shape[0]
            if len(names) != count or not all(isinstance(x, str) for x in names):
                raise ValueError(f"human.point_segments: expected {count} segment names (one "
                                 f"per point of points_m), got {self.point_segments!r}")
            object.__setattr__(self, "point_segments", names)

    def human_points(self) -> FloatArray | None:
        """The points of the per-segment constraints: ``points_m``, else ``point_m`` as a
        (1, 3) array, else None."""
        if self.points_m is not None:
            return self.points_m
        return None if self.point_m is None else self.point_m.reshape(1, 3)


@dataclass(frozen=True, eq=False)
class ContactState:
    """Whether a physical human-robot contact is under way (from a detector, never truth).

    Attributes:
        active: constraint (16) applies.
        x_star_m: X* of eq. (16), the desired position of the contact point (m, world);
            None: the task's desired position x_des of the same step.
    """

    active: bool = True
    x_star_m: FloatArray | None = None

    def __post_init__(self) -> None:
        if self.x_star_m is not None:
            x_star = _finite_vector("contact.x_star_m", self.x_star_m, 3)
            object.__setattr__(self, "x_star_m", x_star)


@dataclass(frozen=True, eq=False)
class EnergyPairs:
    """The pairs (robot segment i, human point j) of eq. (7) in one solve, one entry each.

    Attributes:
        segment: the robot segment of each pair (body name; "end_effector" with
            ``segments="end_effector"``).
        point_index: index of the pair's human point in ``HumanSensing.human_points()``
            (-1: the sensed direction alone, no point).
        point_c_m: (P, 3) C, the segment's point nearest the human point, at step k
            (world, m).
        direction: (P, 3) n, unit vector from C toward the human point.
        distance_m: d_i of (9)-(10), from C to the human point (the sensed distance with
            ``segments="end_effector"``), m.
        equivalent_mass_kg: m_eq of eq. (2) at C along n (``inf``: C cannot move along n).
        kinetic_energy_j: eq. (7), 1/2 m_eq v^2 at step k (J).
        kinetic_energy_next_j: eq. (15) at k+1 under the returned command, as predicted
            (J).
        kinetic_energy_limit_j: eqs. (9)-(10) at d_i (J).
        kinetic_energy_bound_j: the bound (15) on kinetic_energy_next_j (J; NaN without
            the energy constraints).
        constrained: whether the pair's rows were in the QP (False: pruned as unreachable,
            ``EnergyQPParams.prune_unreachable``, or immovable along n, or no constraints).
        virtual: the pair's point is a virtual one ``point_uncertainty_m`` off the sensed
            point ``point_index`` (module docstring, "Per segment").
        human_point_m: (P, 3) the point each pair is toward (the sensed one, or the
            virtual one), world, m.
    """

    segment: tuple[str, ...]
    point_index: NDArray[np.intp]
    point_c_m: FloatArray
    direction: FloatArray
    distance_m: FloatArray
    equivalent_mass_kg: FloatArray
    kinetic_energy_j: FloatArray
    kinetic_energy_next_j: FloatArray
    kinetic_energy_limit_j: FloatArray
    kinetic_energy_bound_j: FloatArray
    constrained: NDArray[np.bool_]
    virtual: NDArray[np.bool_]
    human_point_m: FloatArray

    def __len__(self) -> int:
        return len(self.segment)


@dataclass(frozen=True, eq=False)
class EnergyQPResult:
    """One solve of the energy QP.

    Attributes:
        tau_nm: the joint torque command (N m), within the torque limits.
        q_ddot_rad_s2: the joint acceleration the model predicts for it (rad/s^2); with
            tau, M q_ddot + b = tau (13).
        status: "optimal", "infeasible_braking" (no solution: braking command) or
            "solver_error_braking" (the backend failed or returned a point outside the
            constraints: braking command).
        active_constraints: names of the constraints active at the returned command:
            "position_min[j]", "position_max[j]", "velocity_min[j]", "velocity_max[j]",
            "torque_min[j]", "torque_max[j]" (j from 0), "kinetic_energy_approach",
            "kinetic_energy_recede", "potential_energy_x|y|z".
        kinetic_energy_j: eq. (7) at the current state (J); NaN without a human.
        kinetic_energy_next_j: eq. (15) at k+1 under this command (J), as the QP predicts
            it (with ``predict_hold``: the held step's at this command, m_eq at q_{k+1},
            within (1 + hold_tolerance)^2 of the bound); NaN without a human.
        kinetic_energy_limit_j: eqs. (9)-(10) at the sensed distance (J); NaN without a
            human (without the energy constraints: the value it would have).
        kinetic_energy_bound_j: the bound (15) imposed on kinetic_energy_next_j (J): the
            limit at the nearest distance reachable within the step (see
            ``limit_at_next_distance``); NaN when (15) is not imposed.
        equivalent_mass_kg: m_eq of eq. (7) toward the human (kg); NaN without a human.
        potential_energy_j: eq. (16) per world axis x, y, z under this command (J), in
            contact (also without the energy constraints); zeros outside contact.
        potential_energy_limit_j: E_p_limit (J).
        task_accel_m_s2: X_ddot_c of eq. (12) (m/s^2).
        solve_time_s: wall time of solving (s): the backend call, the solution check and
            the braking QP when there is one.
        cycle_time_s: wall time of the whole :meth:`EnergyQP.solve` (s).
        kinetic_energy_limit_ratio: the largest E_i / E_c_limit(d_i) over the pairs at
            the current state (the controller's own, from its model and the sensed
            points); NaN without a human. The scalar kinetic-energy fields above are those
            of the pair that reaches it (the end effector with ``segments="end_effector"``).
        pairs: every (robot segment, human point) pair of eq. (7) the controller evaluated
            (:class:`EnergyPairs`); None without a human.
    """

    tau_nm: FloatArray
    q_ddot_rad_s2: FloatArray
    status: str
    active_constraints: tuple[str, ...]
    kinetic_energy_j: float
    kinetic_energy_next_j: float
    kinetic_energy_limit_j: float
    kinetic_energy_bound_j: float
    equivalent_mass_kg: float
    potential_energy_j: FloatArray
    potential_energy_limit_j: float
    task_accel_m_s2: FloatArray
    solve_time_s: float
    cycle_time_s: float
    kinetic_energy_limit_ratio: float = math.nan
    pairs: EnergyPairs | None = None

    @property
    def braking(self) -> bool:
        """Whether the command is the braking fallback."""
        return self.status != STATUS_OPTIMAL


# -- the paper's indicators as pure functions ---------------------------------------------


def equivalent_mass_kg(jacobian_c: ArrayLike, mass_matrix: ArrayLike) -> float:
    """m_eq of eq. (2): 1 / (J_C M^-1 J_C^T) for a 1 x n projected Jacobian J_C (kg).

    ``math.inf`` when J_C M^-1 J_C^T vanishes (the point cannot move along that direction).
    """
    J_c = np.asarray(jacobian_c, dtype=float).reshape(-1)
    inv_m = float(J_c @ np.linalg.solve(np.asarray(mass_matrix, dtype=float), J_c))
    return math.inf if inv_m <= 1e-12 else 1.0 / inv_m


def kinetic_energy_toward(
    jacobian_lin: ArrayLike, mass_matrix: ArrayLike, q_dot: ArrayLike, direction: ArrayLike
) -> float:
    """S_c of eqs. (2), (7): 1/2 m_eq v^2 of a point toward an obstacle (J).

    Args:
        jacobian_lin: 3 x n Jacobian of the point's linear velocity (world axes).
        mass_matrix: n x n joint-space inertia M(q).
        q_dot: joint velocities (rad/s).
        direction: vector from the point toward the obstacle (normalised here).

    v = n^T J q_dot; m_eq = 1 / (n^T J M^-1 J^T n). 0 when the point cannot move along n.
    """
    n = np.asarray(direction, dtype=float)
    n = n / np.linalg.norm(n)
    J_c = n @ np.asarray(jacobian_lin, dtype=float)
    m_eq = equivalent_mass_kg(J_c, mass_matrix)
    if math.isinf(m_eq):
        return 0.0
    v = float(J_c @ np.asarray(q_dot, dtype=float))
    return 0.5 * m_eq * v * v


def sensed_human(
    distance_m: float, direction: ArrayLike, contact_distance_m: float = CONTACT_DISTANCE_M,
    point_m: ArrayLike | None = None,
) -> tuple[HumanSensing | None, ContactState | None]:
    """The QP's view of a distance-sensing reading: the nearest human and the contact state.

    Args:
        distance_m: sensed distance from the end effector to the nearest human point (m;
            negative readings, in penetration, count as 0).
        direction: unit vector toward that point; a zero vector means nobody is sensed.
        contact_distance_m: distance below which the human counts as in contact (16).
        point_m: the sensed nearest human point (world, m), if the pipeline reports it.

    Returns:
        (None, None) when nobody is sensed; else the :class:`HumanSensing` and, below
        ``contact_distance_m``, a :class:`ContactState` (else None).

    Raises:
        ValueError: a non-finite distance or direction (a caller holds its last finite
            reading instead: ``EnergyShield``).
    """
    n = np.asarray(direction, dtype=float)
    d = float(distance_m)
    if not (math.isfinite(d) and np.all(np.isfinite(n))):
        # Fail loudly, never open: a NaN direction must not read as "nobody sensed".
        raise ValueError(f"distance_m, direction: must be finite, got {distance_m!r}, {n!r}")
    if not np.linalg.norm(n) > 0.5:
        return None, None
    human = HumanSensing(max(d, 0.0), n, None if point_m is None else np.asarray(point_m))
    return human, (ContactState() if d < contact_distance_m else None)


def sensed_point_m(obs: Mapping[str, ArrayLike]) -> FloatArray | None:
    """The sensed nearest human point of an observation: ``human_point_m`` (world, m) when
    ``human_point_valid`` says a point was sensed and it is finite; else None (nobody sensed,
    a corrupt frame, or an observation without these entries)."""
    valid, point = obs.get("human_point_valid"), obs.get("human_point_m")
    if valid is None or point is None or not float(np.asarray(valid).ravel()[0]) > 0.5:
        return None
    p = np.asarray(point, dtype=float).reshape(-1)
    return p if p.shape == (3,) and np.all(np.isfinite(p)) else None


def kinetic_energy_limit_j(distance_m: float, params: EnergyQPParams | None = None) -> float:
    """E_c_limit of eqs. (9)-(10) at distance d (J).

    E_c_safe + K (d - d_safe) on [d_safe, d_max]; E_c_safe below d_safe; E_c_max beyond
    d_max (module docstring).
    """
    p = params if params is not None else _paper_params()
    d = float(distance_m)
    if math.isnan(d):
        raise ValueError(f"distance_m: must be a number, got {distance_m!r}")
    if d > p.d_max_m:
        return p.kinetic_energy_max_j
    return min(p.e_c_safe_j + p.k_j_per_m * max(d - p.d_safe_m, 0.0), p.kinetic_energy_max_j)


def kinetic_energy_limits_j(
    distances_m: ArrayLike, params: EnergyQPParams | None = None
) -> FloatArray:
    """:func:`kinetic_energy_limit_j` over an array of distances (J).

    Raises:
        ValueError: a NaN distance.
    """
    d = np.asarray(distances_m, dtype=float)
    if np.isnan(d).any():
        raise ValueError(f"distances_m: must be numbers, got {d!r}")
    return _limit_j(d, params if params is not None else _paper_params())


@functools.cache
def _paper_params() -> EnergyQPParams:
    """The default (the paper's) parameters, built once."""
    return EnergyQPParams()


def potential_energy_j(
    equivalent_masses_kg: ArrayLike, accel_m_s2: ArrayLike, displacement_m: ArrayLike
) -> FloatArray:
    """S_p of eqs. (8), (16) per axis: m_eq^alpha X_ddot^alpha (X*_alpha - X_alpha) (J).

    Args:
        equivalent_masses_kg: m_eq^alpha along each axis.
        accel_m_s2: the contact point's acceleration X_ddot along each axis.
        displacement_m: X* - X_C, from the contact point to its desired position.
    """
    return (
        np.asarray(equivalent_masses_kg, dtype=float)
        * np.asarray(accel_m_s2, dtype=float)
        * np.asarray(displacement_m, dtype=float)
    )


# -- the controller -----------------------------------------------------------------------


class EnergyQP:
    """The torque QP of the LWR4 energy paper, eqs. (12)-(17). See the module docstring.

    Args:
        robot_model: the robot's Pinocchio model (``phri_envs.robots.LWR4.robot_model()``).
            Its ``model`` and ``data`` are used directly (one forward pass per solve, the same
            functions as its methods: ``tests/test_energy_qp.py`` checks they agree).
        params: parameters; the paper's by default.

    Raises:
        ValueError: a frame, posture, limit or speed-limit source that does not fit the
            robot.
    """

    def __init__(self, robot_model: RobotModel, params: EnergyQPParams | None = None) -> None:
        self.robot_model = robot_model
        self.params = p = params if params is not None else EnergyQPParams()
        n = robot_model.nq
        self.n_joints = n
        frames = [("task_frame", p.task_frame), ("energy_frame", p.energy_frame)]
        if p.energy_segment is not None:
            if len(p.energy_segment) != 2:
                raise ValueError(f"energy_segment: expected two frame names or None, got "
                                 f"{p.energy_segment!r}")
            frames += [("energy_segment", f) for f in p.energy_segment]
        for name, frame in frames:
            if not robot_model.model.existFrame(frame):
                raise ValueError(f"{name}: unknown frame {frame!r} of the robot model")
        self.q_min_rad = robot_model.lower_limits_rad
        self.q_max_rad = robot_model.upper_limits_rad
        if p.speed_limits_rad_s is None:
            speed = _mjcf_numeric(robot_model.mjcf_path, "joint_max_speed_rad_s")
            if speed is None:
                raise ValueError("speed_limits_rad_s: not given and the MJCF has no custom "
                                 "numeric 'joint_max_speed_rad_s'")
        else:
            speed = np.asarray(p.speed_limits_rad_s, dtype=float)
        self.speed_limits_rad_s = _limits("speed_limits_rad_s", speed, n)
        torque = (np.array(robot_model.model.effortLimit) if p.torque_limits_nm is None
                  else np.asarray(p.torque_limits_nm, dtype=float))
        self.torque_limits_nm = _limits("torque_limits_nm", torque, n)
        self.posture_rad = (None if p.posture_rad is None
                            else _finite_vector("posture_rad", p.posture_rad, n))
        self.damping = (np.array(robot_model.model.damping, dtype=float)
                        if p.model_joint_damping else np.zeros(n))
        self._friction_nm = np.array(robot_model.model.friction, dtype=float)
        # Coulomb friction of the held step: F clip(q_dot / eps, -1, 1) = clip(slope q_dot,
        # -F, F), slope F / eps; 0: F sign(q_dot); None: no friction.
        self._hold_friction_slope: FloatArray | float | None = None
        if p.hold_coulomb_friction:
            eps = p.hold_friction_smoothing_rad_s
            self._hold_friction_slope = self._friction_nm / eps if eps > 0 else 0.0
        options = p.solver_options
        self.solver_options: dict[str, Any] = dict(
            DEFAULT_SOLVER_OPTIONS.get(p.solver, {}) if options is None else options
        )
        # Constants of every solve.
        self._pin_model = robot_model.model
        self._pin_data = robot_model.data
        self._task_fid = int(robot_model.model.getFrameId(p.task_frame))
        self._energy_fid = int(robot_model.model.getFrameId(p.energy_frame))
        self._segment_fids: tuple[int, int] | None = None
        if p.energy_segment is not None:
            a, b = (int(robot_model.model.getFrameId(f)) for f in p.energy_segment)
            frames_of = robot_model.model.frames
            if not frames_of[a].parentJoint == frames_of[b].parentJoint == \
                    frames_of[self._energy_fid].parentJoint:
                raise ValueError("energy_segment: both frames must move with energy_frame "
                                 f"{p.energy_frame!r}, got {p.energy_segment!r}")
            self._segment_fids = (a, b)
            # The segment's ends in the energy frame (all three move with one joint).
            e_placement = frames_of[self._energy_fid].placement
            start, end = (np.array(e_placement.actInv(frames_of[f].placement).translation)
                          for f in (a, b))
            length2 = float((end - start) @ (end - start))
            if length2 < 1e-12:
                raise ValueError(f"energy_segment: the frames {p.energy_segment!r} coincide")
            self._segment_axis = (start, end - start, length2)
        #: The segments of the per-segment constraints (None: the end effector alone).
        self.capsules: RobotCapsules | None = None
        self._segment_joint_ids: tuple[int, ...] = ()
        if p.segments != SEGMENTS_END_EFFECTOR:
            self.capsules = RobotCapsules(
                robot_model, None if p.segments == SEGMENTS_ALL else p.segments)
            self._segment_joint_ids = self.capsules.joint_ids
        #: Per capsule, its segment's name (an object array, gathered per pair).
        self._capsule_segments = np.array(
            [c.segment for c in self.capsules.capsules] if self.capsules else [], dtype=object)
        self._pairs_cache: tuple[tuple[str, ...], tuple[NDArray[np.intp], ...]] | None = None
        self._joint_terms: tuple[FloatArray, ...] = ()
        self._zeros = np.zeros(n)
        self._drift_data = robot_model.model.createData()
        self._euclidean = robot_model.model.nq == robot_model.model.nv  # revolute joints
        self._daqp_buffers: dict[tuple[int, int], tuple[FloatArray, FloatArray, Any]] = {}
        self._b_rigid = np.zeros(n)
        self._lower = np.tril_indices(n, -1)
        self._identity = np.eye(n)
        self._lambda2 = p.posture_damping_m**2 * np.eye(3)
        self._box_rows = np.vstack((-np.eye(n), np.eye(n)))
        self._box_gain = 2.0 / p.dt_limits_s**2
        self._box_q_min = self._box_gain * self.q_min_rad
        self._box_q_max = self._box_gain * self.q_max_rad
        self._box_speed = self.speed_limits_rad_s / p.dt_limits_s
        self._torque_names = tuple(f"torque_max[{j}]" for j in range(n)) + tuple(
            f"torque_min[{j}]" for j in range(n)
        )

    def __getstate__(self) -> dict[str, Any]:
        """Pickled without Pinocchio data (rebuilt on load, see ``RobotModel``)."""
        state = self.__dict__.copy()
        del state["_pin_data"], state["_drift_data"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._pin_data = self.robot_model.data
        self._drift_data = self.robot_model.model.createData()

    # -- public ---------------------------------------------------------------------------

    def solve(
        self,
        q: ArrayLike,
        q_dot: ArrayLike,
        x_des: ArrayLike,
        v_des: ArrayLike,
        a_des: ArrayLike,
        human: HumanSensing | None = None,
        contact: ContactState | None = None,
        tau_policy: ArrayLike | None = None,
    ) -> EnergyQPResult:
        """The torque of one control period.

        Args:
            q: joint positions (rad), as the robot reports them.
            q_dot: joint velocities (rad/s).
            x_des, v_des, a_des: desired position (m), velocity (m/s) and acceleration
                (m/s^2) of ``task_frame``, world frame: the trajectory X*(t) of Sec. 3.1.
            human: the nearest human from the sensing pipeline; None: nobody sensed (no
                constraint (15)).
            contact: a contact under way (constraint (16)); None or inactive: none.
            tau_policy: when given, the objective is the distance to tau_policy
                (``shield_metric``) + eps ||tau||^2 instead of (17): the admissible torque
                closest to a policy's (the shield).

        Returns:
            The command and its diagnostics. Never raises on an infeasible problem or a
            solver failure (braking fallback).

        Raises:
            ValueError: an argument of the wrong shape or with a non-finite entry (named).
        """
        t_start = time.perf_counter()
        p = self.params
        n = self.n_joints
        args = {
            "q": _vector("q", q, n),
            "q_dot": _vector("q_dot", q_dot, n),
            "x_des": _vector("x_des", x_des, 3),
            "v_des": _vector("v_des", v_des, 3),
            "a_des": _vector("a_des", a_des, 3),
        }
        if tau_policy is not None:
            args["tau_policy"] = _vector("tau_policy", tau_policy, n)
        if not np.isfinite(np.concatenate(tuple(args.values()))).all():
            for name, arr in args.items():
                if not np.isfinite(arr).all():
                    raise ValueError(f"{name}: non-finite entry in {arr}")
        q, q_dot = args["q"], args["q_dot"]
        x_des, v_des, a_des = args["x_des"], args["v_des"], args["a_des"]
        tau_pol = args.get("tau_policy")
        if human is not None and not isinstance(human, HumanSensing):
            raise ValueError(f"human: expected HumanSensing or None, got {type(human).__name__}")
        if contact is not None and not isinstance(contact, ContactState):
            raise ValueError(
                f"contact: expected ContactState or None, got {type(contact).__name__}"
            )
        in_contact = contact is not None and contact.active

        x, J, jdot_qdot, M, Minv, b, J_e, jdot_qdot_e = self._terms(q, q_dot)

        # Task (12): X_ddot_c = a_des + K_d (v_des - v) + K_p (x_des - x).
        x_ddot_c = a_des + p.task_kd_per_s * (v_des - J @ q_dot) + p.task_kp_per_s2 * (x_des - x)

        # Objective in q_ddot (tau = M q_ddot + b), as 1/2 x^T P x + c^T x (halved).
        MM = M @ M
        if tau_pol is None:
            r = x_ddot_c - jdot_qdot
            a_post = -p.posture_kd_per_s * q_dot
            if self.posture_rad is not None:
                a_post += p.posture_kp_per_s2 * (self.posture_rad - q)
            # w N stands for w N^T N: N is symmetric and, up to lambda, idempotent.
            wN = p.posture_weight * (
                self._identity - J.T @ np.linalg.solve(J @ J.T + self._lambda2, J)
            )
            P = J.T @ J + p.eps * MM + wN
            c = M @ (p.eps * b) - J.T @ r - wN @ a_post
        elif p.shield_metric == "kinetic":
            # (M q_ddot + b - tau_p)^T M^-1 (...) = q_ddot^T M q_ddot + 2 q_ddot^T (b - tau_p).
            P = M + p.eps * MM
            c = b - tau_pol + p.eps * (M @ b)
        else:
            P = (1.0 + p.eps) * MM
            c = M @ ((1.0 + p.eps) * b - tau_pol)

        # (14) with dt = 5 delta_t: position and speed limits as one box on q_ddot,
        # 2 (q_m - q - q_dot dt) / dt^2 and (q_dot_m - q_dot) / dt below, likewise above.
        box_pos = self._box_gain * (q + q_dot * p.dt_limits_s)
        box_vel = q_dot / p.dt_limits_s
        lb_pos = self._box_q_min - box_pos
        ub_pos = self._box_q_max - box_pos
        lb_vel = -self._box_speed - box_vel
        ub_vel = self._box_speed - box_vel
        lb = np.maximum(lb_pos, lb_vel)
        ub = np.minimum(ub_pos, ub_vel)

        # (14): torque limits, tau_m - b <= M q_ddot <= tau_M - b; then (15), (16).
        tau_max = self.torque_limits_nm
        extra_G: list[FloatArray] = []  # blocks of rows
        extra_h: list[FloatArray] = []
        extra_names: list[str] = []  # of the rows of (16); those of (15) are named when active

        # (15): kinetic energy of each pair (segment, human point) toward the point at k+1.
        kin = (None if human is None
               else self._kinetic_pairs(human, q, q_dot, Minv, J_e, jdot_qdot_e))
        constrained_pairs = np.zeros(0, dtype=np.intp)
        scale = np.zeros(0)
        e_bound = np.zeros(0)
        if kin is not None:
            count = kin.inv_m.size
            movable = kin.inv_m > 1e-12
            kin.m_eq = np.where(movable, 1.0 / np.where(movable, kin.inv_m, 1.0), math.inf)
            kin.e_now = np.where(movable, 0.5 * np.where(movable, kin.m_eq, 0.0)
                                 * kin.v_now**2, 0.0)
            # v_{k+1} = v_free + delta_t J_c q_ddot (module docstring).
            kin.v_free = kin.v_now.copy()
            if p.predict_jdot_qdot:
                kin.v_free += p.delta_t_s * kin.n_accel
            if p.predict_bias_drift and movable.any():
                drift = Minv @ self._bias_drift(q, q_dot)
                kin.v_free -= 0.5 * p.delta_t_s * (kin.J_c @ drift)
            kin.m_eq_next = kin.m_eq.copy()
            e_bound = np.full(count, math.nan)
            scale = np.zeros(count)
            if p.energy_constraints:
                finite = movable & np.isfinite(kin.e_limit)
                safe_limit = np.where(finite, kin.e_limit, 0.0)
                safe_inv_m = np.where(finite, kin.inv_m, 0.0)
                e_bound = kin.e_limit.copy()
                if p.limit_at_next_distance:
                    reach = p.delta_t_s * (np.sqrt(2.0 * safe_limit * safe_inv_m)
                                           + p.human_approach_speed_m_s)
                    e_bound = np.where(finite, _limit_j(kin.distance - reach, p), e_bound)
                v_max = np.sqrt(2.0 * np.where(finite, e_bound, 0.0) * safe_inv_m)
                if p.prune_unreachable and kin.per_segment:
                    # The largest |J_c q_ddot| in the box of (14): sum_j |J_c,j| max |bound_j|.
                    widest = np.maximum(np.abs(lb), np.abs(ub))
                    reachable = np.abs(kin.v_free) + p.delta_t_s * (np.abs(kin.J_c) @ widest)
                    finite &= reachable >= (1.0 - PRUNE_MARGIN) * v_max
                constrained_pairs = np.flatnonzero(finite)
            if constrained_pairs.size:
                # delta_t J_c q_ddot <= v_max - v_free, scaled to a unit row (the rows of
                # (15), (16) are normalised: first-order backends misjudge feasibility on
                # rows 100 times smaller than the torque rows).
                i = constrained_pairs
                norm_c = np.sqrt(np.einsum("ij,ij->i", kin.J_c[i], kin.J_c[i]))
                scale[i] = 1.0 / (p.delta_t_s * norm_c)
                rows = kin.J_c[i] / norm_c[:, None]
                approach_h = scale[i] * (v_max[i] - kin.v_free[i])
                if p.bound_receding:  # approach and recede rows interleaved
                    block = np.empty((2 * i.size, n))
                    block[0::2], block[1::2] = rows, -rows
                    h_block = np.empty(2 * i.size)
                    h_block[0::2] = approach_h
                    h_block[1::2] = scale[i] * (v_max[i] + kin.v_free[i])
                else:
                    block, h_block = rows, approach_h
                extra_G.append(block)
                extra_h.append(h_block)

        # (16): potential energy in contact, per world axis: at the task frame for a
        # contact the caller names, at C of each segment the sensing puts in contact.
        e_p_limit = p.potential_energy_limit_j
        x_star = x_des if contact is None or contact.x_star_m is None else contact.x_star_m
        displacement = x_star - x
        applications: list[tuple[FloatArray, FloatArray, FloatArray]] = []  # m, J, J_dot q_dot
        if in_contact:
            applications.append((self._axis_masses(J, Minv), J, jdot_qdot))
            self._potential_rows(applications[-1], displacement, "", extra_G, extra_h,
                                 extra_names)
        if kin is not None and kin.per_segment:
            for i, label in self._contact_pairs(kin):
                J_point, a_point = self._point_terms(kin, i, q_dot)
                applications.append((self._axis_masses(J_point, Minv), J_point, a_point))
                self._potential_rows(applications[-1], displacement, label, extra_G,
                                     extra_h, extra_names)

        # Every row, as C q_ddot <= d: G (torque, (15), (16)) then the box's -I and I.
        stride = 2 if p.bound_receding else 1
        m_g = 2 * n + stride * constrained_pairs.size + len(extra_names)
        C = np.empty((m_g + 2 * n, n))
        C[:n] = M
        C[n : 2 * n] = -M
        if extra_G:
            C[2 * n : m_g] = np.concatenate(extra_G) if len(extra_G) > 1 else extra_G[0]
        C[m_g:] = self._box_rows
        d = np.concatenate((tau_max - b, tau_max + b, *extra_h, -lb, ub))

        t_solve = time.perf_counter()
        status, q_ddot, active_rows = self._solve_qp(P, c, C, d, m_g, lb, ub)
        if q_ddot is not None and p.predict_hold and constrained_pairs.size:
            assert kin is not None
            # Held step (module docstring): v_{k+1} and 1/m_eq at k+1 integrated at the
            # solution's torque, (15) linearised around it; solve again if (15) binds or
            # breaks there (first pass) or breaks by more than hold_tolerance (later ones).
            pairs = constrained_pairs
            approach = 2 * n + stride * np.arange(pairs.size)  # the kinetic block is first
            kinetic_end = 2 * n + stride * pairs.size
            t_hold = time.perf_counter()
            for iteration in range(p.hold_iterations):
                v_hold, inv_m_next = self._hold_pairs(q, q_dot, M @ q_ddot + b, kin, pairs)
                ok = inv_m_next > 1e-12
                if not ok.any():
                    break
                held, rows = pairs[ok], approach[ok]
                kin.m_eq_next[held] = 1.0 / inv_m_next[ok]
                dv = p.delta_t_s * (kin.J_c[held] @ q_ddot)
                kin.v_free[held] = v_hold[ok] - dv
                v_max = np.sqrt(2.0 * e_bound[held] * inv_m_next[ok])
                d[rows] = scale[held] * (v_max - kin.v_free[held])
                if p.bound_receding:
                    d[rows + 1] = scale[held] * (v_max + kin.v_free[held])
                excess = np.abs(v_hold[ok]) - v_max  # (m/s) at this solution, in the model
                if iteration == 0:
                    again = bool((excess > 0.0).any()) or bool(
                        ((active_rows >= 2 * n) & (active_rows < kinetic_end)).any())
                else:
                    again = bool((excess > p.hold_tolerance * v_max).any())
                if not again:
                    break
                t_hold_solve = time.perf_counter()
                status, q_ddot, active_rows = self._solve_qp(P, c, C, d, m_g, lb, ub)
                t_hold -= time.perf_counter() - t_hold_solve  # the solve is the solve's
                if q_ddot is None:
                    break
            t_solve += time.perf_counter() - t_hold  # the integration is not the solve
        if q_ddot is not None:
            active = self._active_names(active_rows, constrained_pairs, extra_names,
                                        lb_pos >= lb_vel, ub_pos <= ub_vel, kin)
            tau = M @ q_ddot + b
        else:
            q_ddot, tau, active = self._brake(M, b, q_dot)
        t_end = time.perf_counter()

        e_pot = np.zeros(3)
        for m_axes, J_point, a_point in applications:
            e_pot = np.maximum(e_pot, potential_energy_j(m_axes, J_point @ q_ddot + a_point,
                                                         displacement))
        e_now = e_next = e_limit = bound = m_eq = ratio = math.nan
        pairs_out: EnergyPairs | None = None
        if kin is not None:
            v_next = kin.v_free + p.delta_t_s * (kin.J_c @ q_ddot)
            e_next_all = np.where(np.isfinite(kin.m_eq_next),
                                  0.5 * np.where(np.isfinite(kin.m_eq_next), kin.m_eq_next, 0.0)
                                  * v_next**2, 0.0)
            if kin.inv_m.size:
                ratios = kin.e_now / kin.e_limit
                i = int(np.argmax(ratios))
                ratio = float(ratios[i])
                e_now, e_next = float(kin.e_now[i]), float(e_next_all[i])
                e_limit, bound, m_eq = (float(kin.e_limit[i]), float(e_bound[i]),
                                        float(kin.m_eq[i]))
            else:  # no pair (the sensed points on the segments' axes)
                e_now = e_next = ratio = 0.0
                e_limit = kinetic_energy_limit_j(human.distance_m, p) if human else math.nan
            constrained = np.zeros(kin.inv_m.size, dtype=bool)
            constrained[constrained_pairs] = True
            pairs_out = EnergyPairs(
                segment=tuple(kin.segment_names), point_index=kin.point_index,
                point_c_m=kin.point_c, direction=kin.n, distance_m=kin.distance,
                equivalent_mass_kg=kin.m_eq, kinetic_energy_j=kin.e_now,
                kinetic_energy_next_j=e_next_all, kinetic_energy_limit_j=kin.e_limit,
                kinetic_energy_bound_j=e_bound, constrained=constrained,
                virtual=(kin.point_key >= kin.real_points if kin.per_segment
                         else np.zeros(kin.inv_m.size, dtype=bool)),
                human_point_m=(kin.points[kin.point_key] if kin.per_segment
                               else kin.point_c + kin.distance[:, None] * kin.n))
        return EnergyQPResult(
            tau_nm=tau,
            q_ddot_rad_s2=q_ddot,
            status=status,
            active_constraints=active,
            kinetic_energy_j=e_now,
            kinetic_energy_next_j=e_next,
            kinetic_energy_limit_j=e_limit,
            kinetic_energy_bound_j=bound,
            equivalent_mass_kg=m_eq,
            potential_energy_j=e_pot,
            potential_energy_limit_j=e_p_limit,
            task_accel_m_s2=x_ddot_c,
            solve_time_s=t_end - t_solve,
            cycle_time_s=time.perf_counter() - t_start,
            kinetic_energy_limit_ratio=ratio,
            pairs=pairs_out,
        )

    # -- internals ------------------------------------------------------------------------

    def _terms(self, q: FloatArray, q_dot: FloatArray) -> tuple[
        FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
        FloatArray,
    ]:
        """x, J (3 x n), J_dot q_dot, M, M^-1, b (+ damping), and the energy frame's J and
        J_dot q_dot, at (q, q_dot).

        The same Pinocchio functions as :class:`RobotModel`'s ``frame_pose``,
        ``frame_jacobian``, ``frame_jdot_qdot``, ``mass_matrix`` and ``bias_forces``, sharing
        one forward pass (world-aligned axes; the linear rows only); M^-1 from the
        Cholesky factors of that M.
        """
        m, d = self._pin_model, self._pin_data
        pin.forwardKinematics(m, d, q, q_dot, self._zeros)
        placement = pin.updateFramePlacement(m, d, self._task_fid)
        x = np.array(placement.translation)
        acc = pin.getFrameClassicalAcceleration(m, d, self._task_fid, _LWA)
        jdot_qdot = np.array(acc.linear)
        pin.computeJointJacobians(m, d)
        J6 = pin.getFrameJacobian(m, d, self._task_fid, _LWA)
        J = J6[:3]
        if self._energy_fid == self._task_fid:
            J_e, jdot_qdot_e = J, jdot_qdot
        else:
            placement = pin.updateFramePlacement(m, d, self._energy_fid)
            J6 = pin.getFrameJacobian(m, d, self._energy_fid, _LWA)
            J_e = J6[:3]
            acc = pin.getFrameClassicalAcceleration(m, d, self._energy_fid, _LWA)
            jdot_qdot_e = np.array(acc.linear)
        # The energy frame's pose, Jacobian and bias acceleration, for _energy_point.
        self._energy_terms = (placement, J6, acc)
        M = np.array(pin.crba(m, d, q))  # crba fills the upper triangle
        M[self._lower] = M.T[self._lower]
        pin.cholesky.decompose(m, d)
        Minv = np.array(pin.cholesky.computeMinv(m, d))
        self._b_rigid = np.array(pin.nonLinearEffects(m, d, q, q_dot))
        b = self._b_rigid + self.damping * q_dot
        return x, J, jdot_qdot, M, Minv, b, J_e, jdot_qdot_e

    def _energy_point(
        self, human: HumanSensing, q_dot: FloatArray, J_e: FloatArray, jdot_qdot_e: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None, float]:
        """n, J_C, J_dot_C q_dot of eq. (2), C (world; None: the energy frame's origin) and
        the distance from C to the sensed point now (m; NaN without one), after
        :meth:`_terms` at this state.

        Without a sensed point (or an energy segment): the energy frame and the sensed
        direction. With one, P: C is the point of the segment's surface nearest P, n = (P -
        C) / |P - C|, and, for the body point C (r = C - p_e from the energy frame),
        v_C = v_e + w x r: J_C = J_v - [r]x J_w and J_dot_C q_dot = a_e + alpha x r +
        w x (w x r), from the same forward pass.
        """
        if human.point_m is None or self._segment_fids is None:
            return human.direction, J_e, jdot_qdot_e, None, math.nan
        placement, J6, acc = self._energy_terms
        p_e = placement.translation
        R_e = placement.rotation
        start_local, axis_local, length2 = self._segment_axis
        a = p_e + R_e @ start_local
        axis = R_e @ axis_local  # b - a
        s = min(max(float((human.point_m - a) @ axis) / length2, 0.0), 1.0)
        axis_point = a + s * axis
        offset = human.point_m - axis_point
        gap = math.sqrt(float(offset @ offset))
        if gap < 1e-9:  # P on the axis: keep the sensed direction
            return human.direction, J_e, jdot_qdot_e, None, 0.0
        n = offset / gap
        point = axis_point + min(self.params.energy_segment_radius_m, gap) * n
        r = point - p_e
        J_w = J6[3:]
        w = J_w @ q_dot
        r_cross = pin.skew(r)  # w x r = -[r]x w
        J_point = J6[:3] - r_cross @ J_w
        # a_C = a_e + alpha x r + w x (w x r), and w x (w x r) = w (w . r) - r |w|^2.
        a_point = (np.asarray(acc.linear) - r_cross @ np.asarray(acc.angular)
                   + float(w @ r) * w - float(w @ w) * r)
        return n, J_point, a_point, point, gap - self.params.energy_segment_radius_m

    def _bias_drift(self, q: FloatArray, q_dot: FloatArray) -> FloatArray:
        """b(q + q_dot delta_t, q_dot) - b(q, q_dot) (N m), on a second Pinocchio Data (the
        first one holds this state's terms); damping cancels."""
        m, d = self._pin_model, self._drift_data
        dt = self.params.delta_t_s
        shifted = pin.nonLinearEffects(m, d, self._advance(q, q_dot, dt), q_dot)
        return np.asarray(shifted) - self._b_rigid

    def _integrate_hold(
        self, q: FloatArray, q_dot: FloatArray, tau: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """q_{k+1}, q_dot_{k+1} under the held torque tau: ``hold_steps`` midpoint steps of
        the model's forward dynamics (ABA) with its viscous damping and, if
        ``hold_coulomb_friction``, its Coulomb friction; on the second Pinocchio Data."""
        p = self.params
        m, d = self._pin_model, self._drift_data
        steps = p.hold_steps
        h = p.delta_t_s / steps
        q_i, v_i = q, q_dot
        for _ in range(steps):
            a_1 = pin.aba(m, d, q_i, v_i, tau - self._passive_torques(v_i))
            q_mid = self._advance(q_i, v_i, 0.5 * h)
            v_mid = v_i + (0.5 * h) * a_1
            a_2 = pin.aba(m, d, q_mid, v_mid, tau - self._passive_torques(v_mid))
            q_i = self._advance(q_i, v_mid, h)
            v_i = v_i + h * a_2
        return q_i, v_i

    def _hold(
        self, q: FloatArray, q_dot: FloatArray, tau: FloatArray, n: FloatArray,
        point: FloatArray | None,
    ) -> tuple[float, float]:
        """v_C toward n and 1 / m_eq (J_C M^-1 J_C^T) at the end of the step under the held
        torque tau (:meth:`_integrate_hold`), of the body point C (None: the energy frame's
        origin) and n of step k at the state reached. After :meth:`_terms` and
        :meth:`_energy_point` at (q, q_dot); on the second Pinocchio Data."""
        m, d = self._pin_model, self._drift_data
        placement = self._energy_terms[0]
        local = (None if point is None
                 else placement.rotation.T @ (point - placement.translation))
        q_i, v_i = self._integrate_hold(q, q_dot, tau)
        pin.computeJointJacobians(m, d, q_i)  # and the joint placements at q_i
        placement = pin.updateFramePlacement(m, d, self._energy_fid)
        J6 = pin.getFrameJacobian(m, d, self._energy_fid, _LWA)
        if local is None:
            J_c = n @ J6[:3]
        else:  # n^T J_C with J_C = J_v - [r]x J_w (_energy_point), r at q_i
            J_c = n @ (J6[:3] - pin.skew(placement.rotation @ local) @ J6[3:])
        Minv = pin.computeMinverse(m, d, q_i)  # upper triangle only: x^T (U + U^T - D) x
        x = np.triu(Minv) @ J_c
        inv_m = 2.0 * float(J_c @ x) - float((Minv.diagonal() * J_c) @ J_c)
        return float(J_c @ v_i), inv_m

    def _hold_pairs(
        self, q: FloatArray, q_dot: FloatArray, tau: FloatArray, kin: _Kinetic,
        pairs: NDArray[np.intp],
    ) -> tuple[FloatArray, FloatArray]:
        """v_C toward n and 1 / m_eq at the end of the held step for the given pairs, at
        the state the model's integration reaches (:meth:`_integrate_hold`): per segment,
        C and n of the segment's nearest point to the human point at q_{k+1} (eq. 15's
        v_{k+1} "of the closest point": on a segment moving along a person the nearest
        point slides over its surface); the end effector's, the body point and n of k."""
        if not kin.per_segment:
            v, inv_m = self._hold(q, q_dot, tau, kin.n[0], kin.hold_point)
            return np.array([v]), np.array([inv_m])
        m, d = self._pin_model, self._drift_data
        q_i, v_i = self._integrate_hold(q, q_dot, tau)
        pin.computeJointJacobians(m, d, q_i)  # and the joint placements at q_i
        joints = kin.joint[pairs]
        origin, rotation, J6 = self._joint_placements(d)
        assert self.capsules is not None
        starts, ends = self.capsules.axes_from_joints(origin, rotation)
        near = self.capsules.nearest(starts, ends, kin.points,
                                     (kin.capsule[pairs], kin.point_key[pairs]))
        if near.capsule.size == pairs.size:  # the nearest points at q_{k+1}
            n = near.direction
            r = near.point_c_m - origin[joints]
        else:  # a point on an axis: the body points of step k
            n = kin.n[pairs]
            r = np.einsum("pij,pj->pi", rotation[joints], kin.r_local[pairs])  # R r_local
        # n^T (J_v - [r]x J_w) = n^T J_v - (n x r)^T J_w
        J_c = (np.einsum("pi,pij->pj", n, J6[joints, :3])
               - np.einsum("pi,pij->pj", _cross_rows(n, r), J6[joints, 3:]))
        Minv = np.array(pin.computeMinverse(m, d, q_i))  # upper triangle only
        Minv[self._lower] = Minv.T[self._lower]
        inv_m = np.einsum("ij,jk,ik->i", J_c, Minv, J_c)
        return J_c @ v_i, inv_m

    def _segment_joint_terms(self) -> tuple[FloatArray, ...]:
        """Per joint carrying a capsule (``RobotCapsules.joint_ids``), after :meth:`_terms`'
        forward pass: origin (world, m), rotation, the linear and angular Jacobian rows
        (world axes) and the classical linear and angular bias acceleration J_dot q_dot of
        the origin."""
        m, d = self._pin_model, self._pin_data
        origin, rotation, J6 = self._joint_placements(d)
        acc = np.array([pin.getClassicalAcceleration(m, d, jid, _LWA).vector
                        for jid in self._segment_joint_ids])  # linear, angular
        return origin, rotation, J6[:, :3], J6[:, 3:], acc[:, :3], acc[:, 3:]

    def _joint_placements(self, d: pin.Data) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Origin (world, m), rotation and Jacobian (6 x n, world axes) of each joint carrying
        a capsule (``RobotCapsules.joint_ids``), from ``d`` after ``computeJointJacobians``."""
        oMi = d.oMi
        placement = np.array([oMi[jid].homogeneous for jid in self._segment_joint_ids])
        J6 = np.array([pin.getJointJacobian(self._pin_model, d, jid, _LWA)
                       for jid in self._segment_joint_ids])
        return placement[:, :3, 3], placement[:, :3, :3], J6

    def _kinetic_pairs(
        self, human: HumanSensing, q: FloatArray, q_dot: FloatArray, Minv: FloatArray,
        J_e: FloatArray, jdot_qdot_e: FloatArray,
    ) -> _Kinetic:
        """The pairs of eq. (7) at this state (after :meth:`_terms`): the end effector's
        one pair (``segments="end_effector"``, or no sensed point), else every segment
        with every point sensed for it (module docstring, "Per segment")."""
        p = self.params
        points = human.human_points()
        if self.capsules is None or points is None:
            direction, J_e, jdot_qdot_e, point_c, d_now = self._energy_point(
                human, q_dot, J_e, jdot_qdot_e)
            distance = human.distance_m
            if p.distance_from_point and math.isfinite(d_now):
                distance = min(distance, d_now)
            J_c = (direction @ J_e).reshape(1, -1)
            kin = _Kinetic(per_segment=False, segment_names=[SEGMENTS_END_EFFECTOR])
            kin.point_index = np.array([-1 if point_c is None else 0], dtype=np.intp)
            kin.point_c = (self._energy_terms[0].translation if point_c is None
                           else point_c).reshape(1, 3).copy()
            kin.hold_point = point_c
            kin.n = direction.reshape(1, 3)
            kin.distance = np.array([distance])
            kin.J_c = J_c
            kin.n_accel = np.array([float(direction @ jdot_qdot_e)])
            kin.v_now = J_c @ q_dot
            kin.inv_m = np.array([float(J_c[0] @ Minv @ J_c[0])])
            kin.e_limit = np.array([kinetic_energy_limit_j(distance, p)])
            return kin
        caps = self.capsules
        selection = (None if human.point_segments is None
                     else self._pairs_of_segments(human.point_segments))
        # The joints' terms at this state, for this method, _point_terms and _hold_pairs.
        self._joint_terms = self._segment_joint_terms()
        origin, rotation = self._joint_terms[:2]
        starts, ends = caps.axes_from_joints(origin, rotation)
        near = caps.nearest(starts, ends, points, selection)
        parent = near.point.copy()
        sigma = p.point_uncertainty_m
        close = np.flatnonzero(near.distance_m < 100.0 * sigma) if sigma > 0 else []
        if len(close):
            # Where the point may be instead (module docstring, "Per segment"): four
            # virtual points sigma off it, across the pair's direction n.
            n_close = near.direction[close]
            t_1 = _cross_rows(n_close, np.where(np.abs(n_close[:, :1]) < 0.9, _X, _Y))
            t_1 /= np.sqrt(np.einsum("ij,ij->i", t_1, t_1))[:, None]
            t_2 = _cross_rows(n_close, t_1)
            base = points[near.point[close]]
            shifted = np.concatenate([base + sigma * t_1, base - sigma * t_1,
                                      base + sigma * t_2, base - sigma * t_2])
            extra = (np.tile(near.capsule[close], 4),
                     points.shape[0] + np.arange(shifted.shape[0]))
            points = np.concatenate([points, shifted])
            virtual = caps.nearest(starts, ends, points, extra)
            near = NearestOnCapsules(
                *(np.concatenate([a, b]) for a, b in
                  zip((near.capsule, near.point, near.point_c_m, near.direction,
                       near.distance_m),
                      (virtual.capsule, virtual.point, virtual.point_c_m, virtual.direction,
                       virtual.distance_m), strict=True)))
            owner = np.tile(parent[close], 4)
            parent = np.concatenate([parent, owner[virtual.point - extra[1][0]]])
        origin, rotation, J_v, J_w, a_lin, a_ang = self._joint_terms
        joint = caps.joint_of_capsule[near.capsule]
        n = near.direction
        r = near.point_c_m - origin[joint]
        n_cross_r = _cross_rows(n, r)
        J_c = (np.einsum("pi,pij->pj", n, J_v[joint])
               - np.einsum("pi,pij->pj", n_cross_r, J_w[joint]))
        w = np.einsum("jik,k->ji", J_w, q_dot)[joint]
        # n . a_C, a_C = a_o + alpha x r + w x (w x r); n . (alpha x r) = -alpha . (n x r).
        n_accel = (np.einsum("pi,pi->p", n, a_lin[joint])
                   - np.einsum("pi,pi->p", a_ang[joint], n_cross_r)
                   + np.einsum("pi,pi->p", w, r) * np.einsum("pi,pi->p", n, w)
                   - np.einsum("pi,pi->p", w, w) * np.einsum("pi,pi->p", n, r))
        kin = _Kinetic(per_segment=True,
                       segment_names=self._capsule_segments[near.capsule].tolist())
        kin.point_index = parent
        kin.point_key = near.point
        kin.real_points = human.human_points().shape[0]  # type: ignore[union-attr]
        kin.points = points
        kin.capsule = near.capsule
        kin.point_c = near.point_c_m
        kin.n = n
        kin.distance = near.distance_m
        kin.J_c = J_c
        kin.n_accel = n_accel
        kin.v_now = J_c @ q_dot
        kin.inv_m = np.einsum("ij,jk,ik->i", J_c, Minv, J_c)
        kin.e_limit = _limit_j(near.distance_m, p)
        kin.joint = joint
        kin.r = r
        kin.r_local = np.einsum("pji,pj->pi", rotation[joint], r)  # R^T r
        return kin

    def _pairs_of_segments(self, point_segments: tuple[str, ...]
                           ) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """(capsule, point) indices of every capsule of each point's segment
        (``HumanSensing.point_segments``); the last answer is kept, as the sensing's
        segments seldom change from one step to the next."""
        if self._pairs_cache is not None and self._pairs_cache[0] == point_segments:
            return self._pairs_cache[1]
        assert self.capsules is not None
        caps = self.capsules
        capsule_idx: list[int] = []
        point_idx: list[int] = []
        for j, name in enumerate(point_segments):
            found = caps.capsules_of_segment.get(name)
            if found is None:
                raise ValueError(f"human.point_segments: {name!r} is no moving robot "
                                 f"body with a collision geom; valid choices: "
                                 f"{list(caps.available_segments)}")
            capsule_idx += found  # none: a segment the controller does not constrain
            point_idx += [j] * len(found)
        selection = (np.array(capsule_idx, dtype=np.intp), np.array(point_idx, dtype=np.intp))
        self._pairs_cache = (point_segments, selection)
        return selection

    def _contact_pairs(self, kin: _Kinetic) -> list[tuple[int, str]]:
        """Per segment within ``contact_distance_m`` of a sensed point, its nearest pair
        and the label of its rows of (16)."""
        close = np.flatnonzero((kin.distance < self.params.contact_distance_m)
                               & (kin.point_key < kin.real_points))  # sensed points only
        best: dict[str, int] = {}
        for i in close.tolist():
            name = kin.segment_names[i]
            if name not in best or kin.distance[i] < kin.distance[best[name]]:
                best[name] = i
        return [(i, f"[{name}]") for name, i in best.items()]

    def _point_terms(self, kin: _Kinetic, i: int, q_dot: FloatArray
                     ) -> tuple[FloatArray, FloatArray]:
        """J_C (3 x n) and J_dot_C q_dot (world) of the body point C of pair i."""
        _, _, J_v, J_w, a_lin, a_ang = self._joint_terms
        j = int(kin.joint[i])
        r = kin.r[i]
        r_cross = pin.skew(r)
        w = J_w[j] @ q_dot
        J_point = J_v[j] - r_cross @ J_w[j]
        a_point = a_lin[j] - r_cross @ a_ang[j] + float(w @ r) * w - float(w @ w) * r
        return J_point, a_point

    @staticmethod
    def _axis_masses(J: FloatArray, Minv: FloatArray) -> FloatArray:
        """m_eq^alpha = 1 / (e_alpha^T J M^-1 J^T e_alpha) per world axis (0: immovable)."""
        diag = ((J @ Minv) * J).sum(axis=1)
        return np.where(diag > 1e-12, 1.0 / np.maximum(diag, 1e-12), 0.0)

    def _potential_rows(
        self, application: tuple[FloatArray, FloatArray, FloatArray], displacement: FloatArray,
        label: str, G: list[FloatArray], h: list[FloatArray], names: list[str],
    ) -> None:
        """The rows of (16) of one contact point: m_axes, its J and J_dot q_dot."""
        m_axes, J_point, a_point = application
        limit = self.params.potential_energy_limit_j
        for k in range(3 if self.params.energy_constraints else 0):
            coef = m_axes[k] * displacement[k]
            norm = abs(coef) * math.sqrt(float(J_point[k] @ J_point[k]))
            if abs(displacement[k]) < 1e-9 or norm < 1e-12:
                continue
            # coef (J_k q_ddot + (J_dot q_dot)_k) <= E_p_limit, as a unit row.
            G.append(((coef / norm) * J_point[k]).reshape(1, -1))
            h.append(np.array([(limit - coef * a_point[k]) / norm]))
            names.append(f"potential_energy_{_AXES[k]}{label}")

    def _passive_torques(self, q_dot: FloatArray) -> FloatArray:
        """Viscous damping and (``hold_coulomb_friction``) smoothed Coulomb friction torques
        opposing q_dot in the held step's integration (N m, as resisting torques)."""
        out = self.damping * q_dot
        slope = self._hold_friction_slope
        if slope is None:
            return out
        if isinstance(slope, float):  # no smoothing
            return out + self._friction_nm * np.sign(q_dot)
        return out + np.fmin(np.fmax(slope * q_dot, -self._friction_nm), self._friction_nm)

    def _advance(self, q: FloatArray, q_dot: FloatArray, dt: float) -> FloatArray:
        """q integrated at q_dot over dt (revolute joints: q + q_dot dt)."""
        if self._euclidean:
            return q + q_dot * dt
        return np.asarray(pin.integrate(self._pin_model, q, q_dot * dt))

    def _solve_qp(
        self, P: FloatArray, c: FloatArray, C: FloatArray, d: FloatArray, m_g: int,
        lb: FloatArray, ub: FloatArray,
    ) -> tuple[str, FloatArray | None, NDArray[np.intp]]:
        """Status, q_ddot and active rows of C q_ddot <= d (q_ddot None: no usable solution).

        The backend gets the first m_g rows as G q_ddot <= h and the box rows as lb, ub. A
        solution is usable when it is finite and meets every row within _FEASIBILITY_TOL;
        a row is active within _ACTIVE_TOL of its bound (absolute, in the row's units).
        """
        none = np.empty(0, dtype=np.intp)
        if (lb > ub).any():
            return STATUS_INFEASIBLE, None, none
        try:
            found, x = self._call_backend(P, c, C[:m_g], d[:m_g], lb, ub)
        except Exception:  # any backend failure becomes a braking command
            return STATUS_SOLVER_ERROR, None, none
        if not found:
            return STATUS_INFEASIBLE, None, none
        if x is None or x.shape != c.shape:
            return STATUS_SOLVER_ERROR, None, none
        excess = C @ x - d
        if not excess.max() <= _FEASIBILITY_TOL:  # NaN fails too
            return STATUS_SOLVER_ERROR, None, none
        return STATUS_OPTIMAL, np.asarray(x, dtype=float), np.flatnonzero(excess >= -_ACTIVE_TOL)

    def _active_names(
        self, rows: NDArray[np.intp], kinetic_pairs: NDArray[np.intp], extra_names: list[str],
        lb_is_pos: NDArray[np.bool_], ub_is_pos: NDArray[np.bool_], kin: _Kinetic | None,
    ) -> tuple[str, ...]:
        """Names of the active rows numbered as in :meth:`_solve_qp`: the torque rows, the
        rows of (15) of ``kinetic_pairs`` (approach, then recede with ``bound_receding``),
        those of ``extra_names``, the box."""
        n = self.n_joints
        stride = 2 if self.params.bound_receding else 1
        n_kinetic = 2 * n + stride * kinetic_pairs.size
        n_g = n_kinetic + len(extra_names)
        names: list[str] = []
        for i in rows.tolist():
            if i < 2 * n:
                names.append(self._torque_names[i])
            elif i < n_kinetic:
                assert kin is not None
                pair, side = divmod(i - 2 * n, stride)
                kind = "kinetic_energy_recede" if side else "kinetic_energy_approach"
                names.append(kind + kin.label(int(kinetic_pairs[pair])))
            elif i < n_g:
                names.append(extra_names[i - n_kinetic])
            elif i < n_g + n:
                j = i - n_g
                names.append(f"{'position' if lb_is_pos[j] else 'velocity'}_min[{j}]")
            else:
                j = i - n_g - n
                names.append(f"{'position' if ub_is_pos[j] else 'velocity'}_max[{j}]")
        return tuple(names)

    def _call_backend(
        self, P: FloatArray, c: FloatArray, G: FloatArray, h: FloatArray,
        lb: FloatArray | None, ub: FloatArray | None,
    ) -> tuple[bool, FloatArray | None]:
        """Whether the backend found a solution, and the solution, of
        min 1/2 x^T P x + c^T x s.t. G x <= h, lb <= x <= ub (lb, ub None: no box)."""
        solver = self.params.solver
        if solver == "daqp" and self.params.daqp_direct:
            return self._call_daqp(P, c, G, h, lb, ub)
        if solver in _SPARSE_SOLVERS:
            problem = qpsolvers.Problem(spa.csc_matrix(P), c, spa.csc_matrix(G), h, lb=lb, ub=ub)
        else:
            problem = qpsolvers.Problem(P, c, G, h, lb=lb, ub=ub)
        if solver in _WARNING_SOLVERS:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                solution = qpsolvers.solve_problem(problem, solver, **self.solver_options)
        else:
            solution = qpsolvers.solve_problem(problem, solver, **self.solver_options)
        return bool(solution.found), solution.x

    def _call_daqp(
        self, P: FloatArray, c: FloatArray, G: FloatArray, h: FloatArray,
        lb: FloatArray | None, ub: FloatArray | None,
    ) -> tuple[bool, FloatArray | None]:
        """``daqp.solve`` on exactly the arrays qpsolvers' daqp wrapper builds from the same
        problem (box rows first, then G x <= h with lower bounds -1e30, all of sense 0),
        without its Problem and Solution objects (``EnergyQPParams.daqp_direct``)."""
        ms = 0 if lb is None else lb.size
        mtot = ms + h.size
        buffers = self._daqp_buffers.get((ms, mtot))
        if buffers is None:
            lower = np.full(mtot, -1e30)
            buffers = (np.empty(mtot), lower, np.zeros(mtot, dtype=c_int))
            self._daqp_buffers[(ms, mtot)] = buffers
        upper, lower, sense = buffers
        if ms:
            assert lb is not None and ub is not None
            upper[:ms] = ub
            lower[:ms] = lb
        upper[ms:] = h
        x, _, exitflag, _ = daqp.solve(P, c, G, upper, lower, sense, **self.solver_options)
        return exitflag > 0, (x if exitflag > 0 else None)

    def _brake(
        self, M: FloatArray, b: FloatArray, q_dot: FloatArray
    ) -> tuple[FloatArray, FloatArray, tuple[str, ...]]:
        """q_ddot, tau and active torque limits of the braking fallback.

        min ||q_ddot + q_dot / T||^2 + eps ||M q_ddot + b||^2 under the torque limits only
        (never empty); if the backend fails, the unconstrained brake's torque, clipped.
        """
        p = self.params
        n = self.n_joints
        tau_max = self.torque_limits_nm
        a_brake = -q_dot / p.brake_time_s
        G = np.vstack((M, -M))
        h = np.concatenate((tau_max - b, tau_max + b))
        x: FloatArray | None = None
        try:
            found, solution = self._call_backend(
                np.eye(n) + p.eps * (M @ M), M @ (p.eps * b) - a_brake, G, h, None, None
            )
            if found and solution is not None and np.isfinite(solution).all():
                x = np.asarray(solution, dtype=float)
        except Exception:  # the clipped brake below needs no solver
            x = None
        if x is None or not np.max(G @ x - h) <= _FEASIBILITY_TOL:
            tau = np.clip(M @ a_brake + b, -tau_max, tau_max)
            x = np.linalg.solve(M, tau - b)
        else:
            tau = np.clip(M @ x + b, -tau_max, tau_max)
        active = tuple(self._torque_names[i] for i in np.flatnonzero(G @ x - h >= -_ACTIVE_TOL))
        return x, tau, active


# -- helpers ------------------------------------------------------------------------------


class _Kinetic:
    """The pairs of eq. (7) of one solve, as arrays over the pairs (internal).

    Filled by ``EnergyQP._kinetic_pairs`` (geometry, J_c, speeds, limits) and ``solve``
    (masses, energies, the predicted speed v_free of v_{k+1} = v_free + delta_t J_c q_ddot).
    """

    def __init__(self, per_segment: bool, segment_names: list[str]) -> None:
        self.per_segment = per_segment
        self.segment_names = segment_names
        empty = np.zeros(0)
        self.point_index: NDArray[np.intp] = np.zeros(0, dtype=np.intp)
        self.point_c = self.n = self.J_c = self.r = self.r_local = np.zeros((0, 3))
        self.distance = self.n_accel = self.v_now = self.inv_m = self.e_limit = empty
        self.m_eq = self.e_now = self.v_free = self.m_eq_next = empty
        self.joint: NDArray[np.intp] = np.zeros(0, dtype=np.intp)
        self.capsule: NDArray[np.intp] = np.zeros(0, dtype=np.intp)
        self.points: FloatArray = np.zeros((0, 3))  # the sensed, then the virtual points
        self.point_key: NDArray[np.intp] = np.zeros(0, dtype=np.intp)  # index in points
        self.real_points = 0  # points[:real_points] are the sensed ones
        self.hold_point: FloatArray | None = None

    def label(self, i: int) -> str:
        """Suffix of pair i's constraint names ("" for the end effector's one pair)."""
        if not self.per_segment:
            return ""
        return f"[{self.segment_names[i]}:{int(self.point_index[i])}]"


def _limit_j(distance_m: FloatArray, params: EnergyQPParams) -> FloatArray:
    """:func:`kinetic_energy_limit_j` over an array of distances."""
    p = params
    d = np.asarray(distance_m, dtype=float)
    inside = np.minimum(p.e_c_safe_j + p.k_j_per_m * np.maximum(d - p.d_safe_m, 0.0),
                        p.kinetic_energy_max_j)
    return np.where(d > p.d_max_m, p.kinetic_energy_max_j, inside)


_X = np.array([1.0, 0.0, 0.0])
_Y = np.array([0.0, 1.0, 0.0])


def _cross_rows(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise cross products of two (k, 3) arrays (np.cross is slow on small arrays)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _scalar(name: str, value: Any) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {value!r}") from None


def _vector(name: str, value: Any, size: int) -> FloatArray:
    """``value`` as a float vector of ``size`` entries (finiteness is checked by callers)."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected {size} numbers, got {value!r}") from None
    if arr.shape != (size,):
        raise ValueError(f"{name}: expected shape ({size},), got {arr.shape}")
    return arr


def _finite_vector(name: str, value: Any, size: int) -> FloatArray:
    arr = _vector(name, value, size)
    if not np.isfinite(arr).all():
        raise ValueError(f"{name}: non-finite entry in {arr}")
    return arr


def _limits(name: str, value: FloatArray, size: int) -> FloatArray:
    arr = _finite_vector(name, value, size)
    if np.any(arr <= 0):
        raise ValueError(f"{name}: every limit must be positive, got {arr}")
    return arr


def _mjcf_numeric(path: Any, name: str) -> FloatArray | None:
    """The data of an MJCF ``<custom><numeric name=...>`` element, or None."""
    root = ET.parse(str(path)).getroot()
    for numeric in root.iter("numeric"):
        if numeric.get("name") == name:
            return np.array([float(v) for v in numeric.get("data", "").split()])
    return None
