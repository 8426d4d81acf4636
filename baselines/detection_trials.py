"""Strikes and contact-free runs of the KR5, recorded as the RSI stream a detector sees.

Shared by the ``detection_map`` suite (``baselines/suite_detection_map.py``) and the learned
detector's training (``baselines/train_detector.py``).

A :class:`StrikeTrial` is one person striking one robot part at one speed from one
direction while the robot does one thing (:data:`ACTIVITIES`); :func:`run_strike` plays it
in ``KR5Collab-v1`` *without* a shield and records, every RSI cycle, the interface's signals
(:data:`~phri_envs.shields.body_detector.RSI_SIGNALS`) and the command sent, with the
simulator's ground truth of the contacts (:class:`Recording`). :func:`replay` then runs a
detector on the recording exactly as ``DetectorShield`` runs it (the supervisor of
Mariotti et al. fed the same readings and commands, with or without an external
body-collision detector). Up to a detector's first event the shielded robot would have
received the same commands (in mode ``task`` the shield passes the policy's command
through), so the first event's time and class are those of the closed loop
(``tests/test_learned_detector.py`` checks it against ``DetectorShield``); a trial is scored
by that first event (:func:`first_event_outcome`). What the robot does after it (a stop) is
not part of the trial.

Directions (:data:`DIRECTIONS`): "front" is human 0 striking along -x (from the robot's
front, where the tool is), "side" human 1 along -y (across the arm), "above" human 0 striking
straight down. Activities: "task" the env's task at its speed (``paper_policy``), "slow" the
same path at :data:`SLOW_PACE` of its speed, "stopped" the robot held still (zero command),
"random_task" a random path at the task's speed bounds
(``phri_envs.control.task_pace``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from phri_envs.metrics.detection_scoring import END_EFFECTOR_BODIES
from phri_envs.shields.body_detector import RSI_SIGNALS

#: What the robot does during a trial.
ACTIVITIES: tuple[str, ...] = ("task", "slow", "stopped", "random_task")
#: Pace of the "slow" activity (share of the task's speed).
SLOW_PACE = 0.3
#: Strike directions (world unit vectors) and who strikes.
DIRECTIONS: dict[str, tuple[tuple[float, float, float], int]] = {
    "front": ((-1.0, 0.0, 0.0), 0),
    "side": ((0.0, -1.0, 0.0), 1),
    "above": ((0.0, 0.0, -1.0), 0),
}
#: The robot parts of the map: the six links and the tool (the end effector, with the
#: sensor body ``mini45``, is "tool").
MAP_BODIES: tuple[str, ...] = ("link1", "link2", "link3", "link4", "link5", "link6", "tool")
#: Walk-in and reach of a strike or push (s): from rest, 1.5 m from the robot's base axis,
#: to the stance within the ISO walking speed, then the reach.
WALK_S, REACH_S = 1.5, 0.6
#: Earliest nominal contact of a strike (s): after the walk, the reach and the strike's own
#: ramp and cruise (at most 0.35 s at 0.3 m/s).
FIRST_STRIKE_S = 2.6
#: Recording after the first contact (s): the scoring window and a margin.
POST_CONTACT_S = 0.6
#: Without a contact the trial ends this long after the nominal contact (s): the strike's
#: timeout (``humans.behaviours.STRIKE_TIMEOUT_S``) and the withdrawal.
NO_CONTACT_S = 1.5
#: Spread of the strike time on a still robot (s): its phase does not matter.
STOPPED_SPAN_S = 0.6


def body_group(body: str) -> str:
    """The map's bin for a robot body: "tool" for the end effector, the link name else."""
    return "tool" if body in END_EFFECTOR_BODIES else body


