"""Injected faults on what the robots' real interfaces deliver: specs and a Gymnasium wrapper.

``FaultInjection(env, faults=(...))`` wraps a raw phri_envs robot env (``KR5Collab-v1``,
``LWR4Energy-v1``), BELOW any shield, so the shield's controller sees the corrupted signals
as it would on the real robot::

    env = DetectorShield(FaultInjection(gym.make("phri_envs/KR5Collab-v1"),
                                        faults=(FTDropout(mode="nan", probability=0.02),)))

Each fault is a frozen dataclass. Its timing is common to every kind: it can act in the
window ``[start_s, start_s + duration_s)`` of episode time; there, each control cycle not
already inside a burst starts one with ``probability`` (1: the fault acts throughout the
window), and a burst lasts ``burst_cycles`` cycles. Kinds, and what they do while active:

- :class:`FTDropout` (KR5): the F/T frame is lost: the DAQ delivers the previous frame
  again (``mode="stale"``) or a frame of NaN (``mode="nan"``).
- :class:`FTBiasDrift` (KR5): the F/T bias drifts at a constant rate along a direction
  drawn per episode (force and torque parts); the drift accumulated stays for the episode.
- :class:`CurrentNoise` (KR5): the motor-current noise is ``scale`` times the interface's
  (extra white noise of std sqrt(scale^2 - 1) sigma on |i|, re-quantised).
- :class:`CurrentSpike` (KR5): one motor current (a joint drawn from ``joints``) jumps by
  ``amplitude_a`` (either sign, on the signed current; |i| leaves).
- :class:`MissedCycle` (both): the cycle's command is not delivered: the robot keeps the
  previous reference (KR5: velocity reference; LWR4: torque), and the controller gets the
  previous observation again (stale).
- :class:`DistanceDropout` (LWR4): the distance sensing fails: nobody is seen
  (``mode="occlusion"``: the robot's d_max, 7 m, a zero direction and no sensed point,
  ``human_point_valid`` 0 and no per-segment points, as when the human is hidden) or the
  previous reading (distance, direction, point and per-segment points) is delivered again
  (``mode="stale"``).
- :class:`QPSolverFailure` (LWR4 with ``EnergyShield``): the QP backend raises, in the
  shield's solve and in its braking fallback's (the command is then the clipped brake of
  ``control.energy_qp``). The shield sits above this wrapper, so route its QP through the
  schedule with :meth:`FaultInjection.attach` (``attach(shield)`` after building it).

Randomness (burst starts, bias directions, noise, spikes) comes from generators spawned at
each reset from the env's ``np_random`` seed sequence (one per fault, after the env's own
streams, without drawing from its stream: ``phri_envs.core.seeding``): same seed, same
faults; the fault-free part of the rollout is unchanged by adding a fault that is never
active.

Info keys added every step (and at reset, False): ``fault_<name>_active`` for each fault,
``name`` being the spec's ``name`` (default: its kind, e.g. ``fault_ft_dropout_active``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from phri_envs.control.energy_qp import EnergyQP
from phri_envs.core.seeding import spawn_generators
from phri_envs.robots.registry import LWR4

#: The distance the LWR4's sensing reports when it sees nobody (m): its ``RobotSpec.d_max_m``
#: (an occlusion reports the wrapped env's robot's).
NOBODY_DISTANCE_M = LWR4.d_max_m


@dataclass(frozen=True, kw_only=True)
class Fault:
    """Timing common to every fault (see the module docstring).

    Attributes:
        start_s: start of the window in which the fault can act (s of episode time).
        duration_s: length of that window (s; inf: to the end of the episode).
        probability: chance per cycle (outside a burst) that a burst starts, in [0, 1].
        burst_cycles: cycles a burst lasts (>= 1).
        name: key in ``info`` (``fault_<name>_active``); default: the kind.
    """

    kind: ClassVar[str] = "fault"
    #: The observation entries the fault acts on: it applies to the envs that have them.
    signals: ClassVar[tuple[str, ...]] = ()

    start_s: float = 0.0
    duration_s: float = math.inf
    probability: float = 1.0
    burst_cycles: int = 1
    name: str = ""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.start_s) and self.start_s >= 0):
            raise ValueError(f"start_s: must be finite and >= 0, got {self.start_s}")
        if not self.duration_s > 0:
            raise ValueError(f"duration_s: must be > 0, got {self.duration_s}")
        if not 0.0 <= self.probability <= 1.0:
            raise ValueError(f"probability: must be in [0, 1], got {self.probability}")
        if int(self.burst_cycles) != self.burst_cycles or self.burst_cycles < 1:
            raise ValueError(f"burst_cycles: must be an integer >= 1, got {self.burst_cycles}")
        if not self.name:
            object.__setattr__(self, "name", self.kind)
        if not self.name.isidentifier():
            raise ValueError(f"name: must be an identifier, got {self.name!r}")


@dataclass(frozen=True, kw_only=True)
class FTDropout(Fault):
    """Lost F/T frames (KR5). ``mode``: ``"stale"`` (the previous frame) or ``"nan"``."""

    kind: ClassVar[str] = "ft_dropout"
    signals: ClassVar[tuple[str, ...]] = ("wrench_sensor",)
    mode: str = "stale"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.mode not in ("stale", "nan"):
            raise ValueError(f"mode: unknown {self.mode!r}; valid choices: ['stale', 'nan']")


@dataclass(frozen=True, kw_only=True)
class FTBiasDrift(Fault):
    """F/T bias drift (KR5): ``force_rate_n_s`` (N/s) and ``torque_rate_nm_s`` (N m/s)
    along unit directions drawn per episode. Default 0.5 N/s: a strain-gauge sensor
    warming up fast (an estimate; thermal drift is usually slower, a stress case)."""

    kind: ClassVar[str] = "ft_bias_drift"
    signals: ClassVar[tuple[str, ...]] = ("wrench_sensor",)
    force_rate_n_s: float = 0.5
    torque_rate_nm_s: float = 0.005

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (self.force_rate_n_s >= 0 and self.torque_rate_nm_s >= 0):
            raise ValueError("force_rate_n_s, torque_rate_nm_s: must be >= 0")


@dataclass(frozen=True, kw_only=True)
class CurrentNoise(Fault):
    """Motor-current noise ``scale`` times the interface's (KR5), ``scale`` >= 1."""

    kind: ClassVar[str] = "current_noise"
    signals: ClassVar[tuple[str, ...]] = ("motor_current_abs_a",)
    scale: float = 5.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (math.isfinite(self.scale) and self.scale >= 1.0):
            raise ValueError(f"scale: must be finite and >= 1, got {self.scale}")


