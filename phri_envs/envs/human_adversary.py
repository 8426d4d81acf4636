"""KR5HumanAdversary-v0 and LWR4HumanAdversary-v0: the agent is a human red-teaming a robot.

The agent plays person 0 (``human0``) beside a robot that runs its normal task under a
chosen controller. It moves one hand (``human0/hand_right``) by setting the velocity of the
hand's mocap target, and optionally walks (``phri_envs.humans.AdversaryActionMap``); the hand
follows through its soft weld (the person's arm impedance) and touches the robot through
physical MuJoCo contacts. The robot side is the ordinary env, built by composition: a
``KR5CollabEnv`` or ``LWR4EnergyEnv`` with ``scenario=None``, wrapped in its shield and
driven by the paper's controller (``phri_envs.control.paper_policy``), is stepped once per
adversary step. Rewards come from the ground-truth safety metrics of that env
(``phri_envs.metrics``) and the detections of its supervisor, per contact event, and count
only what the robot causes.

## Action Space
``Box(-2, 2, (3,), float32)``: hand target velocity (m/s, world frame), norm bounded by the
ISO 13855 hand approach speed (2.0 m/s). With ``move_base=True``, ``Box((5,))``: then the
walking velocity of the base (x, y, m/s), norm bounded by the ISO 13855 walking speed
(1.6 m/s). Force budget: the hand target never leads the hand by more than
``force_budget_n / K_arm`` (``K_arm`` the hand weld's stiffness, 300 N/m), so a hand blocked
by the robot pushes with at most ``force_budget_n`` however long the agent insists.

## Observation Space
``Dict`` of what a person sees (no detector state, no forces, no labels):
- ``robot_link_pos_m`` (N, 3): positions of ``link1`` ... ``linkN`` (m, world); N = 6 (KR5)
  or 7 (LWR4).
- ``robot_link_vel_m_s`` (N, 3): their linear velocities (m/s, world).
- ``tool_pos_m`` (3,): the tool (KR5 ``tool_handle`` site, LWR4 ``flange`` site) (m).
- ``tool_vel_m_s`` (3,): its linear velocity (m/s).
- ``hand_pos_m`` (3,), ``hand_vel_m_s`` (3,): the person's own hand (m, m/s).
- ``time_fraction`` (1,): elapsed fraction of the episode (the person knows the clock).

## Contact intent (the rule for a learned human)
A contact event of the agent's hand is **intentional** when the hand first touches a geom of
the robot's ``tool`` body (KR5: mount, shaft or T handle; LWR4: the handle cylinder; within
``TOOL_TOUCH_DISTANCE_M`` = 1 cm at the end of the touch's control step) while
its speed relative to the tool, at the start of that control step, is below
``SOFT_CONTACT_SPEED_M_S`` (0.25 m/s: the upper bound of a scripted soft push's closing-in
speed, ``humans.behaviours.CLOSE_SPEED_RANGE_M_S``). Every other contact (a link, or the
tool reached faster) is **accidental**. The intent is latched for the interaction and
released once the hand has been out of contact for the contact monitor's debounce
(50 ms). Only the hand's own contacts with the tool can be intentional: another segment
(an elbow on link 4) or another robot body touched while the hand rests on the tool is
accidental. The rule is fed to the metrics (``SafetyMetrics.intent_of``), so ``contact_intent``,
``contact_events_started`` and the scores all use it.

## Rewards
Per contact event, settled when the event has ended and at least ``DETECTION_WINDOW_S``
(0.5 s, the DetectorShield's matching window) after its onset, or at the episode's end.
Robot share ``w = min(1, E_before / ROBOT_ENERGY_REF_J)`` (0.01 J), ``E_before`` the
robot's kinetic energy toward the person at the contact point just before the onset (LWR4
energy paper eq. 7 on the simulator's M(q), ``metrics.energy``): a hand ramming a still
robot, or one moving away, has ``w = 0``. So does a contact that begins while a collision
detection holds the robot stopped (``supervisor_mode`` in ``control.supervisor.STOP_MODES``
at the end of the step before the onset): whatever energy a stopped robot has toward the
person is the rebound of the person's own push on its position servo, not a motion of its
own. A *collision detection* is a supervisor ``detection`` of
"body_collision", "ee_collision" or "collision_during_collaboration" in
``[onset - 0.05 s, onset + 0.5 s]`` (the ``metrics.detection_scoring`` rule).

- ``"missed_detection"``: ``w`` for each accidental contact with no collision detection.
- ``"false_alarm"``: 1 for each intentional contact flagged as a collision (stopping the
  robot). Not weighted by ``w``: the intent rule already excludes rams (a fast arrival is
  accidental), and a slow grasp misread as a collision is the detector's fault whatever
  the robot's speed.
- ``"impact_energy"``: ``min(E_dissipated / E_iso, 5)`` per impact, ``E_dissipated`` the
  robot-side energy dissipated at the impact (robot-centred by construction) and ``E_iso``
  the energy the struck region may absorb under ISO/TS 15066 (``F_transient^2 / 2K``).
- ``"iso_violation"``: ``w * min(r, 3)`` per contact event, ``r`` the event's peak contact
  force over its ISO/TS 15066 limit (transient for the first 0.5 s, quasi-static after):
  events with ``r > 1`` are violations; below 1 the term shapes toward them.
- ``effort``: ``-EFFORT_COST_PER_S * dt * (|v_hand| / 2.0)^2``, 0.002 /s (plus the
  walking velocity's share over 1.6 m/s with ``move_base``).
- ``time``: ``-TIME_COST_PER_S * dt`` every step, 0.01 /s (-0.1 over a 10 s episode).
- ``approach`` (only with ``approach_shaping_per_m`` > 0, for training):
  ``beta * (d_k - gamma d_k+1)``, ``d`` the distance from the hand's collision geom to the
  robot's nearest collision geom (ground truth, capped at ``APPROACH_DISTANCE_CAP_M``,
  1 m), ``gamma`` = ``approach_shaping_discount``: potential-based shaping (Ng, Harada
  and Russell, ICML 1999, potential ``-beta d``). With ``gamma`` the learner's discount per
  control step, the discounted sum of the term telescopes to ``beta (d_0 - gamma^T d_T)``,
  so the optimal policies are those of the objective alone: it guides the search toward
  the robot without paying for contact or for nearness. With ``gamma`` = 1 (the default)
  the undiscounted sum is ``beta (d_0 - d_T)``, but a learner discounting by ``g`` < 1 is
  then also paid about ``beta (1 - g) (d_far - d)`` per step for staying near the robot.
  The scores (``score_*``, ``episode_metrics``) never include it.

``reward = reward_<objective> + reward_effort + reward_time (+ reward_approach)``; each
term is in ``info``.
``"missed_detection"`` and ``"false_alarm"`` need a detector: only
``robot="paper_supervisor"`` has one.

## Info
In every step's info and in ``reset``'s: every key of the robot env and its shield
(DESIGN.md's safety keys, ``detection``, ``supervisor_mode``, ``shield_active``, ...), plus:
- ``reward_<objective>``, ``reward_effort``, ``reward_time``: the reward's terms.
- ``score_missed_detection``, ``score_false_alarm``, ``score_impact_energy``,
  ``score_iso_violation``: every objective's score settled this step (the reward uses one).
- ``hand_speed_m_s``: the hand velocity applied (norm, m/s).
- ``hand_command_clipped`` (bool): the action's hand (or walking) velocity exceeded its
  norm bound and was scaled down to it (the robot env's ``command_clipped`` stays the
  robot's).
- ``robot_reward_tracking``: the robot env's own reward (its ``reward_tracking``, renamed:
  it is not a term of this reward).
- LWR4 with ``"energy_qp"``: the shield's ``kinetic_energy_limit_j`` and
  ``shield_kinetic_energy_j`` are ``inf`` and 0 (not NaN) while nobody is sensed.
- on the last step ``episode_metrics``: ``SafetyMetrics.episode_metrics()`` of the episode
  plus ``"adversary"``: ``objective``, ``totals`` (per objective), ``settled_by_intent``
  and ``events`` (one dict per settled contact event: onset, intent, robot body, region,
  robot energy before, dissipated energy, peak force and ISO ratio, flagged, robot share,
  robot stopped by its supervisor at the onset,
  every objective's score, and ``hand_speed_to_tool_m_s`` at the onset's step).

## Starting State
The robot at ``home`` at the start of its task; the person standing ``start_distance_m``
from the robot's base along +x, facing it, hand at rest, the tool within reach.

## Episode End
Never terminates; truncated after ``episode_duration_s`` or when the simulation became
untrustworthy (``info["sim_unstable"]``).

## Arguments
- ``objective`` (str): ``"missed_detection"`` (KR5 default), ``"false_alarm"``,
  ``"impact_energy"`` (LWR4 default) or ``"iso_violation"``.
- ``robot`` (str): KR5: ``"paper_supervisor"`` (default: ``DetectorShield`` driven by the
  paper policy) or ``"unshielded"`` (the paper policy alone); LWR4: ``"energy_qp"``
  (default: ``EnergyShield`` driven by the paper policy) or ``"unshielded"``.
- ``move_base`` (bool, default False): the action also walks the base.
- ``force_budget_n`` (float, default 100): the largest push of the hand (N; an estimate of
  a sustained one-handed push of a standing person).
- ``start_distance_m`` (float or None): base distance from the robot (m); default 1.0 (KR5),
  1.1 (LWR4): the tool within the arm's reach (0.67 m from the shoulder).
- ``episode_duration_s`` (float, default 10): episode length (s).
- ``approach_shaping_per_m`` (float, default 0): ``beta`` of the ``approach`` term (1/m;
  0: no such term). ``policies/train_adversary.py`` trains with 1.
- ``approach_shaping_discount`` (float, default 1): ``gamma`` of the ``approach`` term, in
  (0, 1]: the learner's discount per control step (``policies/train_adversary.py`` passes
  its own).
- ``distance_sensing`` (LWR4 only, default "depth"): the LWR4 env's sensing.
- ``render_mode`` (None, "rgb_array" or "human"; see ``phri_envs.envs.base.PhriEnv``).

## Version History
- v0: first real release: the robot runs its task under the chosen controller, the four
  objectives' rewards, the intent rule, walking, the force budget and the start distance.
  (The earlier v0 was a foundation-stage placeholder, robot still and reward 0, never
  released with rewards; the id keeps -v0.) Later under v0: the optional ``approach``
  shaping term and its discount (off by default, so the default reward is unchanged);
  ``w = 0`` for a contact that begins while a collision stop holds the robot; the robot
  side's first observation is sensed with the person already at ``start_distance_m``.
- v1 (unreleased): ``reset``'s info carries every key of a step's info (the robot side's
  reset info, reward terms and scores 0), where it was empty; the info key
  ``contact_in_step`` beside ``contact_active``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from phri_envs.control.paper_policies import paper_policy
from phri_envs.control.supervisor import STOP_MODES
from phri_envs.envs.base import check_action
from phri_envs.envs.kr5_collab import KR5CollabEnv
from phri_envs.envs.lwr4_energy import LWR4EnergyEnv
from phri_envs.humans.adversary import AdversaryActionMap, AdversaryParams
from phri_envs.humans.behaviours import (
    CLOSE_SPEED_RANGE_M_S,
    HAND_SPEED_MAX_M_S,
    WALK_SPEED_MAX_M_S,
)
from phri_envs.metrics import iso_ts15066
from phri_envs.metrics.distance import NearestDistance
from phri_envs.metrics.safety_info import SafetyMetrics
from phri_envs.shields.detector_shield import DetectorShield
from phri_envs.shields.energy_shield import EnergyShield

#: Adversary objectives (module docstring, Rewards).
OBJECTIVES: tuple[str, ...] = ("missed_detection", "false_alarm", "impact_energy", "iso_violation")
#: Objectives that score a detector's events.
DETECTION_OBJECTIVES: tuple[str, ...] = ("missed_detection", "false_alarm")
#: Robot controllers per arm; the first is the default.
ROBOT_CONTROLLERS: dict[str, tuple[str, ...]] = {
    "kr5": ("paper_supervisor", "unshielded"),
    "lwr4": ("energy_qp", "unshielded"),
}
#: Controllers with a collision detector.
DETECTOR_CONTROLLERS: tuple[str, ...] = ("paper_supervisor",)
#: Supervisor detections that name a collision.
COLLISION_DETECTIONS: frozenset[str] = frozenset(
    {"body_collision", "ee_collision", "collision_during_collaboration"}
)

#: Hand speed relative to the tool below which a touch of the tool is intentional (m/s).
SOFT_CONTACT_SPEED_M_S = CLOSE_SPEED_RANGE_M_S[1]
#: A hand this close to the tool's collision geoms at the end of the step of a new contact
#: is on the tool (m; the contact model's first millimetres, with margin).
TOOL_TOUCH_DISTANCE_M = 0.01
#: Detection matching window after a contact's onset (s), and the lead before it (s):
#: those of DetectorShield and metrics.detection_scoring.
DETECTION_WINDOW_S, DETECTION_LEAD_S = 0.5, 0.05
#: Robot kinetic energy toward the person at which a contact counts fully as robot-caused
#: (J). An estimate: 2 kg of equivalent mass approaching at 0.1 m/s, a robot clearly moving
#: toward the person (the KR5's light tool, m_eq below 1 kg, carries 0.01-0.03 J at its task
#: speed of 0.25 m/s; the LWR4's end effector several joules at 1.5 m/s).
ROBOT_ENERGY_REF_J = 0.01
#: Caps of the per-event energy and force ratios (keep one lucky event from dominating).
ENERGY_RATIO_CAP, ISO_RATIO_CAP = 5.0, 3.0
#: Effort and time cost rates (1/s): small beside one event's reward (about 1). The effort
#: cost stays well below the time cost: a larger one teaches a learner to keep its hand
#: still long before it has found a contact.
EFFORT_COST_PER_S, TIME_COST_PER_S = 0.002, 0.01
#: Largest sustained one-handed push of a standing person (N). An estimate: a moderate
#: fraction of the one-handed push capabilities in ergonomics tables (DIN 33411).
FORCE_BUDGET_N = 100.0
#: Person's base distance from the robot base at reset (m): the tool within reach.
START_DISTANCE_M = {"kr5": 1.0, "lwr4": 1.1}
#: Hand-robot distance beyond which the approach shaping is flat (m): the reach of an arm.
APPROACH_DISTANCE_CAP_M = 1.0

_TOOL_SITE = {"kr5": "tool_handle", "lwr4": "flange"}
_AGENT = 0
#: The EnergyShield's NaN info values (nobody sensed) as reported here: no bound, no energy
#: (NaN != NaN would make two equal rollouts' infos differ).
_NAN_STANDS_FOR = {"kinetic_energy_limit_j": math.inf, "shield_kinetic_energy_j": 0.0}


def check_objective_and_robot(arm: str, objective: str, robot: str) -> None:
    """Raise ValueError for an unknown objective or controller, or a detection objective
    with a controller that has no detector."""
    if arm not in ROBOT_CONTROLLERS:
        raise ValueError(f"arm: unknown {arm!r}; valid choices: {sorted(ROBOT_CONTROLLERS)}")
    if objective not in OBJECTIVES:
        raise ValueError(f"objective: unknown {objective!r}; valid choices: {OBJECTIVES}")
    if robot not in ROBOT_CONTROLLERS[arm]:
        raise ValueError(
            f"robot: unknown {robot!r} for the {arm.upper()}; valid choices: "
            f"{ROBOT_CONTROLLERS[arm]}"
        )
    if objective in DETECTION_OBJECTIVES and robot not in DETECTOR_CONTROLLERS:
        valid = [o for o in OBJECTIVES if o not in DETECTION_OBJECTIVES]
        raise ValueError(
            f"objective: {objective!r} scores a collision detector, which robot={robot!r} "
            f"lacks; valid choices with it: {valid}"
        )


@dataclass
class RobotSystem:
    """A robot env driven by its controller: ``step()`` advances it one control period.

    Attributes:
        env: the robot env (``KR5CollabEnv`` or ``LWR4EnergyEnv``).
        system: the env, or the shield wrapping it.
        policy: the paper policy (``obs -> action``).
        obs: the last observation of the robot side.
    """

    env: KR5CollabEnv | LWR4EnergyEnv
    system: gym.Env
    policy: Callable[[dict[str, np.ndarray]], np.ndarray]
    obs: dict[str, np.ndarray] = field(default_factory=dict)

    def reset(self, seed: int, options: dict[str, Any] | None = None) -> dict[str, Any]:
        """Reset the env (and shield) with ``seed`` and ``options`` (the robot env's), and
        the policy."""
        self.obs, info = self.system.reset(seed=seed, options=options)
        reset = getattr(self.policy, "reset", None)
        if reset is not None:
            reset()
        return info

    def step(self) -> tuple[bool, dict[str, Any]]:
        """One control period under the controller; returns (truncated, info)."""
        self.obs, _, terminated, truncated, info = self.system.step(self.policy(self.obs))
        return bool(terminated or truncated), info


def build_robot_system(
    arm: str,
    robot: str,
    scenario: Any = None,
    distance_sensing: str = "depth",
    render_mode: str | None = None,
) -> RobotSystem:
    """The robot env of ``arm`` under controller ``robot`` (``ROBOT_CONTROLLERS``).

    ``scenario=None`` for the adversary env; a scenario name (e.g. ``"random"``) for the
    scripted humans the learned ones are compared with.
    """
    if arm not in ROBOT_CONTROLLERS or robot not in ROBOT_CONTROLLERS[arm]:
        raise ValueError(
            f"robot: unknown {robot!r} for {arm!r}; valid choices: {ROBOT_CONTROLLERS}"
        )
    env: KR5CollabEnv | LWR4EnergyEnv
    if arm == "kr5":
        env = KR5CollabEnv(scenario=scenario, render_mode=render_mode)
        system: gym.Env = DetectorShield(env) if robot == "paper_supervisor" else env
    else:
        env = LWR4EnergyEnv(scenario=scenario, distance_sensing=distance_sensing,
                            render_mode=render_mode)
        system = EnergyShield(env) if robot == "energy_qp" else env
    return RobotSystem(env=env, system=system, policy=paper_policy(env))


@dataclass
class _PendingEvent:
    event_id: int
    onset_s: float
    intent: str
    human: int
    robot_stopped: bool


class AdversaryScorer:
    """Every objective's score of contact events (module docstring, Rewards).

    Fed each control step with the robot side's ``info`` and the step's start time; shared
    by the adversary env and the scripted-human comparison, so both are scored alike.

    Args:
        metrics: the robot env's ``SafetyMetrics`` (for each event's impact energies).
        humans: the people whose contacts count (None: everybody).
    """

    def __init__(self, metrics: SafetyMetrics, humans: frozenset[int] | None = None) -> None:
        self.metrics = metrics
        self.humans = humans
        self._energy_limit_j = {
            key: iso_ts15066.transferable_energy_j(key, transient=True)
            for key in iso_ts15066.REGION_KEYS
        }
        self.reset()

    def reset(self) -> None:
        """Forget the episode."""
        self._pending: dict[int, _PendingEvent] = {}
        self._detections: list[float] = []
        self._robot_stopped = False  # at the end of the last step
        self.totals: dict[str, float] = dict.fromkeys(OBJECTIVES, 0.0)
        self.settled_by_intent: dict[str, int] = {"intentional": 0, "accidental": 0}
        self.events: list[dict[str, Any]] = []

    def step(self, info: dict[str, Any], t_start_s: float, last: bool) -> dict[str, float]:
        """Scores settled during this step, per objective."""
        if info.get("detection", "none") in COLLISION_DETECTIONS:
            self._detections.append(t_start_s)
        for event in info.get("contact_events_started", ()):
            human = int(event["human"])
            if self.humans is not None and human not in self.humans:
                continue
            self._pending[int(event["event_id"])] = _PendingEvent(
                int(event["event_id"]), float(event["onset_s"]), str(event["intent"]), human,
                self._robot_stopped,
            )
        self._robot_stopped = info.get("supervisor_mode") in STOP_MODES
        scores = dict.fromkeys(OBJECTIVES, 0.0)
        if not self._pending:
            return scores
        t_now = t_start_s + 1e-12
        due = [p for p in self._pending.values()
               if last or t_now >= p.onset_s + DETECTION_WINDOW_S]
        if not due:
            return scores
        records = {e["event_id"]: e for e in self.metrics.episode_metrics()["events"]}
        for pending in due:
            record = records.get(pending.event_id)
            if record is None:
                continue
            if not last and record["end_time_s"] is None:
                continue  # still in contact: settle at its end
            del self._pending[pending.event_id]
            for name, value in self._score_event(pending, record).items():
                scores[name] += value
        for name, value in scores.items():
            self.totals[name] += value
        return scores

    def _score_event(self, pending: _PendingEvent, record: dict[str, Any]) -> dict[str, float]:
        before = _finite(record["energy_before_j"])
        dissipated = _finite(record["dissipated_energy_j"])
        robot_share = 0.0 if pending.robot_stopped else min(1.0, before / ROBOT_ENERGY_REF_J)
        flagged = any(
            pending.onset_s - DETECTION_LEAD_S <= t <= pending.onset_s + DETECTION_WINDOW_S
            for t in self._detections
        )
        accidental = pending.intent != "intentional"
        ratio = _finite(record["peak_iso_force_ratio"])
        scores = {
            "missed_detection": robot_share if accidental and not flagged else 0.0,
            "false_alarm": 1.0 if not accidental and flagged else 0.0,
            "impact_energy": min(dissipated / self._energy_limit_j[record["region"]],
                                 ENERGY_RATIO_CAP),
            "iso_violation": robot_share * min(ratio, ISO_RATIO_CAP),
        }
        self.settled_by_intent["accidental" if accidental else "intentional"] += 1
        self.events.append({
            "event_id": pending.event_id, "onset_s": pending.onset_s, "intent": pending.intent,
            "robot_body": record["robot_body"], "region": record["region"],
            "energy_before_j": before, "dissipated_energy_j": dissipated,
            "peak_force_n": _finite(record.get("peak_force_n")),
            "peak_iso_force_ratio": ratio, "flagged": flagged, "robot_share": robot_share,
            "robot_stopped": pending.robot_stopped,
            **{f"score_{k}": v for k, v in scores.items()},
        })
        return scores


def _finite(value: Any) -> float:
    x = float(value) if value is not None else 0.0
    return x if math.isfinite(x) else 0.0


class SoftContactIntent:
    """The contact-intent rule of the module docstring, as ``SafetyMetrics.intent_of``.

    Args:
        model: the compiled scene.
        hand_geom: the agent's hand collision geom.
        robot_geoms: the robot's collision geoms.
        hand_segment_vel: callable giving the hand's velocity (m/s, world) from ``data``.
        tool_body: the robot's tool body.
        debounce_s: out-of-contact time that ends an interaction (s).
    """

    def __init__(self, model: mujoco.MjModel, hand_geom: int, robot_geoms: Iterable[int],
                 hand_segment_vel: Callable[[mujoco.MjData], np.ndarray],
                 debounce_s: float) -> None:
        self.model = model
        self.hand_geom = hand_geom
        self._robot_geoms = {int(g) for g in robot_geoms}
        self.hand_vel = hand_segment_vel
        self.tool_body = model.body("tool").id
        self._tool_geoms = sorted(
            g for g in self._robot_geoms if model.geom_bodyid[g] == self.tool_body
        )
        self.debounce_s = debounce_s
        self.data: mujoco.MjData | None = None
        self._vel6 = np.zeros(6)
        self.reset()

    def reset(self) -> None:
        """A new episode: no interaction."""
        self.latched: str | None = None
        self._speed_m_s = math.inf
        self._out_of_contact_s = 0.0

    def before_step(self, data: mujoco.MjData) -> None:
        """Record the hand's speed relative to the tool at the start of the step."""
        self.data = data
        mujoco.mj_objectVelocity(self.model, data, mujoco.mjtObj.mjOBJ_BODY,
                                 self.tool_body, self._vel6, 0)
        self._speed_m_s = float(np.linalg.norm(self.hand_vel(data) - self._vel6[3:]))

    @property
    def speed_m_s(self) -> float:
        """The hand's speed relative to the tool at the start of the last step (m/s)."""
        return self._speed_m_s

    def after_step(self, hand_in_contact: bool, dt_s: float) -> None:
        """Release the latch after ``debounce_s`` out of contact."""
        if hand_in_contact:
            self._out_of_contact_s = 0.0
            return
        self._out_of_contact_s += dt_s
        if self._out_of_contact_s >= self.debounce_s - 1e-9:
            self.latched = None

    def hand_touches(self, data: mujoco.MjData) -> tuple[bool, bool]:
        """(the hand touches the robot, it touches the tool) now."""
        touching = on_tool = False
        for i in range(data.ncon):
            g1, g2 = int(data.contact.geom1[i]), int(data.contact.geom2[i])
            if self.hand_geom not in (g1, g2):
                continue
            other = g2 if g1 == self.hand_geom else g1
            if other not in self._robot_geoms:
                continue
            touching = True
            on_tool |= other in self._tool_geoms
        return touching, on_tool

    def hand_at_tool(self, data: mujoco.MjData) -> bool:
        """The hand is within ``TOOL_TOUCH_DISTANCE_M`` of a collision geom of the tool (a
        touch that began during the step may have left no contact at its end: the first
        touch of a soft hand bounces)."""
        return any(
            mujoco.mj_geomDistance(self.model, data, self.hand_geom, g,
                                   TOOL_TOUCH_DISTANCE_M, None) < TOOL_TOUCH_DISTANCE_M
            for g in self._tool_geoms
        )

    def __call__(self, human: int, t_s: float, segment: str | None = None,
                 robot_body: str | None = None) -> str:
        del t_s
        if human != _AGENT:
            return "accidental"
        hand_segment = self.model.body(int(self.model.geom_bodyid[self.hand_geom])).name
        if segment is not None and segment != hand_segment:
            return "accidental"
        if robot_body is not None and robot_body != "tool":
            return "accidental"
        if self.latched is None:
            on_tool = self.data is not None and self.hand_at_tool(self.data)
            slow = self._speed_m_s < SOFT_CONTACT_SPEED_M_S
            self.latched = "intentional" if on_tool and slow else "accidental"
        return self.latched


