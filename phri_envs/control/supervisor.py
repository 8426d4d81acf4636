"""The safe-pHRI supervisor of Mariotti et al., Sec. III, for the KR5 behind RSI.

Every RSI cycle, on interface signals only (encoder positions, absolute motor currents, the
F/T wrench, and the command it sends itself):

- body collision (Sec. III-B1): the motor currents of joints 1-3 through the high-pass of
  eq. (7) against the variable threshold (8), and through the 3-sample mean (9) against
  (10) for an extended contact. The robot stops (q_r_dot = 0) and stays stopped while the
  low-pass signal stays above its threshold; it resumes once both are quiet for a while.
- end-effector collision (Sec. III-B2): ||f_HPF|| of eq. (11) (corrected) above
  eps_fHPF = 10 N stops the robot until both ||f_HPF|| and ||f_LPF|| of eq. (13) are below
  their thresholds, then it resumes "after a short while, for security reasons".
- localisation (our addition): when the currents catch something while the F/T sensor
  also sees force, the cause is at the end effector. With high-frequency force content
  (||f_HPF|| above ``ee_force_fraction`` of eps_fHPF) it is an end-effector collision: an
  impact shorter than the 12 ms cycle (a hand on the tool lasts about 9 ms in the ISO
  model) can escape the force high-pass while the currents see it, and a body collision
  loads the sensor by only the tool's inertia. With a soft, growing force instead
  (||f_LPF|| above that share of eps_fLPF, no high-frequency content) the currents are
  answering a hand taking the tool: no body alarm is raised, and the intentional-contact
  test decides as the force grows. (Cost: a body collision in the very cycles a person
  starts pushing the tool is not flagged.)
- intentional contact (Sec. III-C): ||f_LPF|| above eps_fLPF = 7 N with no high-frequency
  content starts a collaboration: Cartesian admittance (19) around where the contact began,
  driven by the low-passed force of eq. (13) (with the raw force the loop through the
  hand's stiff contact goes unstable at the 12 ms cycle: loop gain C K_contact Tc >> 1);
  released, the tool returns there softly and the task resumes 4 s later.
- an impact on the tool while it returns after a collaboration (||f_HPF|| > eps_fHPF, nobody
  guiding it for more than ``regrasp_s``) is an end-effector collision too. (While a hand
  guides the tool, a firm push makes enough high-frequency force to be mistaken for one,
  and a hand that slips off and takes the tool again within ``regrasp_s`` is still
  guiding, so the check waits.)
- collision during collaboration (Sec. III-C1): the residual (18), with i_off the last
  currents before the collaboration, above eps_r on any monitored joint stops the robot.
  Our extension (``collaboration_current_hpf``, on by default) also stops it when the
  currents' high-pass exceeds its threshold (8) by more than the wrench explains: a strike
  is too brief for the residual's threshold, which must sit above the residual's baseline
  during guidance.

While the robot is stopped, a new strike (the high-pass filters crossing their thresholds
after ``redetect_quiet_s`` of quiet) is reported as a detection of its own; the mode stays.

An external body-collision detector (a learned one: ``phri_envs.shields.LearnedDetector``)
may take part in the body-collision decision: :meth:`KR5Supervisor.step` takes its verdict
of the cycle (``body_collision``) and ``SupervisorParams.external_body_rule`` says how it
combines with the currents' test of eqs. (7)-(10) where that test starts a body-collision
stop (mode ``task``): ``"or"`` either one, ``"replace"`` the external verdict alone. The
localisation (an impact the F/T sensor sees is an end-effector collision), the
intentional contact, the collaboration and its residual, the resume and the re-detection on
a stopped robot stay the supervisor's own. Without a verdict (``body_collision=None``, the
default) the supervisor is the paper's.

The task itself is the caller's (a policy, or the paper's kinematic control): in the
``task`` mode its command passes through; in every other mode the supervisor replaces it.
The thresholds of eqs. (8) and (10) and eps_r are the simulated robot's calibrated values
(``kr5_calibration.py``); the force thresholds are the paper's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from phri_envs.control.admittance import AdmittanceParams, CartesianAdmittance
from phri_envs.control.filters import (
    RSI_PERIOD_S,
    chebyshev_current_highpass,
    first_order_highpass,
    moving_average_3,
    rc_lowpass,
)
from phri_envs.control.ft_compensation import ToolCompensation
from phri_envs.control.residual import CollaborationResidual
from phri_envs.control.thresholds import VariableThreshold
from phri_envs.robots.model import RobotModel
from phri_envs.robots.registry import KR5

FloatArray = NDArray[np.float64]

#: Supervisor modes.
MODES: tuple[str, ...] = (
    "task",
    "body_collision_stop",
    "ee_collision_stop",
    "collaboration",
    "release",
    "collaboration_collision_stop",
)

#: The modes in which a collision detection holds the robot stopped.
STOP_MODES: frozenset[str] = frozenset({"body_collision_stop", "ee_collision_stop",
                                        "collaboration_collision_stop"})

#: Detection events, as in the ``detection`` info key (``docs/metrics.md``).
DETECTIONS: tuple[str, ...] = (
    "none",
    "body_collision",
    "ee_collision",
    "intentional_contact",
    "collision_during_collaboration",
)


#: Values of ``SupervisorParams.external_body_rule``.
EXTERNAL_BODY_RULES: tuple[str, ...] = ("or", "replace")


def _default_hpf() -> VariableThreshold:
    from phri_envs.control.kr5_calibration import CURRENT_HPF_THRESHOLD

    return CURRENT_HPF_THRESHOLD


def _default_lpf() -> VariableThreshold:
    from phri_envs.control.kr5_calibration import CURRENT_LPF_THRESHOLD

    return CURRENT_LPF_THRESHOLD


def _default_residual() -> float:
    from phri_envs.control.kr5_calibration import RESIDUAL_THRESHOLD_NM

    return RESIDUAL_THRESHOLD_NM


@dataclass(frozen=True)
class SupervisorParams:
    """Thresholds, timings and integrator data of the supervisor.

    Attributes:
        current_hpf: eq. (8) on |i_HPF| of ``monitored_joints`` (calibrated default).
        current_lpf: eq. (10) on i_LPF of ``monitored_joints`` (calibrated default).
        force_hpf_threshold_n: eps_fHPF (N), the paper's 10 N.
        force_lpf_threshold_n: eps_fLPF (N), the paper's 7 N.
        residual_threshold_nm: eps_r (N m) on |r| of eq. (18) (calibrated default; the
            paper's 22 for the real drives).
        monitored_joints: joints whose currents and residual are watched (the paper: 1-3).
        resume_quiet_s: how long the filters must stay quiet before a stopped robot
            resumes (the paper: "after a short while"; 1 s, an estimate).
        resume_after_release_s: time from the end of a collaboration to the task's resume
            (the paper: 4 s).
        ee_force_fraction: share of the force thresholds above which a current-detected
            collision is located on the end effector (module docstring; 0.5: above twice
            the 1-3 N an arm collision or the nominal motion puts on the sensor).
        collaboration_current_hpf: our extension, on by default (``False``: the paper's
            method alone, the residual): also flag a collision during collaboration when the
            current high-pass (7), less the high-pass of the current the sensed wrench
            explains (J^T F / k_m, eq. 16), crosses its threshold (8) with no
            high-frequency force at the tool. The residual's baseline during guidance (the
            mode switch's deceleration, gravity load changing as the tool moves, the drives
            lagging the hand's force: up to 25 N m on clean collaborations, hence eps_r
            about 31 N m) hides a 1 m/s strike on link 4 (10 N m for one cycle) and even a
            80 N press on it; the high-pass sees both within 30 ms.
        collaboration_hpf_settle_s: with ``collaboration_current_hpf``, the check waits this
            long (s) after a collaboration starts: the command steps from the task's velocity
            to the admittance's, an acceleration far outside the nominal motion the
            thresholds (8) were calibrated on, and the currents answer it over the servo's
            rise time (an estimate: 0.1 s, about 3 cycles of latency and rise time).
        redetect_quiet_s: while the robot is stopped, a new impact (the high-pass of the
            currents or of the force above its threshold) after the high-pass filters were
            quiet this long (s), and every contact signal with them (the currents' low-pass,
            the force low-pass on a stopped end effector), is reported as a detection of its
            own: a second strike on a stopped robot (0.5 s, an estimate: longer than a
            strike's bounces, shorter than the time between two deliberate moves of a
            person).
        regrasp_s: after a release, a hand taking the tool again within this time (s) is the
            same collaboration, even with an impact (an estimate).
        accel_hold_cycles: the |q_r_ddot| of eqs. (8), (10) is the largest of the last this
            many cycles: the currents answer a command step one RSI cycle later (latency)
            and over the servo's rise time, so the threshold must still be raised then.
        cycle_s: RSI period (s).
        drive_gain_nm_per_a: the integrator's nominal k_m per joint (N m/A), for eq. (18):
            the KR5's ``RobotSpec.drive_gain_nm_per_a`` (``DetectorShield`` passes the
            interface's).
        tool_mass_kg: mass behind the sensor (tool data sheet).
        tool_com_sensor_m: its centre of mass in the sensor frame (m).
        admittance: eq. (19) gains.
        external_body_rule: how an external body-collision verdict (``step(...,
            body_collision=...)``) combines with the currents' test in mode ``task``:
            ``"or"`` (either starts a body-collision stop) or ``"replace"`` (the external
            verdict alone; the currents still localise an impact and decide the resume).
    """

    current_hpf: VariableThreshold = field(default_factory=_default_hpf)
    current_lpf: VariableThreshold = field(default_factory=_default_lpf)
    force_hpf_threshold_n: float = 10.0
    force_lpf_threshold_n: float = 7.0
    residual_threshold_nm: float = field(default_factory=_default_residual)
    monitored_joints: tuple[int, ...] = (0, 1, 2)
    resume_quiet_s: float = 1.0
    resume_after_release_s: float = 4.0
    accel_hold_cycles: int = 3
    ee_force_fraction: float = 0.5
    regrasp_s: float = 0.5
    redetect_quiet_s: float = 0.5
    collaboration_current_hpf: bool = True
    collaboration_hpf_settle_s: float = 0.1
    cycle_s: float = RSI_PERIOD_S
    drive_gain_nm_per_a: tuple[float, ...] = KR5.drive_gain_nm_per_a or ()
    tool_mass_kg: float = 0.3
    tool_com_sensor_m: tuple[float, float, float] = (0.0, 0.0, 0.0685)
    admittance: AdmittanceParams = field(default_factory=AdmittanceParams)
    external_body_rule: str = "or"

    def __post_init__(self) -> None:
        if self.external_body_rule not in EXTERNAL_BODY_RULES:
            raise ValueError(f"external_body_rule: unknown {self.external_body_rule!r}; valid "
                             f"choices: {list(EXTERNAL_BODY_RULES)}")
        n = len(self.monitored_joints)
        if len(self.current_hpf.tau_min_a) != n or len(self.current_lpf.tau_min_a) != n:
            raise ValueError("current_hpf, current_lpf: one threshold per monitored joint")
        if not 0.0 < self.ee_force_fraction <= 1.0:
            raise ValueError(f"ee_force_fraction: must be in (0, 1], got {self.ee_force_fraction}")
        for name in ("force_hpf_threshold_n", "force_lpf_threshold_n",
                     "residual_threshold_nm", "cycle_s"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name}: must be positive, got {getattr(self, name)}")
        if self.accel_hold_cycles < 1:
            raise ValueError(f"accel_hold_cycles: must be >= 1, got {self.accel_hold_cycles}")
        if self.resume_quiet_s < 0 or self.resume_after_release_s < 0:
            raise ValueError("resume_quiet_s, resume_after_release_s: must be >= 0")
        if self.redetect_quiet_s < 0 or self.collaboration_hpf_settle_s < 0:
            raise ValueError("redetect_quiet_s, collaboration_hpf_settle_s: must be >= 0")


@dataclass(frozen=True)
class SupervisorSignals:
    """The filtered signals and thresholds of one cycle (for plots like Figs. 4-9), and the
    commanded velocity and (held) acceleration of the monitored joints the thresholds used."""

    q_r_dot_rad_s: FloatArray
    q_r_ddot_rad_s2: FloatArray
    current_hpf_a: FloatArray
    current_lpf_a: FloatArray
    threshold_hpf_a: FloatArray
    threshold_lpf_a: FloatArray
    force_hpf_norm_n: float
    force_lpf_norm_n: float
    residual_nm: FloatArray


@dataclass(frozen=True)
class SupervisorOutput:
    """What the supervisor decided this cycle.

    Attributes:
        command_rad_s: q_r_dot to send (rad/s).
        mode: the mode after this cycle (one of ``MODES``).
        detection: the event detected this cycle (one of ``DETECTIONS``).
        overridden: the caller's command was replaced.
        signals: filtered signals and thresholds.
    """

    command_rad_s: FloatArray
    mode: str
    detection: str
    overridden: bool
    signals: SupervisorSignals


class KR5Supervisor:
    """Collision detection, collaboration and reaction of Mariotti et al. on RSI signals.

    Args:
        model: the robot's kinematics (DH, from the robot-only MJCF file).
        params: thresholds and timings.
    """

    def __init__(self, model: RobotModel, params: SupervisorParams | None = None) -> None:
        self.model = model
        self.params = params if params is not None else SupervisorParams()
        p = self.params
        n_mon = len(p.monitored_joints)
        self._joints = np.asarray(p.monitored_joints)
        self._i_hpf = chebyshev_current_highpass(n_mon)
        self._i_wrench_hpf = chebyshev_current_highpass(n_mon)
        self._i_lpf = moving_average_3(n_mon)
        self._f_hpf = first_order_highpass(3, period_s=p.cycle_s)
        self._f_lpf = rc_lowpass(3, period_s=p.cycle_s)
        self.tool = ToolCompensation(model, p.tool_mass_kg, np.asarray(p.tool_com_sensor_m))
        self.admittance = CartesianAdmittance(model, p.admittance)
        self.residual = CollaborationResidual(model, p.drive_gain_nm_per_a)
        self.mode = "task"
        self._quiet_s = 0.0
        self._release_s = 0.0
        self._collab_s = 0.0
        self._impact_quiet_s = 0.0
        self._last_current = np.zeros(model.nq)
        self._last_command = np.zeros(model.nq)
        self._prev_command = np.zeros(model.nq)
        self._accels: list[FloatArray] = []

    def reset(self, q_rad: FloatArray, current_abs_a: FloatArray, wrench_sensor: FloatArray
              ) -> None:
        """Start with the robot at rest and no contact: zero the F/T sensor, settle filters."""
        q = np.asarray(q_rad, dtype=float)
        current = np.asarray(current_abs_a, dtype=float)
        self.tool.zero(q, wrench_sensor)
        self._i_hpf.reset(current[self._joints])
        self._i_lpf.reset(current[self._joints])
        self._f_hpf.reset(np.zeros(3))
        self._f_lpf.reset(np.zeros(3))
        self.mode = "task"
        self._quiet_s = 0.0
        self._release_s = 0.0
        self._collab_s = 0.0
        self._impact_quiet_s = 0.0
        self._last_current = current.copy()
        self._last_command = np.zeros(self.model.nq)
        self._prev_command = np.zeros(self.model.nq)
        self._accels = []

    def step(self, q_rad: FloatArray, current_abs_a: FloatArray, wrench_sensor: FloatArray,
             command_rad_s: FloatArray, body_collision: bool | None = None
             ) -> SupervisorOutput:
        """One RSI cycle: filter, detect, decide the command to send.

        Args:
            q_rad, current_abs_a, wrench_sensor: the cycle's RSI readings.
            command_rad_s: the caller's command (passed through in mode ``task``).
            body_collision: an external detector's verdict for this cycle (a collision on
                the robot's body), combined by ``params.external_body_rule``; None: the
                currents' test alone (the paper).
        """
        p = self.params
        q = np.asarray(q_rad, dtype=float)
        current = np.asarray(current_abs_a, dtype=float)
        nominal = np.asarray(command_rad_s, dtype=float)

        # Filters and thresholds, every cycle whatever the mode.
        i_mon = current[self._joints]
        i_hpf = np.abs(self._i_hpf(i_mon))
        i_lpf = self._i_lpf(i_mon)
        q_r_dot = self._last_command[self._joints]
        self._accels.append(np.abs(self._last_command - self._prev_command)[self._joints]
                            / p.cycle_s)
        del self._accels[: -p.accel_hold_cycles]
        q_r_ddot = np.max(self._accels, axis=0)
        tau_hpf = p.current_hpf(q_r_dot, q_r_ddot)
        tau_lpf = p.current_lpf(q_r_dot, q_r_ddot)
        wrench_local, wrench_world, R_world_sensor = self.tool.external(q, wrench_sensor)
        f_sensor = wrench_local[:3]
        f_hpf = float(np.linalg.norm(self._f_hpf(f_sensor)))
        f_lpf_sensor = self._f_lpf(f_sensor)
        f_lpf = float(np.linalg.norm(f_lpf_sensor))
        residual = np.zeros(self.model.nq)
        i_hpf_unexplained = i_hpf
        if self.mode in ("collaboration", "release", "collaboration_collision_stop"):
            tau_wrench = self.residual.wrench_torque_nm(q, wrench_world)
            residual = self.residual(q, current, wrench_world, tau_wrench)
            # Eq. (16) through the high-pass (7): the part of |i_HPF| that the sensed
            # wrench's own J^T F / k_m does not explain (a lower bound of a body
            # collision's high-frequency current while no drive torque changes sign).
            i_wrench = (tau_wrench / self.residual.k_m)[self._joints]
            i_hpf_unexplained = i_hpf - np.abs(self._i_wrench_hpf(i_wrench))

        hpf_hit = bool(np.any(i_hpf > tau_hpf))
        collab_hpf_hit = bool(np.any(i_hpf_unexplained > tau_hpf))
        lpf_hit = bool(np.any(i_lpf > tau_lpf))
        force_hit = f_hpf > p.force_hpf_threshold_n
        force_soft = f_lpf > p.force_lpf_threshold_n
        residual_hit = bool(np.any(np.abs(residual[self._joints]) > p.residual_threshold_nm))
        force_impact = f_hpf > p.ee_force_fraction * p.force_hpf_threshold_n
        force_soft_onset = (not force_impact
                            and f_lpf > p.ee_force_fraction * p.force_lpf_threshold_n)

        current_body_hit = hpf_hit or lpf_hit
        if body_collision is None:
            body_hit, impact_seen = current_body_hit, hpf_hit
        else:
            external = bool(body_collision)
            body_hit = (current_body_hit or external if p.external_body_rule == "or"
                        else external)
            impact_seen = hpf_hit or external

        detection = "none"
        mode = self.mode
        if mode == "task":
            if force_hit or (impact_seen and force_impact):
                mode, detection = "ee_collision_stop", "ee_collision"
            elif force_soft:
                mode, detection = "collaboration", "intentional_contact"
                self.admittance.start(q)
                self.residual.start(self._last_current)
                self._collab_s = 0.0
                self._i_wrench_hpf.reset(
                    (self.residual.wrench_torque_nm(q, wrench_world) / self.residual.k_m)[
                        self._joints])
            elif body_hit and not force_soft_onset:
                mode, detection = "body_collision_stop", "body_collision"
            self._quiet_s = 0.0
        elif mode == "ee_collision_stop":
            self._quiet_s = 0.0 if (force_hit or force_soft) else self._quiet_s + p.cycle_s
            if self._quiet_s >= p.resume_quiet_s:
                mode = "task"
        elif mode == "body_collision_stop":
            self._quiet_s = 0.0 if (hpf_hit or lpf_hit) else self._quiet_s + p.cycle_s
            if self._quiet_s >= p.resume_quiet_s:
                mode = "task"
        elif mode in ("collaboration", "release"):
            if force_hit and mode == "release" and self._release_s > p.regrasp_s:
                mode, detection = "ee_collision_stop", "ee_collision"
                self._quiet_s, self._release_s = 0.0, 0.0
            elif residual_hit or (p.collaboration_current_hpf and collab_hpf_hit
                                  and not force_impact
                                  and self._collab_s >= p.collaboration_hpf_settle_s):
                mode, detection = "collaboration_collision_stop", "collision_during_collaboration"
                self._quiet_s = 0.0
            elif force_soft:
                mode, self._release_s = "collaboration", 0.0
            else:
                mode = "release"
                self._release_s += p.cycle_s
                if self._release_s >= p.resume_after_release_s:
                    mode, self._release_s = "task", 0.0
        elif mode == "collaboration_collision_stop":
            self._quiet_s = 0.0 if (residual_hit or force_soft) else self._quiet_s + p.cycle_s
            if self._quiet_s >= p.resume_quiet_s:
                mode = "task"
        # A new impact on the stopped robot is reported too (the mode stays): a strike
        # after every contact signal was quiet for ``redetect_quiet_s`` (an extended
        # contact's changes of force are that contact, not a new one).
        impact_now = force_hit or hpf_hit
        contact_now = impact_now or lpf_hit or (mode == "ee_collision_stop" and force_soft)
        if (detection == "none" and mode == self.mode and mode in STOP_MODES and impact_now
                and self._impact_quiet_s >= p.redetect_quiet_s):
            if mode == "collaboration_collision_stop" and force_soft:
                detection = "collision_during_collaboration"
            elif force_hit or force_impact:
                detection = "ee_collision"
            else:
                detection = "body_collision"
        self._impact_quiet_s = 0.0 if contact_now else self._impact_quiet_s + p.cycle_s

        if mode == "task" and self.mode == "task":
            command = nominal
        elif mode in ("collaboration", "release"):
            # Eq. (19) on the low-passed force of eq. (13): the raw force carries the
            # contact's stiffness at frequencies the 83 Hz loop cannot follow.
            command = self.admittance(q, R_world_sensor @ f_lpf_sensor)
        else:
            command = np.zeros(self.model.nq)
        if mode in ("collaboration", "release"):
            self._collab_s += p.cycle_s
        overridden = not (mode == "task" and self.mode == "task")
        self.mode = mode
        self._prev_command = self._last_command
        self._last_command = np.asarray(command, dtype=float)
        self._last_current = current
        signals = SupervisorSignals(
            q_r_dot_rad_s=q_r_dot,
            q_r_ddot_rad_s2=q_r_ddot,
            current_hpf_a=i_hpf,
            current_lpf_a=i_lpf,
            threshold_hpf_a=tau_hpf,
            threshold_lpf_a=tau_lpf,
            force_hpf_norm_n=f_hpf,
            force_lpf_norm_n=f_lpf,
            residual_nm=residual,
        )
        return SupervisorOutput(self._last_command.copy(), mode, detection, overridden, signals)
