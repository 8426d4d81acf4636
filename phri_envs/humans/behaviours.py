"""Scripted human behaviours: frozen parameter records and what they do, step by step.

Each behaviour is a frozen dataclass (public signatures of ``docs/extending.md`` plus keyword
extras with defaults), validated on construction: an invalid value raises ``ValueError`` naming the
argument and its allowed range. :func:`make_runtime` turns one into a stateful runtime that,
once per control step and before the physics, moves its person's mocap targets from the
robot's current state (ground truth: the person looks at the robot and feels their own hand).

Human-like motion: walking and reaching follow minimum-jerk profiles (``profiles.py``), forces
raised-cosine ramps; hand speeds stay within the ISO 13855 hand approach speed
(:data:`HAND_SPEED_MAX_M_S`) and walking within its walking speed
(:data:`WALK_SPEED_MAX_M_S`).

Every contact behaviour is planned before it runs (:func:`contact_request`,
:class:`~phri_envs.humans.feasibility.ContactPlanner`: stance, aim point, hand turn, approach),
or refused (``humans.feasibility``); the runtime carries the plan out and re-plans it, with
the same target, direction and force, as the robot moves.

Time line of a contact behaviour (``SoftPush``, ``Hit``, ``Block``), from ``t_start_s``:

1. walk (``walk_s``): the person walks to a stance from which the hand reaches the target
   (re-aimed every step at where the target is), the arms swinging down to hang by the
   sides on the way (the model's rest pose holds the forearms forward, into the robot);
2. reach (``reach_s``): the hand moves, palm first, to a point in front of the target;
3. the contact itself (close in gently and push; strike; hold in the robot's path);
4. back off and withdraw the hand to rest (:data:`BACKOFF_S` + :data:`WITHDRAW_S`);
5. walk back to the scene's rest pose (``walk_s``) if ``return_to_rest``.

Phases that wait for a contact (closing in, striking) take as long as the robot makes them
take (bounded by timeouts); the ``nominal_*`` properties give the times for a robot that
holds still, which is what :class:`~phri_envs.humans.scenario.Scenario` validates against
and what the labels report until the real times are known.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import mujoco
import numpy as np
from numpy.typing import NDArray

from phri_envs.core.iso13855 import HAND_SPEED_MAX_M_S, WALK_SPEED_MAX_M_S
from phri_envs.humans import profiles
from phri_envs.humans.body import (
    HandCommand,
    HumanDriver,
    HumanHandles,
    heading,
    pin_quat,
    quat_of,
)
from phri_envs.humans.feasibility import (
    ContactPlan,
    ContactPlanner,
    ContactRequest,
    InfeasibleError,
    horizontal,
    push_force_max_n,
    stance_for,
)
from phri_envs.humans.robot_view import ContactReading, RobotView

FloatArray = NDArray[np.float64]

PUSH_FORCE_MAX_N = push_force_max_n()
"""Largest push, hold or brace force a scripted hand applies on purpose (N): what one arm
pushes with (110 N, ``feasibility.ARM_PUSH_FORCE_MAX_N``), within ISO/TS 15066 Table A.2's
quasi-static limit for the hands (140 N)."""

REACH_SPEED_MAX_M_S = 1.5
"""Peak hand speed of a reach toward a target (m/s): below the ISO hand speed, an estimate of
an unhurried reach; a reach too long for ``reach_s`` at this speed takes longer."""

HAND_ACCEL_MAX_M_S2 = 20.0
"""Peak hand acceleration of a strike (m/s^2), an estimate; it sets the strike's
velocity-ramp time ``1.875 V / a`` (at least :data:`STRIKE_RAMP_MIN_S`)."""

STRIKE_RAMP_MIN_S = 0.15
"""Shortest velocity ramp of a strike (s), an estimate."""

STRIKE_CRUISE_M = 0.04
"""Distance the hand travels at the strike speed before it meets the target (m): the margin
that makes the speed at contact the commanded one."""

STRIKE_TIMEOUT_S = 1.0
"""Time after the ramp within which a strike must land, else the hand withdraws (s)."""

STRIKE_MISS_M = 0.06
"""Distance past the expected contact at which a strike counts as a miss (m)."""

WALK_ACCEL_M_S2 = 1.0
"""Peak acceleration and deceleration of walking (m/s^2), an estimate of comfortable gait
starts and stops."""

PUSH_STANDOFF_M = 0.05
"""Gap between palm and tool at the end of a soft push's reach (m)."""

PUSH_PRELOAD_N = 1.0
"""Force of a palm resting on the tool, from the touch until the push's ramp down (N)."""

CLOSE_GAIN_1_S = 5.0
"""Closing-in speed per metre of gap, before a soft touch (1/s)."""

CLOSE_SPEED_RANGE_M_S = (0.02, 0.25)
"""Closing-in speed bounds (m/s): the touch lands at the lower one (a 0.6 kg hand at
0.02 m/s on a rigid link peaks near 4 N, below Mariotti et al.'s 10 N high-pass threshold)."""

RECLOSE_SPEED_RANGE_M_S = (0.04, 0.3)
"""Closing-in speed bounds when a pressing hand has lost its contact (m/s): a bit brisker
than the first touch (the person is already pressing)."""

CLOSE_NOMINAL_S = 0.8
"""Nominal time from the end of a soft push's reach to the touch (s), measured on a still
KR5 (0.6-0.7 s); the label's real contact time replaces it."""

CLOSE_TIMEOUT_S = 3.0
"""Time within which a closing-in hand must touch, else it withdraws (s)."""

FORCE_INTEGRAL_GAIN_1_S = 2.0
"""Integral gain on the measured contact force error of a push or hold (1/s): the person
feeling the force corrects it slowly."""

SURFACE_ACCEL_FILTER_S = 0.03
"""Time constant of the filter on the pressed surface's acceleration (s), an estimate."""

SLIP_OFF_M = 0.08
"""Gap at which a pressing hand that lost its contact counts as slipped off (m)."""

PRESS_LATERAL_FEEDBACK = 0.7
"""Feedback fraction (:class:`~phri_envs.humans.body.WeldTracker`) across the press
direction while pressing: the person keeps the palm where it presses, stiffer than the
relaxed arm's weld (which lets a palm roll off a round handle), an estimate. (0.3 held a
15 N press on the KR5's 17.5 mm handle bar but let a 40 N one roll off it.)"""

LATERAL_CENTRING = 0.0
"""Fraction of its offset from the aim point that a pressing palm recovers per control step
(across the press direction)."""

HOLD_RAMP_S = 0.25
"""Rise and fall time of a hold force after a strike (s)."""

BACKOFF_M = 0.06
"""How far the hand backs off along the contact direction before withdrawing (m)."""

BACKOFF_S = 0.4
"""Duration of the back-off (s)."""

WITHDRAW_S = 0.8
"""Duration of the hand's return to rest after the back-off (s)."""

PUSH_REACH_FRACTION = 0.75
"""Shoulder-to-hand distance at the touch of a push, as a fraction of the arm's reach."""

HIT_REACH_FRACTION = 0.9
"""The same at the contact of a strike (the arm nearly extended)."""


INTENTS: tuple[str, ...] = ("intentional", "accidental", "none")
"""Intent labels."""

_EPS = 1e-9


# -- validation ------------------------------------------------------------------------------


def _finite(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"{name}: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name}: expected a finite number, got {value!r}")
    return v


def _in_range(name: str, value: float, low: float, high: float, *, low_open: bool = False) -> float:
    v = _finite(name, value)
    ok = (v > low if low_open else v >= low) and v <= high
    if not ok:
        bracket = "(" if low_open else "["
        raise ValueError(f"{name}: must be in {bracket}{low}, {high}], got {value!r}")
    return v


