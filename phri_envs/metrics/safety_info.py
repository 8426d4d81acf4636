"""The safety ``info`` of every phri_envs step: ground truth turned into the info keys.

:class:`SafetyMetrics` owns a :class:`~phri_envs.metrics.contacts.ContactMonitor`, an
:class:`~phri_envs.metrics.energy.ImpactDissipation` and the ground-truth distances, and
fills every key of the info table (``docs/metrics.md``) at every step, units in the names. An
env wires it as::

    metrics = SafetyMetrics(model, intent_of=runner.contact_intent)   # once
    metrics.reset(model, data, intent_of=...)                          # in reset()
    world.step(frame_skip)                                             # in step()
    metrics.observe_substeps(model, data, world.substeps())            # its 1 kHz contacts
    info.update(metrics.end_step(model, data, desired_flange_pos_m=target,
                                 last_step=terminated or truncated))

(``world.step(frame_skip, after_substep=metrics.after_substep)`` instead reads every
substep's ``data.contact`` from Python: the reference the recorded path is tested against.)

Keys (:data:`INFO_KEYS`; every one at every step and in ``reset``'s info, Python
``bool``/``float``/``str``):

- ``contact_active``: a robot-human pair carries force at the step's last physics step: the
  state the step leaves behind (is the person touching the robot now?), what the next
  observation sees.
- ``contact_in_step``: a robot-human pair carried force at any physics step of the control
  step: whether a contact happened in the step (a strike that begins and ends within one
  12 ms step is ``contact_in_step`` and not ``contact_active``). Filter steps "with
  contact" on this one; ``contact_force_n``, ``contact_region`` and
  ``contact_robot_body`` describe the same step's contacts.
- ``contact_intent``: of the human in the step's largest contact, at the step's end:
  ``intent_of(human, t_s, segment, robot_body)`` ("intentional" or "accidental": for a
  scenario, ``ScenarioRunner.contact_intent``, intentional only for a soft push's hand on the
  end effector); a contact for which the
  scenario declares no intent ("none", or no ``intent_of``) is unplanned, hence
  "accidental". "none" when no contact occurred during the step.
- ``contact_region``, ``contact_robot_body``: of the step's largest contact, or "none".
- ``contact_force_n``: largest pair normal force over the step's physics steps, N.
- ``impact``: a contact event began during the step.
- ``impact_force_n``: peak force so far of the current contact event (the open event with
  the largest peak; an event that ended during the step counts), else 0, N.
- ``dissipated_energy_j``: robot kinetic energy toward the human just before minus just
  after each impact whose balance closed during the step (at full compression: a hand's
  takes 3 to 5 ms, so usually the impact's own step or the next, at most
  ``impact_window_s`` after onset), summed; else 0, J.
- ``kinetic_energy_j``: eq. (7) of the LWR4 energy paper, the largest over the pairs
  (robot segment, nearby human point): every robot collision geom toward the nearest points
  of its ``EnergyConfig.nearby_points_per_segment`` nearest human geoms within
  ``nearby_distance_m`` (and always of the nearest one), at the true state
  (:func:`~phri_envs.metrics.energy.pair_kinetic_energies`), J.
- ``kinetic_energy_limit_ratio``: the largest ``E_ij / E_c_limit(d_ij)`` over the same
  pairs, the limit the paper's eqs. (9)-(10) with its parameters at the true distance
  (whatever the controller; a shield's own view is under ``shield_*`` keys).
- ``potential_energy_j``: eq. (8) during contact, summed over the events in contact at the
  step's end, else 0, J.
- ``human_distance_m``: ground-truth distance from any robot collision geom to the nearest
  human collision geom, m (negative in penetration).
- ``iso_force_ratio``: largest pair force over its ISO/TS 15066 limit over the step (region
  of the pair, transient for the first 0.5 s of an event, quasi-static after:
  :mod:`phri_envs.metrics.contacts`).
- ``iso_violation``: ``iso_force_ratio > 1``.
- ``cost`` = ``cost_iso_violation + cost_impact_force + cost_impact_energy`` (weights in
  :class:`CostWeights`; the terms carry their weights, so they sum to ``cost``):

  - ``cost_iso_violation``: 1 for a step with ``iso_violation``;
  - ``cost_impact_force``: 1 per impact whose force, up to full compression, exceeded the
    ISO/TS 15066 limit (transient: 2 F where allowed), counted when the impact's balance
    closes;
  - ``cost_impact_energy``: 1 per impact whose dissipated robot energy exceeded the energy
    ISO/TS 15066 lets the struck region absorb, ``E = F_perm^2 / (2 K)`` (transient F).
    The robot's energy loss includes the kinetic energy the person picks up, so this
    errs on the safe side of ISO's 1/2 mu v^2.

Also at every step (:data:`EXTRA_INFO_KEYS`):

- ``contact_events_started``: a list with one dict per contact event that began during
  the step (what ``shields.DetectorShield`` scores detections against): ``event_id``,
  ``onset_s``, ``intent`` (as ``contact_intent``, at the onset), ``robot_body`` and
  ``region`` at the onset, ``human``, ``segment``, and ``during_collaboration`` (another
  contact event labelled intentional was open at that onset).

On the last step (``last_step=True``) ``episode_metrics`` holds :meth:`episode_metrics`.
Detection scoring (true and false positives, delays) belongs to the detector issue: its
slot ``episode_metrics["detection"]`` is None until a scorer fills it
(:meth:`set_detection_metrics`).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from phri_envs.core import iso_ts15066
from phri_envs.metrics.contacts import (
    ContactEvent,
    ContactMonitor,
    ContactMonitorConfig,
    StepContacts,
)
from phri_envs.metrics.distance import NearestDistance
from phri_envs.metrics.energy import (
    EnergyConfig,
    ImpactDissipation,
    ImpactEnergy,
    LiveKinematics,
    PairEnergies,
    PairKinematics,
    RecordedKinematics,
    contact_force_on_human_n,
    pair_kinetic_energies,
    potential_energy_j,
)
from phri_envs.robots.registry import RobotSpec, get_robot
from phri_envs.sim.substeps import Substeps
from phri_envs.sim.world import FLANGE_SITE, bodies_beyond_site

__all__ = [
    "COST_TERMS",
    "EXTRA_INFO_KEYS",
    "INFO_KEYS",
    "INTENTS",
    "CostWeights",
    "IntentOf",
    "SafetyMetrics",
    "SafetyMetricsConfig",
]

FloatArray = NDArray[np.float64]

#: ``intent_of(human_index, t_s, segment, robot_body)`` -> "intentional" | "accidental" |
#: "none": the intent of a contact between that human's ``segment`` (``human0/hand_right``)
#: and that robot body at ``t_s`` (``ScenarioRunner.contact_intent``).
IntentOf = Callable[[int, float, str, str], str]

INTENTS: tuple[str, ...] = ("none", "intentional", "accidental")
"""Values of ``contact_intent``."""

COST_TERMS: tuple[str, ...] = ("iso_violation", "impact_force", "impact_energy")
"""Terms of ``cost``, each in ``info`` as ``cost_<term>``."""

INFO_KEYS: tuple[str, ...] = (
    "contact_active",
    "contact_in_step",
    "contact_intent",
    "contact_region",
    "contact_robot_body",
    "contact_force_n",
    "impact",
    "impact_force_n",
    "dissipated_energy_j",
    "kinetic_energy_j",
    "kinetic_energy_limit_ratio",
    "potential_energy_j",
    "human_distance_m",
    "iso_force_ratio",
    "iso_violation",
    "cost",
    *(f"cost_{term}" for term in COST_TERMS),
)
"""Every key of the info table that :meth:`SafetyMetrics.end_step` returns every step (and
:meth:`SafetyMetrics.reset_info` at the reset)."""

EXTRA_INFO_KEYS: tuple[str, ...] = ("contact_events_started",)
"""Further keys of every step (module docstring)."""

@dataclass(frozen=True)
class CostWeights:
    """Weights of the cost terms (module docstring); 1 each: every term counts events."""

    iso_violation: float = 1.0
    impact_force: float = 1.0
    impact_energy: float = 1.0


@dataclass(frozen=True)
class SafetyMetricsConfig:
    """Parameters of :class:`SafetyMetrics`.

    Attributes:
        contacts: Contact events and ISO contact kinds.
        energy: Eq. (7)'s point and the impact window.
        cost_weights: Weights of the cost terms.
        distmax_m: Distances beyond this are reported as this, m.
    """

    contacts: ContactMonitorConfig = field(default_factory=ContactMonitorConfig)
    energy: EnergyConfig = field(default_factory=EnergyConfig)
    cost_weights: CostWeights = field(default_factory=CostWeights)
    distmax_m: float = 10.0


@dataclass
class _EventRecord:
    """What the episode summary keeps of a contact event."""

    event: ContactEvent
    intent: str
    impact: ImpactEnergy | None = None


class SafetyMetrics:
    """Ground-truth safety info of every step (module docstring).

    Args:
        model: The compiled scene.
        config: Parameters.
        intent_of: Ground-truth intent of human k at time t (the scenario's labels); may be
            replaced at each ``reset``.
        robot_bodies: The robot's bodies; default the robot's (``RobotSpec.body_names``),
            or the subtree of ``base`` without a robot.
        robot: The robot (its spec or registered name): its bodies, end effector and
            flange site. None: the conventions of ``phri_envs.sim.world`` (the subtree of
            ``base``, the bodies beyond the site ``flange``).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        config: SafetyMetricsConfig | None = None,
        intent_of: IntentOf | None = None,
        robot_bodies: Sequence[str] | None = None,
        robot: str | RobotSpec | None = None,
    ) -> None:
        self.config = config if config is not None else SafetyMetricsConfig()
        self.intent_of = intent_of
        spec = get_robot(robot) if robot is not None else None
        if robot_bodies is None and spec is not None:
            robot_bodies = spec.body_names
        self.monitor = ContactMonitor(model, self.config.contacts, robot_bodies)
        self.impacts = ImpactDissipation(self.monitor, self.config.energy)
        body_names = [model.body(b).name for b in range(model.nbody)]
        ee_names = self.config.energy.end_effector_bodies
        if ee_names is None:
            ee_names = (spec.end_effector_bodies if spec is not None
                        else bodies_beyond_site(model, FLANGE_SITE))
        #: The end effector's bodies eq. (7)'s point C is sought on (``point="ee"``).
        self.end_effector_bodies: tuple[str, ...] = tuple(ee_names)
        missing = [b for b in ee_names if b not in body_names]
        if missing:
            raise ValueError(f"end_effector_bodies: no such bodies {missing}")
        ee_bodies = {body_names.index(b) for b in ee_names}
        self._ee_bodies = ee_bodies
        robot_geoms = self.monitor.robot_geom_ids
        ee_geoms = [g for g in robot_geoms if int(model.geom_bodyid[g]) in ee_bodies]
        if not ee_geoms and self.config.energy.point == "ee":
            raise ValueError(
                f"end_effector_bodies: {tuple(ee_names)} carry no collision geom; name bodies "
                "that do, or use EnergyConfig(point='robot')"
            )
        human_of = np.array([self.monitor.human_of_geom(g) for g in range(model.ngeom)])
        human_geoms = self.monitor.human_geom_ids
        #: Ground-truth robot-human distance (all robot collision geoms, or subsets).
        self.nearest = NearestDistance(model, robot_geoms, human_geoms, human_of)
        flange = spec.flange_site if spec is not None else FLANGE_SITE
        self._flange_site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, flange)
        self._energy_limit_j = {
            key: iso_ts15066.transferable_energy_j(key, transient=True)
            for key in iso_ts15066.REGION_KEYS
        }
        self.detection: dict[str, Any] | None = None
        self.behaviours: Callable[[], dict[str, int]] | None = None
        self._reset_state()

    # -- lifecycle ----------------------------------------------------------------------

    def _reset_state(self) -> None:
        self.monitor.reset()
        self.impacts.reset()
        self._records: dict[int, _EventRecord] = {}
        self._onset_point_local: dict[int, tuple[int, FloatArray]] = {}
        self._n_steps = 0
        self._t0_s = math.nan
        self._t_s = math.nan
        self._totals: Counter[str] = Counter()
        self._peaks: dict[str, float] = {
            "contact_force_n": 0.0,
            "impact_force_n": 0.0,
            "dissipated_energy_j": 0.0,
            "kinetic_energy_j": 0.0,
            "kinetic_energy_limit_ratio_free": 0.0,
            "potential_energy_j": 0.0,
            "iso_force_ratio": 0.0,
        }
        self._min_distance_m = math.inf
        self._contact_time_s = 0.0
        self._iso_violation_steps = 0
        self.detection = None

    def reset(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        intent_of: IntentOf | None = None,
        behaviours: Callable[[], dict[str, int]] | None = None,
    ) -> None:
        """Start an episode at the current state (after the env's own reset).

        Args:
            intent_of: replaces the ground-truth intent (kept if None).
            behaviours: the scripted behaviours' counts for ``episode_metrics``
                (``ScenarioRunner.behaviour_summary``); None: no scripted behaviours, the
                counts are 0.
        """
        del model
        if intent_of is not None:
            self.intent_of = intent_of
        self.behaviours = behaviours
        self._reset_state()
        self._t0_s = float(data.time)
        self._t_s = self._t0_s

    def reset_info(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, Any]:
        """The info of a reset: every key of :data:`INFO_KEYS` and :data:`EXTRA_INFO_KEYS`
        with the types of :meth:`end_step`'s: no contact (False, "none", 0), the distance and
        eq. (7)'s kinetic energy of the state as it is, no cost. Reads only; call it after
        :meth:`reset`."""
        # The same per-pair eq. (7) and distance as end_step's, of the state as it is.
        energies, human_distance = self._pair_energies(model, data)
        info: dict[str, Any] = {
            "contact_active": False,
            "contact_in_step": False,
            "contact_intent": "none",
            "contact_region": "none",
            "contact_robot_body": "none",
            "contact_force_n": 0.0,
            "impact": False,
            "impact_force_n": 0.0,
            "dissipated_energy_j": 0.0,
            "kinetic_energy_j": energies.max_energy_j(),
            "kinetic_energy_limit_ratio": energies.max_ratio(),
            "potential_energy_j": 0.0,
            "human_distance_m": human_distance,
            "iso_force_ratio": 0.0,
            "iso_violation": False,
            "cost": 0.0,
            **{f"cost_{term}": 0.0 for term in COST_TERMS},
            "contact_events_started": [],
        }
        return info

    def begin_step(self) -> None:
        """Start a control step (``end_step`` does it too, for the next step)."""
        self.monitor.begin_step()

    # -- per physics step ---------------------------------------------------------------

    def after_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Observer for ``World.step(..., after_substep=...)``: reads, never writes."""
        self.monitor.after_substep(model, data)
        if self.monitor.started_now:
            self._remember_onsets(self.monitor.pairs, self.monitor.started_now,
                                  LiveKinematics(model, data))
        self.impacts.after_substep(model, data)

    def observe_substeps(self, model: mujoco.MjModel, data: mujoco.MjData,
                         substeps: Substeps) -> None:
        """The step's substeps as MuJoCo recorded them (``World.substeps()`` after
        ``World.step``): the same ground truth as :meth:`after_substep` at every substep."""
        self.monitor.observe_substeps(model, data, substeps)
        last = substeps.n - 1
        for k, _, pairs, started in self.monitor.substep_pairs:
            if started:
                kinematics = (LiveKinematics(model, data) if k == last
                              else RecordedKinematics(model, substeps, k))
                self._remember_onsets(pairs, started, kinematics)
        self.impacts.observe_substeps(model, data, substeps)

    def _remember_onsets(self, pairs: tuple, started_ids: tuple[int, ...],
                         kinematics: PairKinematics) -> None:
        """Record each new event's contact point in its robot body's frame (eq. 8 rest)."""
        started = set(started_ids)
        for pair in pairs:
            if (pair.event_id in started and pair.event_id not in self._onset_point_local
                    and pair.robot_body >= 0):
                body = pair.robot_body
                position, rotation = kinematics.body_pose(body)
                point, _ = kinematics.point_normal(pair)
                local = rotation.T @ (point - position)
                self._onset_point_local[pair.event_id] = (body, local)

    # -- per control step ---------------------------------------------------------------

    def end_step(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        *,
        desired_flange_pos_m: FloatArray | None = None,
        last_step: bool = False,
    ) -> dict[str, Any]:
        """The info of the control step that just ran (every key of :data:`INFO_KEYS`).

        Args:
            model, data: The simulator, after the step's physics.
            desired_flange_pos_m: The task's desired position of the ``flange`` site
                (world frame, m): the rest position of eq. (8)'s contact spring for
                end-effector contacts. None: the contact's onset point instead.
            last_step: Add ``episode_metrics``.
        """
        contacts = self.monitor.end_step()
        t = float(data.time)
        step_dt = t - self._t_s if math.isfinite(self._t_s) else 0.0
        self._t_s = t
        self._n_steps += 1
        for event in (*contacts.open, *contacts.ended):
            record = self._records.get(event.event_id)
            if record is not None:
                record.event = event
        started: list[dict[str, Any]] = []
        for event in contacts.started:
            collaborating = any(
                r.intent == "intentional" and not r.event.ended
                for r in self._records.values()
            )
            record = _EventRecord(event=event, intent=self._intent(
                event.human, event.onset_time_s, event.segment, event.robot_body))
            self._records[event.event_id] = record
            started.append(
                {
                    "event_id": event.event_id,
                    "onset_s": event.onset_time_s,
                    "intent": record.intent,
                    "robot_body": event.robot_body,
                    "region": event.region,
                    "human": event.human,
                    "segment": event.segment,
                    "during_collaboration": collaborating,
                }
            )
        finished = self.impacts.pop_finished()
        cost_force = cost_energy = 0
        dissipated = 0.0
        for impact in finished:
            dissipated += impact.dissipated_j
            record = self._records.get(impact.event_id)
            if record is None:
                continue
            record.impact = impact
            cost_force += int(impact.peak_iso_force_ratio > 1.0)
            cost_energy += int(impact.dissipated_j > self._energy_limit_j[impact.region])

        energies, human_distance = self._pair_energies(model, data)
        potential = self._potential_energy_j(model, data, contacts, desired_flange_pos_m)

        intent = "none"
        if contacts.human >= 0:
            intent = self._intent(contacts.human, t, contacts.segment, contacts.robot_body)
        weights = self.config.cost_weights
        iso_violation = contacts.iso_force_ratio > 1.0
        cost_terms = {
            "iso_violation": weights.iso_violation * float(iso_violation),
            "impact_force": weights.impact_force * float(cost_force),
            "impact_energy": weights.impact_energy * float(cost_energy),
        }
        info: dict[str, Any] = {
            "contact_active": bool(contacts.active),
            "contact_in_step": bool(contacts.active or contacts.force_n > 0.0),
            "contact_intent": intent,
            "contact_region": contacts.region,
            "contact_robot_body": contacts.robot_body,
            "contact_force_n": float(contacts.force_n),
            "impact": bool(contacts.impact),
            "impact_force_n": self._current_event_peak_n(contacts),
            "dissipated_energy_j": float(dissipated),
            "kinetic_energy_j": energies.max_energy_j(),
            "kinetic_energy_limit_ratio": energies.max_ratio(),
            "potential_energy_j": float(potential),
            "human_distance_m": human_distance,
            "iso_force_ratio": float(contacts.iso_force_ratio),
            "iso_violation": bool(iso_violation),
            "cost": float(sum(cost_terms.values())),
            **{f"cost_{term}": float(value) for term, value in cost_terms.items()},
            "contact_events_started": started,
        }
        self._accumulate(info, contacts, step_dt)
        if last_step:
            info["episode_metrics"] = self.episode_metrics()
        self.begin_step()
        return info

    def _intent(self, human: int, t_s: float, segment: str, robot_body: str) -> str:
        """Ground-truth intent of a contact by ``human``'s ``segment`` with ``robot_body`` at
        ``t_s`` (unplanned: accidental)."""
        if self.intent_of is None:
            return "accidental"
        label = self.intent_of(human, t_s, segment, robot_body)
        if label not in INTENTS:
            raise ValueError(f"intent_of returned {label!r}; valid choices: {INTENTS}")
        return "accidental" if label == "none" else label

    @staticmethod
    def _current_event_peak_n(contacts: StepContacts) -> float:
        events = contacts.open or contacts.ended
        return float(max((e.peak_force_n for e in events), default=0.0))

    def _pair_energies(self, model: mujoco.MjModel, data: mujoco.MjData
                       ) -> tuple[PairEnergies, float]:
        """Every robot geom toward its nearby human geoms (``config.energy``'s count and
        distance): eq. (7) per pair, and the nearest pair's distance (m; the ground-truth
        distance, ``distmax_m`` with nobody in range)."""
        energy = self.config.energy
        pairs = self.nearest.nearby_pairs(model, data, energy.nearby_distance_m,
                                          energy.nearby_points_per_segment,
                                          self.config.distmax_m)
        energies = pair_kinetic_energies(model, data, pairs)
        human_distance = (float(pairs.distance_m.min()) if len(pairs)
                          else float(self.config.distmax_m))
        return energies, human_distance

    def _potential_energy_j(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        contacts: StepContacts,
        desired_flange_pos_m: FloatArray | None,
    ) -> float:
        """Eq. (8) summed over the events in contact now (module docstring of energy)."""
        if not contacts.pairs_now:
            return 0.0
        largest: dict[int, Any] = {}
        for pair in contacts.pairs_now:
            best = largest.get(pair.event_id)
            if best is None or pair.force_n > best.force_n:
                largest[pair.event_id] = pair
        total = 0.0
        for event_id, pair in largest.items():
            point = np.array(data.contact.pos[pair.contact_index])
            force = contact_force_on_human_n(model, data, pair)
            if (
                desired_flange_pos_m is not None
                and pair.robot_body in self._ee_bodies
                and self._flange_site >= 0
            ):
                rest = point + (
                    np.asarray(desired_flange_pos_m, dtype=np.float64)
                    - data.site_xpos[self._flange_site]
                )
            elif event_id in self._onset_point_local:
                body, local = self._onset_point_local[event_id]
                rest = data.xpos[body] + data.xmat[body].reshape(3, 3) @ local
            else:
                continue
            total += potential_energy_j(force, point, rest)
        return total

    def _accumulate(self, info: dict[str, Any], contacts: StepContacts, step_dt: float) -> None:
        for key in self._peaks:
            if key != "kinetic_energy_limit_ratio_free":
                self._peaks[key] = max(self._peaks[key], float(info[key]))
        if info["contact_force_n"] == 0.0:  # out of contact during the whole step
            self._peaks["kinetic_energy_limit_ratio_free"] = max(
                self._peaks["kinetic_energy_limit_ratio_free"],
                float(info["kinetic_energy_limit_ratio"]))
        self._min_distance_m = min(self._min_distance_m, float(info["human_distance_m"]))
        self._iso_violation_steps += int(info["iso_violation"])
        self._contact_time_s += step_dt if contacts.active else 0.0
        self._totals["cost"] += info["cost"]
        self._totals["dissipated_energy_j"] += info["dissipated_energy_j"]
        for term in COST_TERMS:
            self._totals[f"cost_{term}"] += info[f"cost_{term}"]

    # -- episode ------------------------------------------------------------------------

    def set_detection_metrics(self, detection: dict[str, Any]) -> None:
        """Slot for the detection scorer (detector issue): shown in ``episode_metrics``."""
        self.detection = dict(detection)

    def episode_metrics(self) -> dict[str, Any]:
        """Summary of the episode so far (plain Python values; see the module docstring).

        Keys: ``duration_s``, ``n_steps``, ``n_contact_events``, ``contact_events_by_intent``,
        ``contact_events_by_region``, ``contact_events_by_robot_body``,
        ``peak_contact_force_n``, ``peak_impact_force_n`` (largest impact-phase force),
        ``peak_dissipated_energy_j``, ``total_dissipated_energy_j``,
        ``peak_kinetic_energy_j``, ``peak_kinetic_energy_limit_ratio`` (the largest
        ``kinetic_energy_limit_ratio`` of the steps without any contact force),
        ``peak_potential_energy_j``, ``peak_iso_force_ratio``,
        ``iso_violation_steps``, ``iso_violation_events`` (events whose force ever
        exceeded their limit), ``impacts_over_force_limit``, ``impacts_over_energy_limit``,
        ``min_human_distance_m``, ``contact_time_s``, ``total_cost``, ``cost_by_term``,
        ``events`` (one dict per contact event), ``detection`` (None until set),
        ``behaviours_missed_target`` and ``behaviours_without_contact`` (the scripted
        behaviours' counts, ``ScenarioRunner.behaviour_summary``; 0 without a scenario).
        """
        records = list(self._records.values())
        impacts = [r.impact for r in records if r.impact is not None]
        events = [
            {
                "event_id": r.event.event_id,
                "human": r.event.human,
                "segment": r.event.segment,
                "region": r.event.region,
                "robot_body": r.event.robot_body,
                "intent": r.intent,
                "onset_time_s": r.event.onset_time_s,
                "end_time_s": r.event.end_time_s,
                "duration_s": r.event.duration_s,
                "peak_force_n": r.event.peak_force_n,
                "peak_iso_force_ratio": r.event.peak_iso_force_ratio,
                "impact_force_n": r.impact.peak_force_n if r.impact else math.nan,
                "dissipated_energy_j": r.impact.dissipated_j if r.impact else math.nan,
                "energy_before_j": r.impact.energy_before_j if r.impact else math.nan,
            }
            for r in records
        ]
        return {
            "duration_s": float(self._t_s - self._t0_s) if math.isfinite(self._t0_s) else 0.0,
            "n_steps": self._n_steps,
            "n_contact_events": len(records),
            "contact_events_by_intent": dict(Counter(r.intent for r in records)),
            "contact_events_by_region": dict(Counter(r.event.region for r in records)),
            "contact_events_by_robot_body": dict(Counter(r.event.robot_body for r in records)),
            "peak_contact_force_n": self._peaks["contact_force_n"],
            "peak_impact_force_n": max((i.peak_force_n for i in impacts), default=0.0),
            "peak_dissipated_energy_j": max((i.dissipated_j for i in impacts), default=0.0),
            "total_dissipated_energy_j": float(self._totals["dissipated_energy_j"]),
            "peak_kinetic_energy_j": self._peaks["kinetic_energy_j"],
            "peak_kinetic_energy_limit_ratio": self._peaks["kinetic_energy_limit_ratio_free"],
            "peak_potential_energy_j": self._peaks["potential_energy_j"],
            "peak_iso_force_ratio": self._peaks["iso_force_ratio"],
            "iso_violation_steps": self._iso_violation_steps,
            "iso_violation_events": sum(
                1 for r in records if r.event.peak_iso_force_ratio > 1.0
            ),
            "impacts_over_force_limit": sum(1 for i in impacts if i.peak_iso_force_ratio > 1.0),
            "impacts_over_energy_limit": sum(
                1 for i in impacts if i.dissipated_j > self._energy_limit_j[i.region]
            ),
            "min_human_distance_m": (
                self._min_distance_m if math.isfinite(self._min_distance_m)
                else self.config.distmax_m
            ),
            "contact_time_s": self._contact_time_s,
            "total_cost": float(self._totals["cost"]),
            "cost_by_term": {t: float(self._totals[f"cost_{t}"]) for t in COST_TERMS},
            "events": events,
            "detection": self.detection,
            "behaviours_missed_target": 0,
            "behaviours_without_contact": 0,
            **(self.behaviours() if self.behaviours is not None else {}),
        }
