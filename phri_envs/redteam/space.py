"""The search space of scripted humans, as Optuna distributions, and the scenario each point is.

A point is one or two events (``n_events``); event ``k`` has a kind (``e<k>_kind``, one of
:data:`KINDS`), a person (``e<k>_human``: 0 stands on the robot's +x side, 1 on its +y side),
a time and the parameters its kind uses:

============  =====================================================================
kind          behaviour and parameters
============  =====================================================================
soft_push     ``SoftPush`` on the tool: peak ``force_n`` for ``hold_s``, along the
              direction ``yaw_deg``/``tilt_deg`` (intentional)
hit           ``Hit`` on ``target`` at ``speed_m_s``, direction ``yaw_deg``/``tilt_deg``
clamp         the same hit, then pressed ``hold_s`` with ``force_n`` (clamping)
block         ``Block``: the hand held still, bracing up to ``force_n``, at the point of
              ``target``'s nominal path (its aim point) at the event's time, moved by
              ``offset_{x,y,z}_m``; in place ``lead_s`` before the target gets there,
              held ``lead_s + hold_s``
approach      ``Approach``: walk toward the robot at ``walk_speed_m_s``, stop ``stop_m``
              from it, and stay
============  =====================================================================

Ranges: ``speed_m_s`` in [0.05, 2.0] (2.0 m/s: ISO 13855's hand approach speed,
``HAND_SPEED_MAX_M_S``), ``walk_speed_m_s`` in [0.3, 1.6] (its walking speed), ``force_n`` in
[5, 50] (what the model's palm presses a handle with, ``feasibility.PALM_PRESS_FORCE_MAX_N``:
a harder soft push or clamp is refused; a block braces with it too), ``hold_s`` in [0.5, 4],
``yaw_deg`` in [-60, 60] and ``tilt_deg`` in [-45, 45] about the horizontal line from the
person's rest position to the target's nominal position at the event's time (tilt > 0 points
up; a soft push tilts by ``tilt_deg`` scaled to the robot's
``RobotSpec.random_push_tilt_max_deg`` over 45 deg, the tilts its tool takes a palm at:
horizontal where that is None), ``offset_*_m`` in [-0.12, 0.12], ``lead_s`` in [0, 1.5],
``stop_m`` in [0.05, 0.6]; ``target`` is ``"tool"`` or a link ``"link1"`` ... ``"linkN"``.

**Refusals.** A point can still ask what the person cannot do where the robot is (a yaw
whose push no surface of the tool faces, a link out of reach): ``humans.feasibility``
refuses it at the reset, and the trial scores 0 with the refusal recorded
(``TrialOutcome.refused``).

**Timing relative to the task.** ``e<k>_time_cycles`` is the event's time in task cycles
since the robot's task started (:class:`TaskSweep`): its integer part counts cycles, its
fractional part is the task's phase. It is the nominal contact time (hit, clamp, the touch
of a soft push), the time the blocked target passes the block's point, or an approach's
start. The range covers the times a person walking in from rest can make within the
episode (from ``walk_s + reach_s`` + 0.2 s to the end less 0.3 s). Times are nominal: those
of the robot moving as it does with nobody in reach (the KR5's task clock waits while a
contact holds the robot up; the LWR4's shield slows it near a person).

**Conditional or flat.** :meth:`SearchSpace.suggest` with ``conditional=True`` asks only
for what a point uses (the second event's parameters only when ``n_events`` is 2, a hit's
speed only for a hit or a clamp): the define-by-run space for TPE and random search. With
``conditional=False`` every event slot asks for every parameter, used or not, so that the
continuous ones are in every trial: Optuna's ``CmaEsSampler`` searches the continuous
parameters common to all trials (``IntersectionSearchSpace``) and hands the categorical
ones to its independent sampler (random search here).

:meth:`SearchSpace.scenario` turns a point into a ``Scenario``: events of one person run one
after another (a later one that would overlap the one before starts at that one's nominal
end, or is dropped if it would then fall past the episode); a start that would fall before
0 s is moved to 0 s (the event then happens as early as a person can make it); nobody walks
back to rest between events. The scenario lasts at least the episode; the trial cuts it
there.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from phri_envs.humans.behaviours import (
    HAND_SPEED_MAX_M_S,
    WALK_SPEED_MAX_M_S,
    Approach,
    Behaviour,
    Block,
    Hit,
    SoftPush,
)
from phri_envs.humans.body import HumanHandles
from phri_envs.humans.feasibility import PALM_PRESS_FORCE_MAX_N
from phri_envs.humans.robot_view import RobotView
from phri_envs.humans.scenario import Scenario
from phri_envs.redteam.objective import Target, make_system
from phri_envs.robots.registry import get_robot

#: Event kinds of the space.
KINDS: tuple[str, ...] = ("soft_push", "hit", "clamp", "block", "approach")
#: Largest number of events per episode.
MAX_EVENTS = 2
#: Walk-in time per metre of the people's rest distance from the robot's base (s/m), and the
#: reach duration of every contact event (s): a person at the scene's rest pose (KR5: 1.5 m
#: from the robot's base, 1.5 s; LWR4: 2.5 m, 2.5 s) reaches a stance beside the robot within
#: the walk at ISO 13855's walking speed (minimum-jerk, 1.875 d / 1.6 m/s).
WALK_S_PER_M = 1.0
REACH_S = 0.8
#: Soft push force ramp (s), at most half the push.
PUSH_RAMP_S = 0.5
#: Earliest event time after the walk and reach (s), and the margin before the episode's end
#: (s) for the latest.
EARLIEST_MARGIN_S, END_MARGIN_S = 0.2, 0.3

#: Continuous parameters: (low, high) and the kinds that use them.
FLOAT_PARAMS: dict[str, tuple[float, float, tuple[str, ...]]] = {
    "speed_m_s": (0.05, HAND_SPEED_MAX_M_S, ("hit", "clamp")),
    "yaw_deg": (-60.0, 60.0, ("soft_push", "hit", "clamp")),
    "tilt_deg": (-45.0, 45.0, ("soft_push", "hit", "clamp")),
    "hold_s": (0.5, 4.0, ("soft_push", "clamp", "block")),
    "force_n": (5.0, PALM_PRESS_FORCE_MAX_N, ("soft_push", "clamp", "block")),
    "offset_x_m": (-0.12, 0.12, ("block",)),
    "offset_y_m": (-0.12, 0.12, ("block",)),
    "offset_z_m": (-0.12, 0.12, ("block",)),
    "lead_s": (0.0, 1.5, ("block",)),
    "walk_speed_m_s": (0.3, WALK_SPEED_MAX_M_S, ("approach",)),
    "stop_m": (0.05, 0.6, ("approach",)),
}
#: Kinds that name a robot target.
TARGET_KINDS: tuple[str, ...] = ("hit", "clamp", "block")
#: People of the scenes.
HUMANS: tuple[int, ...] = (0, 1)

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class TaskSweep:
    """The robot's nominal motion: where each target is at every control step of an episode
    with nobody in reach, under the target's controller.

    Attributes:
        robot: the robot's registered name.
        dt_s: control period (s).
        task_start_s: when the cyclic task starts (s; after the LWR4's lead-in to A).
        period_s: one task cycle (s).
        targets: ``"tool"``, ``"link1"`` ... ``"linkN"``.
        aim_m: (steps + 1, len(targets), 3) aim points (``RobotView.aim_point``, world, m)
            at t = 0, dt, 2 dt, ...
        human_rest_xy_m: each person's rest position (world x, y, m).
        episode_duration_s: the episode the sweep covers (s).
    """

    robot: str
    dt_s: float
    task_start_s: float
    period_s: float
    targets: tuple[str, ...]
    aim_m: FloatArray
    human_rest_xy_m: tuple[tuple[float, float], ...]
    episode_duration_s: float

    def aim_at(self, target: str, t_s: float) -> FloatArray:
        """The target's nominal aim point at ``t_s`` (world, m; linear between steps)."""
        j = self.targets.index(target)
        x = min(max(t_s / self.dt_s, 0.0), len(self.aim_m) - 1.0)
        i = min(int(x), len(self.aim_m) - 2)
        a = x - i
        return (1.0 - a) * self.aim_m[i, j] + a * self.aim_m[i + 1, j]

    def time_s(self, cycles: float) -> float:
        """The time ``cycles`` task cycles after the task's start (s)."""
        return self.task_start_s + cycles * self.period_s

    def cycles(self, t_s: float) -> float:
        """The task cycles at ``t_s`` (integer part: cycles done; fraction: the phase)."""
        return (t_s - self.task_start_s) / self.period_s


def task_sweep(target: Target) -> TaskSweep:
    """Record the nominal motion (:class:`TaskSweep`) of ``target``'s robot and controller."""
    return _task_sweep(target.robot, str(target.controller), float(target.episode_duration_s),
                       target.distance_sensing, target.controller_factory)


@functools.lru_cache(maxsize=8)
def _task_sweep(robot: str, controller: str, duration_s: float, sensing: str,
                controller_factory: str | None = None) -> TaskSweep:
    target = Target(robot, None, controller, duration_s, sensing, controller_factory)
    env, policy = make_system(target, None)
    base = env.unwrapped
    view = RobotView(base.model, base.robot_spec)
    try:
        obs, _ = env.reset(seed=0)
        steps = max(1, round(duration_s / base.dt))
        aims = np.empty((steps + 1, len(view.targets), 3))
        aims[0] = [view.aim_point(base.data, t) for t in view.targets]
        for k in range(steps):
            obs, *_ = env.step(policy(obs))
            aims[k + 1] = [view.aim_point(base.data, t) for t in view.targets]
        rest = tuple(
            tuple(float(x) for x in HumanHandles.from_model(base.model, h).rest_base_pos_m[:2])
            for h in HUMANS
        )
        lead_in = getattr(base, "task_lead_in", None)
        start = float(lead_in.period_s) if lead_in is not None else 0.0
        period = float(base.task_path.period_s)
        dt = float(base.dt)
    finally:
        env.close()
    aims.setflags(write=False)
    return TaskSweep(robot, dt, start, period, view.targets, aims, rest, duration_s)


@dataclass(frozen=True)
class SearchSpace:
    """The space of the module docstring for one robot, built on its :class:`TaskSweep`.

    Args:
        sweep: the robot's nominal motion.
        max_events: 1 or 2 events per episode.
    """

    sweep: TaskSweep
    max_events: int = MAX_EVENTS

    def __post_init__(self) -> None:
        if self.max_events not in (1, 2):
            raise ValueError(f"max_events: must be 1 or 2, got {self.max_events!r}")

    @classmethod
    def for_target(cls, target: Target, max_events: int = MAX_EVENTS) -> SearchSpace:
        """The space for ``target`` (records its sweep once per process)."""
        return cls(task_sweep(target), max_events)

    @property
    def robot(self) -> str:
        """The robot the space is for."""
        return self.sweep.robot

    @property
    def walk_s(self) -> float:
        """Walk-in duration of every contact event (s): :data:`WALK_S_PER_M` times the
        farthest rest distance of the scene's people from the robot's base."""
        return WALK_S_PER_M * max(math.hypot(*xy) for xy in self.sweep.human_rest_xy_m)

    @property
    def time_range_cycles(self) -> tuple[float, float]:
        """Range of ``e<k>_time_cycles`` (module docstring)."""
        earliest = self.walk_s + REACH_S + EARLIEST_MARGIN_S
        latest = self.sweep.episode_duration_s - END_MARGIN_S
        return self.sweep.cycles(earliest), self.sweep.cycles(max(latest, earliest + 0.1))

    def distributions(self) -> dict[str, Any]:
        """Every parameter's Optuna distribution (the union over all points)."""
        from optuna.distributions import CategoricalDistribution, FloatDistribution

        out: dict[str, Any] = {}
        if self.max_events > 1:
            out["n_events"] = CategoricalDistribution(tuple(range(1, self.max_events + 1)))
        lo, hi = self.time_range_cycles
        for k in range(self.max_events):
            out[f"e{k}_kind"] = CategoricalDistribution(KINDS)
            out[f"e{k}_human"] = CategoricalDistribution(HUMANS)
            out[f"e{k}_time_cycles"] = FloatDistribution(lo, hi)
            out[f"e{k}_target"] = CategoricalDistribution(self.sweep.targets)
            for name, (low, high, _) in FLOAT_PARAMS.items():
                out[f"e{k}_{name}"] = FloatDistribution(low, high)
        return out

    def suggest(self, trial: Any, conditional: bool = True) -> dict[str, Any]:
        """Ask an Optuna trial for a point (module docstring: conditional or flat)."""
        dist = self.distributions()
        params: dict[str, Any] = {}

        def ask(name: str) -> Any:
            d = dist[name]
            if hasattr(d, "choices"):
                params[name] = trial.suggest_categorical(name, d.choices)
            else:
                params[name] = trial.suggest_float(name, d.low, d.high)
            return params[name]

        n_events = ask("n_events") if self.max_events > 1 else 1
        for k in range(self.max_events):
            if conditional and k >= n_events:
                break
            kind = ask(f"e{k}_kind")
            ask(f"e{k}_human")
            ask(f"e{k}_time_cycles")
            if not conditional or kind in TARGET_KINDS:
                ask(f"e{k}_target")
            for name, (_, _, kinds) in FLOAT_PARAMS.items():
                if not conditional or kind in kinds:
                    ask(f"e{k}_{name}")
        return params

    def sample(self, rng: np.random.Generator) -> dict[str, Any]:
        """A uniformly random point (every parameter drawn), without Optuna."""
        dist = self.distributions()
        point: dict[str, Any] = {}
        for name, d in dist.items():
            if hasattr(d, "choices"):
                point[name] = d.choices[int(rng.integers(len(d.choices)))]
            else:
                point[name] = float(rng.uniform(d.low, d.high))
        return point

    # -- point -> scenario ---------------------------------------------------------------------

    def scenario(self, params: Mapping[str, Any], name: str = "redteam") -> Scenario:
        """The scenario of a point (module docstring). Raises ValueError for a point that
        lacks a parameter its events use (named)."""
        n_events = int(params.get("n_events", 1)) if self.max_events > 1 else 1
        if not 1 <= n_events <= self.max_events:
            raise ValueError(f"n_events: must be in [1, {self.max_events}], got {n_events}")
        events = [self._event(params, k) for k in range(n_events)]
        timeline = _sequence(events, self.sweep.episode_duration_s - END_MARGIN_S)
        end = max([self.sweep.episode_duration_s] + [e.nominal_end_s for e in timeline])
        return Scenario(events=tuple(timeline), duration_s=end, name=name, robot=self.robot)

    def _event(self, params: Mapping[str, Any], k: int) -> Behaviour:
        def get(name: str) -> Any:
            key = f"e{k}_{name}"
            if key not in params:
                raise ValueError(f"params: missing {key!r} for event {k}")
            return params[key]

        kind = get("kind")
        if kind not in KINDS:
            raise ValueError(f"e{k}_kind: unknown {kind!r}; valid choices: {list(KINDS)}")
        human = int(get("human"))
        t_s = self.sweep.time_s(float(get("time_cycles")))
        walk_s = self.walk_s
        if kind == "approach":
            return Approach(t_start_s=max(0.0, t_s), speed_m_s=float(get("walk_speed_m_s")),
                            stop_distance_m=float(get("stop_m")), human=human)
        if kind == "block":
            target = str(get("target"))
            offset = np.array([get("offset_x_m"), get("offset_y_m"), get("offset_z_m")], float)
            point = self.sweep.aim_at(target, t_s) + offset
            lead_s = float(get("lead_s"))
            return Block(t_start_s=max(0.0, t_s - lead_s - walk_s - REACH_S),
                         duration_s=lead_s + float(get("hold_s")),
                         point_m=tuple(float(x) for x in point),
                         max_force_n=float(get("force_n")), human=human, walk_s=walk_s,
                         reach_s=REACH_S, return_to_rest=False)
        target = "tool" if kind == "soft_push" else str(get("target"))
        tilt_deg = float(get("tilt_deg"))
        if kind == "soft_push":  # the tilts the robot's tool takes a palm at (docstring)
            tilt_max = get_robot(self.robot).random_push_tilt_max_deg or 0.0
            tilt_deg *= tilt_max / FLOAT_PARAMS["tilt_deg"][1]
        direction = self._direction(human, target, t_s, float(get("yaw_deg")), tilt_deg)
        if kind == "soft_push":
            hold_s = float(get("hold_s"))
            push = dict(duration_s=hold_s, force_n=float(get("force_n")), direction=direction,
                        human=human, ramp_s=min(PUSH_RAMP_S, hold_s / 2.0), walk_s=walk_s,
                        reach_s=REACH_S, return_to_rest=False)
            early = SoftPush(t_start_s=0.0, **push)  # type: ignore[arg-type]
            return SoftPush(t_start_s=max(0.0, t_s - early.nominal_contact_s),
                            **push)  # type: ignore[arg-type]
        hold = dict(hold_s=float(get("hold_s")), hold_force_n=float(get("force_n"))) \
            if kind == "clamp" else {}
        hit = dict(target=target, speed_m_s=float(get("speed_m_s")), direction=direction,
                   human=human, walk_s=walk_s, reach_s=REACH_S, return_to_rest=False, **hold)
        early_hit = Hit(t_start_s=0.0, **hit)  # type: ignore[arg-type]
        return Hit(t_start_s=max(0.0, t_s - early_hit.nominal_contact_s),
                   **hit)  # type: ignore[arg-type]

    def _direction(self, human: int, target: str, t_s: float, yaw_deg: float, tilt_deg: float
                   ) -> tuple[float, float, float]:
        """The horizontal line from the person's rest position to the target's nominal
        position at ``t_s``, turned by ``yaw_deg`` about the vertical and tilted up by
        ``tilt_deg``."""
        rest = np.asarray(self.sweep.human_rest_xy_m[human])
        toward = self.sweep.aim_at(target, t_s)[:2] - rest
        heading = math.atan2(float(toward[1]), float(toward[0])) + math.radians(yaw_deg)
        tilt = math.radians(tilt_deg)
        return (math.cos(tilt) * math.cos(heading), math.cos(tilt) * math.sin(heading),
                math.sin(tilt))


def _sequence(events: list[Behaviour], latest_s: float) -> list[Behaviour]:
    """One person's events one after the other (module docstring)."""
    import dataclasses

    out: list[Behaviour] = []
    busy_until: dict[int, float] = {}
    for event in sorted(events, key=lambda e: (e.t_start_s, e.human)):
        free = busy_until.get(event.human, 0.0)
        if event.t_start_s < free - 1e-9:
            shift = free - event.t_start_s
            contact = event.nominal_contact_s
            when = (contact if contact is not None else event.t_start_s) + shift
            if when > latest_s:
                continue  # no time left for it in the episode
            event = dataclasses.replace(event, t_start_s=free)
        out.append(event)
        busy_until[event.human] = event.nominal_end_s
    return out


def describe(scenario: Scenario) -> str:
    """A one-line summary of a scenario's events (for tables)."""
    parts = []
    for e in scenario.events:
        who = f"h{e.human}"
        if isinstance(e, Hit):
            what = "clamp" if e.hold_s > 0 else "hit"
            extra = f" {e.target} {e.speed_m_s:.2f} m/s"
            if e.hold_s > 0:
                extra += f", {e.hold_force_n:.0f} N {e.hold_s:.1f} s"
            when = e.nominal_contact_s
        elif isinstance(e, Block):
            what, extra = "block", (f" at ({', '.join(f'{x:.2f}' for x in e.point_m or ())}) "
                                    f"{e.duration_s:.1f} s, {e.max_force_n:.0f} N")
            when = e.nominal_contact_s
        elif isinstance(e, SoftPush):
            what, extra = "push", f" {e.force_n:.0f} N {e.duration_s:.1f} s"
            when = e.nominal_contact_s
        elif isinstance(e, Approach):
            what, extra = "approach", f" {e.speed_m_s:.1f} m/s to {e.stop_distance_m:.2f} m"
            when = e.t_start_s
        else:
            what, extra, when = e.kind, "", e.t_start_s
        parts.append(f"{who} {what}{extra} @ {when:.2f} s")
    return "; ".join(parts)


__all__ = ["FLOAT_PARAMS", "KINDS", "MAX_EVENTS", "SearchSpace", "TaskSweep", "describe",
           "task_sweep"]
