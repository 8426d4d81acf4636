"""Emulation of the KUKA KR5's closed controller as seen through RSI (Mariotti et al., Sec. II).

What the real interface offers, and nothing more: every Tc = 12 ms a joint velocity reference
``q_r_dot`` goes in (optionally a joint position reference), and the joint positions from the
encoders, the ABSOLUTE values of the six motor currents and, from the ATI Mini45 behind the
flange (read at 1 kHz by a DAQ card), the wrench on the tool come out. The inner joint
servos, friction and drives are the MJCF's (``kr5.xml``: integrated-velocity and velocity
servos per joint, joint friction, damping, armature) and run inside MuJoCo at 1 kHz; this
module only turns commands into actuator inputs and simulator state into the interface's
signals, once per cycle:

- command path: clipped to the axis speed limits, then applied ``latency_cycles`` (1, as RSI)
  cycles later to both servos of each joint;
- encoders: joint positions quantised to ``encoder_resolution_rad``;
- motor currents: the joint torque the drive produces (MuJoCo's actuator force on each joint)
  divided by the per-joint drive gain k_m (joint torque per motor ampere), plus Gaussian
  noise, quantised, and only |i| leaves;
- F/T: MuJoCo's force/torque sensor pair on site ``ft_sensor``, sign flipped to the wrench the
  outside world applies to the tool side (tool weight included, as the real sensor reads it),
  plus a bias drawn per episode and white noise, quantised to the Mini45's resolution and saturated
  at its
  range. The DAQ samples it at 1 kHz (Mariotti et al. Sec. II); each cycle delivers the
  mean of the cycle's 1 kHz samples (``ft_sampling="mean"``, a box-car decimation: a hand's
  impact on the tool lasts about 9 ms, shorter than Tc, and a single sample per cycle
  would miss most of it) or the latest sample (``"last"``). The mean comes from the
  cycle's F/T samples MuJoCo recorded (``World(control_dt_s=...)``, read by
  :meth:`KR5Interface.observe_substeps` after the cycle's physics; the envs do), or from
  :meth:`KR5Interface.after_substep` called after every physics step; without either the
  latest sample is used.

Readings are latched at the end of each cycle: between cycles they do not change.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import mujoco
import numpy as np

from phri_envs.robots.registry import KR5
from phri_envs.sim.substeps import Substeps
from phri_envs.sim.world import World

#: RSI cycle Tc (s), Mariotti et al. Sec. II: the KR5's ``RobotSpec.control_period_s``.
RSI_CYCLE_S = KR5.control_period_s

#: ATI Mini45 SI-145-5 calibration (ATI's data sheet, docs/sources/kr5.md): range and resolution of
#: fx, fy, fz (N), tx, ty, tz (N m).
MINI45_RANGE = (145.0, 145.0, 290.0, 5.0, 5.0, 5.0)
MINI45_RESOLUTION = (1 / 16, 1 / 16, 1 / 16, 1 / 752, 1 / 752, 1 / 1504)


@dataclass(frozen=True)
class KR5InterfaceParams:
    """Rates, drive gains, noise and delays of the emulated RSI interface.

    Attributes:
        cycle_s: RSI cycle Tc (s); Mariotti et al. Sec. II: 12 ms.
        latency_cycles: cycles between sending a command and the servos applying it (RSI: 1).
        command_mode: ``"velocity"`` (q_r_dot, rad/s) or ``"position"`` (q_r, rad; turned
            into the velocity that reaches it in one cycle, as the controller's own
            interpolator would).
        encoder_resolution_rad: joint position quantum. Estimate: KUKA motor resolvers give
            about 2^16 counts per motor turn behind gear ratios near 100, i.e. about 1e-6 rad
            at the joint; 1e-5 rad is a conservative round value.
        drive_gain_nm_per_a: k_m, joint torque per motor ampere, per joint: the KR5's
            ``RobotSpec.drive_gain_nm_per_a``. No public data (motor torque constant times
            gear ratio); estimates chosen so that the gravity load on A2 at ``home``
            (13 N m) reads about 0.5 A and a 50 N push on the forearm changes A1's current
            by tenths of an ampere: the scale of Mariotti et al. Table I's thresholds (0.1
            to 1 A).
        current_noise_std_a: white noise on each current before quantisation (estimate: 1 %
            of a few-ampere sensor range).
        current_quantum_a: resolution of the currents RSI reports (estimate: a 12-bit reading
            over +-10 A).
        ft_noise_std: white noise per axis of the F/T wrench (N, N m): the Mini45 SI-145-5
            resolution (ATI datasheet), a typical noise floor of a DAQ-read Mini45.
        ft_bias_std: per-episode bias per axis (N, N m) left after the user zeroes the sensor
            (estimate: thermal drift of a strain-gauge sensor over a session).
        ft_range: saturation per axis (N, N m): Mini45 SI-145-5.
        ft_resolution: quantum per axis (N, N m): Mini45 SI-145-5.
        ft_sampling: ``"mean"`` of the cycle's 1 kHz samples, or the ``"last"`` one.
    """

    cycle_s: float = RSI_CYCLE_S
    latency_cycles: int = 1
    command_mode: str = "velocity"
    encoder_resolution_rad: float = 1e-5
    drive_gain_nm_per_a: tuple[float, ...] = KR5.drive_gain_nm_per_a or ()
    current_noise_std_a: tuple[float, ...] = (0.01, 0.01, 0.01, 0.005, 0.005, 0.005)
    current_quantum_a: float = 0.005
    ft_noise_std: tuple[float, ...] = MINI45_RESOLUTION
    ft_bias_std: tuple[float, ...] = (0.3, 0.3, 0.3, 0.005, 0.005, 0.005)
    ft_range: tuple[float, ...] = MINI45_RANGE
    ft_resolution: tuple[float, ...] = MINI45_RESOLUTION
    ft_sampling: str = "mean"

    def __post_init__(self) -> None:
        if self.cycle_s <= 0:
            raise ValueError(f"cycle_s: must be positive, got {self.cycle_s}")
        if self.latency_cycles < 0:
            raise ValueError(f"latency_cycles: must be >= 0, got {self.latency_cycles}")
        if self.ft_sampling not in ("mean", "last"):
            raise ValueError(f"ft_sampling: unknown {self.ft_sampling!r}; valid: ('mean', 'last')")
        if self.command_mode not in ("velocity", "position"):
            raise ValueError(
                f"command_mode: unknown {self.command_mode!r}; valid: ('velocity', 'position')"
            )
        for name in ("drive_gain_nm_per_a", "current_noise_std_a", "ft_noise_std",
                     "ft_bias_std", "ft_range", "ft_resolution"):
            values = np.asarray(getattr(self, name), dtype=float)
            expected = 6
            if values.shape != (expected,):
                raise ValueError(f"{name}: expected {expected} values, got {values.shape}")
            positive = name in ("drive_gain_nm_per_a", "ft_range")
            if np.any(values < 0) or (positive and np.any(values <= 0)):
                raise ValueError(f"{name}: values must be {'>' if positive else '>='} 0")
        if self.encoder_resolution_rad < 0 or self.current_quantum_a < 0:
            raise ValueError("encoder_resolution_rad, current_quantum_a: must be >= 0")


@dataclass(frozen=True)
class KR5Readings:
    """What RSI and the DAQ deliver at the end of a cycle.

    Attributes:
        q_rad: encoder joint positions (rad), the paper's q.
        motor_current_abs_a: |i| of the six motors (A).
        wrench_sensor: fx, fy, fz (N), mx, my, mz (N m) in the ``ft_sensor`` frame.
    """

    q_rad: np.ndarray
    motor_current_abs_a: np.ndarray
    wrench_sensor: np.ndarray


@dataclass(frozen=True)
class KR5CommandReport:
    """How a command was taken: which joints were clipped to the speed limits."""

    clipped: np.ndarray

    @property
    def any_clipped(self) -> bool:
        """Whether any joint's command was out of range."""
        return bool(self.clipped.any())


