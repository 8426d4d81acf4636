"""Emulation of the KUKA LWR4's torque interface (Fast Research Interface, FRI).

It serves any torque-controlled arm of the registry (``RobotSpec.interface``) whose robot file
follows the LWR4's conventions: torque actuators ``actuator1`` ... ``actuatorN`` (their
``ctrlrange`` the torque limits), torque sensors ``joint<i>_torque`` and the speed limits in
a custom numeric ``joint_max_speed_rad_s``.

The energy paper (Sec. 4.1) commands the LWR4 in joint torque through FRI and runs its QP
every 15 ms (noting that 1 ms would track better). What the interface offers here: joint
torques in, every ``cycle_s`` (15 ms by default, down to the 1 ms physics step), clipped to the
joint torque limits; joint positions, joint velocities, the joint torque sensors' readings
and the flange pose out.

Gravity compensation: the real KRC can add its own gravity model to FRI torque commands.
The energy paper's QP computes full torques from the model b(q, q_dot) (its eq. 13), so the
default is OFF: the command is the whole joint torque. With ``gravity_compensation=True`` the
interface adds g(q) from the robot's Pinocchio model to every command (the robot's own
model, not the simulator's), as the KRC would.

The torque sensors are MuJoCo ``torque`` sensors at each joint (lwr4.xml), read along the
joint axis: the torque transmitted through the joint, external pushes included. Speed limits
are not enforced by the robot here; exceeding them is flagged (the real controller would
brake: the robustness issue handles that).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from phri_envs.robots.model import RobotModel
from phri_envs.robots.registry import LWR4, get_robot
from phri_envs.sim.world import FLANGE_SITE, World

#: Control period (s) of the energy paper's QP, Sec. 4: the LWR4's
#: ``RobotSpec.control_period_s``.
FRI_CYCLE_S = LWR4.control_period_s


@dataclass(frozen=True)
class LWR4InterfaceParams:
    """Rates, noise and delays of the emulated FRI interface.

    Attributes:
        cycle_s: control period (s): 15 ms as in the energy paper; any multiple of 1 ms.
        latency_cycles: cycles between sending torques and their application (0: FRI at
            this rate delivers within the cycle).
        gravity_compensation: add the robot's own g(q) to every command (default off: the
            energy QP commands full torques).
        encoder_resolution_rad: joint position quantum (estimate; the LWR4 has motor and
            link-side position sensors, far finer than this).
        velocity_noise_std_rad_s: white noise on the joint velocities FRI reports (they
            are filtered differences of positions; estimate).
        torque_noise_std_nm: white noise of the joint torque sensors (estimate: a few
            tenths of a percent of the 176 N m range).
        torque_bias_std_nm: per-episode offset of each torque sensor (estimate).
    """

    cycle_s: float = FRI_CYCLE_S
    latency_cycles: int = 0
    gravity_compensation: bool = False
    encoder_resolution_rad: float = 1e-5
    velocity_noise_std_rad_s: float = 1e-3
    torque_noise_std_nm: float = 0.05
    torque_bias_std_nm: float = 0.05

    def __post_init__(self) -> None:
        if self.cycle_s <= 0:
            raise ValueError(f"cycle_s: must be positive, got {self.cycle_s}")
        if self.latency_cycles < 0:
            raise ValueError(f"latency_cycles: must be >= 0, got {self.latency_cycles}")
        for name in ("encoder_resolution_rad", "velocity_noise_std_rad_s",
                     "torque_noise_std_nm", "torque_bias_std_nm"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name}: must be >= 0, got {getattr(self, name)}")


@dataclass(frozen=True)
class LWR4Readings:
    """What FRI delivers at the end of a cycle.

    Attributes:
        q_rad: joint positions (rad).
        q_dot_rad_s: joint velocities (rad/s).
        tau_measured_nm: joint torque sensors (N m).
        flange_pos_m: flange position in the world (= base) frame (m).
        flange_rot: flange orientation, a 3 x 3 rotation matrix (world <- flange).
        speed_limit_exceeded: per joint, |q_dot| above the LWR4's speed limit.
    """

    q_rad: np.ndarray
    q_dot_rad_s: np.ndarray
    tau_measured_nm: np.ndarray
    flange_pos_m: np.ndarray
    flange_rot: np.ndarray
    speed_limit_exceeded: np.ndarray


@dataclass(frozen=True)
class LWR4CommandReport:
    """How a torque command was taken: which joints were clipped to the torque limits."""

    clipped: np.ndarray
    applied_nm: np.ndarray

    @property
    def any_clipped(self) -> bool:
        """Whether any joint's torque was out of range."""
        return bool(self.clipped.any())


