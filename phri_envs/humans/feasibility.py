"""What a person can physically do to the robot, and the plan of each contact.

Before a contact behaviour runs (``SoftPush``, ``Hit``, ``Block``), its request is checked
against the person's body (``assets/human/README.md``) and the robot as it stands, and turned
into a :class:`ContactPlan`: where the person stands, which point of the target the palm
meets, how the hand is turned, the contact direction. A request the person cannot carry out
is refused (:class:`InfeasibleError`, a ``ValueError`` raised by the scenario runner at the reset,
naming the behaviour, the argument and what is possible); one that needs a choice the user
left open (a strike with no direction: from where) is served by the first choice that works,
and the plan says which (:attr:`ContactPlan.note`, copied into the event's label).

What a person can do (the model, each rule with its source or its status as an estimate):

- **Reach.** The person stands upright on a kinematic base (legs and trunk do not bend), at
  least :data:`STANCE_MIN_FROM_ROBOT_AXIS_M` from the robot's base axis, facing the
  horizontal approach direction with the acting shoulder behind the contact point
  (:func:`stance_for`). The hand reaches the points within the arm's reach of that shoulder,
  ``ArmGeometry.reach_m`` (0.67 m for the model's 1.75 m adult: upper arm, forearm and the
  wrist-to-hand-centre distance of Drillis and Contini's proportions, ``human.xml``).
- **Force.** One arm pushes, holds or braces with at most :data:`ARM_PUSH_FORCE_MAX_N`
  (110 N, Eastman Kodak Company's recommended upper limit for a standing one-arm push with the
  arm and shoulder muscles, arms extended) and never above ISO/TS 15066's quasi-static limit
  for the hands (140 N, Table A.2; ``behaviours.PUSH_FORCE_MAX_N``). The stance does not
  limit it further: the model's base is kinematic (a standing 75 kg person's weight, 736 N,
  and foot friction are far above these forces).
- **A palm presses at most** :data:`PALM_PRESS_FORCE_MAX_N` (50 N) on a handle: the model's
  hand has no fingers to grip with (a limit of the model, measured).
- **A palm can push only against a surface that faces it.** The force of a palm that does
  not grip is its contact force: normal force plus friction. The contact normal must lie
  within :data:`PUSH_NORMAL_ANGLE_MAX_RAD` of the push direction (friction then carries the
  rest with a margin of two on the skin's coefficient 0.7: ``tan(angle) <= 0.35``), else the
  palm slides off and the force turns to the surface's normal. The check uses MuJoCo's own
  distance between the model's hand ellipsoid, turned as it will be, and the target's geoms.
- **A clear way in.** The walk to the stance (straight, arms hanging) keeps
  :data:`BODY_CLEARANCE_M` from the robot, and so do the person's trunk and legs at the
  stance. Along the last part of the approach (a push's close-in, a strike's
  velocity ramp and cruise) the hand keeps :data:`HAND_CLEARANCE_M` from every robot geom
  other than the one it presses on (a push: two geoms would share the force) or other than
  the target body's (a strike); forearm and upper arm keep :data:`ARM_CLEARANCE_M` from the
  robot at the contact and at the start of the approach; the person's trunk and legs at the
  stance keep :data:`BODY_CLEARANCE_M`.
- **Clear over the give.** A soft push moves the tool: the robot's collaboration controller
  lets it give way along the push, ``force_n`` times ``RobotView.push_compliance_m_per_n``
  at rest (the KR5's admittance, Mariotti et al. eq. 19: 50 mm at 15 N). The hand goes with
  it, so forearm and upper arm keep :data:`ARM_CLEARANCE_M` from the robot displaced by the
  give (its joints moved by the position Jacobian's pseudo-inverse times the give, the
  admittance's own rule ``q_dot = J_p^# v``), at :data:`GIVE_FRACTIONS` of it.

Moving robots. Feasibility is judged on the robot where it stands when it is checked: at the
reset (the robot's start pose) for the scenario's validation, and again when the behaviour
starts and when its reach starts, on the robot where it is then (the person re-plans the aim
point, the hand's turn and, for a strike without a direction, where to stand; target,
direction and force never change). A robot that moves between the last plan and the
contact can still put another body in the way: the labels say where the contact landed
(``EventLabel.missed_target``) and ``episode_metrics["behaviours_missed_target"]`` counts
them. The clearances above are the margin for that motion.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from phri_envs.core.iso_ts15066 import BODY_REGIONS
from phri_envs.humans.body import (
    SIDES,
    TRUNK_SEGMENTS,
    HumanHandles,
    arm_pose,
    heading,
    pin_quat,
    unit,
    yaw_quat,
)
from phri_envs.humans.robot_view import RobotView

FloatArray = NDArray[np.float64]

PALM_PRESS_FORCE_MAX_N = 50.0
"""Largest force a palm presses a robot's handle with in this model (N): the human model's
hand is one ellipsoid without fingers, so it cannot grip; pressed harder, it rocks and rolls
off a round handle. Measured (``tests/test_humans_force_tracking.py``, the ``behaviours``
bench): held at 60 N and lost at 80 N on the KR5's 17.5 mm handle bar, held at 40 N and
lost at 60 N on the LWR4's 25 mm tool cylinder; the bound keeps below both. A limit of the
model, not of people (who grip)."""

GIVE_FRACTIONS = (0.5, 1.0)
"""Fractions of a soft push's give at which the arm's clearance is checked (module
docstring)."""

ARM_PUSH_FORCE_MAX_N = 110.0
"""Largest force one arm pushes, holds or braces with (N): Eastman Kodak Company, Ergonomic
Design for People at Work, Vol. 2 (Van Nostrand Reinhold, 1986), recommended upper force
limits for horizontal pushing and pulling, standing, primarily arm and shoulder muscles, arms
fully extended: 110 N. The same bound is used in every direction (no directional data are
used: an estimate)."""

SKIN_FRICTION = 0.7
"""Friction coefficient of the hand's skin on the robot's covers (``human.xml``, an estimate:
Derler and Gerhardt 2012 report 0.2 to 1.2)."""

PUSH_NORMAL_ANGLE_MAX_RAD = math.atan(0.5 * SKIN_FRICTION)
"""Largest angle between a push's direction and the palm's contact normal (rad, 19.3 deg):
friction carries the force across the normal with a margin of two on the coefficient."""

STRIKE_NORMAL_ANGLE_MAX_RAD = math.radians(45.0)
"""Largest angle between a strike's direction and the surface it meets (rad): a more
glancing strike skids along the surface (an estimate)."""

HAND_CLEARANCE_M = 0.01
"""Clearance of the hand from the robot's other bodies along its final approach (m): the hand
moves there, its tracking lags by millimetres, and the robot may move (from the target's own
geoms: :data:`CONTACT_CLEARANCE_M`)."""

RIM_BAND_M = 0.003
"""A push's contact point on a cylinder may not lie this near its rim (m): no press on an
edge, where the normal is no face's and the palm settles onto one of them."""

