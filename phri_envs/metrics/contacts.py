"""Ground truth of robot-human contacts, read from MuJoCo at every 1 ms physics step.

A :class:`ContactMonitor` is built once from the compiled model: it tabulates, per geom,
the robot body it belongs to (the subtree of ``base``: ``link1`` ... ``linkN`` and the
payload, ``RobotSpec.body_names``) or
the human it belongs to (``human<k>/``), the human segment (the body carrying the geom)
and the ISO/TS 15066 region written in the geom's name (``<region>__<part>``). Then, in
the order of a control step::

    monitor.begin_step()
    world.step(n)                                         # the substeps, one MuJoCo call
    monitor.observe_substeps(model, data, world.substeps())   # their recorded contacts
    contacts = monitor.end_step()                         # -> StepContacts

(or ``world.step(n, after_substep=monitor.after_substep)``, which reads ``data.contact``
after every ``mj_step``: the reference the recorded path is tested against.)

Per physics step, recorded (``observe_substeps``)
    MuJoCo's contact sensors (``phri_envs.sim.substeps``) record, at every substep of the
    control step, each human collision geom's (up to) two strongest contact points with the
    robot: normal force, position, normal and separation speed, and the robot body of each
    point (matched by position with the robot bodies' own contact sensors). A substep
    without contact costs nothing; one with contact is a few NumPy gathers and the event
    bookkeeping below. The step's last substep is read from ``data.contact`` exactly as
    ``after_substep`` does (``data`` holds it after ``mj_step``). Definitions as below, with
    one difference: a recorded *pair* is one contact point of a human geom (the human model
    touches a robot geom at a single point, so this is the (human geom, robot geom) pair),
    and a pair's ``robot_geom`` is not known (-1).

Per physics step (``after_substep``)
    The robot-human contacts of ``data.contact`` and their normal force. With elliptic
    friction cones (every phri_envs scene) a contact's normal force is the first row of its
    constraint block, ``data.efc_force[contact.efc_address]``, read straight from the
    solver's output; with pyramidal cones (whose rows are the pyramid's edges)
    :func:`mujoco.mj_contactForce` is called per contact (``tests/test_metrics_contacts.py``
    checks both against ``mj_contactForce``). The contact arrays are read once per step
    (``contact.geom``, ``contact.efc_address``) and walked as Python lists: with the one to
    a dozen contacts of these scenes that is several times faster than NumPy masks, whose
    per-call overhead dominates on arrays that small. Contact points of the same
    (human geom, robot geom) pair are summed into one *pair* force: one contact area. A
    step without contacts costs one attribute read (``data.ncon``).

Per contact event
    An event is a continuous contact between one human *segment* (a body of the human
    model: ``human0/hand_right``, ``human0/torso``, ``human0/base`` for the kinematic legs
    and pelvis) and the robot, whichever robot geom it touches. It begins (``onset_time_s``)
    at the first physics step with a pair force above ``min_force_n`` and ends at the last
    one (``end_time_s``) once no force has been seen for more than ``debounce_s``: a gap of
    up to ``debounce_s`` (50 ms by default) does not end it; the event's end is then known
    ``debounce_s`` + one step after the last contact, and reported in that control step.
    Why 50 ms: a sustained press in MuJoCo's soft contact can lose a contact for a step or
    two when the contact point migrates from one robot geom to the next, and a slow touch
    bounces on the nearly undamped contact spring (zeta = 0.02, sim/contact_model.py) and
    is pulled back by the arm's weld within tens of milliseconds: a hand touching a link at
    5 cm/s made 16 separate 5 ms-debounced events before it settled. Those are one contact.
    Two distinct hits of a person are separated by more (the shortest human reaction and
    movement times are of the order of 100 ms), so an impact followed by a separate clamp is
    not merged unless they touch again within 50 ms. Each event keeps its peak pair force
    so far, the robot body and region of that peak, and its largest ISO force ratio.

ISO/TS 15066 force ratio (per pair and physics step)
    ``F / F_perm(region, kind)`` with :func:`iso_ts15066.permissible_force_n`. ``kind`` is
    *transient* during the first ``quasi_static_after_s`` (0.5 s) of the event and
    *quasi-static* after it: ISO/TS 15066 treats the first 0.5 s of a contact as its
    transient phase (the duration commonly quoted with its Annex A limits; the tables give
    no duration, so this is a documented choice: ``docs/sources/iso_ts15066.md``). A contact
    on a segment that cannot recoil (a kinematic body of the human model: pelvis, thighs,
    lower legs on the mocap ``base``) is quasi-static from its onset when
    ``immovable_quasi_static`` is set: ISO's transient limits presume the body part can move
    away, which those cannot.
    On the skull/forehead and the face transient contact is not permitted; the ratio then
    uses the quasi-static F (``permissible_force_n``'s rule) at all times.

Per control step (``end_step``)
    The peak pair force over the step's physics steps, the region, robot body, human and
    segment of that peak, the largest ISO ratio and the kind it was computed with, the
    events that began and ended in the step and a snapshot of the open ones.

Timestamps are ``data.time`` as MuJoCo leaves it after ``mj_step``: the end of the physics
step whose contacts (found at the step's starting positions) and forces these are.

The monitor only reads ``MjModel`` and ``MjData``; it never writes them.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np
from numpy.typing import NDArray

from phri_envs.core import iso_ts15066
from phri_envs.sim.substeps import ContactPoints, Substeps
from phri_envs.sim.world import robot_body_ids

FloatArray = NDArray[np.float64]

__all__ = [
    "ContactEvent",
    "ContactMonitor",
    "ContactMonitorConfig",
    "PairContact",
    "StepContacts",
]

_HUMAN_PREFIX = re.compile(r"^human(\d+)/")
_NONE = "none"


@dataclass(frozen=True)
class ContactMonitorConfig:
    """Parameters of :class:`ContactMonitor` (module docstring: why these values).

    Attributes:
        debounce_s: A gap without force up to this long does not end a contact event, s.
        min_force_n: A pair counts as in contact when its normal force exceeds this, N
            (0: any compressive force; MuJoCo's normal force is never negative).
        quasi_static_after_s: Age of an event after which ISO/TS 15066's quasi-static
            limits apply instead of the transient ones, s (ISO/TS 15066: transient contact
            lasts up to 0.5 s).
        immovable_quasi_static: Contacts on human segments that cannot recoil (kinematic
            bodies) are quasi-static from their onset.
    """

    debounce_s: float = 0.05
    min_force_n: float = 0.0
    quasi_static_after_s: float = 0.5
    immovable_quasi_static: bool = True

    def __post_init__(self) -> None:
        for name in ("debounce_s", "min_force_n", "quasi_static_after_s"):
            value = getattr(self, name)
            if not (0.0 <= value < math.inf):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")


class PairContact(NamedTuple):
    """One (human geom, robot geom) pair in contact at one physics step.

    A named tuple rather than a frozen dataclass: one is built per pair and physics step,
    and a tuple is built four times faster.

    Attributes:
        event_id: The contact event this pair belongs to.
        human: Index k of ``human<k>/``.
        segment_body: Body id of the human segment.
        human_geom, robot_geom: Geom ids.
        robot_body: Body id of the robot geom.
        force_n: Normal force of the pair (sum over its contact points), N.
        contact_index: Index in ``data.contact`` of the pair's largest contact point.
        robot_is_geom1: Whether the robot geom is ``geom1`` of that contact (MuJoCo's
            normal points from geom1 to geom2).
        iso_force_ratio: ``force_n`` over the ISO/TS 15066 limit of the pair's region and
            contact kind at this step.
        transient: The contact kind used for that limit.
        pos_m: Contact position (world, m) of a recorded pair (None: read it from
            ``data.contact[contact_index]``).
        normal_robot_to_human: Its unit normal from the robot into the human (world).
        separation_m_s: Its separation speed ``n . (v_human - v_robot)``, m/s.
    """

    event_id: int
    human: int
    segment_body: int
    human_geom: int
    robot_geom: int
    robot_body: int
    force_n: float
    contact_index: int
    robot_is_geom1: bool
    iso_force_ratio: float
    transient: bool
    pos_m: FloatArray | None = None
    normal_robot_to_human: FloatArray | None = None
    separation_m_s: float = math.nan


@dataclass(frozen=True)
class ContactEvent:
    """A contact event between one human segment and the robot (snapshot).

    Attributes:
        event_id: Increasing id, unique over the monitor's life (until ``reset``).
        human: Index k of ``human<k>/``.
        segment: Name of the human segment's body (``human0/hand_right``).
        region: ISO/TS 15066 region key of the peak's human geom.
        robot_body: Robot body name at the peak.
        onset_time_s: First physics step with force (``data.time``), s.
        last_contact_time_s: Latest physics step with force so far, s.
        end_time_s: Equal to ``last_contact_time_s`` once the event has ended, else None.
        peak_force_n: Largest pair normal force so far, N.
        peak_time_s: When it occurred, s.
        peak_iso_force_ratio: Largest ISO/TS 15066 force ratio so far.
        regions: Every region touched so far, in order of first touch.
        robot_bodies: Every robot body touched so far, in order of first touch.
    """

    event_id: int
    human: int
    segment: str
    region: str
    robot_body: str
    onset_time_s: float
    last_contact_time_s: float
    end_time_s: float | None
    peak_force_n: float
    peak_time_s: float
    peak_iso_force_ratio: float
    regions: tuple[str, ...]
    robot_bodies: tuple[str, ...]

    @property
    def ended(self) -> bool:
        """Whether the event is over."""
        return self.end_time_s is not None

    @property
    def duration_s(self) -> float:
        """Time from the first to the latest physics step with force, s."""
        return self.last_contact_time_s - self.onset_time_s


@dataclass(frozen=True)
class StepContacts:
    """Robot-human contacts of one control step (``ContactMonitor.end_step``).

    Attributes:
        active: A robot-human pair carries force at the step's last physics step.
        force_n: Largest pair normal force over the step's physics steps, N (0 if none).
        force_now_n: Largest pair normal force at the last physics step, N.
        region, robot_body, segment: Of the pair with ``force_n`` ("none" if none).
        human: Index of that pair's human (-1 if none).
        iso_force_ratio: Largest ISO/TS 15066 force ratio over the step (0 if none).
        iso_contact_kind: "transient" or "quasi_static" for that ratio, "none" if none.
        started: Events that began in this step.
        ended: Events that ended in this step (final snapshots).
        open: Events still open at the end of the step (snapshots).
        pairs_now: The pairs in contact at the last physics step.
        n_substeps: Physics steps observed in this control step.
        any_contact: A robot-human pair carried force at any physics step of the control step.
    """

    active: bool
    force_n: float
    force_now_n: float
    region: str
    robot_body: str
    segment: str
    human: int
    iso_force_ratio: float
    iso_contact_kind: str
    started: tuple[ContactEvent, ...]
    ended: tuple[ContactEvent, ...]
    open: tuple[ContactEvent, ...]
    pairs_now: tuple[PairContact, ...]
    n_substeps: int
    any_contact: bool = False

    @property
    def impact(self) -> bool:
        """A contact event began in this step."""
        return bool(self.started)


class _Event:
    """Mutable state of an open event (internal)."""

    __slots__ = (
        "event_id",
        "human",
        "last_t",
        "onset_t",
        "peak_f",
        "peak_ratio",
        "peak_region",
        "peak_robot_body",
        "peak_t",
        "regions",
        "robot_bodies",
        "segment_body",
    )

    def __init__(self, event_id: int, human: int, segment_body: int, t: float) -> None:
        self.event_id = event_id
        self.human = human
        self.segment_body = segment_body
        self.onset_t = t
        self.last_t = t
        self.peak_f = -1.0
        self.peak_t = t
        self.peak_ratio = 0.0
        self.peak_region = -1
        self.peak_robot_body = -1
        self.regions: list[int] = []
        self.robot_bodies: list[int] = []


class ContactMonitor:
    """Robot-human contact ground truth at the physics rate (module docstring).

    Args:
        model: The compiled scene.
        config: Parameters (defaults documented in :class:`ContactMonitorConfig`).
        robot_bodies: Names of the robot's bodies (``RobotSpec.body_names``); by default
            the subtree of ``base`` (``phri_envs.sim.world.robot_body_ids``).

    Attributes:
        robot_body_names: Robot body names, by body id (``body_name[body_id]``).
        history: Every event that has ended since the last ``reset``, in order of ending.
        pairs: The pairs in contact at the latest physics step.
        started_now: Event ids that began at the latest physics step.
        substep_pairs: ``(substep, end time s, pairs, started ids)`` of every physics step
            with contact of the last ``observe_substeps`` (for the impacts' energy balance,
            the onset points and the scenario's contact notes), oldest first.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        config: ContactMonitorConfig | None = None,
        robot_bodies: Sequence[str] | None = None,
    ) -> None:
        self.config = config if config is not None else ContactMonitorConfig()
        self._timestep_s = float(model.opt.timestep)
        self._elliptic = int(model.opt.cone) == int(mujoco.mjtCone.mjCONE_ELLIPTIC)
        body_names = [model.body(i).name for i in range(model.nbody)]
        if robot_bodies is None:
            robot_set = set(robot_body_ids(model))
        else:
            unknown = [n for n in robot_bodies if n not in body_names]
            if unknown:
                raise ValueError(f"robot_bodies: no such bodies {unknown}")
            robot_set = {body_names.index(n) for n in robot_bodies}
        self.body_names: tuple[str, ...] = tuple(body_names)
        self.robot_body_names: tuple[str, ...] = tuple(
            body_names[i] for i in sorted(robot_set)
        )
        ngeom = model.ngeom
        # Per geom: robot body id or -1; human index, segment body, region index or -1.
        self._geom_robot_body = np.full(ngeom, -1, dtype=np.int64)
        self._geom_human = np.full(ngeom, -1, dtype=np.int64)
        self._geom_segment = np.full(ngeom, -1, dtype=np.int64)
        self._geom_region = np.full(ngeom, -1, dtype=np.int64)
        self._geom_recoils = np.ones(ngeom, dtype=bool)
        for g in range(ngeom):
            if model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0:
                continue
            body = int(model.geom_bodyid[g])
            name = model.geom(g).name
            match = _HUMAN_PREFIX.match(name)
            if match is not None:
                self._geom_human[g] = int(match.group(1))
                self._geom_segment[g] = body
                region = iso_ts15066.region_of_geom(name)
                self._geom_region[g] = iso_ts15066.REGION_KEYS.index(region)
                self._geom_recoils[g] = int(model.body_dofnum[body]) > 0
            elif body in robot_set:
                self._geom_robot_body[g] = body
        self.human_geom_ids = np.flatnonzero(self._geom_human >= 0)
        self.robot_geom_ids = np.flatnonzero(self._geom_robot_body >= 0)
        self.n_humans = int(self._geom_human.max()) + 1 if self.human_geom_ids.size else 0
        # ISO/TS 15066 limits per region index: [quasi-static, transient].
        self._limit_n = np.array(
            [
                [
                    iso_ts15066.permissible_force_n(key, transient=False),
                    iso_ts15066.permissible_force_n(key, transient=True),
                ]
                for key in iso_ts15066.REGION_KEYS
            ]
        )
        # The same tables as Python lists: the per-step loop indexes them a few times.
        self._human_list: list[int] = self._geom_human.tolist()
        self._robot_list: list[int] = self._geom_robot_body.tolist()
        self._segment_list: list[int] = self._geom_segment.tolist()
        self._region_list: list[int] = self._geom_region.tolist()
        self._recoils_list: list[bool] = self._geom_recoils.tolist()
        self._limit_list: list[list[float]] = self._limit_n.tolist()
        self._force_buf = np.zeros(6)
        self.reset()

    # -- lifecycle ----------------------------------------------------------------------

    def reset(self) -> None:
        """Forget every event and the current step (call at the episode's reset)."""
        self._open: dict[int, _Event] = {}
        self._next_id = 0
        self.history: list[ContactEvent] = []
        self.pairs: tuple[PairContact, ...] = ()
        self.started_now: tuple[int, ...] = ()
        self.substep_pairs: list[tuple[int, float, tuple[PairContact, ...], tuple[int, ...]]] = []
        self.begin_step()

    def begin_step(self) -> None:
        """Start a control step: clear the per-step peak and event lists."""
        self._step_peak_f = 0.0
        self._step_peak_pair: PairContact | None = None
        self._step_ratio = 0.0
        self._step_ratio_transient = True
        self._step_started: list[int] = []
        self._step_ended: list[ContactEvent] = []
        self._step_started_snap: dict[int, ContactEvent] = {}
        self._n_substeps = 0
        self._step_any = False

    # -- per physics step ---------------------------------------------------------------

    def after_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Record the robot-human contacts of the physics step that just ran.

        Signature of ``World.step``'s ``after_substep`` observer; reads only.
        """
        self._n_substeps += 1
        t = float(data.time)
        self._observe(t, self._pairs_of(model, data, t) if data.ncon else ())

    def observe_substeps(self, model: mujoco.MjModel, data: mujoco.MjData,
                         substeps: Substeps) -> None:
        """Record the robot-human contacts of the substeps of the step just simulated.

        ``substeps`` is what ``World.substeps()`` returns after ``World.step``: MuJoCo's
        recorded contact sensors (module docstring); the last substep is read from
        ``data.contact`` as :meth:`after_substep` does. Fills :attr:`substep_pairs`.
        """
        self.substep_pairs = []
        n = substeps.n
        counts = substeps.robot_contacts()[:-1]
        if not counts.any():  # no contact before the last substep (the common case)
            if self._open and n > 1:
                self._close_stale(float(substeps.start_time_s[n - 1]), ())
            self._n_substeps += n - 1
            self.after_substep(model, data)
            if self.pairs:
                self.substep_pairs.append((n - 1, float(data.time), self.pairs,
                                           self.started_now))
            return
        t_end = substeps.end_time_s.tolist()
        contact = np.flatnonzero(counts > 0.0)
        previous = -1
        if contact.size:
            points = substeps.contact_points(contact)
            starts = np.searchsorted(points.substep, contact, side="left")
            stops = np.searchsorted(points.substep, contact, side="right")
            for k, a, b in zip(contact.tolist(), starts.tolist(), stops.tolist(), strict=True):
                if k > previous + 1 and self._open:
                    self._close_stale(t_end[k - 1], ())
                self._n_substeps += 1
                pairs = self._pairs_from_points(points, range(a, b), t_end[k])
                self._observe(t_end[k], pairs)
                if pairs:
                    self.substep_pairs.append((k, t_end[k], pairs, self.started_now))
                previous = k
        if n - 1 > previous + 1 and self._open:
            self._close_stale(t_end[n - 2], ())
        self._n_substeps += n - 1 - contact.size
        self.after_substep(model, data)
        if self.pairs:
            self.substep_pairs.append((n - 1, t_end[n - 1], self.pairs, self.started_now))

    def _observe(self, t: float, pairs: tuple[PairContact, ...]) -> None:
        """The events' bookkeeping of one physics step ending at ``t`` with these pairs."""
        self.pairs = pairs
        if not pairs:
            self.started_now = ()
            if self._open:
                self._close_stale(t, ())
            return
        self._step_any = True
        started: list[int] = []
        seen_events: set[int] = set()
        for pair in pairs:
            seen_events.add(pair.event_id)
            event = self._open[pair.event_id]
            if event.onset_t == t and event.peak_f < 0.0:
                started.append(event.event_id)
            event.last_t = t
            region = self._region_list[pair.human_geom]
            if region not in event.regions:
                event.regions.append(region)
            if pair.robot_body >= 0 and pair.robot_body not in event.robot_bodies:
                event.robot_bodies.append(pair.robot_body)
            if pair.force_n > event.peak_f:
                event.peak_f = pair.force_n
                event.peak_t = t
                event.peak_region = region
                if pair.robot_body >= 0 or event.peak_robot_body < 0:
                    event.peak_robot_body = pair.robot_body
            event.peak_ratio = max(event.peak_ratio, pair.iso_force_ratio)
            if pair.force_n > self._step_peak_f:
                self._step_peak_f = pair.force_n
                self._step_peak_pair = pair
            if pair.iso_force_ratio > self._step_ratio:
                self._step_ratio = pair.iso_force_ratio
                self._step_ratio_transient = pair.transient
        self.started_now = tuple(started)
        self._step_started.extend(started)
        self._close_stale(t, seen_events)

    def _pairs_of(
        self, model: mujoco.MjModel, data: mujoco.MjData, t: float
    ) -> tuple[PairContact, ...]:
        """The robot-human pairs with force at this physics step.

        Plain Python over the (few) contacts: on one to a dozen contacts, list indexing
        beats NumPy's per-call overhead by a factor of several.
        """
        contact = data.contact
        human_of = self._human_list
        robot_of = self._robot_list
        # (human geom, robot geom) -> [total force, largest point force, its index, robot first]
        by_pair: dict[tuple[int, int], list[float]] = {}
        address: list[int] | None = None
        efc_force = None
        for i, (g1, g2) in enumerate(contact.geom.tolist()):
            if robot_of[g1] >= 0 and human_of[g2] >= 0:
                key, first = (g2, g1), 1.0
            elif human_of[g1] >= 0 and robot_of[g2] >= 0:
                key, first = (g1, g2), 0.0
            else:
                continue
            if self._elliptic:
                if address is None:
                    address = contact.efc_address.tolist()
                    efc_force = data.efc_force
                adr = address[i]
                f = float(efc_force[adr]) if adr >= 0 else 0.0
            else:
                mujoco.mj_contactForce(model, data, i, self._force_buf)
                f = float(self._force_buf[0])
            entry = by_pair.get(key)
            if entry is None:
                by_pair[key] = [f, f, float(i), first]
            else:
                entry[0] += f
                if f > entry[1]:
                    entry[1], entry[2], entry[3] = f, float(i), first
        if not by_pair:
            return ()
        min_force = self.config.min_force_n
        out: list[PairContact] = []
        for (human_geom, robot_geom), (total, _, i, first) in by_pair.items():
            if total <= min_force:
                continue
            event, transient, limit = self._classify(human_geom, t)
            out.append(
                PairContact(
                    event_id=event.event_id,
                    human=event.human,
                    segment_body=event.segment_body,
                    human_geom=human_geom,
                    robot_geom=robot_geom,
                    robot_body=robot_of[robot_geom],
                    force_n=total,
                    contact_index=int(i),
                    robot_is_geom1=bool(first),
                    iso_force_ratio=total / limit,
                    transient=transient,
                )
            )
        return tuple(out)

    def _pairs_from_points(self, points: ContactPoints, rows: range, t: float
                           ) -> tuple[PairContact, ...]:
        """The pairs of one recorded substep: one per contact point with force."""
        min_force = self.config.min_force_n
        out: list[PairContact] = []
        for i in rows:
            force = float(points.force_n[i])
            if force <= min_force:
                continue
            human_geom = int(points.human_geom[i])
            event, transient, limit = self._classify(human_geom, t)
            out.append(
                PairContact(
                    event_id=event.event_id,
                    human=event.human,
                    segment_body=event.segment_body,
                    human_geom=human_geom,
                    robot_geom=-1,
                    robot_body=int(points.robot_body[i]),
                    force_n=force,
                    contact_index=-1,
                    robot_is_geom1=False,
                    iso_force_ratio=force / limit,
                    transient=transient,
                    pos_m=points.pos_m[i],
                    normal_robot_to_human=points.normal_robot_to_human[i],
                    separation_m_s=float(points.separation_m_s[i]),
                )
            )
        return tuple(out)

    def _classify(self, human_geom: int, t: float) -> tuple[_Event, bool, float]:
        """A touching human geom's event (open or new at ``t``), whether its contact is
        transient (the first ``quasi_static_after_s`` of the event, unless the region is
        held against something immovable), and its region's ISO/TS 15066 force limit (N)."""
        event = self._event_for(self._segment_list[human_geom], self._human_list[human_geom], t)
        transient = (t - event.onset_t) < self.config.quasi_static_after_s and (
            self._recoils_list[human_geom] or not self.config.immovable_quasi_static
        )
        return event, transient, self._limit_list[self._region_list[human_geom]][int(transient)]

    def _event_for(self, segment: int, human: int, t: float) -> _Event:
        """The open event of a segment, or a new one starting at ``t``."""
        for event in self._open.values():
            if event.segment_body == segment:
                return event
        event = _Event(self._next_id, human, segment, t)
        self._open[event.event_id] = event
        self._next_id += 1
        return event

    def _close_stale(self, t: float, seen: set[int] | tuple[()]) -> None:
        """End the open events without force for longer than the debounce."""
        limit = self.config.debounce_s + 0.5 * self._timestep_s
        for event_id in [e for e in self._open if e not in seen]:
            event = self._open[event_id]
            if t - event.last_t > limit:
                del self._open[event_id]
                snapshot = self._snapshot(event, ended=True)
                self.history.append(snapshot)
                self._step_ended.append(snapshot)
                if event_id in self._step_started:
                    self._step_started_snap[event_id] = snapshot

    # -- per control step ---------------------------------------------------------------

    def end_step(self) -> StepContacts:
        """Summarise the control step and start the next one."""
        pair = self._step_peak_pair
        started = tuple(
            self._step_started_snap[i] if i in self._step_started_snap
            else self._snapshot(self._open[i], ended=False)
            for i in self._step_started
        )
        force_now = max((p.force_n for p in self.pairs), default=0.0)
        result = StepContacts(
            active=bool(self.pairs),
            force_n=self._step_peak_f,
            force_now_n=force_now,
            region=self.region_of_geom(pair.human_geom) if pair else _NONE,
            robot_body=(self.body_names[pair.robot_body] if pair and pair.robot_body >= 0
                        else _NONE),
            segment=self.body_names[pair.segment_body] if pair else _NONE,
            human=pair.human if pair else -1,
            iso_force_ratio=self._step_ratio,
            iso_contact_kind=(
                _NONE if pair is None
                else "transient" if self._step_ratio_transient else "quasi_static"
            ),
            started=started,
            ended=tuple(self._step_ended),
            open=tuple(self._snapshot(e, ended=False) for e in self._open.values()),
            pairs_now=self.pairs,
            n_substeps=self._n_substeps,
            any_contact=self._step_any,
        )
        self.begin_step()
        return result

    # -- queries ------------------------------------------------------------------------

    def region_of_geom(self, geom: int) -> str:
        """ISO/TS 15066 region key of a human geom id ("none" for other geoms)."""
        index = int(self._geom_region[geom])
        return iso_ts15066.REGION_KEYS[index] if index >= 0 else _NONE

    def human_of_geom(self, geom: int) -> int:
        """Human index of a geom id (-1 for non-human geoms)."""
        return int(self._geom_human[geom])

    def open_event(self, event_id: int) -> ContactEvent | None:
        """Snapshot of an open event, or None if it is not open."""
        event = self._open.get(event_id)
        return None if event is None else self._snapshot(event, ended=False)

    def _snapshot(self, event: _Event, ended: bool) -> ContactEvent:
        keys = iso_ts15066.REGION_KEYS
        return ContactEvent(
            event_id=event.event_id,
            human=event.human,
            segment=self.body_names[event.segment_body],
            region=keys[event.peak_region] if event.peak_region >= 0 else _NONE,
            robot_body=(
                self.body_names[event.peak_robot_body] if event.peak_robot_body >= 0 else _NONE
            ),
            onset_time_s=event.onset_t,
            last_contact_time_s=event.last_t,
            end_time_s=event.last_t if ended else None,
            peak_force_n=max(event.peak_f, 0.0),
            peak_time_s=event.peak_t,
            peak_iso_force_ratio=event.peak_ratio,
            regions=tuple(keys[r] for r in event.regions),
            robot_bodies=tuple(self.body_names[b] for b in event.robot_bodies),
        )
