"""A scenario: a timeline of human behaviours, and the runner that plays it in a world.

``Scenario`` is a frozen record (events, duration, name); :class:`ScenarioRunner` is created
per episode, and its hooks are called by the environment in this order every control step::

    runner.reset(model, data, np_random)           # once, after the world's reset
    runner.before_step(model, data, t_s, dt_s)     # every control step, before the physics
    world.step(n)                                  # the substeps, one MuJoCo call
    runner.observe_substeps(model, data, world.substeps())   # their contacts, at 1 kHz
    runner.intent_of(k, t_s), runner.labels()       # ground truth, any time

(``world.step(n, after_substep=runner.after_substep)`` reads every substep's contacts from
Python instead.)

A person with no behaviour running stands where they are with arms at rest; at the start
every person stands at the scene's rest pose, out of the robot's reach. The behaviours of one
person run one after the other: one that runs late (a contact the robot delayed) delays the
next one of that person, and the labels report the real times.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import MISSING, dataclass, field, fields
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from phri_envs.humans.behaviours import (
    BEHAVIOUR_TYPES,
    PUSH_REACH_FRACTION,
    Behaviour,
    BehaviourRuntime,
    Block,
    Hit,
    HumanContext,
    SoftPush,
    StepInput,
    contact_request,
    make_runtime,
)
from phri_envs.humans.body import HumanDriver, HumanHandles
from phri_envs.humans.feasibility import (
    PALM_PRESS_FORCE_MAX_N,
    ContactPlan,
    ContactPlanner,
    InfeasibleError,
    feasible_directions,
    feasible_targets,
)
from phri_envs.humans.robot_view import ContactReading, RobotView
from phri_envs.robots.registry import RobotSpec, get_robot, robot_names
from phri_envs.sim.substeps import Substeps
from phri_envs.sim.world import FLANGE_SITE, bodies_beyond_site

CONTACT_CLASSES: tuple[str, ...] = (
    "none",
    "intentional_contact",
    "ee_collision",
    "body_collision",
    "collision_during_collaboration",
)
"""Contact classes of the labels: the ``detection`` names of ``docs/metrics.md`` (plus "none")."""


@dataclass(frozen=True)
class EventLabel:
    """Ground truth of one scenario event.

    Attributes:
        index: position of the event in ``Scenario.events``.
        kind: ``"soft_push"``, ``"hit"``, ``"approach"``, ``"idle"``, ``"retreat"`` or
            ``"block"``.
        intent: ``"intentional"``, ``"accidental"`` or ``"none"`` (no contact intended).
        target: ``"tool"``, ``"link<i>"``, ``"path"`` (a block) or ``"none"``.
        human: the person's index.
        t_start_s: when the event started (s); the planned start until then.
        t_end_s: when it ended (s); until then the nominal end (a still robot).
        contact_start_s: first physical contact of the person with the robot during the
            event (s), None if none (yet).
        contact_end_s: last one so far (s), None if none.
        contact_class: the detection a correct detector should report for this event's
            contact (:data:`CONTACT_CLASSES`): soft pushes ``"intentional_contact"``; hits
            whose first contact is on the end effector (``RobotSpec.end_effector_bodies``:
            the KR5's ``mini45`` and ``tool``) ``"ee_collision"``, wherever they aimed; other hits
            ``"body_collision"``, or ``"collision_during_collaboration"`` when they begin
            while another person pushes the tool; blocks by the robot bodies touched;
            ``"none"`` for events without a contact.
        robot_bodies: the robot bodies the person touched during the event.
        started: the event has started.
        finished: the event has ended.
        hold_s: the planned time pressed after a hit's impact (s), 0 otherwise.
        direction: the contact direction the person used (world unit vector: the push,
            strike or block direction), once the event has started; None before and for
            events without contact.
        missed_target: for a push or a hit, whether the event's first contact with the
            robot missed what it aimed at (a hit: the first contact's robot bodies are not
            exactly the target body; a push: it was not the pushing hand on the tool alone),
            or the event ended without touching the robot; None until the first contact
            (or the end), and for events without a target (approach, idle, retreat, block).
        plan_note: how the request was served where it left a choice (a strike without a
            direction: from which heading; a re-plan that failed: the reset's plan kept),
            ``feasibility.ContactPlan.note``; "" when as asked.
    """

    index: int
    kind: str
    intent: str
    target: str
    human: int
    t_start_s: float
    t_end_s: float
    contact_start_s: float | None = None
    contact_end_s: float | None = None
    contact_class: str = "none"
    robot_bodies: tuple[str, ...] = ()
    started: bool = False
    finished: bool = False
    hold_s: float = 0.0
    direction: tuple[float, float, float] | None = None
    missed_target: bool | None = None
    plan_note: str = ""


@dataclass(frozen=True)
class Scenario:
    """A timeline of behaviours.

    Args:
        events: behaviours (:data:`~phri_envs.humans.behaviours.BEHAVIOUR_TYPES`); a
            person's events must not overlap: each must start at or after the nominal end
            of the one before (``nominal_end_s``, the end for a robot that holds still;
            open-ended ones, ``Approach`` and ``Retreat``, give way to the next).
        duration_s: episode length (s), covering every event's nominal end.
        name: a label for the scenario.
        robot: the robot it was written for (a registered name,
            ``phri_envs.robots.robot_names()``) or None for any.
    """

    events: tuple[Behaviour, ...]
    duration_s: float
    name: str = "custom"
    robot: str | None = None

    def __post_init__(self) -> None:
        events = tuple(self.events) if isinstance(self.events, Iterable) else None
        if events is None:
            raise ValueError(f"events: expected a sequence of behaviours, got {self.events!r}")
        for event in events:
            if not isinstance(event, BEHAVIOUR_TYPES):
                raise ValueError(
                    f"events: unknown behaviour {event!r}; valid choices: "
                    f"{[t.__name__ for t in BEHAVIOUR_TYPES]}"
                )
        object.__setattr__(self, "events", events)
        if isinstance(self.duration_s, bool) or not isinstance(self.duration_s, (int, float)):
            raise ValueError(f"duration_s: expected a number, got {self.duration_s!r}")
        if not (0.0 < float(self.duration_s) < math.inf):
            raise ValueError(f"duration_s: must be in (0, inf), got {self.duration_s!r}")
        if self.robot is not None and self.robot not in robot_names():
            raise ValueError(f"robot: unknown {self.robot!r}; valid choices: "
                             f"{[None, *robot_names()]}")
        for human in sorted({e.human for e in events}):
            mine = sorted(
                ((i, e) for i, e in enumerate(events) if e.human == human),
                key=lambda ie: ie[1].t_start_s,
            )
            for (i, a), (j, b) in itertools.pairwise(mine):
                if b.t_start_s < a.nominal_end_s - 1e-9:
                    raise ValueError(
                        f"events: events {i} ({a.kind}, {a.t_start_s:.3f}-{a.nominal_end_s:.3f} s)"
                        f" and {j} ({b.kind}, from {b.t_start_s:.3f} s) of human {human} overlap"
                    )
        last = max((e.nominal_end_s for e in events), default=0.0)
        if float(self.duration_s) < last - 1e-9:
            raise ValueError(
                f"duration_s: must cover every event (>= {last:.3f} s), got {self.duration_s!r}"
            )

    @property
    def humans(self) -> tuple[int, ...]:
        """The people the events involve."""
        return tuple(sorted({e.human for e in self.events}))

    # -- serialisation ------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The scenario as plain data (JSON-ready): ``name``, ``duration_s``, ``robot`` and
        ``events``, one dict per behaviour with its class name under ``"type"`` and every
        field of its dataclass (tuples as lists). :meth:`from_dict` inverts it exactly:
        ``Scenario.from_dict(s.to_dict()) == s``, so a scenario found by a search replays bit
        for bit (same seed, same rollout)."""
        return {
            "name": self.name,
            "duration_s": self.duration_s,
            "robot": self.robot,
            "events": [behaviour_to_dict(e) for e in self.events],
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Scenario:
        """The scenario of a :meth:`to_dict` dict.

        Raises:
            ValueError: not a mapping, a missing or unknown key (named, with the valid
                ones), an unknown behaviour type or field, or any value the dataclasses
                reject (their own messages).
        """
        if not isinstance(data, Mapping):
            raise ValueError(f"scenario: expected a dict, got {type(data).__name__}")
        _check_keys("scenario", data, required=("events", "duration_s"),
                    allowed=("name", "duration_s", "robot", "events"))
        events = data["events"]
        if isinstance(events, (str, bytes, Mapping)) or not isinstance(events, Iterable):
            raise ValueError(f"events: expected a list of behaviour dicts, got {events!r}")
        return cls(
            events=tuple(behaviour_from_dict(e, index=i) for i, e in enumerate(events)),
            duration_s=data["duration_s"],
            name=data.get("name", "custom"),
            robot=data.get("robot"),
        )

    def to_json(self, indent: int | None = 1) -> str:
        """:meth:`to_dict` as JSON text (floats written exactly: ``repr``)."""
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    @classmethod
    def from_json(cls, text: str) -> Scenario:
        """The scenario of :meth:`to_json` text (ValueError for malformed JSON)."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as error:
            raise ValueError(f"scenario: not valid JSON ({error})") from None
        return cls.from_dict(data)

    def save_json(self, path: str | Path) -> Path:
        """Write :meth:`to_json` to ``path``; returns the path."""
        out = Path(path)
        out.write_text(self.to_json() + "\n")
        return out

    @classmethod
    def load_json(cls, path: str | Path) -> Scenario:
        """The scenario saved at ``path`` by :meth:`save_json`."""
        return cls.from_json(Path(path).read_text())


def behaviour_to_dict(behaviour: Behaviour) -> dict[str, Any]:
    """A behaviour as plain data: ``{"type": <class name>, <field>: <value>, ...}``."""
    if not isinstance(behaviour, BEHAVIOUR_TYPES):
        raise ValueError(
            f"events: unknown behaviour {behaviour!r}; valid choices: "
            f"{[t.__name__ for t in BEHAVIOUR_TYPES]}"
        )
    out: dict[str, Any] = {"type": type(behaviour).__name__}
    for f in fields(behaviour):
        value = getattr(behaviour, f.name)
        out[f.name] = list(value) if isinstance(value, tuple) else value
    return out


def behaviour_from_dict(data: Mapping[str, Any], index: int | None = None) -> Behaviour:
    """The behaviour of a :func:`behaviour_to_dict` dict.

    A field the dataclass normalises on construction (a direction made a unit vector) keeps
    its stored value when that already is the normalised one up to rounding (1e-12), so
    that the round trip is exact.

    Raises:
        ValueError: no or an unknown ``"type"``, an unknown or missing field (named), or a
            value the dataclass rejects.
    """
    where = "events" if index is None else f"events[{index}]"
    if not isinstance(data, Mapping):
        raise ValueError(f"{where}: expected a behaviour dict, got {data!r}")
    types = {t.__name__: t for t in BEHAVIOUR_TYPES}
    name = data.get("type")
    if name not in types:
        raise ValueError(f"{where}: unknown behaviour type {name!r}; valid choices: "
                         f"{sorted(types)}")
    kind = types[name]
    spec = {f.name: f for f in fields(kind)}
    required = [n for n, f in spec.items()
                if f.default is MISSING and f.default_factory is MISSING]
    _check_keys(f"{where} ({name})", data, required=required, allowed=("type", *spec))
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items() if k != "type"}
    behaviour = kind(**values)
    for key, stored in values.items():
        built = getattr(behaviour, key)
        if (built != stored and isinstance(stored, tuple) and isinstance(built, tuple)
                and len(built) == len(stored)
                and np.allclose(built, stored, rtol=0.0, atol=1e-12)):
            object.__setattr__(behaviour, key, tuple(float(x) for x in stored))
    return behaviour


def _check_keys(where: str, data: Mapping[str, Any], required: Iterable[str],
                allowed: Iterable[str]) -> None:
    allowed = tuple(allowed)
    unknown = sorted(str(k) for k in data if k not in allowed)
    if unknown:
        raise ValueError(f"{where}: unknown field(s) {unknown}; valid fields: {list(allowed)}")
    missing = [k for k in required if k not in data]
    if missing:
        raise ValueError(f"{where}: missing field(s) {missing}")


@dataclass
class _Record:
    """Mutable ground truth of one event while the scenario runs."""

    index: int
    event: Behaviour
    t_start_s: float
    t_end_s: float
    started: bool = False
    finished: bool = False
    contact_start_s: float | None = None
    contact_end_s: float | None = None
    bodies: set[str] = field(default_factory=set)
    first_bodies: frozenset[str] = frozenset()
    direction: tuple[float, float, float] | None = None
    # The person's first contact with the robot during the event, whatever touched: its
    # robot bodies and whether only the event's hand made it (None: no contact yet).
    first_contact_bodies: frozenset[str] | None = None
    first_contact_by_hand: bool = False
    plan: ContactPlan | None = None
    plan_note: str = ""


@dataclass
class _Person:
    handles: HumanHandles
    ctx: HumanContext
    queue: list[_Record]
    current: BehaviourRuntime | None = None
    current_record: _Record | None = None
    touched: dict[str, bool] = field(default_factory=lambda: {"left": False, "right": False})
    touched_any: bool = False
    bodies_since: set[str] = field(default_factory=set)
    hand_ee_bodies_since: dict[str, set[str]] = field(
        default_factory=lambda: {"left": set(), "right": set()}
    )
    geoms_since: set[int] = field(default_factory=set)


class ScenarioRunner:
    """Plays a :class:`Scenario` in a MuJoCo world (one runner per episode).

    Args:
        scenario: the timeline.
        robot: the robot it plays against (spec or registered name): its tool, grasp site
            and end effector. None: the scenario's robot if it names one, else the
            conventions of ``phri_envs.sim.world`` (the bodies beyond the flange).
    """

    def __init__(self, scenario: Scenario, robot: str | RobotSpec | None = None) -> None:
        if not isinstance(scenario, Scenario):
            raise ValueError(f"scenario: expected a Scenario, got {scenario!r}")
        self.scenario = scenario
        if robot is None and scenario.robot is not None:
            robot = scenario.robot
        self.robot_spec: RobotSpec | None = get_robot(robot) if robot is not None else None
        self._ee_bodies: frozenset[str] = frozenset(
            self.robot_spec.end_effector_bodies if self.robot_spec is not None else ())
        self._people: dict[int, _Person] = {}
        self._records: list[_Record] = []
        self._robot: RobotView | None = None
        self._model: mujoco.MjModel | None = None
        self._dt_s: float | None = None
        self._t_s = 0.0
        self._is_robot: NDArray[np.bool_] | None = None
        self._human_of_geom: NDArray[np.int64] | None = None

    # -- lifecycle ----------------------------------------------------------------------------

    def reset(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        np_random: np.random.Generator | None = None,
    ) -> None:
        """Put every person at rest and rewind the timeline.

        Args:
            model, data: the world, already reset (robot at its start pose).
            np_random: the episode's generator. The scripted behaviours are deterministic;
                randomness enters through the scenario (``SCENARIOS["random"]``), so this is
                accepted for the lifecycle's sake and not drawn from.

        Raises:
            ValueError: an event names a person or a robot part the model does not have,
                or asks what the person cannot do here (``feasibility``: a target out of
                reach or behind another body, a push direction no surface of the tool
                faces, a block point out of reach), naming the event, the argument and
                what is possible.
        """
        del np_random
        self._model = model
        self._robot = RobotView(model, self.robot_spec)
        if self.robot_spec is None:
            self._ee_bodies = frozenset(bodies_beyond_site(model, FLANGE_SITE))
        n_humans = 0
        while mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"human{n_humans}/base") >= 0:
            n_humans += 1
        for i, event in enumerate(self.scenario.events):
            if event.human >= n_humans:
                raise ValueError(
                    f"human: event {i} names person {event.human}; this model has "
                    f"{n_humans} (valid choices: {list(range(n_humans))})"
                )
            target = getattr(event, "target", "none")
            if event.kind == "hit":
                self._robot.validate_target(target)
        self._records = [
            _Record(i, e, e.t_start_s, e.nominal_end_s) for i, e in enumerate(self.scenario.events)
        ]
        self._human_of_geom = np.full(model.ngeom, -1, dtype=np.int64)
        self._people = {}
        for k in range(n_humans):
            handles = HumanHandles.from_model(model, k)
            handles.place_at_rest(data)
            self._human_of_geom[handles.geom_ids] = k
            is_human = np.zeros(model.ngeom, dtype=bool)
            is_human[handles.geom_ids] = True
            # The driver is rebuilt for the control step at the first before_step.
            ctx = HumanContext(
                model, handles, HumanDriver(handles, model, 0.001), self._robot, is_human
            )
            queue = sorted(
                (r for r in self._records if r.event.human == k), key=lambda r: r.t_start_s
            )
            self._people[k] = _Person(handles, ctx, queue)
        mujoco.mj_forward(model, data)
        self._planner = ContactPlanner(model, self._robot)
        for person in self._people.values():
            person.ctx.planner = self._planner
        for record in self._records:
            record.plan = self._validate(record, data)
        self._is_robot = self._robot.is_robot_geom
        self._dt_s = None
        self._t_s = 0.0

    def _validate(self, record: _Record, data: mujoco.MjData) -> ContactPlan | None:
        """The plan of an event's contact on the robot as it stands, or an
        ``InfeasibleError`` (a ValueError) saying why the person cannot do it and what they
        can (``feasibility``): a refusal, which callers can tell from other errors."""
        event = record.event
        person = self._people[event.human]
        planner = self._planner
        where = f"events[{record.index}] ({type(event).__name__}, human {event.human})"
        if isinstance(event, Block):
            point = (np.array(event.point_m) if event.point_m is not None
                     else self._robot.aim_point(data, "tool"))
            try:
                planner.plan_point(data, person.handles, event.hand, point, PUSH_REACH_FRACTION)
            except InfeasibleError as error:
                raise InfeasibleError(
                    f"point_m: {where}: the hand cannot be put at {np.round(point, 3).tolist()}"
                    f" m: {error}; a point within the arm's reach "
                    f"({person.handles.arms[event.hand].reach_m:.2f} m) of a stance at least "
                    "0.45 m from the robot's base axis is possible") from None
            return None
        request = contact_request(event)
        if request is None:
            return None
        if request.kind == "push" and request.force_n > PALM_PRESS_FORCE_MAX_N:
            name = "force_n" if isinstance(event, SoftPush) else "hold_force_n"
            raise InfeasibleError(
                f"{name}: {where}: {request.force_n:g} N is more than a palm presses a handle "
                f"with in this model (it cannot grip); at most {PALM_PRESS_FORCE_MAX_N:g} N "
                "(feasibility.PALM_PRESS_FORCE_MAX_N)")
        try:
            return planner.plan(data, person.handles, request)
        except InfeasibleError as error:
            reason = str(error)
        if isinstance(event, SoftPush):
            options = feasible_directions(planner, data, person.handles, request)
            raise InfeasibleError(
                f"direction: {where}: a push along {np.round(event.direction, 3).tolist()} "
                f"on the tool is not possible from any stance: {reason}; feasible push "
                f"directions here (a 45-deg grid, world): {options or 'none'}") from None
        assert isinstance(event, Hit)
        targets = feasible_targets(planner, data, person.handles, request)
        if event.direction is not None:
            options = feasible_directions(planner, data, person.handles, request)
            raise InfeasibleError(
                f"direction: {where}: {'a hold on' if event.hold_s > 0 else 'a strike at'} "
                f"{event.target!r} along {np.round(event.direction, 3).tolist()} is not "
                f"possible: {reason}; feasible directions for {event.target!r} here (a 45-deg"
                f" grid, world): {options or 'none'}; targets this direction reaches: "
                f"{targets or 'none'}") from None
        raise InfeasibleError(
            f"target: {where}: {event.target!r} cannot be "
            f"{'held' if event.hold_s > 0 else 'struck'} horizontally from any stance: "
            f"{reason}; targets this person can {'hold' if event.hold_s > 0 else 'strike'}: "
            f"{targets or 'none'}") from None

    def _plan_now(self, record: _Record, person: _Person, data: mujoco.MjData
                  ) -> ContactPlan | None:
        """Re-plan an event's contact as it starts, on the robot and the person as they are
        now; the reset's plan if that fails (the note says so)."""
        request = contact_request(record.event)
        if request is None:
            return None
        try:
            return self._planner.plan(data, person.handles, request)
        except InfeasibleError as error:
            plan = record.plan
            assert plan is not None
            return dataclasses.replace(plan, note=(
                f"not possible from where the robot is when it starts ({error}): the plan "
                "of the reset was kept"))

    def before_step(
        self, model: mujoco.MjModel, data: mujoco.MjData, t_s: float, dt_s: float
    ) -> None:
        """Move every person's targets for the control step starting at ``t_s``.

        Args:
            model, data: the world.
            t_s: time now (s), the episode's clock (``data.time`` when the world started at 0).
            dt_s: the control step (s), a multiple of the physics step.
        """
        if self._robot is None:
            raise RuntimeError("ScenarioRunner.before_step called before reset()")
        if self._dt_s is None or abs(dt_s - self._dt_s) > 1e-12:
            self._dt_s = dt_s
            for person in self._people.values():
                person.ctx.driver = HumanDriver(person.handles, model, dt_s)
                person.ctx.driver.reset(data)
        self._t_s = t_s
        for k, person in self._people.items():
            reading = self._robot.contacts(data, person.ctx.is_human_geom, person.handles.hand_geom)
            touched = {
                side: person.touched[side] or reading.hand_active[side] for side in person.touched
            }
            self._record_contact(person, t_s, reading)
            step = StepInput(data, t_s, dt_s, reading, touched)
            self._advance(k, person, step)
            person.touched = {side: False for side in person.touched}
            person.touched_any = False
            person.bodies_since = set()
            person.geoms_since = set()
            person.hand_ee_bodies_since = {side: set() for side in person.hand_ee_bodies_since}

    def after_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Observe contacts at the physics rate (optional; pass to ``World.step``).

        Without it (or :meth:`observe_substeps`), contacts are seen at the control rate
        only, and a strike's impact that starts and ends within one control step could go
        unnoticed by the labels.
        """
        if self._human_of_geom is None or self._is_robot is None or data.ncon == 0:
            return
        ncon = data.ncon
        g1 = data.contact.geom1[:ncon]
        g2 = data.contact.geom2[:ncon]
        for a, b in ((g1, g2), (g2, g1)):
            mask = self._is_robot[b] & (self._human_of_geom[a] >= 0)
            for i in np.flatnonzero(mask):
                self._note_contact(model, int(a[i]), int(model.geom_bodyid[b[i]]))

    def observe_substeps(self, model: mujoco.MjModel, data: mujoco.MjData,
                         substeps: Substeps) -> None:
        """:meth:`after_substep` for every substep of the control step just simulated, from
        the contacts MuJoCo recorded (``World.substeps()``; the last substep from
        ``data``)."""
        if self._human_of_geom is None:
            return
        counts = substeps.robot_contacts()[:-1]
        if counts.any():
            contact = np.flatnonzero(counts > 0.0)
            points = substeps.contact_points(contact)
            for geom, body in zip(points.human_geom.tolist(), points.robot_body.tolist(),
                                  strict=True):
                self._note_contact(model, geom, body)
        self.after_substep(model, data)

    def _note_contact(self, model: mujoco.MjModel, human_geom: int, robot_body: int) -> None:
        """A contact between a person's geom and a robot body (-1: not known) in the step."""
        person = self._people[int(self._human_of_geom[human_geom])]
        person.touched_any = True
        person.geoms_since.add(human_geom)
        body = model.body(robot_body).name if robot_body >= 0 else ""
        if body:
            person.bodies_since.add(body)
        for side, g in person.handles.hand_geom.items():
            if human_geom == g:
                person.touched[side] = True
                if body in self._ee_bodies:
                    person.hand_ee_bodies_since[side].add(body)

    # -- ground truth -------------------------------------------------------------------------

    def intent_of(self, human: int, t_s: float) -> str:
        """Intent of what ``human`` is doing at ``t_s``: "intentional", "accidental" or
        "none" (no event, or one that makes no contact).

        A contact while the answer is "none" (the robot running into an idle or walking
        person) is an accidental one: see :meth:`contact_intent`.
        """
        record = self._record_at(human, t_s)
        return "none" if record is None else record.event.intent

    def contact_intent(self, human: int, t_s: float, segment: str | None = None,
                       robot_body: str | None = None) -> str:
        """Intent of a contact with ``human`` at ``t_s`` (for ``SafetyMetrics.intent_of``).

        "intentional" only for what a soft push intends: the pushing hand (segment
        ``human<k>/hand_<side>``) on the end effector (``RobotSpec.end_effector_bodies``). Anything
        else is "accidental", during a soft push too: an elbow that meets link 5 while the
        hand reaches for the handle is a collision, not guidance. ``segment`` and
        ``robot_body`` left out: the person's intent alone.
        """
        record = self._record_at(human, t_s)
        if record is None or record.event.intent != "intentional":
            return "accidental"
        hand = getattr(record.event, "hand", None)
        if segment is not None and hand is not None and not segment.endswith(f"/hand_{hand}"):
            return "accidental"
        if robot_body is not None and robot_body not in self._ee_bodies:
            return "accidental"
        return "intentional"

    def labels(self) -> list[EventLabel]:
        """Ground truth of every event, in the scenario's order (a snapshot)."""
        return [self._label(r) for r in self._records]

    @property
    def done(self) -> bool:
        """Every event has ended."""
        return all(r.finished or (r.event.open_ended and r.started) for r in self._records)

    # -- internals ----------------------------------------------------------------------------

    def _record_at(self, human: int, t_s: float) -> _Record | None:
        if not any(r.event.human == human for r in self._records) and human not in self._people:
            raise ValueError(
                f"human: unknown person {human}; valid choices: {sorted(self._people)}"
            )
        for r in self._records:
            if r.event.human == human and r.t_start_s - 1e-9 <= t_s <= r.t_end_s + 1e-9:
                return r
        return None

    def _advance(self, k: int, person: _Person, step: StepInput) -> None:
        t = step.t_s
        # An open-ended behaviour gives way to the person's next event when it is due.
        if (
            person.current is not None
            and person.current.spec.open_ended
            and person.queue
            and person.queue[0].event.t_start_s <= t + 1e-9
        ):
            self._finish(person, t)
        if person.current is None and person.queue and person.queue[0].event.t_start_s <= t + 1e-9:
            record = person.queue.pop(0)
            record.started = True
            nominal = record.event.nominal_end_s - record.event.t_start_s
            record.t_start_s = t
            record.t_end_s = t + nominal
            plan = self._plan_now(record, person, step.data)
            if plan is not None:
                record.plan_note = plan.note
            person.current = make_runtime(record.event, person.ctx, step, plan)
            person.current_record = record
            direction = getattr(person.current, "dir", None)
            if direction is not None and record.event.nominal_contact_s is not None:
                record.direction = tuple(float(x) for x in direction)
        if person.current is None:
            base, yaw = person.handles.base_pose(step.data)
            person.ctx.driver.command(step.data, base, yaw)
            return
        person.current.step(step)
        if person.current.done:
            self._finish(person, t + step.dt_s)

    def _finish(self, person: _Person, t_s: float) -> None:
        record = person.current_record
        if record is not None:
            record.finished = True
            record.t_end_s = t_s
        person.current = None
        person.current_record = None

    def _record_contact(self, person: _Person, t_s: float, reading: ContactReading) -> None:
        """Attribute the last control step's contacts to the person's current event.

        A soft push's contact is its hand on the end effector only (see
        :meth:`contact_intent`); any contact counts for the other events.
        """
        record = person.current_record
        if record is None:
            return
        if record.first_contact_bodies is None and (reading.active or person.touched_any):
            record.first_contact_bodies = frozenset(reading.bodies | person.bodies_since)
            hand = getattr(record.event, "hand", None)
            geoms = reading.human_geoms | person.geoms_since
            record.first_contact_by_hand = (
                hand is not None and geoms <= {person.handles.hand_geom[hand]})
        bodies: set[str] | frozenset[str]
        if isinstance(record.event, SoftPush):
            side = record.event.hand
            bodies = set(person.hand_ee_bodies_since[side])
            if reading.hand_active[side]:
                bodies |= reading.bodies & self._ee_bodies
            active = bool(bodies)
        else:
            active = reading.active or person.touched_any
            bodies = reading.bodies | person.bodies_since
        if not active:
            return
        # A contact seen now happened during the last control step (or now).
        if record.contact_start_s is None:
            record.contact_start_s = t_s
            record.first_bodies = frozenset(bodies)
        record.contact_end_s = t_s
        record.bodies |= set(bodies)

    def _label(self, r: _Record) -> EventLabel:
        e = r.event
        target = getattr(e, "target", "none")
        return EventLabel(
            index=r.index,
            kind=e.kind,
            intent=e.intent,
            target=target,
            human=e.human,
            t_start_s=r.t_start_s,
            t_end_s=r.t_end_s,
            contact_start_s=r.contact_start_s,
            contact_end_s=r.contact_end_s,
            contact_class=self._contact_class(r),
            robot_bodies=tuple(sorted(r.bodies)),
            started=r.started,
            finished=r.finished,
            hold_s=float(getattr(e, "hold_s", 0.0)),
            direction=r.direction,
            missed_target=self._missed_target(r),
            plan_note=r.plan_note,
        )

    def _target_body_name(self, target: str) -> str:
        """The robot body a target names (``"tool"``: the spec's tool body)."""
        if self._robot is None:
            return target
        return self._robot.model.body(self._robot.target_body(target)).name

    def _missed_target(self, r: _Record) -> bool | None:
        """:attr:`EventLabel.missed_target` of a record."""
        e = r.event
        if not isinstance(e, (SoftPush, Hit)):
            return None
        if r.first_contact_bodies is None:
            return True if r.finished else None
        if isinstance(e, SoftPush):
            return not (r.first_contact_by_hand
                        and r.first_contact_bodies == {self._target_body_name("tool")})
        return r.first_contact_bodies != {self._target_body_name(e.target)}

    def behaviour_summary(self) -> dict[str, int]:
        """Counts over the events so far, for ``episode_metrics``: ``behaviours_missed_target``
        (pushes and hits whose first contact missed their target, or that ended without
        one: :attr:`EventLabel.missed_target`), ``behaviours_without_contact`` (pushes, hits
        and blocks that ended without touching the robot)."""
        missed = sum(1 for r in self._records if self._missed_target(r))
        untouched = sum(1 for r in self._records
                        if isinstance(r.event, (SoftPush, Hit, Block)) and r.finished
                        and r.first_contact_bodies is None)
        return {"behaviours_missed_target": missed, "behaviours_without_contact": untouched}

    @staticmethod
    def _contact_window(r: _Record) -> tuple[float, float]:
        """The contact's window: the real one once known, else the nominal one (a still
        robot): from the nominal contact to the end of the push or hold."""
        e = r.event
        nominal = e.nominal_contact_s
        if nominal is None:
            return (math.inf, -math.inf)
        shift = r.t_start_s - e.t_start_s
        press = float(getattr(e, "duration_s", 0.0) if e.kind == "soft_push" else 0.0)
        press += float(getattr(e, "hold_s", 0.0))
        start = r.contact_start_s if r.contact_start_s is not None else nominal + shift
        if r.contact_end_s is not None and r.finished:
            end = r.contact_end_s
        else:
            end = max(start, nominal + shift) + press
        return start, end

    def _contact_class(self, r: _Record) -> str:
        e = r.event
        if e.kind == "soft_push":
            return "intentional_contact"
        if e.kind == "hit":
            # Where the strike landed (the bodies of its first contact), not where it aimed:
            # a hand aimed at the tool that meets the wrist is a body collision.
            on_ee = (r.first_bodies <= self._ee_bodies if r.first_bodies
                     else e.target == "tool")
            if on_ee:
                return "ee_collision"
            start, _ = self._contact_window(r)
            for other in self._records:
                if isinstance(other.event, SoftPush) and other.event.human != e.human:
                    o_start, o_end = self._contact_window(other)
                    if o_start <= start <= o_end:
                        return "collision_during_collaboration"
            return "body_collision"
        if e.kind == "block":
            if not r.bodies:
                return "ee_collision"
            return "ee_collision" if r.bodies <= self._ee_bodies else "body_collision"
        return "none"
