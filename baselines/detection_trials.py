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

Observability (ground truth, never a detector input): while recording, every physics
substep's robot-human contact forces (MuJoCo's contact sensors, :class:`ContactTorques`)
are mapped to the joint torques they cause, tau_c = J_c^T f (the contact point's Jacobian
on the robot body touched, at the robot's recorded joint angles), and kept per RSI cycle as
the peak |tau_c| and the cycle's mean tau_c (:class:`Recording`). :func:`observability`
turns a strike's into the motor-current change they imply (tau_c over the drive gain k_m)
against the interface's current noise: a strike whose implied current change stays below
:data:`OBSERVABLE_SNR` noise standard deviations on every joint, even at its peak
substep, leaves the currents within their noise for any current-based detector. The
currents are not the only signal (the encoders and the F/T sensor also see a contact; the
F/T sensor every one on the tool): the figure says which misses no detector of the
currents can catch.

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
from phri_envs.robots.kr5 import KR5InterfaceParams
from phri_envs.shields.body_detector import RSI_SIGNALS

#: What the robot does during a trial.
ACTIVITIES: tuple[str, ...] = ("task", "slow", "stopped", "random_task")
#: ``StopAndGo``: time between stops and their length (s), drawn uniformly; estimates of
#: the shield's stops (``SupervisorParams.resume_quiet_s`` = 1 s after the filters quiet).
STOP_EVERY_S = (2.0, 8.0)
STOP_FOR_S = (1.0, 4.0)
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
#: A strike is observable in the currents when the current change its contact torque
#: implies reaches this many noise standard deviations on some joint (:func:`observability`).
#: Three standard deviations: a single reading's excursion that Gaussian noise exceeds on
#: 0.27 % of the cycles, i.e. on some joint of six about once a second at the 12 ms cycle;
#: below it no threshold on the currents can separate the strike from the noise without
#: false alarms every second or so.
OBSERVABLE_SNR = 3.0
#: Cycles before a strike's onset whose drive torques are its still robot's baseline
#: (:func:`observability`): 0.24 s.
BASELINE_CYCLES = 20
#: The scoring window after a contact's onset (s), ``metrics.detection_scoring``'s
#: (:func:`first_event_outcome`): the span whose contact torques count for observability.
SCORING_WINDOW_S = 0.5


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
        contact_torque_peak_nm: ground truth, (T, 6) float32: per cycle k (the physics
            between the readings k and k + 1), the largest |tau_c| per joint over its
            substeps, tau_c = J_c^T f of every robot-human contact (:class:`ContactTorques`);
            None when not recorded (older recordings).
        contact_torque_mean_nm: ground truth, (T, 6) float32: the cycle's mean tau_c (its
            contact impulse over the cycle), signed; None when not recorded.
        actuator_torque_nm: ground truth, (T, 6) float32: the drives' torque at the end of
            cycle k (``qfrc_actuator``: the reading k + 1's currents times k_m, before noise
            and rounding); None when not recorded.
    """

    signals: dict[str, np.ndarray]
    actions: np.ndarray
    dt_s: float
    contacts: list[dict[str, Any]] = field(default_factory=list)
    spec: dict[str, Any] = field(default_factory=dict)
    sim_unstable: bool = False
    contact_torque_peak_nm: np.ndarray | None = None
    contact_torque_mean_nm: np.ndarray | None = None
    actuator_torque_nm: np.ndarray | None = None

    @property
    def n_cycles(self) -> int:
        """Number of recorded cycles."""
        return int(self.actions.shape[0])

    def first_contact(self) -> dict[str, Any] | None:
        """The first contact event, or None."""
        return self.contacts[0] if self.contacts else None


def contact_frame_tangent(normal: np.ndarray) -> np.ndarray:
    """The first tangent of MuJoCo's contact frame for a unit normal, as ``mju_makeFrame``
    builds it when a collision function leaves it undefined (those of this scene's geom
    pairs do): world y, else world z, made orthogonal to the normal. The same for the
    normal and its opposite, so for either geom order of a contact."""
    n = np.asarray(normal, dtype=float)
    seed = np.array([0.0, 1.0, 0.0]) if -0.5 < n[1] < 0.5 else np.array([0.0, 0.0, 1.0])
    t = seed - n.dot(seed) * n
    return t / np.linalg.norm(t)


class ContactTorques:
    """Joint torques of the robot-human contacts of a step's physics substeps (ground truth).

    Per contact point of ``World.substeps()`` (MuJoCo's contact sensors: the human geom,
    the robot body, the position, the normal from the human into the robot and the force in
    the contact frame), the force on the robot in the world frame is
    ``f = f_n n + s (f_t1 t1 + f_t2 t2)``: ``n`` the normal from the human into the robot,
    ``t1`` MuJoCo's first tangent (:func:`contact_frame_tangent`), ``t2 = n x t1``, and
    ``s = -1`` when the robot's geom is the contact's first geom (MuJoCo orders a pair by
    geom type, then by id: its collision functions take type1 <= type2; the sensor then
    reverses the frame's normal and second tangent, which turns the friction's sign as seen
    from the robot), else +1. The joint torques are ``tau_c = J_c^T f``, ``J_c`` the
    translational Jacobian of that point on that body at the robot's joint angles of that
    substep (``Substeps.robot_data``). On a body with several collision geoms the point's
    geom is the one nearest the human geom at the step's end (``mj_geomDistance``).
    ``tests/test_learned_detector.py`` checks the result against MuJoCo's own constraint
    forces (``efc_J^T efc_force``) at a step's last substep.

    Args:
        world: the env's ``World`` (with recorded substeps).

    Attributes:
        unattributed_points: contact points that no robot body's sensor reported (more than
            two points on one body in a substep), left out; counted over the instance's life.
    """

    def __init__(self, world: Any) -> None:
        import mujoco

        from phri_envs.sim.world import robot_body_ids

        self.world = world
        model = world.model
        self._dof = np.asarray(world.dof_adr)
        robot = set(robot_body_ids(model))
        self._geoms_of_body: dict[int, list[int]] = {}
        for g in range(model.ngeom):
            b = int(model.geom_bodyid[g])
            if b in robot and (model.geom_contype[g] or model.geom_conaffinity[g]):
                self._geoms_of_body.setdefault(b, []).append(g)
        self._type = np.asarray(model.geom_type)
        self._jacp = np.zeros((3, model.nv))
        self._fromto = np.zeros(6)
        self._mujoco = mujoco
        self.unattributed_points = 0

    def _robot_is_first(self, human_geom: int, robot_body: int) -> bool:
        geoms = self._geoms_of_body[robot_body]
        g = geoms[0]
        if len(geoms) > 1:
            m, d = self.world.model, self.world.data
            g = min(geoms, key=lambda r: self._mujoco.mj_geomDistance(
                m, d, human_geom, r, 0.5, self._fromto))
        t_r, t_h = int(self._type[g]), int(self._type[human_geom])
        return t_r < t_h or (t_r == t_h and g < human_geom)

    def step(self) -> np.ndarray | None:
        """tau_c (N m) per substep of the last step, (substeps, joints), or None when no
        substep had a robot-human contact."""
        sub = self.world.substeps()
        if not np.any(sub.robot_contacts() > 0):
            return None
        points = sub.contact_points()
        out = np.zeros((sub.n, len(self._dof)))
        for i in range(len(points.substep)):
            body = int(points.robot_body[i])
            if body < 0:
                self.unattributed_points += 1
                continue
            n = -points.normal_robot_to_human[i]
            n = n / np.linalg.norm(n)
            t1 = contact_frame_tangent(n)
            t2 = np.cross(n, t1)
            f_n, f_t1, f_t2 = points.force_contact_frame_n[i]
            sign = -1.0 if self._robot_is_first(int(points.human_geom[i]), body) else 1.0
            force = f_n * n + sign * (f_t1 * t1 + f_t2 * t2)
            k = int(points.substep[i])
            out[k] += self.point_torque_nm(sub.robot_data(k), body, points.pos_m[i], force)
        return out

    def point_torque_nm(self, data: Any, body: int, pos_m: np.ndarray, force_n: np.ndarray
                        ) -> np.ndarray:
        """J^T f: the robot's joint torques (N m) of a force ``force_n`` (world, N) on robot
        body ``body`` at the world point ``pos_m``, at the kinematics of ``data``."""
        self._mujoco.mj_jac(self.world.model, data, self._jacp, None,
                            np.asarray(pos_m, dtype=float), int(body))
        return self._jacp[:, self._dof].T @ np.asarray(force_n, dtype=float)


@dataclass(frozen=True)
class CurrentObservability:
    """What the KR5's motor currents can show of a contact torque (:func:`observability`).

    Attributes:
        drive_gain_nm_per_a: k_m per joint (N m/A), the interface's
            (``KR5InterfaceParams.drive_gain_nm_per_a``: the KR5's
            ``RobotSpec.drive_gain_nm_per_a``, estimates documented there).
        current_noise_std_a: white noise per current reading (A), the interface's
            (``KR5InterfaceParams.current_noise_std_a``, an estimate documented there).
        current_quantum_a: the readings' resolution (A), the interface's; its rounding adds
            quantum / sqrt(12) of noise.
        snr_observable: the threshold of :data:`OBSERVABLE_SNR`.
        window_s: the span after the first contact's onset whose torques count (s).
    """

    drive_gain_nm_per_a: tuple[float, ...]
    current_noise_std_a: tuple[float, ...]
    current_quantum_a: float
    snr_observable: float = OBSERVABLE_SNR
    window_s: float = SCORING_WINDOW_S

    @classmethod
    def of_interface(cls, params: KR5InterfaceParams | None = None) -> CurrentObservability:
        """The figures of an RSI interface (default: ``KR5Collab-v1``'s)."""
        p = params if params is not None else KR5InterfaceParams()
        return cls(tuple(p.drive_gain_nm_per_a), tuple(p.current_noise_std_a),
                   float(p.current_quantum_a))

    @property
    def noise_a(self) -> np.ndarray:
        """The standard deviation of a current reading per joint (A): the white noise and
        the rounding, sqrt(std^2 + quantum^2 / 12)."""
        std = np.asarray(self.current_noise_std_a, dtype=float)
        return np.sqrt(std ** 2 + self.current_quantum_a ** 2 / 12.0)


def observability(recording: Recording, params: CurrentObservability | None = None
                  ) -> dict[str, Any]:
    """How visible a run's first contact is in the motor currents (module docstring).

    Over the cycles from the one holding the first contact's onset to ``params.window_s``
    after it (every contact of those cycles, on any robot part), per joint: the peak
    contact torque (``peak_torque_nm``, the largest |tau_c| of any substep) and the largest
    cycle-mean one (``cycle_torque_nm``), each over the drive gain (the current change it
    implies, A) and over the current noise (``snr_peak``, ``snr_cycle``: their largest
    over the joints). ``observable``: ``snr_peak`` reaches ``params.snr_observable``
    (``joint``, 1-based, is the joint of the largest); a strike that is not observable
    leaves every current within that many noise standard deviations even at its peak.
    Without a contact, or a recording without contact torques, ``observable`` is None.

    ``snr_peak`` is an upper bound of what the currents show: the drives answer a contact
    through the servo, so a brief impact moves a 12 ms reading by less. On a still robot
    (activity "stopped": the drives' torque is constant before the strike) the answer is
    measured: ``snr_measured`` is the largest change of the drives' noise-free torque
    (``Recording.actuator_torque_nm``) in the window from its mean over the
    :data:`BASELINE_CYCLES` cycles before the onset, over k_m and the noise; NaN
    otherwise (a moving robot's drives change with its motion).
    """
    p = params if params is not None else CurrentObservability.of_interface()
    first = recording.first_contact()
    none = {"observable": None, "snr_peak": math.nan, "snr_cycle": math.nan,
            "snr_measured": math.nan, "joint": 0,
            "peak_torque_nm": [], "cycle_torque_nm": []}
    if first is None or recording.contact_torque_peak_nm is None:
        return none
    assert recording.contact_torque_mean_nm is not None
    dt = recording.dt_s
    # The cycle holding the onset: an onset is the end of the first substep in contact
    # (``metrics.contacts``), so cycle k holds the onsets in (k dt, (k + 1) dt].
    k0 = max(0, math.ceil(first["onset_s"] / dt - 1e-9) - 1)
    k1 = min(recording.n_cycles, math.ceil((first["onset_s"] + p.window_s) / dt) + 1)
    if k1 <= k0:
        return none
    peak = np.abs(recording.contact_torque_peak_nm[k0:k1]).max(axis=0).astype(float)
    cycle = np.abs(recording.contact_torque_mean_nm[k0:k1]).max(axis=0).astype(float)
    scale = np.asarray(p.drive_gain_nm_per_a, dtype=float) * p.noise_a
    snr_peak, snr_cycle = peak / scale, cycle / scale
    measured = math.nan
    drives = recording.actuator_torque_nm
    if (drives is not None and recording.spec.get("activity") == "stopped"
            and k0 >= BASELINE_CYCLES):
        base = drives[k0 - BASELINE_CYCLES:k0].astype(float).mean(axis=0)
        measured = float((np.abs(drives[k0:k1] - base).max(axis=0) / scale).max())
    return {"observable": bool(snr_peak.max() >= p.snr_observable),
            "snr_peak": float(snr_peak.max()), "snr_cycle": float(snr_cycle.max()),
            "snr_measured": measured,
            "joint": int(np.argmax(snr_peak)) + 1,
            "peak_torque_nm": [round(float(x), 4) for x in peak],
            "cycle_torque_nm": [round(float(x), 4) for x in cycle]}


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
    if activity == "stop_and_go":
        base = ("task", "random_task")[int(rng.integers(2))]
        return StopAndGo(make_policy(env, base, rng), env.unwrapped.dt, rng)
    raise ValueError(f"activity: unknown {activity!r}; valid: {list(ACTIVITIES)} and "
                     f"'stop_and_go' (contact-free runs)")


class StopAndGo:
    """A policy stopped and resumed the way ``DetectorShield`` stops and resumes the robot
    after a detection: every :data:`STOP_EVERY_S` (drawn) the command is zero
    (q_r_dot = 0, the supervisor's stop) for :data:`STOP_FOR_S` (drawn; the supervisor
    waits ``resume_quiet_s`` = 1 s of quiet filters, longer while a hand presses), then the
    policy's own command again. The policy is asked every cycle, as the shield asks it, so
    its task goes on meanwhile and the resume is as abrupt as the shield's. The task
    control a contact-free run never shows otherwise."""

    def __init__(self, policy: Any, dt_s: float, rng: np.random.Generator) -> None:
        self.policy, self.dt_s, self.rng = policy, float(dt_s), rng
        self._t = 0.0
        self._next_stop = float(rng.uniform(*STOP_EVERY_S))
        self._resume = -1.0

    def __call__(self, obs: Any) -> np.ndarray:
        action = np.asarray(self.policy(obs))
        t, self._t = self._t, self._t + self.dt_s
        if t >= self._next_stop:
            self._resume = t + float(self.rng.uniform(*STOP_FOR_S))
            self._next_stop = self._resume + float(self.rng.uniform(*STOP_EVERY_S))
        return np.zeros_like(action) if t < self._resume else action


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
            stop_after_contact_s: float | None
            ) -> tuple[dict[str, list], list, list, bool, np.ndarray]:
    """Run an episode; returns the signals, commands, contact events, whether the
    simulation became unstable, and the ground truth per cycle (3, T, 6): the peak |tau_c|,
    the mean tau_c and the drives' torque (:class:`Recording`)."""
    obs, _ = env.reset(seed=seed)
    world = env.unwrapped.world
    probe = ContactTorques(world)
    torques: list[tuple[int, np.ndarray]] = []
    drives: list[np.ndarray] = []
    dof = np.asarray(world.dof_adr)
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
        tau = probe.step()
        if tau is not None:
            torques.append((k, tau))
        drives.append(world.data.qfrc_actuator[dof].astype(np.float32))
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
    # Per cycle: the peak |tau_c| over its substeps and the mean tau_c (Recording).
    truth = np.zeros((3, k, 6), dtype=np.float32)
    for cycle, tau in torques:
        truth[0, cycle] = np.abs(tau).max(axis=0)
        truth[1, cycle] = tau.mean(axis=0)
    if drives:
        truth[2] = np.asarray(drives)
    return rows, actions, contacts, unstable, truth