class LWR4Interface:
    """The LWR4 as FRI shows it. Call :meth:`reset`, then per cycle :meth:`send` before the
    physics of the cycle and :meth:`read` after it.

    Args:
        world: the simulated world holding the robot's scene (the LWR4's, or another
            torque-controlled arm's: module docstring).
        params: interface parameters.
        robot_model: the robot's own model (for gravity compensation); built from the
            world's robot (``RobotSpec.robot_path``) when not given.
    """

    def __init__(
        self,
        world: World,
        params: LWR4InterfaceParams | None = None,
        robot_model: RobotModel | None = None,
    ) -> None:
        self.world = world
        self.params = params if params is not None else LWR4InterfaceParams()
        model = world.model
        n = self.n_joints = len(world.joint_names)
        self._actuator_ids = np.array([model.actuator(f"actuator{i + 1}").id for i in range(n)])
        self.torque_limits_nm = model.actuator_ctrlrange[self._actuator_ids, 1].copy()
        # The datasheet's speed limits, kept in the robot file (MuJoCo joints have none).
        self.speed_limits_rad_s = model.numeric("joint_max_speed_rad_s").data.copy()
        self._robot_model = robot_model
        if self.params.gravity_compensation and self._robot_model is None:
            if not world.name:
                raise ValueError("robot_model: gravity_compensation needs the robot's model "
                                 "(or a world made by RobotSpec.make_world)")
            self._robot_model = get_robot(world.name).robot_model()
        self._rng = np.random.default_rng(0)
        self._pending: deque[np.ndarray] = deque()
        self._torque_bias = np.zeros(n)
        self._readings: LWR4Readings | None = None

    @property
    def cycle_s(self) -> float:
        """Control period (s)."""
        return self.params.cycle_s

    def reset(self, np_random: np.random.Generator) -> LWR4Readings:
        """Start an episode: empty command pipeline, new sensor offsets; first readings."""
        self._rng = np_random
        n = self.n_joints
        self._pending = deque(np.zeros(n) for _ in range(self.params.latency_cycles))
        self._torque_bias = self._rng.normal(0.0, self.params.torque_bias_std_nm, n)
        self._apply(np.zeros(n))
        return self._latch()

    def send(self, tau_nm: np.ndarray) -> LWR4CommandReport:
        """Take this cycle's joint torques (N m, one per joint); clipped to the torque limits.

        Raises:
            ValueError: wrong shape or a non-finite entry.
        """
        tau = np.asarray(tau_nm, dtype=np.float64)
        n = self.n_joints
        if tau.shape != (n,) or not np.all(np.isfinite(tau)):
            raise ValueError(f"LWR4 torque command: expected {n} finite values, got {tau_nm!r}")
        if self.params.gravity_compensation:
            assert self._robot_model is not None
            tau = tau + self._robot_model.gravity(self.world.q_rad)
        limit = self.torque_limits_nm
        clipped = np.abs(tau) > limit
        applied = np.clip(tau, -limit, limit)
        self._pending.append(applied)
        self._apply(self._pending.popleft())
        return LWR4CommandReport(clipped=clipped, applied_nm=applied)

    def after_substep(self, model: object, data: object) -> None:
        """Nothing to sample at 1 kHz: FRI delivers the readings of the cycle's end."""

    def read(self) -> LWR4Readings:
        """Latch and return the readings at the end of the cycle just simulated."""
        return self._latch()

    @property
    def readings(self) -> LWR4Readings:
        """The readings latched at the end of the last cycle."""
        if self._readings is None:
            raise RuntimeError("LWR4Interface: call reset() first")
        return self._readings

    def _apply(self, tau: np.ndarray) -> None:
        self.world.data.ctrl[self._actuator_ids] = tau

    def _latch(self) -> LWR4Readings:
        p = self.params
        data = self.world.data
        q = self.world.q_rad
        if p.encoder_resolution_rad > 0:
            q = np.round(q / p.encoder_resolution_rad) * p.encoder_resolution_rad
        q_dot_true = self.world.q_dot_rad_s
        n = self.n_joints
        q_dot = q_dot_true + self._rng.normal(0.0, p.velocity_noise_std_rad_s, n)
        tau = (
            self.world.joint_torques_measured_nm()
            + self._torque_bias
            + self._rng.normal(0.0, p.torque_noise_std_nm, n)
        )
        site = data.site(FLANGE_SITE)
        self._readings = LWR4Readings(
            q_rad=q,
            q_dot_rad_s=q_dot,
            tau_measured_nm=tau,
            flange_pos_m=site.xpos.copy(),
            flange_rot=site.xmat.reshape(3, 3).copy(),
            speed_limit_exceeded=np.abs(q_dot_true) > self.speed_limits_rad_s,
        )
        return self._readings