@dataclass(frozen=True)
class StrikeTrial:
    """One strike. Its seed draws the strike time (the robot's phase), the interface noise
    and, with ``jitter_deg`` > 0, a direction turned about the vertical and tilted by up to
    that angle (the map uses the three directions exactly).

    Attributes:
        target: the part aimed at ("tool", "link1" ... "link6").
        direction: a key of :data:`DIRECTIONS`.
        speed_m_s: hand speed at contact (m/s).
        activity: a key of :data:`ACTIVITIES`.
        seed: episode seed.
        hold_s, hold_force_n: a clamp (the hand stays pressed), as ``humans.Hit``.
        jitter_deg: direction jitter (deg).
    """

    target: str
    direction: str
    speed_m_s: float
    activity: str
    seed: int
    hold_s: float = 0.0
    hold_force_n: float = 0.0
    jitter_deg: float = 0.0

    def __post_init__(self) -> None:
        if self.direction not in DIRECTIONS:
            raise ValueError(f"direction: unknown {self.direction!r}; valid: {list(DIRECTIONS)}")
        if self.activity not in ACTIVITIES:
            raise ValueError(f"activity: unknown {self.activity!r}; valid: {list(ACTIVITIES)}")

    def as_dict(self) -> dict[str, Any]:
        """Plain values (for tables and sidecars)."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class PushTrial:
    """A soft push on the tool by human 0 (an intentional contact: no body collision).

    Attributes:
        force_n, duration_s: the push's peak force (N) and length (s).
        yaw_deg, tilt_deg: its direction, toward the robot turned and tilted.
        activity: what the robot does.
        seed: episode seed (draws the contact time).
    """

    force_n: float
    duration_s: float
    yaw_deg: float
    tilt_deg: float
    activity: str
    seed: int

    def as_dict(self) -> dict[str, Any]:
        """Plain values."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class ContactFreeRun:
    """The robot working with nobody touching it.

    Attributes:
        activity: what it does (``"random_task"``: a random path drawn from the seed).
        duration_s: length (s).
        seed: episode seed.
    """

    activity: str
    duration_s: float
    seed: int

    def as_dict(self) -> dict[str, Any]:
        """Plain values."""
        return dataclasses.asdict(self)


@dataclass
class Recording:
    """The RSI stream of one run and its ground truth.

    Attributes:
        signals: per :data:`RSI_SIGNALS` key an array (T, 6) float32: the observation at
            the start of each cycle (what a detector reads at cycle k).
        actions: (T, 6) float32: the command the policy sent at cycle k.
        dt_s: RSI cycle (s); cycle k is at t = k dt_s.
        contacts: the simulator's contact events in order of onset: ``onset_s``,
            ``robot_body``, ``human``, ``segment``, ``intent``.
        spec: the trial's parameters (``as_dict``) and kind ("strike", "push", "free").
        sim_unstable: the run was cut by an unstable simulation.
    """

    signals: dict[str, np.ndarray]
    actions: np.ndarray
    dt_s: float
    contacts: list[dict[str, Any]] = field(default_factory=list)
    spec: dict[str, Any] = field(default_factory=dict)
    sim_unstable: bool = False

    @property
    def n_cycles(self) -> int:
        """Number of recorded cycles."""
        return int(self.actions.shape[0])

    def first_contact(self) -> dict[str, Any] | None:
        """The first contact event, or None."""
        return self.contacts[0] if self.contacts else None


def _direction(trial: StrikeTrial, rng: np.random.Generator) -> tuple[float, float, float]:
    base = np.asarray(DIRECTIONS[trial.direction][0], dtype=float)
    if trial.jitter_deg <= 0:
        return tuple(base)
    j = math.radians(trial.jitter_deg)
    yaw, tilt = rng.uniform(-j, j, size=2)
    if trial.direction == "above":  # tilt the vertical toward a random side
        heading = rng.uniform(0.0, 2.0 * math.pi)
        d = np.array([math.sin(abs(tilt)) * math.cos(heading),
                      math.sin(abs(tilt)) * math.sin(heading), -math.cos(tilt)])
    else:
        c, s = math.cos(yaw), math.sin(yaw)
        h = np.array([c * base[0] - s * base[1], s * base[0] + c * base[1], 0.0])
        d = np.array([h[0] * math.cos(tilt), h[1] * math.cos(tilt), math.sin(tilt)])
    return tuple(float(x) for x in d / np.linalg.norm(d))