def _recording(rows: dict[str, list], actions: list, contacts: list, unstable: bool,
               truth: np.ndarray, dt_s: float, spec: dict[str, Any]) -> Recording:
    return Recording(
        signals={key: np.asarray(v, dtype=np.float32).reshape(-1, 6) for key, v in rows.items()},
        actions=np.asarray(actions, dtype=np.float32).reshape(-1, 6), dt_s=dt_s,
        contacts=contacts, spec=spec, sim_unstable=unstable,
        contact_torque_peak_nm=truth[0], contact_torque_mean_nm=truth[1],
        actuator_torque_nm=truth[2])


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
    rows, actions, contacts, unstable, torques = _record(
        env, policy, trial.seed, drawn["nominal_contact_s"] + NO_CONTACT_S + trial.hold_s, post)
    spec = {"kind": "strike", **trial.as_dict(), **drawn}
    dt = env.unwrapped.dt
    env.close()
    return _recording(rows, actions, contacts, unstable, torques, dt, spec)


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
    rows, actions, contacts, unstable, torques = _record(env, policy, trial.seed,
                                                         push.nominal_end_s, None)
    spec = {"kind": "push", **trial.as_dict()}
    dt = env.unwrapped.dt
    env.close()
    return _recording(rows, actions, contacts, unstable, torques, dt, spec)


def run_contact_free(run: ContactFreeRun) -> Recording:
    """The robot working alone for ``run.duration_s`` (nobody acting, humans out of reach)."""
    import gymnasium as gym

    import phri_envs  # noqa: F401

    rng = np.random.default_rng([run.seed, 23])
    env = gym.make("phri_envs/KR5Collab-v1", scenario=None)
    env.reset(seed=run.seed)  # the home pose, for the random path's first point
    policy = make_policy(env, run.activity, rng)
    rows, actions, contacts, unstable, torques = _record(env, policy, run.seed,
                                                         run.duration_s, None)
    dt = env.unwrapped.dt
    env.close()
    return _recording(rows, actions, contacts, unstable, torques, dt,
                      {"kind": "free", **run.as_dict()})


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