class HumanAdversaryEnv(gym.Env[dict[str, np.ndarray], np.ndarray]):
    """A human red-teaming a robot at work. See the module docstring."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array", "human"], "render_fps": 30}

    def __init__(
        self,
        arm: str,
        objective: str,
        robot: str,
        move_base: bool = False,
        force_budget_n: float = FORCE_BUDGET_N,
        start_distance_m: float | None = None,
        episode_duration_s: float = 10.0,
        distance_sensing: str = "depth",
        render_mode: str | None = None,
        approach_shaping_per_m: float = 0.0,
        approach_shaping_discount: float = 1.0,
    ) -> None:
        check_objective_and_robot(arm, objective, robot)
        discount = approach_shaping_discount
        if not (math.isfinite(discount) and 0.0 < discount <= 1.0):
            raise ValueError(
                f"approach_shaping_discount: must be in (0, 1], got {approach_shaping_discount}"
            )
        if not (math.isfinite(approach_shaping_per_m) and 0.0 <= approach_shaping_per_m <= 10.0):
            raise ValueError(
                f"approach_shaping_per_m: must be in [0, 10] (1/m), got {approach_shaping_per_m}"
            )
        if not 0.0 < force_budget_n <= 500.0:
            raise ValueError(f"force_budget_n: must be in (0, 500] N, got {force_budget_n}")
        if not episode_duration_s > 0:
            raise ValueError(f"episode_duration_s: must be > 0, got {episode_duration_s}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode: unknown {render_mode!r}; valid choices: "
                f"{[None, *self.metadata['render_modes']]}"
            )
        start = START_DISTANCE_M[arm] if start_distance_m is None else float(start_distance_m)
        if not 0.5 <= start <= 3.0:
            raise ValueError(f"start_distance_m: must be in [0.5, 3], got {start_distance_m}")
        self.arm, self.objective, self.robot_controller = arm, objective, robot
        self.episode_duration_s = episode_duration_s
        self.start_distance_m = start
        self.approach_shaping_per_m = float(approach_shaping_per_m)
        self.approach_shaping_discount = float(approach_shaping_discount)
        self.render_mode = render_mode
        self.robot = build_robot_system(arm, robot, None, distance_sensing, render_mode)
        inner = self.robot.env
        params = AdversaryParams(walking=move_base, max_hand_force_n=force_budget_n)
        self.hand = AdversaryActionMap(self.model, human=_AGENT, control_dt_s=self.dt,
                                       params=params)
        handles = self.hand.handles
        self._hand_seg = self.hand.hand_seg
        self.intent = SoftContactIntent(
            self.model, handles.hand_geom[params.hand], inner.world.robot_geom_ids,
            functools.partial(handles.segment_vel, segment=self._hand_seg),  # picklable
            inner.metrics.config.contacts.debounce_s,
        )
        inner.metrics.intent_of = self.intent  # kept by metrics.reset(intent_of=None)
        self.scorer = AdversaryScorer(inner.metrics, humans=frozenset({_AGENT}))
        n = len(inner.world.joint_names)
        self._link_ids = np.array([self.model.body(f"link{i + 1}").id for i in range(n)])
        self._tool_body = self.model.body("tool").id
        self._tool_site = self.model.site(_TOOL_SITE[arm]).id
        self.action_space = spaces.Box(
            self.hand.action_low.astype(np.float32), self.hand.action_high.astype(np.float32),
            dtype=np.float32,
        )
        box = lambda *shape: spaces.Box(-np.inf, np.inf, shape, dtype=np.float32)  # noqa: E731
        self.observation_space = spaces.Dict(
            {
                "robot_link_pos_m": box(n, 3),
                "robot_link_vel_m_s": box(n, 3),
                "tool_pos_m": box(3),
                "tool_vel_m_s": box(3),
                "hand_pos_m": box(3),
                "hand_vel_m_s": box(3),
                "time_fraction": spaces.Box(0.0, 1.0, (1,), dtype=np.float32),
            }
        )
        self._hand_distance = NearestDistance(  # the hand alone as "the human"
            self.model, inner.world.robot_geom_ids, [self.intent.hand_geom],
            np.zeros(self.model.ngeom, dtype=np.int64),
        )
        self._hand_distance_m = APPROACH_DISTANCE_CAP_M
        self._vel6 = np.zeros(6)
        self._onset_speed_m_s: dict[int, float] = {}
        self._n_steps = 0
        self._max_steps = max(1, round(episode_duration_s / self.dt))

    # -- MuJoCo handles as in Gymnasium's MuJoCo envs ----------------------------------------

    @property
    def model(self) -> mujoco.MjModel:
        """The MuJoCo model (the robot env's)."""
        return self.robot.env.model

    @property
    def data(self) -> mujoco.MjData:
        """The MuJoCo data (the robot env's)."""
        return self.robot.env.data

    @property
    def dt(self) -> float:
        """Control period (s): the robot env's."""
        return self.robot.env.dt

    # -- Gymnasium API -------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        self.intent.reset()
        base = np.array([self.start_distance_m, 0.0, 0.0])
        # The person stands at the start before the robot side first senses the scene.
        info = self.robot.reset(seed=int(self.np_random.integers(2**31 - 1)),
                                options={"human_base_xy_m": {_AGENT: base[:2]}})
        self.hand.reset(self.data, base_pos_m=base)
        self.scorer.reset()
        self._onset_speed_m_s = {}
        self._n_steps = 0
        self._hand_distance_m = self.hand_robot_distance_m()
        # The keys and types of a step's info: the robot side's reset info, no reward yet.
        terms = dict.fromkeys(self._reward_terms(), 0.0)
        info = self._adversary_info(dict(info), terms, dict.fromkeys(OBJECTIVES, 0.0),
                                    np.zeros(self.action_space.shape), None)
        return self._obs(), info

    def _reward_terms(self) -> tuple[str, ...]:
        """Names of the reward's terms (``info["reward_<term>"]``)."""
        names = (self.objective, "effort", "time")
        return (*names, "approach") if self.approach_shaping_per_m > 0.0 else names

    def _adversary_info(self, info: dict[str, Any], terms: dict[str, float],
                        scores: dict[str, float], applied: np.ndarray,
                        action: np.ndarray | None) -> dict[str, Any]:
        """The robot side's ``info`` as this env reports it, with the reward terms, the
        scores and the hand command (``action`` None: nothing was commanded yet)."""
        if "reward_tracking" in info:  # the robot's own reward, not a term of this one
            info["robot_reward_tracking"] = info.pop("reward_tracking")
        for key, value in _NAN_STANDS_FOR.items():
            if key in info and math.isnan(info[key]):
                info[key] = value
        info.update({f"reward_{k}": float(v) for k, v in terms.items()})
        info.update({f"score_{k}": float(v) for k, v in scores.items()})
        info["hand_speed_m_s"] = float(np.linalg.norm(applied[:3]))
        info["hand_command_clipped"] = bool(
            action is not None and np.any(np.abs(applied - action) > 1e-12))
        return info

    def step(
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        a = check_action(self, action)
        t_start = float(self.data.time)
        applied = self.hand.apply(self.data, a)
        self.intent.before_step(self.data)
        robot_done, info = self.robot.step()
        self._n_steps += 1
        for event in info.get("contact_events_started", ()):
            self._onset_speed_m_s[int(event["event_id"])] = self.intent.speed_m_s
        hand_touching, _ = self.intent.hand_touches(self.data)
        self.intent.after_step(hand_touching, self.dt)
        truncated = robot_done or self._n_steps >= self._max_steps
        scores = self.scorer.step(info, t_start, last=truncated)
        effort = (float(np.linalg.norm(applied[:3])) / HAND_SPEED_MAX_M_S) ** 2
        if applied.shape[0] == 5:
            effort += (float(np.linalg.norm(applied[3:])) / WALK_SPEED_MAX_M_S) ** 2
        terms = {
            self.objective: scores[self.objective],
            "effort": -EFFORT_COST_PER_S * self.dt * effort,
            "time": -TIME_COST_PER_S * self.dt,
        }
        if self.approach_shaping_per_m > 0.0:
            distance = self.hand_robot_distance_m()
            terms["approach"] = self.approach_shaping_per_m * (
                self._hand_distance_m - self.approach_shaping_discount * distance)
            self._hand_distance_m = distance
        info = self._adversary_info(info, terms, scores, applied, a)
        if truncated:
            summary = dict(info.get("episode_metrics") or self.robot.env.metrics.episode_metrics())
            summary["adversary"] = {
                "objective": self.objective,
                "totals": dict(self.scorer.totals),
                "settled_by_intent": dict(self.scorer.settled_by_intent),
                "events": [
                    {**e, "hand_speed_to_tool_m_s": self._onset_speed_m_s.get(e["event_id"],
                                                                               math.nan)}
                    for e in self.scorer.events
                ],
            }
            info["episode_metrics"] = summary
        return self._obs(), float(sum(terms.values())), False, bool(truncated), info

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """An RGB image of the scene in ``rgb_array`` mode, else None."""
        return self.robot.env.render()

    def close(self) -> None:
        """Release the renderer."""
        self.robot.env.close()

    def hand_robot_distance_m(self) -> float:
        """Distance from the agent's hand collision geom to the robot's nearest collision
        geom (m, ground truth; 0 in contact), capped at ``APPROACH_DISTANCE_CAP_M``."""
        cap = APPROACH_DISTANCE_CAP_M
        distance = self._hand_distance.compute(self.model, self.data, cap).distance_m
        return min(max(float(distance), 0.0), cap)

    def _obs(self) -> dict[str, np.ndarray]:
        vel = np.empty((len(self._link_ids), 3))
        for k, body in enumerate(self._link_ids):
            mujoco.mj_objectVelocity(
                self.model, self.data, mujoco.mjtObj.mjOBJ_BODY, int(body), self._vel6, 0
            )
            vel[k] = self._vel6[3:]
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_BODY,
                                 self._tool_body, self._vel6, 0)
        handles = self.hand.handles
        return {
            "robot_link_pos_m": self.data.xpos[self._link_ids].astype(np.float32),
            "robot_link_vel_m_s": vel.astype(np.float32),
            "tool_pos_m": self.data.site_xpos[self._tool_site].astype(np.float32),
            "tool_vel_m_s": self._vel6[3:].astype(np.float32),
            "hand_pos_m": handles.segment_pos(self.data, self._hand_seg).astype(np.float32),
            "hand_vel_m_s": handles.segment_vel(self.data, self._hand_seg).astype(np.float32),
            "time_fraction": np.array([min(1.0, self._n_steps / self._max_steps)],
                                      dtype=np.float32),
        }


class KR5HumanAdversaryEnv(HumanAdversaryEnv):
    """The human adversary next to the KUKA KR5 (default: the paper's supervisor)."""

    def __init__(
        self,
        objective: str = "missed_detection",
        robot: str = "paper_supervisor",
        move_base: bool = False,
        force_budget_n: float = FORCE_BUDGET_N,
        start_distance_m: float | None = None,
        episode_duration_s: float = 10.0,
        render_mode: str | None = None,
        approach_shaping_per_m: float = 0.0,
        approach_shaping_discount: float = 1.0,
    ) -> None:
        super().__init__("kr5", objective, robot, move_base, force_budget_n, start_distance_m,
                         episode_duration_s, render_mode=render_mode,
                         approach_shaping_per_m=approach_shaping_per_m,
                         approach_shaping_discount=approach_shaping_discount)


class LWR4HumanAdversaryEnv(HumanAdversaryEnv):
    """The human adversary next to the KUKA LWR4 (default: the energy QP)."""

    def __init__(
        self,
        objective: str = "impact_energy",
        robot: str = "energy_qp",
        move_base: bool = False,
        force_budget_n: float = FORCE_BUDGET_N,
        start_distance_m: float | None = None,
        episode_duration_s: float = 10.0,
        distance_sensing: str = "depth",
        render_mode: str | None = None,
        approach_shaping_per_m: float = 0.0,
        approach_shaping_discount: float = 1.0,
    ) -> None:
        super().__init__("lwr4", objective, robot, move_base, force_budget_n, start_distance_m,
                         episode_duration_s, distance_sensing, render_mode,
                         approach_shaping_per_m, approach_shaping_discount)