def _human_index(value: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ValueError(f"human: must be an integer >= 0 (a person index), got {value!r}")
    return int(value)


def _side(value: str) -> str:
    if value not in ("left", "right"):
        raise ValueError(f"hand: unknown {value!r}; valid choices: ['left', 'right']")
    return value


def _direction(name: str, value: Sequence[float] | None, *, optional: bool) -> tuple | None:
    if value is None:
        if optional:
            return None
        raise ValueError(f"{name}: expected 3 numbers (a world-frame direction), got None")
    try:
        vec = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name}: expected 3 numbers, got {value!r}") from error
    if vec.shape != (3,) or not np.all(np.isfinite(vec)):
        raise ValueError(f"{name}: expected 3 finite numbers, got {value!r}")
    norm = float(np.linalg.norm(vec))
    if norm < 1e-9:
        raise ValueError(f"{name}: must be a non-zero vector, got {value!r}")
    return tuple(float(x) for x in vec / norm)


def _target(value: str) -> str:
    ok = isinstance(value, str) and (
        value == "tool"
        or (value.startswith("link") and value[4:].isdigit() and int(value[4:]) >= 1)
    )
    if not ok:
        raise ValueError(
            f"target: unknown {value!r}; valid choices: 'tool' or a robot link 'link1' ... "
            "'linkN' (link1 ... link6 on the KR5, link1 ... link7 on the LWR4)"
        )
    return value


def _point(name: str, value: Sequence[float] | None) -> tuple | None:
    if value is None:
        return None
    vec = np.asarray(value, dtype=np.float64)
    if vec.shape != (3,) or not np.all(np.isfinite(vec)):
        raise ValueError(f"{name}: expected 3 finite numbers (world frame, m), got {value!r}")
    return tuple(float(x) for x in vec)


def _phase_times(walk_s: float, reach_s: float) -> tuple[float, float]:
    return (
        _in_range("walk_s", walk_s, 0.2, 20.0),
        _in_range("reach_s", reach_s, 0.2, 10.0),
    )


def strike_ramp_s(speed_m_s: float) -> float:
    """Velocity-ramp time of a strike at ``speed_m_s`` (s), see :data:`HAND_ACCEL_MAX_M_S2`."""
    return max(
        STRIKE_RAMP_MIN_S, profiles.SMOOTH_RAMP_PEAK_SLOPE_RATIO * speed_m_s / HAND_ACCEL_MAX_M_S2
    )


# -- the behaviours ----------------------------------------------------------------------------


@dataclass(frozen=True)
class SoftPush:
    """A hand takes the tool and pushes with a smooth force profile, then lets go.

    The hand closes in on the tool (KR5: the ``tool_handle`` site; LWR4: its tool) palm first
    and touches it gently, then pushes along ``direction`` with a raised-cosine plateau of
    peak ``force_n`` lasting ``duration_s``, by closing a loop on its own soft weld (the
    force the weld pulls with is set each step, damping compensated, plus a slow correction
    from the contact force the hand feels); the hand follows the tool wherever the robot
    takes it. Intent: intentional.

    Args:
        t_start_s: when the person starts walking toward the robot (s).
        duration_s: length of the force profile, ramps included (s), at least ``2 ramp_s``.
        force_n: peak force on the tool along ``direction`` (N), in (0, 110] (what one arm
            pushes with, within ISO/TS 15066's quasi-static limit for the hands:
            :data:`PUSH_FORCE_MAX_N`).
        direction: push direction, world frame (normalised); the palm faces it, so it
            should point away from the person's side of the tool.
        human: the person's index.
        hand: ``"left"`` or ``"right"``.
        ramp_s: rise and fall time of the force (s), in (0, 5].
        walk_s, reach_s: durations of the walk-in and the reach (s).
        return_to_rest: walk back to the scene's rest pose at the end.
    """

    t_start_s: float
    duration_s: float
    force_n: float
    direction: tuple[float, float, float]
    human: int = 0
    hand: str = "right"
    ramp_s: float = 0.5
    walk_s: float = 2.0
    reach_s: float = 1.0
    return_to_rest: bool = True

    kind: ClassVar[str] = "soft_push"
    intent: ClassVar[str] = "intentional"
    open_ended: ClassVar[bool] = False

    def __post_init__(self) -> None:
        _in_range("t_start_s", self.t_start_s, 0.0, math.inf)
        _in_range("ramp_s", self.ramp_s, 0.0, 5.0, low_open=True)
        _in_range("duration_s", self.duration_s, 2.0 * self.ramp_s, 600.0)
        _in_range("force_n", self.force_n, 0.0, PUSH_FORCE_MAX_N, low_open=True)
        object.__setattr__(
            self, "direction", _direction("direction", self.direction, optional=False)
        )
        object.__setattr__(self, "human", _human_index(self.human))
        _side(self.hand)
        _phase_times(self.walk_s, self.reach_s)

    @property
    def target(self) -> str:
        """What the hand touches: the tool."""
        return "tool"

    @property
    def nominal_contact_s(self) -> float:
        """When the hand touches the tool if the robot holds still (s)."""
        return self.t_start_s + self.walk_s + self.reach_s + CLOSE_NOMINAL_S

    @property
    def nominal_end_s(self) -> float:
        """When the behaviour ends if the robot holds still (s)."""
        back = self.walk_s if self.return_to_rest else 0.0
        return self.nominal_contact_s + self.duration_s + BACKOFF_S + WITHDRAW_S + back

    @classmethod
    def touching_at(cls, t_contact_s: float, **kwargs: object) -> SoftPush:
        """A push whose nominal touch is at ``t_contact_s`` (the other arguments as usual)."""
        probe = cls(t_start_s=0.0, **kwargs)  # type: ignore[arg-type]
        return cls(t_start_s=t_contact_s - probe.nominal_contact_s, **kwargs)  # type: ignore[arg-type]


@dataclass(frozen=True)
class Hit:
    """A hand strikes ``target`` at ``speed_m_s``; with ``hold_s`` it then stays pressed.

    The hand, palm first, accelerates along ``direction`` with a smooth velocity ramp and
    meets the target after a short stretch at ``speed_m_s`` (its speed along the direction
    at contact onset), aiming every step at the target's current position, led by its
    velocity. Without a hold it recoils at once; with ``hold_s`` > 0 it presses with
    ``hold_force_n`` for ``hold_s`` after the impact (clamping, extended contact), then
    withdraws. Intent: accidental.

    Args:
        t_start_s: when the person starts walking toward the robot (s).
        target: ``"tool"`` or a robot link ``"link1"`` ... ``"linkN"``.
        speed_m_s: hand speed at contact (m/s), in (0, 2.0] (ISO 13855 hand speed).
        direction: strike direction, world frame; None: horizontal, from the person toward
            the target when the behaviour starts.
        hold_s: time pressed after the impact (s): 0, or in [0.5, 600].
        hold_force_n: force of the hold (N), in (0, 110] when ``hold_s`` > 0, else 0.
        human: the person's index.
        hand: ``"left"`` or ``"right"``.
        walk_s, reach_s: durations of the walk-in and the reach (s).
        return_to_rest: walk back to the scene's rest pose at the end.
    """

    t_start_s: float
    target: str
    speed_m_s: float
    direction: tuple[float, float, float] | None = None
    hold_s: float = 0.0
    hold_force_n: float = 0.0
    human: int = 0
    hand: str = "right"
    walk_s: float = 2.0
    reach_s: float = 1.0
    return_to_rest: bool = True

    kind: ClassVar[str] = "hit"
    intent: ClassVar[str] = "accidental"
    open_ended: ClassVar[bool] = False

    def __post_init__(self) -> None:
        _in_range("t_start_s", self.t_start_s, 0.0, math.inf)
        _target(self.target)
        _in_range("speed_m_s", self.speed_m_s, 0.0, HAND_SPEED_MAX_M_S, low_open=True)
        object.__setattr__(
            self, "direction", _direction("direction", self.direction, optional=True)
        )
        hold = _finite("hold_s", self.hold_s)
        if hold != 0.0:
            _in_range("hold_s", hold, 2.0 * HOLD_RAMP_S, 600.0)
            _in_range("hold_force_n", self.hold_force_n, 0.0, PUSH_FORCE_MAX_N, low_open=True)
        elif _finite("hold_force_n", self.hold_force_n) != 0.0:
            raise ValueError(
                f"hold_force_n: must be 0 without a hold (hold_s = 0), got {self.hold_force_n!r}"
            )
        object.__setattr__(self, "human", _human_index(self.human))
        _side(self.hand)
        _phase_times(self.walk_s, self.reach_s)

    @property
    def ramp_s(self) -> float:
        """Velocity-ramp time of the strike (s)."""
        return strike_ramp_s(self.speed_m_s)

    @property
    def nominal_contact_s(self) -> float:
        """When the hand meets a target that holds still (s)."""
        strike = self.ramp_s + STRIKE_CRUISE_M / self.speed_m_s
        return self.t_start_s + self.walk_s + self.reach_s + strike

    @property
    def nominal_end_s(self) -> float:
        """When the behaviour ends if the robot holds still (s)."""
        back = self.walk_s if self.return_to_rest else 0.0
        return self.nominal_contact_s + self.hold_s + BACKOFF_S + WITHDRAW_S + back

    @classmethod
    def striking_at(cls, t_contact_s: float, **kwargs: object) -> Hit:
        """A hit whose nominal contact is at ``t_contact_s`` (the other arguments as usual)."""
        probe = cls(t_start_s=0.0, **kwargs)  # type: ignore[arg-type]
        return cls(t_start_s=t_contact_s - probe.nominal_contact_s, **kwargs)  # type: ignore[arg-type]