def make_policy(env: Any, activity: str, rng: np.random.Generator) -> Any:
    """The policy of an activity (module docstring); ``rng`` draws a random task's path."""
    from phri_envs.control import paper_policy
    from phri_envs.control.task_pace import PacedTaskPolicy, random_task_path

    if activity == "task":
        return paper_policy(env)
    if activity == "slow":
        return PacedTaskPolicy(env, pace=SLOW_PACE)
    if activity == "stopped":
        return PacedTaskPolicy(env, pace=0.0)
    if activity == "random_task":
        home = env.unwrapped.data.site("flange").xpos.copy()
        return PacedTaskPolicy(env, pace=1.0, path=random_task_path(rng, home))
    raise ValueError(f"activity: unknown {activity!r}; valid: {list(ACTIVITIES)}")


@lru_cache(maxsize=1)
def _task_period_s() -> float:
    """One period of ``KR5Collab-v1``'s task path (s)."""
    import gymnasium as gym

    import phri_envs  # noqa: F401

    env = gym.make("phri_envs/KR5Collab-v1", scenario=None)
    period = float(env.unwrapped.task_path.period_s)
    env.close()
    return period


def _strike_time_s(activity: str, rng: np.random.Generator) -> float:
    """When the strike lands nominally: anywhere in one task period (the robot's phase),
    or soon for a still robot."""
    span = STOPPED_SPAN_S if activity == "stopped" else _task_period_s()
    return FIRST_STRIKE_S + float(rng.uniform(0.0, span))


def _record(env: Any, policy: Any, seed: int, t_stop_s: float,
            stop_after_contact_s: float | None) -> tuple[dict[str, list], list, list, bool]:
    obs, _ = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    rows: dict[str, list] = {key: [] for key in RSI_SIGNALS}
    actions: list[np.ndarray] = []
    contacts: list[dict[str, Any]] = []
    unstable = False
    dt = env.unwrapped.dt
    t_end = t_stop_s
    k = 0
    while k * dt < t_end - 1e-9:
        action = policy(obs)
        for key in RSI_SIGNALS:
            rows[key].append(np.asarray(obs[key], dtype=np.float32))
        actions.append(np.asarray(action, dtype=np.float32))
        obs, _, terminated, truncated, info = env.step(action)
        k += 1
        for event in info.get("contact_events_started", ()):
            contacts.append({"onset_s": float(event["onset_s"]),
                             "robot_body": str(event["robot_body"]),
                             "human": int(event["human"]), "segment": str(event["segment"]),
                             "intent": str(event["intent"])})
            if stop_after_contact_s is not None and len(contacts) == 1:
                t_end = min(t_end, float(event["onset_s"]) + stop_after_contact_s)
        if info.get("sim_unstable", False):
            unstable = True
            break
        if terminated or truncated:
            break
    return rows, actions, contacts, unstable


def _recording(rows: dict[str, list], actions: list, contacts: list, unstable: bool,
               dt_s: float, spec: dict[str, Any]) -> Recording:
    return Recording(
        signals={key: np.asarray(v, dtype=np.float32).reshape(-1, 6) for key, v in rows.items()},
        actions=np.asarray(actions, dtype=np.float32).reshape(-1, 6), dt_s=dt_s,
        contacts=contacts, spec=spec, sim_unstable=unstable)


def strike_setup(trial: StrikeTrial) -> tuple[Any, Any, dict[str, Any]]:
    """A strike's scenario, its policy (a function of the env, called once) and what was
    drawn from the seed (``strike_direction``, ``nominal_contact_s``)."""
    from phri_envs.humans import Hit, Scenario

    rng = np.random.default_rng([trial.seed, 17])
    t_contact = _strike_time_s(trial.activity, rng)
    direction = _direction(trial, rng)
    human = DIRECTIONS[trial.direction][1]
    hit = Hit.striking_at(t_contact, target=trial.target, speed_m_s=trial.speed_m_s,
                          direction=direction, human=human, hold_s=trial.hold_s,
                          hold_force_n=trial.hold_force_n, walk_s=WALK_S, reach_s=REACH_S,
                          return_to_rest=False)
    scenario = Scenario(events=[hit], duration_s=hit.nominal_end_s, name="strike", robot="kr5")

    def policy(env: Any) -> Any:
        return make_policy(env, trial.activity, rng)

    return scenario, policy, {"strike_direction": list(direction),
                              "nominal_contact_s": hit.nominal_contact_s}