WRIST_PRESS_TORQUE_MAX_NM = 0.2
"""Torque about the hand's centre a pressing palm holds (N m): the human model's wrist, its
hand weld's rotational stiffness on the hand's softest axis (about 0.2 N m/rad,
``assets/human/README.md``) with the orientation target at most a radian ahead
(``body.WeldTracker.orientation_target``); a press farther off the palm's centre than this
over the force rolls the hand off (a palm on the round end of a bar at 40 N)."""

STRIKE_CLEARANCE_M = 0.03
"""Clearance of a striking hand at the contact from the robot's other bodies (m): the margin
for the robot's motion between the last plan and the impact (the strike re-plans on the
robot extrapolated to the contact, a few hundred milliseconds ahead)."""

CONTACT_CLEARANCE_M = 0.005
"""Clearance of the hand at the contact from the robot geoms it must not touch (m): the palm
is held in place across the push there."""

PUSH_APPROACH_MIN_M = 0.02
"""Shortest close-in of a push (m): where the way in is clear only near the contact, the
hand's reach ends this near the tool (instead of ``behaviours.PUSH_STANDOFF_M``)."""

ARM_CLEARANCE_M = 0.04
"""Clearance of forearm and upper arm from the robot (m)."""

BODY_CLEARANCE_M = 0.02
"""Clearance of the trunk and legs at the stance from the robot (m)."""

STANCE_MIN_FROM_ROBOT_AXIS_M = 0.45
"""Closest a stance puts the person's base to the robot's base axis (m): the body keeps
clear of the robot's lower links."""

REACH_TOLERANCE_M = 1e-3
"""Slack on the arm's reach (m)."""

REACH_DETOUR_M = (0.12, 0.25)
"""Detours of a reach tried when the straight one is blocked: first to a point this much
farther back along the contact direction, or back toward the person, then in (m)."""

WALK_STEP_M = 0.1
"""Spacing of the base positions checked along a walk to a stance (m)."""

REACH_STEP_M = 0.03
"""Spacing of the hand positions checked along a reach (m)."""

AZIMUTH_STEP_RAD = math.radians(15.0)
"""Step of the approach headings tried for a contact whose direction is free (rad)."""

VERTICAL_AZIMUTH_STEP_RAD = math.radians(45.0)
"""The same for a vertical contact direction (where to stand to push straight down or up;
rad)."""

FINGER_TURNS_RAD = (0.0, 0.5 * math.pi, 0.25 * math.pi, -0.25 * math.pi)
"""Turns of the hand about the contact direction tried, from the default (rad)."""

EXPLAIN_CANDIDATES = 150
"""Candidates the refusal's list of what is possible tries per direction or target."""

_PROBE_BACK_M = 0.005
_TRACE_BACK_M = 0.08


def stance_for(
    handles: HumanHandles,
    side: str,
    touch_m: FloatArray,
    approach: FloatArray,
    reach_fraction: float,
    robot_axis_m: FloatArray,
) -> tuple[FloatArray, float]:
    """Where to stand (base position, heading) to touch ``touch_m`` with one hand.

    The person faces the horizontal ``approach`` direction with that side's shoulder right
    behind the point, at ``reach_fraction`` of the arm's reach from it; never closer to the
    robot's base axis than :data:`STANCE_MIN_FROM_ROBOT_AXIS_M`.
    """
    yaw = math.atan2(float(approach[1]), float(approach[0]))
    floor = handles.rest_base_pos_m.copy()
    floor[:2] = 0.0
    shoulder_rel = handles.shoulder_for_base(side, floor, yaw) - floor
    dz = float(touch_m[2]) - float(shoulder_rel[2] + handles.rest_base_pos_m[2])
    reach = reach_fraction * handles.arms[side].reach_m
    r_h = math.sqrt(max(reach * reach - dz * dz, 0.15**2))
    shoulder_xy = np.asarray(touch_m)[:2] - np.asarray(approach)[:2] * r_h
    base = handles.rest_base_pos_m.copy()
    base[:2] = shoulder_xy - shoulder_rel[:2]
    axis = np.asarray(robot_axis_m)[:2]
    offset = base[:2] - axis
    dist = float(np.linalg.norm(offset))
    if dist < STANCE_MIN_FROM_ROBOT_AXIS_M:
        # Step back along the approach direction until clear.
        a = np.asarray(approach)[:2]
        # Solve |offset - a s| = r_min for the smallest s >= 0.
        b = float(np.dot(offset, a))
        c = dist * dist - STANCE_MIN_FROM_ROBOT_AXIS_M**2
        s = b + math.sqrt(max(b * b - c, 0.0))
        base[:2] = base[:2] - a * s
    return base, yaw


def horizontal(vector: FloatArray | Sequence[float]) -> FloatArray | None:
    """The horizontal part of a vector, normalised; None if it is (nearly) vertical."""
    h = np.array([vector[0], vector[1], 0.0], dtype=np.float64)
    norm = float(np.linalg.norm(h))
    return None if norm < 1e-6 else h / norm


def push_force_max_n() -> float:
    """The largest push, hold or brace force of one hand (N): :data:`ARM_PUSH_FORCE_MAX_N`,
    within ISO/TS 15066's quasi-static limit for the hands."""
    return min(ARM_PUSH_FORCE_MAX_N, BODY_REGIONS["hands_fingers"].quasi_static_force_n)


class InfeasibleError(ValueError):
    """A behaviour the person cannot carry out (raised before the first step)."""