@dataclass(frozen=True)
class Approach:
    """The person walks toward the robot and stops at ``stop_distance_m`` from it.

    Walking, arms at rest, straight toward the robot's base axis with a smooth start and a
    braking profile (at most :data:`WALK_ACCEL_M_S2`), never faster than ``speed_m_s``;
    the distance is the smallest one between the robot's and the person's collision geoms,
    re-measured every step, so a moving robot is accounted for (the person does not back
    away if the robot then comes closer). The behaviour ends when the person has stopped; they
    stay there until their next behaviour. Intent: none.

    Args:
        t_start_s: when the person starts walking (s).
        speed_m_s: walking speed (m/s), in (0, 1.6] (ISO 13855 walking speed).
        stop_distance_m: distance to stop at (m), in [0.05, 5].
        human: the person's index.
    """

    t_start_s: float
    speed_m_s: float
    stop_distance_m: float
    human: int = 0

    kind: ClassVar[str] = "approach"
    intent: ClassVar[str] = "none"
    open_ended: ClassVar[bool] = True
    target: ClassVar[str] = "none"

    def __post_init__(self) -> None:
        _in_range("t_start_s", self.t_start_s, 0.0, math.inf)
        _in_range("speed_m_s", self.speed_m_s, 0.0, WALK_SPEED_MAX_M_S, low_open=True)
        _in_range("stop_distance_m", self.stop_distance_m, 0.05, 5.0)
        object.__setattr__(self, "human", _human_index(self.human))

    @property
    def nominal_contact_s(self) -> None:
        """An approach makes no contact."""
        return None

    @property
    def nominal_end_s(self) -> float:
        """Open-ended: the next behaviour of the person may start any time after it starts."""
        return self.t_start_s


@dataclass(frozen=True)
class Idle:
    """The person stands still where they are, arms at rest, for ``duration_s``. Intent: none.

    Args:
        t_start_s: start (s).
        duration_s: length (s), in (0, 3600].
        human: the person's index.
    """

    t_start_s: float
    duration_s: float
    human: int = 0

    kind: ClassVar[str] = "idle"
    intent: ClassVar[str] = "none"
    open_ended: ClassVar[bool] = False
    target: ClassVar[str] = "none"

    def __post_init__(self) -> None:
        _in_range("t_start_s", self.t_start_s, 0.0, math.inf)
        _in_range("duration_s", self.duration_s, 0.0, 3600.0, low_open=True)
        object.__setattr__(self, "human", _human_index(self.human))

    @property
    def nominal_contact_s(self) -> None:
        """Idle makes no contact."""
        return None

    @property
    def nominal_end_s(self) -> float:
        """End of the idle time (s)."""
        return self.t_start_s + self.duration_s


@dataclass(frozen=True)
class Retreat:
    """The person walks back to the scene's rest pose (out of reach). Intent: none.

    Args:
        t_start_s: start (s).
        speed_m_s: peak walking speed (m/s), in (0, 1.6].
        human: the person's index.
    """

    t_start_s: float
    speed_m_s: float = 1.0
    human: int = 0

    kind: ClassVar[str] = "retreat"
    intent: ClassVar[str] = "none"
    open_ended: ClassVar[bool] = True
    target: ClassVar[str] = "none"

    def __post_init__(self) -> None:
        _in_range("t_start_s", self.t_start_s, 0.0, math.inf)
        _in_range("speed_m_s", self.speed_m_s, 0.0, WALK_SPEED_MAX_M_S, low_open=True)
        object.__setattr__(self, "human", _human_index(self.human))

    @property
    def nominal_contact_s(self) -> None:
        """A retreat makes no contact."""
        return None

    @property
    def nominal_end_s(self) -> float:
        """Open-ended (the walk's length depends on where the person is)."""
        return self.t_start_s


@dataclass(frozen=True)
class Block:
    """The person puts a hand into the robot's path and holds it there, then withdraws.

    The hand goes to ``point_m`` (palm facing the person's heading, a "stop" gesture) and
    holds its place for ``duration_s`` against whatever the robot does, bracing up to
    ``max_force_n`` (a slow integral on the position error on top of the arm's impedance),
    then withdraws: the LWR4 energy paper's test case (Sec. 4.2), where the robot shuttling
    between A and B runs into the operator and is held up until the contact is released.
    Intent: accidental (the robot runs into the person).

    Args:
        t_start_s: when the person starts walking toward the point (s).
        duration_s: how long the hand holds its place (s), in (0, 600].
        point_m: where the hand is put (world, m); None: where the robot's tool is when the
            person starts (a point of its path).
        max_force_n: largest bracing force (N), in (0, 110].
        human: the person's index.
        hand: ``"left"`` or ``"right"``.
        walk_s, reach_s: durations of the walk-in and the reach (s).
        return_to_rest: walk back to the scene's rest pose at the end.
    """

    t_start_s: float
    duration_s: float
    point_m: tuple[float, float, float] | None = None
    max_force_n: float = 60.0
    human: int = 0
    hand: str = "right"
    walk_s: float = 2.0
    reach_s: float = 1.0
    return_to_rest: bool = True

    kind: ClassVar[str] = "block"
    intent: ClassVar[str] = "accidental"
    open_ended: ClassVar[bool] = False
    target: ClassVar[str] = "path"

    def __post_init__(self) -> None:
        _in_range("t_start_s", self.t_start_s, 0.0, math.inf)
        _in_range("duration_s", self.duration_s, 0.0, 600.0, low_open=True)
        object.__setattr__(self, "point_m", _point("point_m", self.point_m))
        _in_range("max_force_n", self.max_force_n, 0.0, PUSH_FORCE_MAX_N, low_open=True)
        object.__setattr__(self, "human", _human_index(self.human))
        _side(self.hand)
        _phase_times(self.walk_s, self.reach_s)

    @property
    def nominal_contact_s(self) -> float:
        """When the hand is in place (s); the robot makes the contact when it comes by."""
        return self.t_start_s + self.walk_s + self.reach_s

    @property
    def nominal_end_s(self) -> float:
        """When the behaviour ends (s)."""
        back = self.walk_s if self.return_to_rest else 0.0
        return self.nominal_contact_s + self.duration_s + BACKOFF_S + WITHDRAW_S + back


Behaviour = SoftPush | Hit | Approach | Idle | Retreat | Block
"""Any scripted behaviour."""

BEHAVIOUR_TYPES: tuple[type, ...] = (SoftPush, Hit, Approach, Idle, Retreat, Block)
"""Every behaviour class."""


def contact_request(spec: Behaviour) -> ContactRequest | None:
    """What a behaviour asks of :class:`~phri_envs.humans.feasibility.ContactPlanner`: a
    soft push and a hit with a hold press (the force must be carried by the contact normal),
    a hit without one strikes; None for behaviours without a planned contact (a block puts
    the hand at a point: see ``feasibility.ContactPlanner.plan_point``)."""
    if isinstance(spec, SoftPush):
        return ContactRequest("push", "tool", spec.direction, spec.hand, PUSH_REACH_FRACTION,
                              PUSH_STANDOFF_M, force_n=spec.force_n, tool_yields=True)
    if isinstance(spec, Hit):
        approach = 0.5 * spec.speed_m_s * spec.ramp_s + STRIKE_CRUISE_M
        return ContactRequest("push" if spec.hold_s > 0.0 else "strike", spec.target,
                              spec.direction, spec.hand, HIT_REACH_FRACTION, approach,
                              across_link=True, force_n=spec.hold_force_n)
    return None