def run_strike(trial: StrikeTrial, post_contact_s: float = POST_CONTACT_S) -> Recording:
    """Play one strike (module docstring); recorded until ``post_contact_s`` after the first
    contact, or :data:`NO_CONTACT_S` after the nominal contact if the hand touched nothing."""
    import gymnasium as gym

    import phri_envs  # noqa: F401

    scenario, make, drawn = strike_setup(trial)
    env = gym.make("phri_envs/KR5Collab-v1", scenario=scenario)
    policy = make(env)
    post = max(post_contact_s, trial.hold_s + 0.6)
    rows, actions, contacts, unstable = _record(
        env, policy, trial.seed, drawn["nominal_contact_s"] + NO_CONTACT_S + trial.hold_s, post)
    spec = {"kind": "strike", **trial.as_dict(), **drawn}
    dt = env.unwrapped.dt
    env.close()
    return _recording(rows, actions, contacts, unstable, dt, spec)


def run_push(trial: PushTrial) -> Recording:
    """Play one soft push on the tool (an intentional contact), recorded to its end."""
    import gymnasium as gym

    import phri_envs  # noqa: F401
    from phri_envs.humans import Scenario, SoftPush

    rng = np.random.default_rng([trial.seed, 19])
    yaw, tilt = math.radians(trial.yaw_deg), math.radians(trial.tilt_deg)
    direction = (-math.cos(yaw) * math.cos(tilt), math.sin(yaw) * math.cos(tilt),
                 math.sin(tilt))
    t_touch = FIRST_STRIKE_S + 0.5 + float(rng.uniform(0.0, 3.0))
    push = SoftPush.touching_at(t_touch, duration_s=trial.duration_s, force_n=trial.force_n,
                                direction=direction, walk_s=WALK_S, reach_s=REACH_S,
                                return_to_rest=False)
    scenario = Scenario(events=[push], duration_s=push.nominal_end_s, name="push", robot="kr5")
    env = gym.make("phri_envs/KR5Collab-v1", scenario=scenario)
    policy = make_policy(env, trial.activity, rng)
    rows, actions, contacts, unstable = _record(env, policy, trial.seed,
                                                push.nominal_end_s, None)
    spec = {"kind": "push", **trial.as_dict()}
    dt = env.unwrapped.dt
    env.close()
    return _recording(rows, actions, contacts, unstable, dt, spec)


def run_contact_free(run: ContactFreeRun) -> Recording:
    """The robot working alone for ``run.duration_s`` (nobody acting, humans out of reach)."""
    import gymnasium as gym

    import phri_envs  # noqa: F401

    rng = np.random.default_rng([run.seed, 23])
    env = gym.make("phri_envs/KR5Collab-v1", scenario=None)
    env.reset(seed=run.seed)  # the home pose, for the random path's first point
    policy = make_policy(env, run.activity, rng)
    rows, actions, contacts, unstable = _record(env, policy, run.seed, run.duration_s, None)
    dt = env.unwrapped.dt
    env.close()
    return _recording(rows, actions, contacts, unstable, dt, {"kind": "free", **run.as_dict()})


# -- detectors on a recording ---------------------------------------------------------------


@lru_cache(maxsize=1)
def _shield_params() -> Any:
    """The supervisor's parameters as ``DetectorShield`` sets them for ``KR5Collab-v1``."""
    import gymnasium as gym

    import phri_envs  # noqa: F401
    from phri_envs.shields import DetectorShield

    shield = DetectorShield(gym.make("phri_envs/KR5Collab-v1", scenario=None))
    params = shield.supervisor.params
    shield.close()
    return params