@dataclass(frozen=True)
class ContactRequest:
    """What a contact behaviour asks of the planner.

    Attributes:
        kind: ``"push"`` (a push or a hold: the force must be carried by the contact normal)
            or ``"strike"``.
        target: ``"tool"`` or ``"link<i>"``.
        direction: the contact direction (world, unit), or None: horizontal, the approach
            heading chosen by the planner (the bearing from the person first).
        side: the acting hand.
        reach_fraction: shoulder-to-hand distance at the contact over the arm's reach (the
            stance's, :func:`stance_for`).
        approach_m: length of the final approach along the direction that must be clear (m).
        across_link: try the fingers across the target link's long axis first (a strike on
            a link: the hand's narrow side along it keeps it off the neighbouring links).
        force_n: the force the hand presses with (a push or a hold), N; 0 for a strike.
        tool_yields: a soft push: the robot lets the tool give way along the direction by
            ``force_n * RobotView.push_compliance_m_per_n`` and the hand goes with it (the
            arm is checked over that give; a hold presses on a robot that stands).
    """

    kind: str
    target: str
    direction: tuple[float, float, float] | None
    side: str
    reach_fraction: float
    approach_m: float
    across_link: bool = False
    force_n: float = 0.0
    tool_yields: bool = False


@dataclass(frozen=True)
class ContactPlan:
    """How a contact will be made (world frame, m, at the time of planning).

    Attributes:
        target: the target (``"tool"``, ``"link<i>"``).
        direction: the contact direction (unit).
        aim_in_body_m: the aim point, in the target body's frame (it moves with the robot).
        hand_quat: the hand's orientation at the contact (MuJoCo ``(w, x, y, z)``, world;
            the palm faces ``direction``).
        touch_m: the hand's centre at the contact.
        stance_m: where the person stands (base position).
        stance_yaw_rad: the person's heading there.
        normal_angle_rad: angle between the direction and the palm's contact normal.
        clearance_m: the smallest clearance of the checks (module docstring).
        approach_m: length of the final approach along the direction, clear of the robot
            (a push's close-in may start nearer than asked, :data:`PUSH_APPROACH_MIN_M`).
        reach_via_m: the reach first goes to the approach's start plus this offset (world),
            then straight to it (zeros: straight to the approach's start), so that it
            passes clear of the robot: back along the direction or back toward the
            person (:data:`REACH_DETOUR_M`).
        note: how the request was served where it left a choice ("" when as asked).
    """

    target: str
    direction: tuple[float, float, float]
    aim_in_body_m: tuple[float, float, float]
    hand_quat: tuple[float, float, float, float]
    touch_m: tuple[float, float, float]
    stance_m: tuple[float, float, float]
    stance_yaw_rad: float
    normal_angle_rad: float
    clearance_m: float
    approach_m: float
    reach_via_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    note: str = ""


@dataclass
class _Candidate:
    plan: ContactPlan | None
    reason: str
    score: float  # how far from feasible (smaller is closer)