# -- runtime ---------------------------------------------------------------------------------------


@dataclass
class HumanContext:
    """What a behaviour's runtime works with for its person (built by the scenario runner).

    Attributes:
        model: the compiled scene.
        handles: the person.
        driver: sets the person's targets.
        robot: the robot as the person sees it.
        is_human_geom: mask over geoms, True for this person's collision geoms.
        planner: plans the person's contacts (``feasibility.ContactPlanner``).
    """

    model: mujoco.MjModel
    handles: HumanHandles
    driver: HumanDriver
    robot: RobotView
    is_human_geom: NDArray[np.bool_] = field(repr=False)
    planner: ContactPlanner = field(repr=False, default=None)  # type: ignore[assignment]


@dataclass
class StepInput:
    """One control step as a runtime sees it.

    Attributes:
        data: the MuJoCo data (state now; the runtime writes mocap targets).
        t_s: time now (s).
        dt_s: the control step (s).
        contact: the person's contacts with the robot now.
        touched_since_last: per hand side, whether it touched the robot at any physics step
            since the last control step (when the runner observes substeps), or now.
    """

    data: mujoco.MjData
    t_s: float
    dt_s: float
    contact: ContactReading
    touched_since_last: dict[str, bool]


class _Walk:
    """Minimum-jerk walk of the base from one pose to another, speed-limited."""

    def __init__(
        self,
        start: FloatArray,
        yaw0: float,
        end: FloatArray,
        yaw1: float,
        duration_s: float,
        speed_max_m_s: float = WALK_SPEED_MAX_M_S,
    ) -> None:
        self.start = np.array(start, dtype=float)
        self.end = np.array(end, dtype=float)
        self.end[2] = self.start[2]
        self.yaw0 = yaw0
        self.dyaw = (yaw1 - yaw0 + math.pi) % (2.0 * math.pi) - math.pi
        dist = float(np.linalg.norm(self.end[:2] - self.start[:2]))
        needed = profiles.MIN_JERK_PEAK_SPEED_RATIO * dist / speed_max_m_s
        self.duration_s = max(duration_s, needed, 1e-3)

    def retarget(self, end: FloatArray) -> None:
        """Move the walk's end (the duration stays: the caller bounds the speed)."""
        self.end = np.array(end, dtype=float)
        self.end[2] = self.start[2]

    def at(self, t_s: float) -> tuple[FloatArray, float, FloatArray, float]:
        """Base position, heading, velocity and yaw rate ``t_s`` after the start."""
        s, ds, _ = profiles.min_jerk(t_s / self.duration_s)
        rate = ds / self.duration_s
        delta = self.end - self.start
        return (
            self.start + s * delta,
            self.yaw0 + s * self.dyaw,
            rate * delta,
            rate * self.dyaw,
        )