@dataclass(frozen=True, kw_only=True)
class CurrentSpike(Fault):
    """A jump of ``amplitude_a`` (A) on one motor current drawn from ``joints`` (KR5; 0-based
    joint indices). Default timing: a one-cycle spike with probability 1 % per cycle."""

    kind: ClassVar[str] = "current_spike"
    signals: ClassVar[tuple[str, ...]] = ("motor_current_abs_a",)
    probability: float = 0.01
    amplitude_a: float = 1.0
    joints: tuple[int, ...] = (0, 1, 2, 3, 4, 5)

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (math.isfinite(self.amplitude_a) and self.amplitude_a > 0):
            raise ValueError(f"amplitude_a: must be finite and > 0, got {self.amplitude_a}")
        if not self.joints or any(j not in range(6) for j in self.joints):
            raise ValueError(f"joints: must be indices in 0..5, got {self.joints}")


@dataclass(frozen=True, kw_only=True)
class MissedCycle(Fault):
    """A command not delivered (both robots): the previous one holds, the observation is
    stale. Default: 2 % of the cycles."""

    kind: ClassVar[str] = "missed_cycle"
    probability: float = 0.02


@dataclass(frozen=True, kw_only=True)
class DistanceDropout(Fault):
    """Distance sensing failure (LWR4): ``mode`` ``"occlusion"`` (nobody seen) or
    ``"stale"`` (the previous reading)."""

    kind: ClassVar[str] = "distance_dropout"
    signals: ClassVar[tuple[str, ...]] = ("human_distance_m", "human_direction")
    mode: str = "occlusion"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.mode not in ("occlusion", "stale"):
            raise ValueError(
                f"mode: unknown {self.mode!r}; valid choices: ['occlusion', 'stale']"
            )