class ContactPlanner:
    """Plans contacts in one compiled scene (module docstring).

    Geometry is checked with MuJoCo's distances between the person's geoms, placed where the
    plan puts them, and the robot's geoms where they are now (a scratch ``MjData``: the
    simulation's state is never written).

    Args:
        model: the compiled scene.
        robot: the robot as the person sees it.
    """

    def __init__(self, model: mujoco.MjModel, robot: RobotView) -> None:
        self.model = model
        self.robot = robot
        self._scratch = mujoco.MjData(model)
        self._fromto = np.zeros(6)
        self._nearest_point = np.zeros(3)
        self._nearest_to = np.zeros(3)
        self._best_fromto = np.zeros(6)
        self._geoms_of_body: dict[int, NDArray[np.int64]] = {}
        collides = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
        for g in np.flatnonzero(collides):
            body = int(model.geom_bodyid[g])
            self._geoms_of_body.setdefault(body, np.zeros(0, dtype=np.int64))
            self._geoms_of_body[body] = np.append(self._geoms_of_body[body], g)
        self._geom_rot = {
            int(g): pin_quat(model.geom_quat[g]).matrix() for g in np.flatnonzero(collides)
        }
        # The robot's hinge and slide joints (their positions are extrapolated).
        joints = [j for j in range(model.njnt)
                  if int(model.jnt_bodyid[j]) in set(int(b) for b in robot.body_ids)
                  and int(model.jnt_type[j]) in (int(mujoco.mjtJoint.mjJNT_HINGE),
                                                 int(mujoco.mjtJoint.mjJNT_SLIDE))]
        self._robot_qpos = np.array([model.jnt_qposadr[j] for j in joints], dtype=int)
        self._robot_dof = np.array([model.jnt_dofadr[j] for j in joints], dtype=int)

    # -- the plan ------------------------------------------------------------------------

    def plan(
        self, data: mujoco.MjData, handles: HumanHandles, request: ContactRequest,
        max_candidates: int | None = None, horizon_s: float = 0.0,
        stance: tuple[FloatArray, float] | None = None,
    ) -> ContactPlan:
        """The plan of ``request`` for the robot as it is in ``data``, or as it will be
        ``horizon_s`` later if its joints keep their velocities (the robot at the contact).

        Candidates are tried in order of preference (the request's heading or the person's
        bearing, the default aim point, the default hand turn first) and the first that
        satisfies every rule is the plan.

        Args:
            max_candidates: stop after this many (None: all of them).
            horizon_s: how far ahead the robot's pose is extrapolated (s; 0: as it is).
            stance: where the person stands (base position, heading), kept: only the aim
                point and the hand's turn are chosen (a re-plan once the person has walked
                in); None: the stance is chosen too (:func:`stance_for`).

        Raises:
            InfeasibleError: no stance, aim point or hand turn satisfies the module's rules; the
                message says which rule failed for the closest candidate.
        """
        state = self._load_robot(data, horizon_s)
        best: _Candidate | None = None
        for n, candidate in enumerate(self._candidates(state, handles, request, stance)):
            if candidate.plan is not None:
                return candidate.plan
            if best is None or candidate.score < best.score:
                best = candidate
            if max_candidates is not None and n + 1 >= max_candidates:
                break
        raise InfeasibleError(best.reason if best is not None else "no aim point on the target")

    def feasible(
        self, data: mujoco.MjData, handles: HumanHandles, request: ContactRequest,
        max_candidates: int | None = None, horizon_s: float = 0.0,
    ) -> bool:
        """Whether :meth:`plan` finds a plan (among the first ``max_candidates``)."""
        try:
            self.plan(data, handles, request, max_candidates, horizon_s)
        except InfeasibleError:
            return False
        return True

    def plan_point(
        self,
        data: mujoco.MjData,
        handles: HumanHandles,
        side: str,
        point_m: FloatArray,
        reach_fraction: float,
    ) -> tuple[FloatArray, float]:
        """Stance (base position, heading) from which the hand is put at ``point_m`` (a block),
        facing it from where the person stands now.

        Raises:
            InfeasibleError: the point is out of the arm's reach from every stance, or the
                person's body would meet the robot there.
        """
        data = self._load_robot(data, 0.0)
        base, base_yaw = handles.base_pose(data)
        point = np.asarray(point_m, dtype=np.float64)
        bearing = horizontal(point - base)
        first = base_yaw if bearing is None else math.atan2(bearing[1], bearing[0])
        reason = ""
        for yaw, _ in self._headings(None, first):
            stance, stance_yaw = stance_for(
                handles, side, point, heading(yaw), reach_fraction, self.robot.base_pos(data)
            )
            reach = float(np.linalg.norm(point - handles.shoulder_for_base(side, stance,
                                                                            stance_yaw)))
            arm = handles.arms[side].reach_m
            if reach > arm + REACH_TOLERANCE_M:
                reason = reason or (
                    f"out of reach: the hand would be {reach:.2f} m from the shoulder at the "
                    f"closest stance (the arm reaches {arm:.2f} m)")
                continue
            blocked = (self._body_blocked(handles, stance, stance_yaw)
                       or self._walk_blocked(handles, data, stance, stance_yaw))
            if blocked:
                reason = reason or blocked
                continue
            return stance, stance_yaw
        raise InfeasibleError(reason)

    # -- candidates ------------------------------------------------------------------------

    def _candidates(
        self, data: mujoco.MjData, handles: HumanHandles, request: ContactRequest,
        stance: tuple[FloatArray, float] | None = None,
    ) -> Iterator[_Candidate]:
        robot = self.robot
        robot.validate_target(request.target)
        base, base_yaw = handles.base_pose(data)
        default_aim = robot.aim_point(data, request.target)
        bearing = horizontal(default_aim - base)
        bearing_yaw = base_yaw if bearing is None else math.atan2(bearing[1], bearing[0])
        given = None if request.direction is None else unit(request.direction)
        headings = (self._headings(given, bearing_yaw) if stance is None
                    else iter([(stance[1], 0)]))
        for yaw, rank in headings:
            d = given if given is not None else heading(yaw)
            for aim in self._aim_points(data, request.target, d, default_aim):
                depth = robot.surface_depth(data, request.target, aim, d)
                if depth <= 0.0:
                    continue
                palm_depth = handles.arms[request.side].palm_depth_m
                touch = aim - d * (depth + palm_depth)
                for quat in self._hand_turns(data, handles, request, d, yaw):
                    yield self._evaluate(data, handles, request, d, yaw, rank, aim, touch, quat,
                                         stance)

    def _headings(
        self, direction: FloatArray | None, bearing_yaw: float
    ) -> Iterator[tuple[float, int]]:
        """Approach headings to try, with their rank (0: the request's or the bearing)."""
        if direction is not None:
            h = horizontal(direction)
            if h is not None:
                yield math.atan2(h[1], h[0]), 0
                return
        step = AZIMUTH_STEP_RAD if direction is None else VERTICAL_AZIMUTH_STEP_RAD
        n = round(math.pi / step)
        yield bearing_yaw, 0
        for k in range(1, n + 1):
            for sign in (1.0, -1.0):
                if k == n and sign < 0.0:
                    break
                yield bearing_yaw + sign * k * step, round(k * step / AZIMUTH_STEP_RAD)

    def _aim_points(
        self, data: mujoco.MjData, target: str, direction: FloatArray, default: FloatArray
    ) -> list[FloatArray]:
        """Points of the target to aim at, nearest the default aim first: the default, then
        points along each collision geom's long axis (capsules, cylinders) or its centre."""
        model = self.model
        points = [default]
        for g in self.robot.target_geoms(target):
            centre = data.geom_xpos[g]
            kind = int(model.geom_type[g])
            if kind in (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER)):
                axis = data.geom_xmat[g].reshape(3, 3)[:, 2]
                radius, half = float(model.geom_size[g][0]), float(model.geom_size[g][1])
                offsets = [0.0, 0.35 * half, 0.7 * half, half]
                if kind == int(mujoco.mjtGeom.mjGEOM_CAPSULE):
                    offsets += [half + 0.3 * radius, half + 0.6 * radius]
                for o in offsets:
                    points += [centre + o * axis, centre - o * axis]
            else:
                points.append(centre.copy())
        unique: list[FloatArray] = []
        for p in points:
            if all(float(np.linalg.norm(p - q)) > 0.004 for q in unique):
                unique.append(p)
        return sorted(unique, key=lambda p: float(np.linalg.norm(p - default)))

    def _hand_turns(
        self,
        data: mujoco.MjData,
        handles: HumanHandles,
        request: ContactRequest,
        direction: FloatArray,
        yaw: float,
    ) -> Iterator[FloatArray]:
        """Hand orientations with the palm facing ``direction`` (MuJoCo quaternions): the
        fingers across a link's axis first if asked, then the default turned about the
        direction by :data:`FINGER_TURNS_RAD`."""
        side = request.side
        if request.across_link and request.target != "tool":
            axis = self.robot.main_axis(data, request.target)
            if axis is not None:
                hint = pin.skew(direction) @ axis
                if float(np.linalg.norm(hint)) > 0.3:
                    yield handles.palm_facing_quat(side, direction, yaw, hint)
        default = handles.palm_facing_quat(side, direction, yaw)
        fingers = pin_quat(default).matrix()[:, 0]
        for turn in FINGER_TURNS_RAD:
            if turn == 0.0:
                yield default
            else:
                hint = pin.exp3(turn * direction) @ fingers
                yield handles.palm_facing_quat(side, direction, yaw, hint)

    # -- checks ------------------------------------------------------------------------------

    def _evaluate(
        self,
        data: mujoco.MjData,
        handles: HumanHandles,
        request: ContactRequest,
        direction: FloatArray,
        yaw: float,
        rank: int,
        aim: FloatArray,
        touch: FloatArray,
        quat: FloatArray,
        fixed_stance: tuple[FloatArray, float] | None = None,
    ) -> _Candidate:
        robot = self.robot
        side = request.side
        arm = handles.arms[side]
        hand_geom = handles.hand_geom[side]
        R_hand = pin_quat(quat).matrix()
        target_geoms = set(int(g) for g in robot.target_geoms(request.target))
        # Where the palm, moving along the direction toward the aim, first meets the robot.
        first = self._first_touch(hand_geom, touch, direction, R_hand)
        if first is None:
            return _Candidate(None, "the palm does not fit against the target there", 9.0)
        touch, first_geom = first
        if first_geom not in target_geoms:
            return _Candidate(None, f"the hand meets {self._name(first_geom)} before "
                              f"{request.target!r}", 4.0 + 0.01 * rank)
        if fixed_stance is None:
            stance, stance_yaw = stance_for(
                handles, side, touch, heading(yaw), request.reach_fraction, robot.base_pos(data)
            )
        else:
            stance, stance_yaw = np.asarray(fixed_stance[0], dtype=np.float64), fixed_stance[1]
        shoulder = handles.shoulder_for_base(side, stance, stance_yaw)
        reach = float(np.linalg.norm(touch - shoulder))
        if reach > arm.reach_m + REACH_TOLERANCE_M:
            return _Candidate(None, (
                f"out of reach: the hand would be {reach:.2f} m from the shoulder at the "
                f"closest stance (the arm reaches {arm.reach_m:.2f} m)"), 10.0 + reach)
        # The palm's contact: nearest target geom and its normal, just before the touch.
        self._place(hand_geom, touch - _PROBE_BACK_M * direction, R_hand)
        gap, touched, normal = self._nearest(hand_geom, sorted(target_geoms))
        if gap <= 0.0 or normal is None:
            return _Candidate(None, "the palm does not fit against the target there", 9.0)
        angle = math.acos(min(1.0, max(-1.0, float(np.dot(normal, direction)))))
        limit = PUSH_NORMAL_ANGLE_MAX_RAD if request.kind == "push" else \
            STRIKE_NORMAL_ANGLE_MAX_RAD
        if angle > limit:
            return _Candidate(None, (
                f"no surface of {request.target!r} faces the direction there: the palm's "
                f"contact normal is {math.degrees(angle):.0f} deg from it (at most "
                f"{math.degrees(limit):.0f} deg for a {request.kind})"), 5.0 + angle)
        probe = touch - _PROBE_BACK_M * direction
        contact_point = self._nearest_point.copy()
        # A press on a cylinder's rim: the contact normal there is no face's, and the palm
        # settles onto one face or the other.
        if request.kind == "push" and self._on_rim(touched, self._nearest_to):
            return _Candidate(None, (
                f"the palm would press on the rim of {self._name(touched)}'s cylinder there"),
                4.8)
        # At the contact: nothing else within the clearance, except the target body's other
        # geoms that the palm meets at the same time with a normal as well aligned (a push
        # shares its force with them along the direction; any of the target's for a strike).
        all_robot = [int(g) for g in robot.geom_ids]
        clearance = math.inf
        near: list[int] = []
        self._place(hand_geom, touch, R_hand)
        for g in all_robot:
            if g == touched:
                continue
            dist, _, _ = self._nearest(hand_geom, [g], STRIKE_CLEARANCE_M + 0.05)
            if g in target_geoms and request.kind == "strike":
                continue
            needed = (STRIKE_CLEARANCE_M if request.kind == "strike" else CONTACT_CLEARANCE_M)
            if dist >= needed:
                clearance = min(clearance, dist)
            elif request.kind == "strike":
                return _Candidate(None, f"the hand passes within {dist * 1000:.0f} mm of "
                                  f"{self._name(g)} at the contact (at least "
                                  f"{STRIKE_CLEARANCE_M * 1000:.0f} mm for a strike)",
                                  3.0 - dist + 0.01 * rank)
            else:
                near.append(g)
        self._place(hand_geom, touch - _PROBE_BACK_M * direction, R_hand)
        for g in near:
            dist, _, other_normal = self._nearest(hand_geom, [g], 0.05)
            shares = (g in target_geoms and other_normal is not None
                      and abs(dist - _PROBE_BACK_M) <= 0.003
                      and float(np.dot(other_normal, direction)) >= math.cos(limit))
            if not shares:
                return _Candidate(None, f"the hand meets {self._name(g)} at the contact",
                                  3.0 - dist + 0.01 * rank)
        shared = bool(near)
        # A press off the palm's centre on a single point turns the hand: the wrist holds the
        # torque up to WRIST_PRESS_TORQUE_MAX_NM (a palm resting on two of the target's
        # geoms is held by both).
        lever = contact_point - probe
        lever -= float(np.dot(lever, direction)) * direction
        off_centre_m = float(np.linalg.norm(lever))
        if not shared and request.force_n * off_centre_m > WRIST_PRESS_TORQUE_MAX_NM:
            return _Candidate(None, (
                f"the palm would press {off_centre_m * 1000:.0f} mm off its centre there: the "
                f"wrist holds {WRIST_PRESS_TORQUE_MAX_NM} N m, at most "
                f"{WRIST_PRESS_TORQUE_MAX_NM / max(off_centre_m, 1e-9):.0f} N"),
                4.5 + request.force_n * off_centre_m)
        # The person's trunk and legs at the stance.
        blocked = (self._body_blocked(handles, stance, stance_yaw)
                   or self._walk_blocked(handles, data, stance, stance_yaw))
        if blocked:
            return _Candidate(None, blocked, 1.5 + 0.01 * rank)
        # The final approach along the direction, the arm at its start, and the reach from
        # the hand hanging at the stance to that start (straight, or by a detour): clear of
        # the robot. A push's close-in starts nearer the contact if it must (down to
        # PUSH_APPROACH_MIN_M).
        lengths = [request.approach_m]
        if request.kind == "push":
            lengths += [x for x in reversed(_samples(request.approach_m))
                        if PUSH_APPROACH_MIN_M <= x < request.approach_m]
        start = handles.posture_hand_pos(side, stance, stance_yaw, 1.0)
        q_start = arm_pose(handles, side, shoulder, stance_yaw, start)[f"hand_{side}"][1]
        failure: tuple[str, float] | None = None
        approach_m = via_m = None
        for length in lengths:
            approach_clear, where = self._approach_clear(hand_geom, touch, direction, R_hand,
                                                         length, target_geoms)
            if approach_clear is None:
                failure = failure or (where, 3.0 + 0.01 * rank)
                continue
            blocked = self._arm_blocked(handles, side, shoulder, stance_yaw,
                                        touch - length * direction, quat)
            if blocked:
                failure = failure or (blocked, 2.0 + 0.01 * rank)
                continue
            pre = touch - length * direction
            for detour in [np.zeros(3)] + [-b * direction for b in REACH_DETOUR_M] + [
                    -b * heading(stance_yaw) for b in REACH_DETOUR_M]:
                legs = [(start, pre + detour, q_start, quat)]
                if detour.any():
                    legs.append((pre + detour, pre, quat, quat))
                blocked_by = self._path_blocked(hand_geom, legs, target_geoms)
                if blocked_by < 0:
                    arm = self._reach_arm_blocked(handles, side, shoulder, stance_yaw, legs)
                    if arm:
                        failure = failure or (arm + " on the reach", 1.9 + 0.01 * rank)
                        continue
                    approach_m, via_m = length, detour
                    clearance = min(clearance, approach_clear)
                    break
                failure = failure or (f"the hand's reach to the target meets "
                                      f"{self._name(blocked_by)}", 1.8 + 0.01 * rank)
            if approach_m is not None:
                break
        if approach_m is None or via_m is None:
            assert failure is not None
            return _Candidate(None, failure[0], failure[1])
        blocked = self._arm_blocked(handles, side, shoulder, stance_yaw, touch, quat)
        if blocked:
            return _Candidate(None, blocked, 2.0 + 0.01 * rank)
        if request.tool_yields:
            blocked = self._give_blocked(handles, request, shoulder, stance_yaw, touch, quat,
                                         direction)
            if blocked:
                return _Candidate(None, blocked, 1.95 + 0.01 * rank)
        note = ""
        if request.direction is None and rank > 0:
            note = (f"struck from heading {math.degrees(stance_yaw):.0f} deg, "
                    f"{math.degrees(rank * AZIMUTH_STEP_RAD):.0f} deg round from the "
                    "person's bearing (that way in is blocked)")
        body_id = robot.target_body(request.target)
        R_body = data.xmat[body_id].reshape(3, 3)
        aim_local = R_body.T @ (aim - data.xpos[body_id])
        plan = ContactPlan(
            target=request.target,
            direction=tuple(float(x) for x in direction),
            aim_in_body_m=tuple(float(x) for x in aim_local),
            hand_quat=tuple(float(x) for x in quat),
            touch_m=tuple(float(x) for x in touch),
            stance_m=tuple(float(x) for x in stance),
            stance_yaw_rad=float(stance_yaw),
            normal_angle_rad=angle,
            clearance_m=float(clearance),
            approach_m=float(approach_m),
            reach_via_m=tuple(float(x) for x in via_m),
            note=note,
        )
        return _Candidate(plan, "", 0.0)

    def _first_touch(
        self, hand_geom: int, guess: FloatArray, direction: FloatArray, R_hand: FloatArray
    ) -> tuple[FloatArray, int] | None:
        """The hand's position where, moving along ``direction`` toward ``guess`` from
        just behind it (2 cm, or where it is first clear of the robot, at most
        :data:`_TRACE_BACK_M`), it first touches a robot geom, and that geom (None if it
        meets nothing). Steps by the distance to the robot, which a translation cannot
        overshoot."""
        all_robot = [int(g) for g in self.robot.geom_ids]
        back = 0.02
        while True:  # a start clear of the robot, just behind the guess
            start = guess - back * direction
            self._place(hand_geom, start, R_hand)
            if self._nearest(hand_geom, all_robot, 0.5)[0] > 0.0:
                break
            back += 0.005
            if back > _TRACE_BACK_M:
                return None
        s = 0.0
        for _ in range(80):
            self._place(hand_geom, start + s * direction, R_hand)
            dist, geom, _ = self._nearest(hand_geom, all_robot, 0.5)
            if dist < 2e-4:
                return start + s * direction, geom
            s += dist
            if s > back + _TRACE_BACK_M:
                return None
        return None

    def _on_rim(self, geom: int, point: FloatArray) -> bool:
        """Whether ``point`` (on ``geom``'s surface) lies within :data:`RIM_BAND_M` of a
        cylinder geom's rim (the edge of its flat ends)."""
        if int(self.model.geom_type[geom]) != int(mujoco.mjtGeom.mjGEOM_CYLINDER):
            return False
        R = self._scratch.geom_xmat[geom].reshape(3, 3)
        local = R.T @ (point - self._scratch.geom_xpos[geom])
        radius, half = float(self.model.geom_size[geom][0]), float(self.model.geom_size[geom][1])
        return (abs(float(local[2])) > half - RIM_BAND_M
                and float(np.hypot(local[0], local[1])) > radius - RIM_BAND_M)

    def _hand_clearance(self, hand_geom: int, target_geoms: set[int]) -> tuple[float, int]:
        """How far the hand, placed, is within the clearances (negative: by how much it
        violates :data:`HAND_CLEARANCE_M` from other bodies or :data:`CONTACT_CLEARANCE_M`
        from the target's geoms), and the robot geom that sets it."""
        others = [int(g) for g in self.robot.geom_ids if int(g) not in target_geoms]
        dist, geom, _ = self._nearest(hand_geom, others, HAND_CLEARANCE_M + 0.05)
        near, near_geom, _ = self._nearest(hand_geom, sorted(target_geoms),
                                           CONTACT_CLEARANCE_M + 0.05)
        margin, worst = dist - HAND_CLEARANCE_M, geom
        if near - CONTACT_CLEARANCE_M < margin:
            margin, worst = near - CONTACT_CLEARANCE_M, near_geom
        return margin, worst

    def _approach_clear(
        self, hand_geom: int, touch: FloatArray, direction: FloatArray, R_hand: FloatArray,
        length_m: float, target_geoms: set[int],
    ) -> tuple[float | None, str]:
        """The smallest distance to the robot along a final approach of ``length_m`` (None
        if the clearances are violated) and, if so, where."""
        smallest = math.inf
        for s in _samples(length_m):
            if s < 2.0 * HAND_CLEARANCE_M:
                continue
            self._place(hand_geom, touch - s * direction, R_hand)
            margin, geom = self._hand_clearance(hand_geom, target_geoms)
            if margin < 0.0:
                return None, (f"the hand meets {self._name(geom)} {s * 100:.0f} cm before the "
                              "contact")
            smallest = min(smallest, margin + CONTACT_CLEARANCE_M)
        return smallest, ""

    def _arm_blocked(
        self, handles: HumanHandles, side: str, shoulder: FloatArray, yaw: float,
        hand_pos: FloatArray, hand_quat: FloatArray,
    ) -> str:
        """Why forearm or upper arm, with the hand at this pose, meet the robot ("" if
        they keep :data:`ARM_CLEARANCE_M`)."""
        all_robot = [int(g) for g in self.robot.geom_ids]
        pose = arm_pose(handles, side, shoulder, yaw, hand_pos, hand_quat)
        for seg in (f"forearm_{side}", f"upper_arm_{side}"):
            p, q = pose[seg]
            dist, geom = self._segment_clearance(handles, seg, p, q, all_robot)
            if dist < ARM_CLEARANCE_M:
                return (f"the {'forearm' if seg.startswith('forearm') else 'upper arm'} "
                        f"meets {self._name(geom)}")
        return ""

    def _give_blocked(
        self, handles: HumanHandles, request: ContactRequest, shoulder: FloatArray,
        yaw: float, touch: FloatArray, hand_quat: FloatArray, direction: FloatArray,
    ) -> str:
        """Why forearm or upper arm meet the robot while the tool gives way along a soft
        push (module docstring: the robot's joints moved by ``J_p^#`` times the give, the
        hand with the tool; "" if they keep :data:`ARM_CLEARANCE_M`). The scratch state is
        put back."""
        give_m = request.force_n * self.robot.push_compliance_m_per_n
        if give_m <= 0.0:
            return ""
        model, scratch = self.model, self._scratch
        body = self.robot.target_body(request.target)
        jacp = np.zeros((3, model.nv))
        mujoco.mj_comPos(model, scratch)
        mujoco.mj_jac(model, scratch, jacp, None, touch, body)
        step = np.linalg.pinv(jacp[:, self._robot_dof]) @ direction
        qpos = scratch.qpos[self._robot_qpos].copy()
        reason = ""
        for fraction in GIVE_FRACTIONS:
            s = fraction * give_m
            scratch.qpos[self._robot_qpos] = qpos + s * step
            mujoco.mj_kinematics(model, scratch)
            blocked = self._arm_blocked(handles, request.side, shoulder, yaw,
                                        touch + s * direction, hand_quat)
            if blocked:
                reason = (f"{blocked} when the tool has given way {s * 1000:.0f} mm along the "
                          f"push (of the {give_m * 1000:.0f} mm it yields at "
                          f"{request.force_n:g} N)")
                break
        scratch.qpos[self._robot_qpos] = qpos
        mujoco.mj_kinematics(model, scratch)
        return reason

    def _reach_arm_blocked(
        self, handles: HumanHandles, side: str, shoulder: FloatArray, yaw: float,
        legs: list[tuple[FloatArray, FloatArray, FloatArray, FloatArray]],
    ) -> str:
        """Why forearm or upper arm meet the robot half-way along each leg of a reach ("" if
        they do not; the legs' ends are checked with the approach)."""
        for a, b, qa, qb in legs:
            q = pin_quat(qa).slerp(0.5, pin_quat(qb))
            blocked = self._arm_blocked(handles, side, shoulder, yaw, 0.5 * (a + b),
                                        np.array([q.w, q.x, q.y, q.z]))
            if blocked:
                return blocked
        return ""

    def _path_blocked(
        self,
        hand_geom: int,
        legs: list[tuple[FloatArray, FloatArray, FloatArray, FloatArray]],
        target_geoms: set[int],
    ) -> int:
        """The first robot geom a hand moving along ``legs`` ((start, end, start quat, end
        quat) each, straight, turning on the way) comes within the clearances of
        (:meth:`_hand_clearance`); -1 if none."""
        for a, b, qa, qb in legs:
            n = max(1, math.ceil(float(np.linalg.norm(b - a)) / REACH_STEP_M))
            q0, q1 = pin_quat(qa), pin_quat(qb)
            for i in range(n + 1):
                f = i / n
                self._place(hand_geom, a + f * (b - a), q0.slerp(f, q1).matrix())
                margin, geom = self._hand_clearance(hand_geom, target_geoms)
                if margin < 0.0:
                    return geom
        return -1

    def _body_blocked(self, handles: HumanHandles, stance: FloatArray, yaw: float,
                      where: str = "at the stance", arms: bool = False) -> str:
        """Why the person's trunk or legs (and with ``arms``, the arms hanging by the sides)
        standing on this base pose meet the robot ("" if they keep
        :data:`BODY_CLEARANCE_M`)."""
        all_robot = [int(g) for g in self.robot.geom_ids]
        segments = [(seg, *handles.rest_segment_pose(seg, stance, yaw))
                    for seg in TRUNK_SEGMENTS]
        if arms:
            for side in SIDES:
                shoulder = handles.shoulder_for_base(side, stance, yaw)
                hand = handles.posture_hand_pos(side, stance, yaw, 1.0)
                pose = arm_pose(handles, side, shoulder, yaw, hand)
                segments += [(seg, p, q) for seg, (p, q) in pose.items()]
        for seg, p, q in segments:
            dist, geom = self._segment_clearance(handles, seg, p, q, all_robot)
            if dist < BODY_CLEARANCE_M:
                return f"the person's {seg.replace('_', ' ')} meets {self._name(geom)} {where}"
        R_base = pin_quat(yaw_quat(yaw)).matrix()
        for g in self._body_geoms(handles, handles.base_body):
            g = int(g)
            self._place(g, stance + R_base @ self.model.geom_pos[g], R_base @ self._geom_rot[g])
            dist, geom, _ = self._nearest(g, all_robot, BODY_CLEARANCE_M + 0.05)
            if dist < BODY_CLEARANCE_M:
                return f"the person's legs meet {self._name(geom)} {where}"
        return ""

    def _walk_blocked(self, handles: HumanHandles, data: mujoco.MjData, stance: FloatArray,
                      yaw: float) -> str:
        """Why the straight walk from where the person stands now to the stance (the
        behaviour's walk, arms hanging) meets the robot ("" if it does not)."""
        base, base_yaw = handles.base_pose(data)
        length = float(np.linalg.norm(np.asarray(stance)[:2] - base[:2]))
        n = max(1, math.ceil(length / WALK_STEP_M))
        turn = (yaw - base_yaw + math.pi) % (2.0 * math.pi) - math.pi
        for i in range(1, n):
            f = i / n
            blocked = self._body_blocked(handles, base + f * (np.asarray(stance) - base),
                                         base_yaw + f * turn, "on the walk to the stance",
                                         arms=True)
            if blocked:
                return blocked
        return ""

    # -- geometry -----------------------------------------------------------------------------

    def _load_robot(self, data: mujoco.MjData, horizon_s: float) -> mujoco.MjData:
        """The scratch data holding the state of ``data`` (positions, mocap bodies), the
        robot's joints advanced by ``horizon_s`` times their velocities, its kinematics
        computed: what the plan is made on."""
        scratch = self._scratch
        scratch.qpos[:] = data.qpos
        scratch.mocap_pos[:] = data.mocap_pos
        scratch.mocap_quat[:] = data.mocap_quat
        if horizon_s > 0.0:
            scratch.qpos[self._robot_qpos] += horizon_s * data.qvel[self._robot_dof]
        mujoco.mj_kinematics(self.model, scratch)
        return scratch

    def _place(self, geom: int, pos: FloatArray, rotation: FloatArray) -> None:
        self._scratch.geom_xpos[geom] = pos
        self._scratch.geom_xmat[geom] = rotation.ravel()

    def _nearest(
        self, geom: int, others: Sequence[int], distmax_m: float = 1.0
    ) -> tuple[float, int, FloatArray | None]:
        """Smallest distance from ``geom`` to ``others`` (m), the geom and the unit normal
        from ``geom`` toward it (None when penetrating or beyond ``distmax_m``)."""
        model, scratch = self.model, self._scratch
        best, best_geom = distmax_m, -1
        ids = np.asarray(others, dtype=np.int64)
        # Lower bounds of the surface distances: centre distance minus both bounding radii
        # (the centre distance as np.linalg.norm computes it, without its dispatch).
        delta = scratch.geom_xpos[ids] - scratch.geom_xpos[geom]
        rbound = model.geom_rbound
        lower = np.sqrt(np.add.reduce(delta * delta, axis=1)) - rbound[geom] - rbound[ids]
        fromto, best_fromto = self._fromto, self._best_fromto
        for g, low in zip(ids.tolist(), lower.tolist(), strict=True):
            if low >= best:
                continue
            dist = mujoco.mj_geomDistance(model, scratch, geom, g, best, fromto)
            if dist < best:
                best, best_geom = dist, g
                best_fromto[:] = fromto
        if best_geom < 0:
            return float(best), best_geom, None
        self._nearest_point = best_fromto[:3].copy()
        self._nearest_to = best_fromto[3:].copy()
        offset = self._nearest_to - self._nearest_point
        length = float(np.linalg.norm(offset))
        normal = offset / length if best > 0.0 and length > 1e-9 else None
        return float(best), best_geom, normal

    def _body_geoms(self, handles: HumanHandles, body: int) -> NDArray[np.int64]:
        return self._geoms_of_body.get(int(body), np.zeros(0, dtype=np.int64))

    def _segment_clearance(
        self, handles: HumanHandles, segment: str, pos: FloatArray, quat: FloatArray,
        others: Sequence[int],
    ) -> tuple[float, int]:
        R = pin_quat(quat).matrix()
        best, best_geom = math.inf, -1
        for g in self._body_geoms(handles, handles.segment_body[segment]):
            self._place(int(g), pos + R @ self.model.geom_pos[g], R @ self._geom_rot[int(g)])
            dist, geom, _ = self._nearest(int(g), others, ARM_CLEARANCE_M + 0.05)
            if dist < best:
                best, best_geom = dist, geom
        return best, best_geom

    def _name(self, geom: int) -> str:
        if geom < 0:
            return "the robot"
        return repr(self.model.body(int(self.model.geom_bodyid[geom])).name)