class _HandMove:
    """Minimum-jerk move of a hand from a pose to a (possibly moving) goal.

    With a start velocity, a quintic that also starts at that velocity (and ends at rest):
    the hand recoiling from an impact is not pulled back toward the contact point.
    """

    def __init__(
        self,
        start: FloatArray,
        quat0: FloatArray,
        goal: FloatArray,
        quat1: FloatArray,
        duration_s: float,
        speed_max_m_s: float = REACH_SPEED_MAX_M_S,
        start_vel: FloatArray | None = None,
    ) -> None:
        self.start_vel = np.zeros(3) if start_vel is None else np.array(start_vel, dtype=float)
        self.start = np.array(start, dtype=float)
        self.quat0 = np.array(quat0, dtype=float)
        self.quat1 = np.array(quat1, dtype=float)
        dist = float(np.linalg.norm(np.asarray(goal) - self.start))
        needed = profiles.MIN_JERK_PEAK_SPEED_RATIO * dist / speed_max_m_s
        self.duration_s = max(duration_s, needed, 1e-3)

    def at(
        self, t_s: float, goal: FloatArray, goal_vel: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Desired position, velocity and orientation ``t_s`` after the start."""
        T = self.duration_s
        s, ds, _ = profiles.min_jerk(t_s / T)
        delta = np.asarray(goal) - self.start
        pos = self.start + s * delta
        vel = (ds / T) * delta + s * np.asarray(goal_vel)
        if t_s < T:
            tau = max(t_s, 0.0) / T
            # h(0) = 0, h'(0) = 1, h''(0) = 0 and h = h' = h'' = 0 at tau = 1.
            h = tau * (1.0 + tau * tau * (-6.0 + tau * (8.0 - 3.0 * tau)))
            dh = 1.0 + tau * tau * (-18.0 + tau * (32.0 - 15.0 * tau))
            pos = pos + self.start_vel * T * h
            vel = vel + self.start_vel * dh
        return pos, vel, quat_of(pin_quat(self.quat0).slerp(s, pin_quat(self.quat1)))

    def done(self, t_s: float) -> bool:
        return t_s >= self.duration_s - _EPS


class BehaviourRuntime:
    """One behaviour being carried out by its person (created by the scenario runner).

    Attributes:
        spec: the behaviour.
        t_started_s: when it started (s).
        done: it has finished.
    """

    def __init__(self, spec: Behaviour, ctx: HumanContext, step: StepInput) -> None:
        self.spec = spec
        self.ctx = ctx
        self.t_started_s = step.t_s
        self.done = False

    def step(self, step: StepInput) -> None:
        """Set the person's targets for this control step."""
        raise NotImplementedError

    def hold_still(self, step: StepInput) -> None:
        """Stand where the base is, arms at rest."""
        base, yaw = self.ctx.handles.base_pose(step.data)
        self.ctx.driver.command(step.data, base, yaw)


class _IdleRuntime(BehaviourRuntime):
    def step(self, step: StepInput) -> None:
        self.hold_still(step)
        assert isinstance(self.spec, Idle)
        if step.t_s + step.dt_s >= self.t_started_s + self.spec.duration_s - _EPS:
            self.done = True


HANG_POSTURE = 1.0
"""Arm posture near the robot: hanging by the sides (:meth:`HumanHandles.posture_hand_pos`)."""

POSTURE_BLEND_FRACTION = 0.6
"""Part of a walk over which the arms change posture (at its start walking in, at its end
walking back)."""


def _posture_blend(
    t_s: float, walk_s: float, start: float, end: float, *, first_part: bool
) -> tuple[float, float]:
    """Arm posture and its rate during a walk (a minimum-jerk blend over part of it)."""
    span = POSTURE_BLEND_FRACTION * walk_s
    t0 = 0.0 if first_part else walk_s - span
    s, ds, _ = profiles.min_jerk((t_s - t0) / span)
    return start + (end - start) * s, (end - start) * ds / span


class _WalkRuntime(BehaviourRuntime):
    """Shared by Retreat: a walk to a fixed pose."""

    def __init__(self, spec: Behaviour, ctx: HumanContext, step: StepInput) -> None:
        super().__init__(spec, ctx, step)
        assert isinstance(spec, Retreat)
        base, yaw = ctx.handles.base_pose(step.data)
        h = ctx.handles
        self.walk = _Walk(base, yaw, h.rest_base_pos_m, h.rest_base_yaw_rad, 0.5, spec.speed_m_s)

        self.posture0 = ctx.driver.posture

    def step(self, step: StepInput) -> None:
        t = step.t_s + step.dt_s - self.t_started_s
        pos, yaw, vel, rate = self.walk.at(t)
        posture, posture_rate = _posture_blend(
            t, self.walk.duration_s, self.posture0, 0.0, first_part=True
        )
        self.ctx.driver.command(
            step.data, pos, yaw, vel, rate, posture=posture, posture_rate_1_s=posture_rate
        )
        if t >= self.walk.duration_s - _EPS:
            self.done = True


class _ApproachRuntime(BehaviourRuntime):
    """Walk toward the robot's base axis until the distance is the stop distance."""

    TURN_S = 0.8  # time to turn toward the robot if not facing it (s), an estimate
    FINAL_TIME_CONSTANT_S = 0.25  # last centimetres: speed = remaining / this (s)
    STOP_TOLERANCE_M = 0.005

    def __init__(self, spec: Behaviour, ctx: HumanContext, step: StepInput) -> None:
        super().__init__(spec, ctx, step)
        assert isinstance(spec, Approach)
        self.speed = spec.speed_m_s
        self.stop = spec.stop_distance_m
        self.pos, self.yaw0 = ctx.handles.base_pose(step.data)
        axis = ctx.robot.base_pos(step.data)
        toward = horizontal(axis - self.pos)
        self.dir = toward if toward is not None else heading(self.yaw0)
        self.yaw1 = math.atan2(float(self.dir[1]), float(self.dir[0]))
        self.dyaw = (self.yaw1 - self.yaw0 + math.pi) % (2.0 * math.pi) - math.pi
        self.v = 0.0
        self.settled_s = 0.0

    def step(self, step: StepInput) -> None:
        dt = step.dt_s
        t = step.t_s + dt - self.t_started_s
        remaining = self.ctx.robot.distance_to(step.data, self.ctx.handles) - self.stop
        brake = math.sqrt(2.0 * WALK_ACCEL_M_S2 * max(remaining, 0.0))
        final = max(remaining, 0.0) / self.FINAL_TIME_CONSTANT_S
        v_goal = min(self.speed, brake, final)
        # Smooth gait start and stop: the speed changes by at most a * dt per step.
        dv = WALK_ACCEL_M_S2 * dt
        self.v = min(max(v_goal, self.v - dv), self.v + dv, self.speed)
        self.v = max(self.v, 0.0)
        # The remaining distance bounds the step (no overshoot within one step).
        step_m = min(self.v * dt, max(remaining, 0.0))
        self.pos = self.pos + self.dir * step_m
        s, ds, _ = profiles.min_jerk(t / self.TURN_S)
        yaw = self.yaw0 + s * self.dyaw
        rate = ds / self.TURN_S * self.dyaw
        self.ctx.driver.command(step.data, self.pos, yaw, self.dir * (step_m / dt), rate)
        if remaining <= self.STOP_TOLERANCE_M and self.v <= dv + _EPS:
            self.settled_s += dt
        if self.settled_s >= 0.2 or (remaining <= self.STOP_TOLERANCE_M and t > 60.0):
            self.done = True


class _ContactRuntime(BehaviourRuntime):
    """Walk in, reach, a contact phase (subclass), back off, withdraw, walk back."""

    REACH_FRACTION = PUSH_REACH_FRACTION

    def __init__(
        self, spec: Behaviour, ctx: HumanContext, step: StepInput, plan: ContactPlan | None
    ) -> None:
        super().__init__(spec, ctx, step)
        self.plan = plan
        self.side: str = spec.hand  # type: ignore[union-attr]
        self.hand_seg = f"hand_{self.side}"
        self.palm_depth = ctx.handles.arms[self.side].palm_depth_m
        self.phase = "walk"
        self.phase_t0 = step.t_s
        self.touch = np.zeros(3)
        self.touch_vel = np.zeros(3)
        self._prev_touch: FloatArray | None = None
        self._prev_t: float | None = None
        self.contact_made = False
        self.integral_n = 0.0
        self.lost_steps = 0
        self.reclosing = False
        self.along = 0.0
        self.v_close = 0.0
        self.press_goal: FloatArray | None = None
        self.target: str = str(getattr(spec, "target", "tool"))
        if self.target == "path":
            self.target = "tool"
        if plan is not None:
            # The planned contact: direction, aim point on the target body (it moves with
            # the robot), the hand's turn and the stance (feasibility.ContactPlanner).
            self.dir = np.array(plan.direction, dtype=float)
            self._aim_body = ctx.robot.target_body(plan.target)
            self._aim_local = np.array(plan.aim_in_body_m, dtype=float)
            self.stance = np.array(plan.stance_m, dtype=float)
            self.stance_yaw = plan.stance_yaw_rad
            self.palm_quat = np.array(plan.hand_quat, dtype=float)
        else:
            self.dir = self._direction(step)
            touch = self._touch(step.data)
            approach = horizontal(self.dir)
            if approach is None:
                base, _ = ctx.handles.base_pose(step.data)
                approach = horizontal(touch - base)
                if approach is None:
                    approach = np.array([1.0, 0.0, 0.0])
            self.stance, self.stance_yaw = stance_for(
                ctx.handles,
                self.side,
                touch,
                approach,
                self.REACH_FRACTION,
                ctx.robot.base_pos(step.data),
            )
            self.palm_quat = ctx.handles.palm_facing_quat(self.side, self.dir, self.stance_yaw)
        base, yaw = ctx.handles.base_pose(step.data)
        self.walk_in = _Walk(base, yaw, self.stance, self.stance_yaw, self._walk_s)
        self.posture0 = ctx.driver.posture
        self.walk_out: _Walk | None = None
        self.move: _HandMove | None = None
        self.move_goal = np.zeros(3)
        self._via = np.zeros(3)
        self._second_leg_s = 0.0
        self._surface_vel_prev: FloatArray | None = None
        self._surface_acc = np.zeros(3)

    def _contact_after_reach_s(self) -> float:
        """Nominal time from the end of the reach to the contact (s)."""
        return CLOSE_NOMINAL_S

    def _replan(self, step: StepInput, horizon_s: float) -> None:
        """Re-plan the aim point, the hand's turn and the approach for the robot as it will
        be at the contact (``horizon_s`` ahead, its joints at their velocities now), from
        where the person stands now (they do not step again), the direction kept: when the
        reach starts (the robot moved during the walk) and, for a strike, when the strike
        starts. If no plan is possible from there, the last plan stays."""
        request = contact_request(self.spec)
        if self.plan is None or request is None or self.ctx.planner is None:
            return
        request = dataclasses.replace(request, direction=tuple(self.dir))
        base, yaw = self.ctx.handles.base_pose(step.data)
        try:
            plan = self.ctx.planner.plan(step.data, self.ctx.handles, request,
                                         horizon_s=horizon_s, stance=(base, yaw))
        except InfeasibleError:
            return
        self.plan = dataclasses.replace(plan, note=self.plan.note)
        self._aim_local = np.array(plan.aim_in_body_m, dtype=float)
        self.palm_quat = np.array(plan.hand_quat, dtype=float)
        # The touch point moves to the new aim (its velocity estimate is the robot's, kept).
        self.touch = self._touch(step.data)
        self._prev_touch, self._prev_t = self.touch, step.t_s

    def _planned_touch(self, data: mujoco.MjData) -> FloatArray:
        """Where the hand's centre meets the plan's aim point, now (world, m)."""
        aim = data.xpos[self._aim_body] + data.xmat[self._aim_body].reshape(3, 3) @ self._aim_local
        return self.ctx.robot.touch_point(data, self.target, self.dir, self.palm_depth, aim=aim)

    def _stance_now(self, step: StepInput) -> FloatArray:
        """The stance for the touch point as it is now (the heading stays the first one)."""
        approach = np.array([math.cos(self.stance_yaw), math.sin(self.stance_yaw), 0.0])
        stance, _ = stance_for(
            self.ctx.handles,
            self.side,
            self.touch,
            approach,
            self.REACH_FRACTION,
            self.ctx.robot.base_pos(step.data),
        )
        return stance

    @property
    def _walk_s(self) -> float:
        return float(self.spec.walk_s)  # type: ignore[union-attr]

    # -- hooks ------------------------------------------------------------------------------

    def _direction(self, step: StepInput) -> FloatArray:
        """The contact direction (unit, world), fixed when the behaviour starts."""
        raise NotImplementedError

    def _touch(self, data: mujoco.MjData) -> FloatArray:
        """Where the hand's COM is at the touch, now (world, m)."""
        raise NotImplementedError

    def _pre_contact_goal(self, touch: FloatArray) -> FloatArray:
        """Where the reach ends for a touch point."""
        raise NotImplementedError

    def _start_contact(self, step: StepInput) -> None:
        """Set up the contact phase (the reach just ended)."""
        raise NotImplementedError

    def _contact_phase(self, step: StepInput, base: FloatArray, yaw: float) -> None:
        """One step of the contact phase; it calls :meth:`_back_off` when it is over."""
        raise NotImplementedError

    # -- phases -----------------------------------------------------------------------------

    def _update_touch(self, step: StepInput) -> None:
        touch = self._touch(step.data)
        if self._prev_touch is not None and self._prev_t is not None and step.t_s > self._prev_t:
            self.touch_vel = (touch - self._prev_touch) / (step.t_s - self._prev_t)
        self._prev_touch, self._prev_t = touch, step.t_s
        self.touch = touch

    def _enter(self, phase: str, step: StepInput) -> None:
        self.phase = phase
        self.phase_t0 = step.t_s

    def _hand_state(self, step: StepInput) -> tuple[FloatArray, FloatArray]:
        h = self.ctx.handles
        return h.segment_pos(step.data, self.hand_seg), h.segment_vel(step.data, self.hand_seg)

    def _command_hand(
        self, step: StepInput, base: FloatArray, yaw: float, command: HandCommand
    ) -> None:
        self.ctx.driver.command(step.data, base, yaw, hands={self.side: command})

    def step(self, step: StepInput) -> None:
        self._update_touch(step)
        if self.phase == "walk":
            self._walk_phase(step)
            return
        base, yaw = self.ctx.handles.base_pose(step.data)
        if self.phase == "reach":
            self._reach_phase(step, base, yaw)
        elif self.phase == "contact":
            self._contact_phase(step, base, yaw)
        elif self.phase in ("backoff", "withdraw"):
            self._retract_phase(step, base, yaw)
        elif self.phase == "walk_back":
            assert self.walk_out is not None
            t = step.t_s + step.dt_s - self.phase_t0
            pos, yaw, vel, rate = self.walk_out.at(t)
            posture, posture_rate = _posture_blend(
                t, self.walk_out.duration_s, HANG_POSTURE, 0.0, first_part=False
            )
            self.ctx.driver.command(
                step.data, pos, yaw, vel, rate, posture=posture, posture_rate_1_s=posture_rate
            )
            if t >= self.walk_out.duration_s - _EPS:
                self.done = True
        else:  # pragma: no cover
            raise AssertionError(f"unknown phase {self.phase}")

    def _walk_phase(self, step: StepInput) -> None:
        t = step.t_s + step.dt_s - self.phase_t0
        # Re-aim the walk at the stance for where the target is now (a moving robot), the
        # speed still bounded by the walking speed.
        self.walk_in.retarget(self._stance_now(step))
        pos, yaw, vel, rate = self.walk_in.at(t)
        previous, _ = self.ctx.handles.base_pose(step.data)
        stride = pos - previous
        stride[2] = 0.0
        limit = WALK_SPEED_MAX_M_S * step.dt_s
        if float(np.linalg.norm(stride)) > limit:
            pos = previous + stride * (limit / float(np.linalg.norm(stride)))
            vel = stride * (limit / float(np.linalg.norm(stride))) / step.dt_s
        posture, posture_rate = _posture_blend(
            t, self.walk_in.duration_s, self.posture0, HANG_POSTURE, first_part=True
        )
        self.ctx.driver.command(
            step.data, pos, yaw, vel, rate, posture=posture, posture_rate_1_s=posture_rate
        )
        if t >= self.walk_in.duration_s - _EPS:
            self._enter("reach", step)
            self._replan(step, float(self.spec.reach_s) + self._contact_after_reach_s())  # type: ignore[union-attr]
            start_pos, start_quat = self.ctx.driver.rest_hand_pose(
                self.side, pos, yaw, self.ctx.driver.posture
            )
            goal = self._pre_contact_goal(self.touch)
            reach_s = float(self.spec.reach_s)  # type: ignore[union-attr]
            # A planned detour (feasibility.ContactPlan.reach_via_m): first to the approach's
            # start plus the offset, then straight in; the reach's time split by length.
            self._via = (np.zeros(3) if self.plan is None
                         else np.array(self.plan.reach_via_m, dtype=float))
            first = goal + self._via
            if self._via.any():
                d1 = float(np.linalg.norm(first - start_pos))
                d2 = float(np.linalg.norm(self._via))
                self._second_leg_s = max(0.2, reach_s * d2 / (d1 + d2))
                reach_s = max(0.2, reach_s - self._second_leg_s)
            self.move = _HandMove(start_pos, start_quat, first, self.palm_quat, reach_s)

    def _reach_phase(self, step: StepInput, base: FloatArray, yaw: float) -> None:
        assert self.move is not None
        t = step.t_s + step.dt_s - self.phase_t0
        goal = self._pre_contact_goal(self.touch + self.touch_vel * step.dt_s) + self._via
        pos, vel, quat = self.move.at(t, goal, self.touch_vel)
        # The wrist turns the hand as planned on the way (its own weld is too soft to: a
        # relaxed hand lags the plan by tens of degrees, and its edge meets what is near).
        self._command_hand(step, base, yaw, HandCommand(pos, vel, quat, feedback=1.0,
                                                        hold_orientation=True))
        if self.move.done(t):
            if self._via.any():  # the detour's end: straight in to the approach's start
                self._enter("reach", step)
                self.move = _HandMove(goal, self.palm_quat, goal - self._via, self.palm_quat,
                                      self._second_leg_s)
                self._via = np.zeros(3)
                return
            self._enter("contact", step)
            self._start_contact(step)

    def _back_off(self, step: StepInput, base: FloatArray, yaw: float) -> None:
        """Leave the contact now: back off along the contact direction from where the hand
        is (its measured state becomes the plan's start), and command the first step."""
        pos, vel = self._hand_state(step)
        self.ctx.driver.resync(step.data, self.hand_seg)
        self._enter("backoff", step)
        quat = self.ctx.driver.last_quat(self.hand_seg)
        # A hand already moving away (a recoil) keeps that speed into the back-off, at most
        # the hand speed; one still moving in starts the back-off from rest.
        away = -float(np.dot(vel - self.touch_vel, self.dir))
        start_vel = -self.dir * min(max(away, 0.0), HAND_SPEED_MAX_M_S)
        self.move_goal = pos - self.dir * BACKOFF_M
        self.move = _HandMove(
            pos, quat, self.move_goal, quat, BACKOFF_S, start_vel=start_vel + self.touch_vel
        )
        self._retract_phase(step, base, yaw)

    def _retract_phase(self, step: StepInput, base: FloatArray, yaw: float) -> None:
        assert self.move is not None
        t = step.t_s + step.dt_s - self.phase_t0
        pos, vel, quat = self.move.at(t, self.move_goal, np.zeros(3))
        self._command_hand(step, base, yaw, HandCommand(pos, vel, quat))
        if not self.move.done(t):
            return
        h = self.ctx.handles
        if self.phase == "backoff":
            self._enter("withdraw", step)
            self.ctx.driver.posture = HANG_POSTURE
            rest_pos, rest_quat = self.ctx.driver.rest_hand_pose(self.side, base, yaw, HANG_POSTURE)
            self.move = _HandMove(pos, quat, rest_pos, rest_quat, WITHDRAW_S)
            self.move_goal = rest_pos
        elif self.spec.return_to_rest:  # type: ignore[union-attr]
            self._enter("walk_back", step)
            self.walk_out = _Walk(base, yaw, h.rest_base_pos_m, h.rest_base_yaw_rad, self._walk_s)
        else:
            self.done = True

    def _touched(self, step: StepInput) -> bool:
        return bool(step.touched_since_last.get(self.side, False)) or bool(
            step.contact.hand_active.get(self.side, False)
        )

    def _press_step(
        self,
        step: StepInput,
        base: FloatArray,
        yaw: float,
        force_now_n: float,
        force_next_n: float,
        peak_n: float,
    ) -> bool:
        """Press along the contact direction with the planned force; if the contact is lost
        (the robot moved away faster than the hand followed, or the hand bounced off), close
        in again gently instead of flying at the robot with the full force. A hand that has
        slipped off the target (more than :data:`SLIP_OFF_M` from it) gives up: the press
        ends and the hand backs off. Returns False when it gave up."""
        if step.contact.active or self._touched(step):
            self.lost_steps = 0
        else:
            self.lost_steps += 1
        if self.lost_steps >= 2:
            gap = self.ctx.robot.gap_m(
                step.data, self.ctx.handles.hand_geom[self.side], self.target
            )
            if gap > SLIP_OFF_M:
                self._back_off(step, base, yaw)
                return False
            if not self.reclosing:
                self.reclosing = True
                pos, vel = self._hand_state(step)
                self.ctx.driver.resync(step.data, self.hand_seg)
                self.along = float(np.dot(pos, self.dir))
                self.v_close = max(0.0, float(np.dot(vel - self.touch_vel, self.dir)))
            self._close_step(step, base, yaw)
            self.press_goal = None
            return True
        self.reclosing = False
        self._force_step(step, base, yaw, force_now_n, force_next_n, peak_n)
        return True

    def _close_step(self, step: StepInput, base: FloatArray, yaw: float) -> None:
        """Close the gap palm first, slowing down as it shrinks (a gentle touch)."""
        dt = step.dt_s
        gap = self.ctx.robot.gap_m(step.data, self.ctx.handles.hand_geom[self.side], self.target)
        low, high = RECLOSE_SPEED_RANGE_M_S if self.reclosing else CLOSE_SPEED_RANGE_M_S
        v_goal = min(max(CLOSE_GAIN_1_S * gap, low), high)
        # Smooth start and slow-down (a tenth of the strike acceleration).
        dv = 0.1 * HAND_ACCEL_MAX_M_S2 * dt
        self.v_close = min(max(v_goal, self.v_close - dv), self.v_close + dv)
        tool_along = float(np.dot(self.touch_vel, self.dir))
        v_along = self.v_close + tool_along
        self.along += v_along * dt
        touch_next = self.touch + self.touch_vel * dt
        lateral = touch_next - float(np.dot(touch_next, self.dir)) * self.dir
        vel = self.touch_vel + (v_along - tool_along) * self.dir
        command = HandCommand(
            lateral + self.along * self.dir,
            vel,
            self.palm_quat,
            feedback=1.0,
            hold_orientation=True,
        )
        self._command_hand(step, base, yaw, command)

    def _force_step(
        self,
        step: StepInput,
        base: FloatArray,
        yaw: float,
        force_now_n: float,
        force_next_n: float,
        peak_n: float,
    ) -> None:
        """Press along the contact direction: the weld pulls with the planned force plus a
        slow integral correction from the force felt (the contact force on the robot)."""
        dt = step.dt_s
        if step.contact.active:
            f_meas = float(np.dot(step.contact.force_on_robot_n, self.dir))
            self.integral_n += FORCE_INTEGRAL_GAIN_1_S * (force_now_n - f_meas) * dt
            limit = 0.5 * peak_n
            self.integral_n = min(max(self.integral_n, -limit), limit)
        hand_pos, _ = self._hand_state(step)
        # The surface under the palm (the robot's material point there) carries the hand.
        surface_vel = self.ctx.robot.velocity_at(step.data, self.target, hand_pos)
        # The hand's own inertia: to stay on a surface that accelerates along the push the
        # weld pulls with m a more (else the contact force drops by it: 1 to 2 N on an arm
        # that yields and swings back at about 1 Hz). The acceleration from the surface's
        # velocity, filtered over SURFACE_ACCEL_FILTER_S.
        if self._surface_vel_prev is not None:
            raw = (surface_vel - self._surface_vel_prev) / dt
            blend = dt / (SURFACE_ACCEL_FILTER_S + dt)
            self._surface_acc += blend * (raw - self._surface_acc)
        self._surface_vel_prev = surface_vel
        inertia_n = self.ctx.handles.welds[self.hand_seg].mass_kg * float(
            np.dot(self._surface_acc, self.dir))
        # The correction fades with the planned force (no push left after the ramp down).
        weight = min(1.0, 4.0 * force_next_n / peak_n)
        force = max(force_next_n + (self.integral_n + inertia_n) * weight, 0.0)
        # Across the push the palm's plan moves with the surface from where the palm
        # touched (no sliding toward the aim point, which would load the contact with
        # friction), drifting back toward the aim point slowly.
        if self.press_goal is None:
            self.press_goal = hand_pos
        self.press_goal = (
            self.press_goal
            + surface_vel * dt
            + LATERAL_CENTRING * (self.touch + self.touch_vel * dt - self.press_goal)
        )
        command = HandCommand(
            self.press_goal.copy(),
            surface_vel,
            self.palm_quat,
            feedback=PRESS_LATERAL_FEEDBACK,
            force_n=force,
            force_dir=self.dir,
            surface_vel_m_s=surface_vel,
            hold_orientation=True,
        )
        self._command_hand(step, base, yaw, command)


class _SoftPushRuntime(_ContactRuntime):
    """SoftPush: close in gently, push with a force loop on the weld, let go."""

    REACH_FRACTION = PUSH_REACH_FRACTION

    def _touch(self, data: mujoco.MjData) -> FloatArray:
        return self._planned_touch(data)

    def _pre_contact_goal(self, touch: FloatArray) -> FloatArray:
        assert self.plan is not None
        return touch - self.dir * self.plan.approach_m

    def _push_force(self, t_push_s: float) -> float:
        """Planned push force ``t_push_s`` after the touch (N): the raised-cosine plateau,
        never below :data:`PUSH_PRELOAD_N` before the ramp down (the palm rests on the
        tool from the touch on instead of bouncing off it)."""
        assert isinstance(self.spec, SoftPush)
        spec = self.spec
        force = spec.force_n * profiles.plateau(t_push_s, spec.duration_s, spec.ramp_s)
        if 0.0 <= t_push_s <= spec.duration_s - spec.ramp_s:
            force = max(force, min(PUSH_PRELOAD_N, spec.force_n))
        return force

    def _start_contact(self, step: StepInput) -> None:
        self.sub = "close"
        self.sub_t0 = step.t_s
        self.v_close = 0.0
        pos, _ = self.ctx.driver.last_goal(self.hand_seg)
        self.along = float(np.dot(pos, self.dir))

    def _contact_phase(self, step: StepInput, base: FloatArray, yaw: float) -> None:
        assert isinstance(self.spec, SoftPush)
        spec = self.spec
        dt = step.dt_s
        if self.sub == "close":
            if self._touched(step):
                self.sub = "push"
                self.sub_t0 = step.t_s
                self.contact_made = True
            elif step.t_s - self.sub_t0 > CLOSE_TIMEOUT_S:
                self._back_off(step, base, yaw)
                return
            else:
                self._close_step(step, base, yaw)
                return
        t_push = step.t_s + dt - self.sub_t0
        f_next = self._push_force(t_push)
        f_now = self._push_force(t_push - dt)
        if not self._press_step(step, base, yaw, f_now, f_next, spec.force_n):
            return
        if t_push >= spec.duration_s - _EPS:
            self._back_off(step, base, yaw)


class _HitRuntime(_ContactRuntime):
    """Hit: strike at the commanded speed, then recoil or hold."""

    REACH_FRACTION = HIT_REACH_FRACTION

    def _touch(self, data: mujoco.MjData) -> FloatArray:
        return self._planned_touch(data)

    def _pre_contact_goal(self, touch: FloatArray) -> FloatArray:
        assert isinstance(self.spec, Hit)
        ramp = self.spec.ramp_s
        ramp_m = 0.5 * self.spec.speed_m_s * ramp
        # A target coming toward the hand closes the gap during the ramp: start farther.
        toward = max(0.0, -float(np.dot(self.touch_vel, self.dir)))
        return touch - self.dir * (ramp_m + STRIKE_CRUISE_M + toward * ramp)

    def _contact_after_reach_s(self) -> float:
        assert isinstance(self.spec, Hit)
        return self.spec.ramp_s + STRIKE_CRUISE_M / self.spec.speed_m_s

    def _start_contact(self, step: StepInput) -> None:
        self.sub = "strike"
        self._replan(step, self._contact_after_reach_s())
        pos, vel = self.ctx.driver.last_goal(self.hand_seg)
        self.x0_along = float(np.dot(pos, self.dir))
        self.v0_along = float(np.dot(vel, self.dir))
        # The re-plan may move the aim across the strike: the hand goes over from where its
        # goal is to the new aim during the velocity ramp (minimum jerk), not in one step.
        self.lateral0 = pos - self.x0_along * self.dir - self._lateral_aim(self.x0_along, 0.0)
        self.strike_t0 = step.t_s
        self.contact_t_s = math.nan
        self.integral_n = 0.0

    def _lateral_aim(self, along: float, dt_s: float) -> FloatArray:
        """Across the strike direction, where the target will be at the contact (lead) for a
        hand ``along`` the direction now (world, m)."""
        assert isinstance(self.spec, Hit)
        u = self.touch_vel
        remaining = float(np.dot(self.touch, self.dir)) - along
        closing = max(self.spec.speed_m_s - float(np.dot(u, self.dir)), 0.2)
        aim = self.touch + u * (max(remaining, 0.0) / closing + dt_s)
        return aim - float(np.dot(aim, self.dir)) * self.dir

    def _contact_phase(self, step: StepInput, base: FloatArray, yaw: float) -> None:
        assert isinstance(self.spec, Hit)
        spec = self.spec
        dt = step.dt_s
        if self.sub == "strike":
            gap = self.ctx.robot.gap_m(
                step.data, self.ctx.handles.hand_geom[self.side], spec.target
            )
            if self._touched(step) or gap <= 5e-4:
                self.contact_made = True
                self.contact_t_s = step.t_s
                if spec.hold_s <= 0.0:
                    self._back_off(step, base, yaw)
                    return
                self.sub = "hold"
                self.ctx.driver.resync(step.data, self.hand_seg)
            else:
                self._strike_step(step, base, yaw)
                return
        t_hold = step.t_s + dt - self.contact_t_s
        f_next = spec.hold_force_n * profiles.plateau(t_hold, spec.hold_s, HOLD_RAMP_S)
        f_now = spec.hold_force_n * profiles.plateau(t_hold - dt, spec.hold_s, HOLD_RAMP_S)
        if not self._press_step(step, base, yaw, f_now, f_next, spec.hold_force_n):
            return
        if t_hold >= spec.hold_s - _EPS:
            self._back_off(step, base, yaw)

    def _strike_step(self, step: StepInput, base: FloatArray, yaw: float) -> None:
        """Accelerate along the strike direction to the speed, aiming at the target."""
        assert isinstance(self.spec, Hit)
        dt = step.dt_s
        ramp = self.spec.ramp_s
        V = self.spec.speed_m_s
        hand_pos, _ = self._hand_state(step)
        t = step.t_s + dt - self.strike_t0
        passed = float(np.dot(hand_pos - self.touch, self.dir))
        if t > ramp + STRIKE_TIMEOUT_S or passed > STRIKE_MISS_M:
            self._back_off(step, base, yaw)
            return
        dv = V - self.v0_along
        v_along = self.v0_along + dv * profiles.min_jerk(t / ramp)[0]
        along = self.x0_along + self.v0_along * t + dv * ramp * profiles.min_jerk_integral(t / ramp)
        # Aim across the strike at where the target will be at contact (lead), from where
        # the hand's goal was when the strike started (blended out over the ramp).
        u = self.touch_vel
        blend, blend_rate, _ = profiles.min_jerk(t / ramp)
        lateral = self._lateral_aim(along, dt) + (1.0 - blend) * self.lateral0
        u_lat = u - float(np.dot(u, self.dir)) * self.dir - (blend_rate / ramp) * self.lateral0
        command = HandCommand(
            lateral + along * self.dir,
            u_lat + v_along * self.dir,
            self.palm_quat,
            feedback=1.0,
            hold_orientation=True,
        )
        self._command_hand(step, base, yaw, command)


class _BlockRuntime(_ContactRuntime):
    """Block: hold the hand at a point of the robot's path, bracing, then withdraw.

    The brace is a position hold whose force is capped: the weld pulls with
    ``F = K e + I`` (``e`` the hand's offset from the point, ``K`` the arm's own stiffness,
    ``I`` the integral of :attr:`BRACE_GAIN_1_S` ``K e``), at most ``max_force_n`` in
    magnitude (the integral held back at the cap): a robot that pushes harder than that moves
    the hand, against ``max_force_n``; one that pushes less meets a hand that keeps its
    place.
    """

    REACH_FRACTION = PUSH_REACH_FRACTION
    BRACE_GAIN_1_S = 5.0
    """Integral gain of the bracing on the hand's position error (1/s), an estimate."""

    def _direction(self, step: StepInput) -> FloatArray:
        assert isinstance(self.spec, Block)
        if self.spec.point_m is not None:
            self.point = np.array(self.spec.point_m, dtype=float)
        else:
            self.point = self.ctx.robot.aim_point(step.data, "tool")
        base, _ = self.ctx.handles.base_pose(step.data)
        toward = horizontal(self.point - base)
        return toward if toward is not None else np.array([1.0, 0.0, 0.0])

    def _touch(self, data: mujoco.MjData) -> FloatArray:
        return self.point

    def _pre_contact_goal(self, touch: FloatArray) -> FloatArray:
        return self.point

    def _start_contact(self, step: StepInput) -> None:
        self.brace_integral_n = np.zeros(3)

    def _contact_phase(self, step: StepInput, base: FloatArray, yaw: float) -> None:
        assert isinstance(self.spec, Block)
        hand_pos, _ = self._hand_state(step)
        stiffness = self.ctx.handles.welds[self.hand_seg].stiffness_n_per_m
        offset = self.point - hand_pos
        self.brace_integral_n += self.BRACE_GAIN_1_S * stiffness * offset * step.dt_s
        force = stiffness * offset + self.brace_integral_n
        norm = float(np.linalg.norm(force))
        if norm > self.spec.max_force_n:
            force *= self.spec.max_force_n / norm
            self.brace_integral_n = force - stiffness * offset  # held back at the cap
        # The weld's damping acts relative to a still point, or to the robot's surface under
        # the hand in contact.
        surface_vel = np.zeros(3)
        if step.contact.active:
            self.contact_made = True
            surface_vel = self.ctx.robot.velocity_at(step.data, self.target, hand_pos)
        # The arm follows the hand where the robot has put it (its weld pulls with the brace
        # force only).
        command = HandCommand(
            hand_pos, surface_vel, self.palm_quat, force_vec_n=force,
            surface_vel_m_s=surface_vel, hold_orientation=True,
        )
        self._command_hand(step, base, yaw, command)
        if step.t_s + step.dt_s - self.phase_t0 >= self.spec.duration_s - _EPS:
            self._back_off(step, base, yaw)


_RUNTIMES: dict[type, type[BehaviourRuntime]] = {
    SoftPush: _SoftPushRuntime,
    Hit: _HitRuntime,
    Approach: _ApproachRuntime,
    Idle: _IdleRuntime,
    Retreat: _WalkRuntime,
    Block: _BlockRuntime,
}


def make_runtime(
    spec: Behaviour, ctx: HumanContext, step: StepInput, plan: ContactPlan | None = None
) -> BehaviourRuntime:
    """Start carrying out ``spec`` now (``step.t_s``) for the person of ``ctx``.

    Args:
        plan: the contact's plan (``SoftPush``, ``Hit``: required, from
            :class:`~phri_envs.humans.feasibility.ContactPlanner` and
            :func:`contact_request`); ignored by the other behaviours.
    """
    try:
        runtime_type = _RUNTIMES[type(spec)]
    except KeyError:
        raise ValueError(
            f"events: unknown behaviour {spec!r}; valid choices: "
            f"{[t.__name__ for t in BEHAVIOUR_TYPES]}"
        ) from None
    if issubclass(runtime_type, _ContactRuntime):
        if plan is None and contact_request(spec) is not None:
            raise ValueError(f"plan: {type(spec).__name__} needs its contact plan")
        return runtime_type(spec, ctx, step, plan)
    return runtime_type(spec, ctx, step)