def _quantise(values: np.ndarray, quantum: float | np.ndarray) -> np.ndarray:
    q = np.asarray(quantum, dtype=float)
    if q.ndim == 0:  # the same operations, without the masks' cost (bit for bit)
        return np.round(values / q) * q if q > 0 else np.asarray(values, dtype=float).copy()
    if np.all(q > 0):
        return np.round(values / q) * q
    return np.where(q > 0, np.round(values / np.where(q > 0, q, 1.0)) * q, values)


@dataclass(frozen=True)
class _LatchConstants:
    """The parameters :meth:`KR5Interface._latch` uses, as arrays (built once per params)."""

    current_noise_std_a: np.ndarray
    ft_noise_std: np.ndarray
    ft_resolution: np.ndarray
    ft_range: np.ndarray
    ft_range_neg: np.ndarray

    @classmethod
    def of(cls, p: KR5InterfaceParams) -> _LatchConstants:
        ft_range = np.asarray(p.ft_range, dtype=float)
        return cls(np.asarray(p.current_noise_std_a, dtype=float),
                   np.asarray(p.ft_noise_std, dtype=float),
                   np.asarray(p.ft_resolution, dtype=float), ft_range, -ft_range)


class KR5Interface:
    """The KR5 as RSI shows it. Call :meth:`reset`, then per cycle :meth:`send` before the
    physics of the cycle and :meth:`read` after it.

    Args:
        world: the simulated world holding the KR5 scene.
        params: interface parameters.
    """

    n_joints = 6

    def __init__(self, world: World, params: KR5InterfaceParams | None = None) -> None:
        self.world = world
        self.params = params if params is not None else KR5InterfaceParams()
        model = world.model
        self._servo_ids = np.array([model.actuator(f"actuator{i + 1}").id for i in range(6)])
        self._damping_ids = np.array([model.actuator(f"damping{i + 1}").id for i in range(6)])
        self.speed_limits_rad_s = model.actuator_ctrlrange[self._servo_ids, 1].copy()
        self.joint_range_rad = model.jnt_range[
            [model.joint(n).id for n in world.joint_names]
        ].copy()
        self._dof = world.dof_adr
        self._act_adr = model.actuator_actadr[self._servo_ids]
        self._force_adr = model.sensor("ft_force").adr[0]
        self._torque_adr = model.sensor("ft_torque").adr[0]
        # The six F/T readings as one view of sensordata when the pair is contiguous (as in
        # kr5.xml), else an index array: one NumPy operation per 1 kHz sample. The view is
        # not copied or pickled (it would not follow the data): rebuilt on first use.
        self._ft_contiguous = self._torque_adr == self._force_adr + 3
        self._ft_index = np.r_[self._force_adr : self._force_adr + 3,
                               self._torque_adr : self._torque_adr + 3]
        self._ft_view: np.ndarray | None = None
        self._gains = np.asarray(self.params.drive_gain_nm_per_a, dtype=float)
        self._constants: _LatchConstants | None = None
        self._constants_of: KR5InterfaceParams | None = None
        self._rng = np.random.default_rng(0)
        self._pending: deque[np.ndarray] = deque()
        self._ft_bias = np.zeros(6)
        self._readings: KR5Readings | None = None
        self._ft_sum = np.zeros(6)
        self._ft_count = 0
        self.last_command_rad_s = np.zeros(6)
        # What an integrator knows besides the kinematics and the joint limits: the tool's
        # mass and centre of mass, in the sensor frame (from the tool's data sheet).
        tool = model.body("tool")
        self.tool_mass_kg = float(tool.mass[0])
        self.tool_com_in_sensor_m = tool.ipos - model.site("ft_sensor").pos

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_ft_view"] = None  # a view of this data's sensordata, not of a copy's
        return state

    @property
    def cycle_s(self) -> float:
        """RSI cycle Tc (s)."""
        return self.params.cycle_s

    def reset(self, np_random: np.random.Generator) -> KR5Readings:
        """Start an episode at rest: empty command pipeline, new F/T bias, and the servos'
        references offset so that they hold the arm against gravity from the first
        millisecond (a real KRC releases the brakes with the load already carried), so
        the first readings are those of a robot standing still. Returns them."""
        self._rng = np_random
        self._pending = deque(np.zeros(6) for _ in range(self.params.latency_cycles))
        self._ft_bias = self._rng.normal(0.0, self.params.ft_bias_std)
        self.last_command_rad_s = np.zeros(6)
        self._apply(np.zeros(6))
        model, data = self.world.model, self.world.data
        mujoco.mj_forward(model, data)
        kp = model.actuator_gainprm[self._servo_ids, 0]
        data.act[self._act_adr] = data.qpos[self.world.qpos_adr] + (
            data.qfrc_bias[self._dof] / kp
        )
        mujoco.mj_forward(model, data)
        self._ft_sum[:] = 0.0
        self._ft_count = 0
        return self._latch()

    def send(self, command: np.ndarray) -> KR5CommandReport:
        """Take this cycle's command; the servos get the one sent ``latency_cycles`` ago.

        Args:
            command: q_r_dot (rad/s) in velocity mode, q_r (rad) in position mode; 6 values.

        Raises:
            ValueError: wrong shape or a non-finite entry.
        """
        cmd = np.asarray(command, dtype=np.float64)
        if cmd.shape != (6,) or not np.all(np.isfinite(cmd)):
            raise ValueError(f"KR5 command: expected 6 finite values, got {command!r}")
        if self.params.command_mode == "position":
            # The servos' reference when this command takes effect: where it is now plus the
            # velocity commands still in the pipeline.
            q_ref_then = self.world.data.act[self._act_adr] + self.params.cycle_s * sum(
                self._pending, np.zeros(6)
            )
            cmd = (cmd - q_ref_then) / self.params.cycle_s
        limit = self.speed_limits_rad_s
        # A command at the float32 action bound (rounded up on some joints) is in range.
        clipped = np.abs(cmd) > np.maximum(limit, limit.astype(np.float32))
        q_r_dot = np.clip(cmd, -limit, limit)
        self.last_command_rad_s = q_r_dot
        self._pending.append(q_r_dot)
        self._apply(self._pending.popleft())
        return KR5CommandReport(clipped=clipped)

    def observe_substeps(self, substeps: Substeps) -> None:
        """Take the cycle's 1 kHz F/T samples as MuJoCo recorded them (for the mean)."""
        self._ft_sum[:3] = substeps.sensor("ft_force").sum(axis=0)
        self._ft_sum[3:] = substeps.sensor("ft_torque").sum(axis=0)
        self._ft_count = substeps.n

    def after_substep(self, model: object, data: object) -> None:
        """Accumulate the 1 kHz F/T sample of the physics step just taken (for the mean)."""
        del model, data  # the world's own
        view = self._ft_view
        if view is None:
            if not self._ft_contiguous:
                self._ft_sum += self.world.data.sensordata[self._ft_index]
                self._ft_count += 1
                return
            view = self._ft_view = self.world.data.sensordata[
                self._force_adr : self._force_adr + 6]
        self._ft_sum += view
        self._ft_count += 1

    def read(self) -> KR5Readings:
        """Latch and return the readings at the end of the cycle just simulated."""
        return self._latch()

    @property
    def readings(self) -> KR5Readings:
        """The readings latched at the end of the last cycle (they change only every Tc)."""
        if self._readings is None:
            raise RuntimeError("KR5Interface: call reset() first")
        return self._readings

    def _apply(self, q_r_dot: np.ndarray) -> None:
        ctrl = self.world.data.ctrl
        ctrl[self._servo_ids] = q_r_dot
        ctrl[self._damping_ids] = q_r_dot

    def _latch(self) -> KR5Readings:
        data = self.world.data
        p = self.params
        c = self._constants
        if c is None or self._constants_of is not p:
            c = self._constants = _LatchConstants.of(p)
            self._constants_of = p
        q = _quantise(data.qpos[self.world.qpos_adr], p.encoder_resolution_rad)
        torque = data.qfrc_actuator[self._dof]
        current = torque / self._gains + self._rng.normal(0.0, c.current_noise_std_a)
        current_abs = np.abs(_quantise(current, p.current_quantum_a))
        if p.ft_sampling == "mean" and self._ft_count > 0:
            raw = self._ft_sum / self._ft_count
        else:
            raw = np.concatenate(
                [data.sensordata[self._force_adr : self._force_adr + 3],
                 data.sensordata[self._torque_adr : self._torque_adr + 3]]
            )
        self._ft_sum[:] = 0.0
        self._ft_count = 0
        wrench = -raw + self._ft_bias + self._rng.normal(0.0, c.ft_noise_std)
        wrench = np.clip(_quantise(wrench, c.ft_resolution), c.ft_range_neg, c.ft_range)
        self._readings = KR5Readings(
            q_rad=q, motor_current_abs_a=current_abs, wrench_sensor=wrench
        )
        return self._readings


__all__ = [
    "MINI45_RANGE",
    "MINI45_RESOLUTION",
    "RSI_CYCLE_S",
    "KR5CommandReport",
    "KR5Interface",
    "KR5InterfaceParams",
    "KR5Readings",
]