def feasible_directions(
    planner: ContactPlanner, data: mujoco.MjData, handles: HumanHandles,
    request: ContactRequest,
) -> list[tuple[float, float, float]]:
    """The directions of a grid (8 headings x elevations -45, 0 and 45 deg, and straight up
    and down) for which ``request`` with that direction has a plan among the first
    :data:`EXPLAIN_CANDIDATES`: what to offer when a direction is refused (a quick
    answer: a direction left out may still have a plan further down the list)."""
    grid: list[FloatArray] = [np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])]
    for az in range(0, 360, 45):
        for el in (-45, 0, 45):
            a, e = math.radians(az), math.radians(el)
            grid.append(np.array([math.cos(a) * math.cos(e), math.sin(a) * math.cos(e),
                                  math.sin(e)]))
    out = []
    for d in grid:
        direction = tuple(float(round(x, 2)) for x in d)
        trial = dataclasses.replace(request, direction=tuple(float(x) for x in d))
        if planner.feasible(data, handles, trial, EXPLAIN_CANDIDATES):
            out.append(direction)
    return out


def feasible_targets(
    planner: ContactPlanner, data: mujoco.MjData, handles: HumanHandles,
    request: ContactRequest,
) -> list[str]:
    """The robot's targets for which ``request`` with that target has a plan."""
    return [t for t in planner.robot.targets
            if planner.feasible(data, handles, dataclasses.replace(request, target=t),
                                EXPLAIN_CANDIDATES)]


def _samples(approach_m: float) -> list[float]:
    """Distances back from the contact where the hand's way in is checked (m)."""
    out = [0.0, 0.01, 0.025]
    s = 0.05
    while s < approach_m:
        out.append(s)
        s += 0.03
    out.append(approach_m)
    return sorted(set(round(x, 6) for x in out if x <= approach_m + 1e-9))


__all__ = [
    "ARM_PUSH_FORCE_MAX_N",
    "PUSH_NORMAL_ANGLE_MAX_RAD",
    "SIDES",
    "ContactPlan",
    "ContactPlanner",
    "ContactRequest",
    "InfeasibleError",
    "feasible_directions",
    "feasible_targets",
    "horizontal",
    "push_force_max_n",
    "stance_for",
]