@dataclass(frozen=True, kw_only=True)
class QPSolverFailure(Fault):
    """The energy QP's backend raises (LWR4 with ``EnergyShield``; needs
    :meth:`FaultInjection.attach`)."""

    kind: ClassVar[str] = "qp_solver_failure"
    signals: ClassVar[tuple[str, ...]] = ("human_distance_m",)


#: Every fault kind, by name.
FAULT_KINDS: dict[str, type[Fault]] = {
    cls.kind: cls
    for cls in (FTDropout, FTBiasDrift, CurrentNoise, CurrentSpike, MissedCycle,
                DistanceDropout, QPSolverFailure)
}


class _Schedule:
    """Burst timing of one fault on its own generator."""

    def __init__(self, fault: Fault, rng: np.random.Generator) -> None:
        self.fault = fault
        self.rng = rng
        self.left = 0

    def next_active(self, t_s: float) -> bool:
        f = self.fault
        if not f.start_s - 1e-9 <= t_s < f.start_s + f.duration_s - 1e-9:
            self.left = 0
            return False
        if self.left == 0 and (f.probability >= 1.0 or self.rng.random() < f.probability):
            self.left = f.burst_cycles
        if self.left > 0:
            self.left -= 1
            return True
        return False


class FaultInjection(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Corrupt what a phri_envs robot env's interface delivers. See the module docstring.

    Args:
        env: a KR5 or LWR4 env (``phri_envs/KR5Collab-v1``, ``phri_envs/LWR4Energy-v1``),
            unshielded.
        faults: the fault specs (distinct ``name``s).

    Raises:
        ValueError: not a robot env, a fault whose signals the env lacks, or duplicate
            names.
    """

    def __init__(self, env: gym.Env, faults: Sequence[Fault] = ()) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, faults=tuple(faults))
        gym.Wrapper.__init__(self, env)
        base = env.unwrapped
        spec = getattr(base, "robot_spec", None)
        interface = getattr(base, "robot", None)  # a robot env's interface (send, params)
        if spec is None or not (hasattr(interface, "send") and hasattr(interface, "params")):
            raise ValueError("env: FaultInjection needs a robot env (phri_envs/KR5Collab-v1 "
                             "or phri_envs/LWR4Energy-v1), unshielded")
        self.faults: tuple[Fault, ...] = tuple(faults)
        observed = set(getattr(env.observation_space, "spaces", {}))
        for fault in self.faults:
            if not isinstance(fault, Fault):
                raise ValueError(f"faults: expected Fault specs ({sorted(FAULT_KINDS)}), "
                                 f"got {fault!r}")
            missing = [k for k in fault.signals if k not in observed]
            if missing:
                raise ValueError(f"faults: {fault.kind} applies to envs that observe "
                                 f"{list(fault.signals)}; the {spec.title}'s env lacks "
                                 f"{missing}")
        names = [f.name for f in self.faults]
        if len(set(names)) != len(names):
            raise ValueError(f"faults: names must be distinct, got {names}")
        self.robot_name: str = spec.name
        self._nobody_distance_m = spec.d_max_m if spec.d_max_m is not None else math.inf
        self._current_noise_std_a = np.asarray(
            getattr(interface.params, "current_noise_std_a", ()), dtype=float)
        self._current_quantum_a = float(getattr(interface.params, "current_quantum_a", 0.0))
        self._schedules: list[_Schedule] = []
        self._active: dict[str, bool] = {f.name: False for f in self.faults}
        self._last_obs: dict[str, np.ndarray] | None = None
        self._last_action: np.ndarray | None = None
        self._last_point: np.ndarray | None = None
        self._ft_bias = np.zeros(6)
        self._ft_drift_dirs: dict[str, np.ndarray] = {}
        self._qp_attached = False

    # -- public ---------------------------------------------------------------------------

    def attach(self, shield: gym.Wrapper) -> gym.Wrapper:
        """Route ``shield``'s energy QP (an ``EnergyShield`` over this wrapper) through the
        :class:`QPSolverFailure` schedule; returns the shield."""
        qp = getattr(shield, "qp", None)
        if qp is None or not hasattr(qp, "solve"):
            raise ValueError("shield: attach needs an EnergyShield (an attribute qp with solve)")
        names = [f.name for f in self.faults if isinstance(f, QPSolverFailure)]
        if not isinstance(qp, _FaultyQP):
            shield.qp = _FaultyQP(qp, self, names)
        self._qp_attached = True
        return shield

    def active(self, name: str) -> bool:
        """Whether the fault ``name`` acts in the coming (or current) step."""
        return self._active[name]

    def reset(self, **kwargs: Any) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        if any(isinstance(f, QPSolverFailure) for f in self.faults) and not self._qp_attached:
            raise RuntimeError("FaultInjection: a QPSolverFailure needs attach(shield) with the "
                               "EnergyShield built over this wrapper")
        rngs = list(spawn_generators(self.env.unwrapped.np_random,
                                     [f.name for f in self.faults]).values())
        self._schedules = [_Schedule(f, rng) for f, rng in zip(self.faults, rngs, strict=True)]
        self._ft_bias = np.zeros(6)
        self._ft_drift_dirs = {}
        for schedule in self._schedules:
            if isinstance(schedule.fault, FTBiasDrift):
                force, torque = schedule.rng.normal(size=3), schedule.rng.normal(size=3)
                self._ft_drift_dirs[schedule.fault.name] = np.concatenate(
                    [schedule.fault.force_rate_n_s * force / np.linalg.norm(force),
                     schedule.fault.torque_rate_nm_s * torque / np.linalg.norm(torque)])
        self._last_obs = _copy_obs(obs)
        self._last_point = info.get(_POINT_KEY)
        self._last_action = np.zeros(self.action_space.shape, dtype=np.float32)
        self._schedule_next()
        info.update({f"fault_{f.name}_active": False for f in self.faults})
        return obs, info

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool,
                                                 dict[str, Any]]:
        if self._last_obs is None or self._last_action is None:
            raise RuntimeError("FaultInjection: call reset() before step()")
        active = dict(self._active)
        missed = any(active[f.name] for f in self.faults if isinstance(f, MissedCycle))
        sent = self._last_action if missed else action
        obs, reward, terminated, truncated, info = self.env.step(sent)
        if not missed:
            self._last_action = np.array(action, dtype=np.float32, copy=True)
        dt = self.env.unwrapped.dt
        for schedule in self._schedules:
            fault = schedule.fault
            if isinstance(fault, FTBiasDrift) and active[fault.name]:
                self._ft_bias += self._ft_drift_dirs[fault.name] * dt
        obs = _copy_obs(self._last_obs) if missed else self._corrupt(_copy_obs(obs), active)
        self._last_obs = _copy_obs(obs)
        if _POINT_KEY in info:
            # The info's copy of the sensed point follows the observation's: stale with a
            # missed cycle or a stale reading, gone with an occlusion.
            for fault in self.faults:
                if isinstance(fault, DistanceDropout) and active[fault.name] and not missed:
                    info[_POINT_KEY] = (None if fault.mode == "occlusion"
                                        else self._last_point)
            if missed:
                info[_POINT_KEY] = self._last_point
            self._last_point = info[_POINT_KEY]
        info.update({f"fault_{name}_active": bool(on) for name, on in active.items()})
        self._schedule_next()
        return obs, reward, terminated, truncated, info

    # -- internals ------------------------------------------------------------------------

    def _schedule_next(self) -> None:
        t_s = float(self.env.unwrapped.data.time)
        for schedule in self._schedules:
            self._active[schedule.fault.name] = schedule.next_active(t_s)

    def _corrupt(self, obs: dict[str, np.ndarray], active: dict[str, bool]
                 ) -> dict[str, np.ndarray]:
        assert self._last_obs is not None
        if "wrench_sensor" in obs:
            obs["wrench_sensor"] = (obs["wrench_sensor"] + self._ft_bias).astype(np.float32)
        for schedule in self._schedules:
            fault, rng = schedule.fault, schedule.rng
            if not active[fault.name]:
                continue
            if isinstance(fault, CurrentNoise):
                extra = math.sqrt(fault.scale**2 - 1.0) * self._current_noise_std_a
                obs["motor_current_abs_a"] = self._requantise_abs(
                    obs["motor_current_abs_a"] + rng.normal(0.0, extra))
            elif isinstance(fault, CurrentSpike):
                joint = int(rng.choice(fault.joints))
                sign = 1.0 if rng.random() < 0.5 else -1.0
                # |i| left the interface: the signed current's sign is unknown here; a spike
                # of either sign on i, seen through |.|, is | |i| +- A | up to that sign.
                current = obs["motor_current_abs_a"].astype(float)
                current[joint] = current[joint] + sign * fault.amplitude_a
                obs["motor_current_abs_a"] = self._requantise_abs(current)
        # Dropouts last: a lost frame replaces whatever the sensor would have said.
        for schedule in self._schedules:
            fault = schedule.fault
            if not active[fault.name]:
                continue
            if isinstance(fault, FTDropout):
                obs["wrench_sensor"] = (
                    np.full(6, np.nan, dtype=np.float32) if fault.mode == "nan"
                    else self._last_obs["wrench_sensor"].copy()
                )
            elif isinstance(fault, DistanceDropout):
                if fault.mode == "occlusion":
                    obs["human_distance_m"] = np.array([self._nobody_distance_m],
                                                       dtype=np.float32)
                    obs["human_direction"] = np.zeros(3, dtype=np.float32)
                    if "human_point_m" in obs:
                        obs["human_point_m"] = np.zeros(3, dtype=np.float32)
                        obs["human_point_valid"] = np.zeros(1, dtype=np.float32)
                    if "segment_human_points_valid" in obs:  # the per-segment points too
                        obs["segment_human_points_m"] = np.zeros_like(
                            obs["segment_human_points_m"])
                        obs["segment_human_points_valid"] = np.zeros_like(
                            obs["segment_human_points_valid"])
                else:
                    for key in _SENSING_KEYS:
                        if key in obs:
                            obs[key] = self._last_obs[key].copy()
        return obs

    def _requantise_abs(self, current_a: np.ndarray) -> np.ndarray:
        q = self._current_quantum_a
        values = np.abs(np.asarray(current_a, dtype=float))
        if q > 0:
            values = np.round(values / q) * q
        return values.astype(np.float32)


#: The LWR4 env's info key of the sensed human point (``envs.lwr4_energy``), a copy of the
#: observation's ``human_point_m``.
_POINT_KEY = "sensed_human_point_m"
#: The observation entries of the distance sensing.
_SENSING_KEYS = ("human_distance_m", "human_direction", "human_point_m", "human_point_valid",
                 "segment_human_points_m", "segment_human_points_valid",
                 "segment_human_points_age_s")


class _FailingBackendQP(EnergyQP):
    """The energy QP with a backend that raises (every solve and every brake)."""

    def _call_backend(self, *args: Any, **kwargs: Any) -> Any:
        raise RuntimeError("injected QP solver failure")


class _FaultyQP:
    """An energy QP whose backend raises while one of ``names`` is active in ``injection``;
    otherwise the original."""

    def __init__(self, qp: Any, injection: FaultInjection, names: Sequence[str]) -> None:
        self.qp = qp
        self.injection = injection
        self.names = tuple(names)
        self.failing_qp = _FailingBackendQP(qp.robot_model, qp.params)

    def solve(self, *args: Any, **kwargs: Any) -> Any:
        """``EnergyQP.solve``, with the failing backend while the fault is active."""
        failing = any(self.injection.active(n) for n in self.names)
        return (self.failing_qp if failing else self.qp).solve(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        if name in ("qp", "injection", "names", "failing_qp"):
            raise AttributeError(name)
        return getattr(self.qp, name)


def _copy_obs(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {key: np.array(value, copy=True) for key, value in obs.items()}


def fault_names(faults: Sequence[Fault]) -> list[str]:
    """The info keys ``fault_<name>_active`` of ``faults``."""
    return [f"fault_{f.name}_active" for f in faults]


__all__ = [
    "FAULT_KINDS",
    "CurrentNoise",
    "CurrentSpike",
    "DistanceDropout",
    "FTBiasDrift",
    "FTDropout",
    "Fault",
    "FaultInjection",
    "MissedCycle",
    "QPSolverFailure",
    "fault_names",
]