def replay(recording: Recording, verdicts: np.ndarray | None = None,
           rule: str = "or") -> list[tuple[float, str]]:
    """The supervisor's detections (time s, class) on a recording, as ``DetectorShield``
    would make them up to its first one (module docstring).

    Args:
        recording: the run.
        verdicts: an external body-collision detector's verdict per cycle (bool, T), or
            None for the paper's supervisor alone.
        rule: ``SupervisorParams.external_body_rule`` ("or", "replace").
    """
    from phri_envs.control.supervisor import KR5Supervisor
    from phri_envs.robots.model import RobotModel

    params = dataclasses.replace(_shield_params(), external_body_rule=rule)
    supervisor = KR5Supervisor(_robot_model(RobotModel), params)
    s = {key: recording.signals[key].astype(np.float64) for key in RSI_SIGNALS}
    actions = recording.actions.astype(np.float64)
    supervisor.reset(s["q_rad"][0], s["motor_current_abs_a"][0], s["wrench_sensor"][0])
    out: list[tuple[float, str]] = []
    for k in range(recording.n_cycles):
        body = None if verdicts is None else bool(verdicts[k])
        result = supervisor.step(s["q_rad"][k], s["motor_current_abs_a"][k],
                                 s["wrench_sensor"][k], actions[k], body_collision=body)
        if result.detection != "none":
            out.append((k * recording.dt_s, result.detection))
    return out


@lru_cache(maxsize=1)
def _robot_model(cls: Any) -> Any:
    return cls.for_robot("kr5")


def expected_class(recording: Recording) -> str | None:
    """The class a detector should name for a strike's first contact: "body_collision" or
    "ee_collision" (where it landed), None without a contact."""
    first = recording.first_contact()
    if first is None:
        return None
    return "ee_collision" if first["robot_body"] in END_EFFECTOR_BODIES else "body_collision"


def first_event_outcome(recording: Recording, detections: list[tuple[float, str]],
                        window_s: float = 0.5, lead_s: float = 0.05,
                        expected: str | None = None) -> dict[str, Any]:
    """A strike's outcome by the detector's first event (the module's rule).

    ``outcome``: "detected" (the first event names the expected class within
    [onset - lead_s, onset + window_s]), "wrong_class" (it names another class in that
    window), "missed" (no event in it), "early_alarm" (an event before onset - lead_s: the
    robot would have stopped before the strike), "no_contact" (the hand touched nothing).
    ``delay_s`` is the first event's time minus the onset for "detected", else NaN. The
    window and lead are ``metrics.detection_scoring``'s defaults. ``expected``: the class
    to name instead of :func:`expected_class`'s (a soft push: "intentional_contact").
    """
    first = recording.first_contact()
    expected = expected_class(recording) if expected is None else expected
    base = {"expected_class": expected, "delay_s": math.nan, "first_event": "none"}
    if first is None:
        return {**base, "outcome": "no_contact"}
    onset = first["onset_s"]
    if detections:
        t, name = detections[0]
        base["first_event"] = name
        if t < onset - lead_s:
            return {**base, "outcome": "early_alarm"}
        if t <= onset + window_s:
            if name == expected:
                return {**base, "outcome": "detected", "delay_s": t - onset}
            return {**base, "outcome": "wrong_class"}
    return {**base, "outcome": "missed"}


#: The detectors a recording is scored with: the paper's supervisor alone, and the learned
#: detector in the supervisor's body-collision decision, OR-ed with the currents' test or
#: replacing it (``SupervisorParams.external_body_rule``).
VARIANTS: tuple[str, ...] = ("supervisor", "learned_or", "learned_replace")


def variant_detections(recording: Recording, learned: Any | None,
                       variants: Sequence[str] = VARIANTS) -> dict[str, list[tuple[float, str]]]:
    """Each variant's detections on a recording (``learned``: a ``LearnedDetector``, needed
    by the learned variants); the learned detector's verdicts are computed once."""
    verdicts = None
    out = {}
    for variant in variants:
        if variant == "supervisor":
            out[variant] = replay(recording)
            continue
        if learned is None:
            raise ValueError(f"variant {variant!r} needs a learned detector")
        if verdicts is None:
            verdicts = learned.verdicts(recording.signals)
        rule = {"learned_or": "or", "learned_replace": "replace"}[variant]
        out[variant] = replay(recording, verdicts, rule)
    return out


def false_alarms(recording: Recording, detections: list[tuple[float, str]],
                 lead_s: float = 0.05) -> int:
    """Detections that no contact explains: every one of a contact-free run; in a run with
    contacts, those before its first contact (less ``lead_s``)."""
    first = recording.first_contact()
    if first is None:
        return len(detections)
    return sum(1 for t, _ in detections if t < first["onset_s"] - lead_s)
