"""The KR5 supervisor's state machine on synthetic RSI signals (no simulator)."""

from __future__ import annotations

import numpy as np
import pytest

from phri_envs.control.ft_compensation import ToolCompensation
from phri_envs.control.supervisor import KR5Supervisor, SupervisorParams
from phri_envs.control.thresholds import VariableThreshold
from phri_envs.robots.model import RobotModel

KR5 = RobotModel.for_robot("kr5")
HOME = np.array([0.0, 0.2, 0.3, 0.0, 1.0708, 0.0])
CURRENTS = np.array([0.05, 0.5, 0.45, 0.01, 0.02, 0.0])
TC = 0.012
THRESHOLD = VariableThreshold((0.12, 0.2, 0.2), (0.0,) * 3, (0.0,) * 3, (1.0,) * 3, (1.0,) * 3)
LPF = VariableThreshold((0.3, 1.0, 1.0), (0.0,) * 3, (0.0,) * 3, (1.0,) * 3, (1.0,) * 3)
PARAMS = SupervisorParams(current_hpf=THRESHOLD, current_lpf=LPF, residual_threshold_nm=5.0)
K_M = np.asarray(PARAMS.drive_gain_nm_per_a)


class Rig:
    """A supervisor fed by a robot standing at HOME, with scripted extra force or current."""

    def __init__(self) -> None:
        self.sup = KR5Supervisor(KR5, PARAMS)
        self.tool = ToolCompensation(KR5, PARAMS.tool_mass_kg, np.asarray(PARAMS.tool_com_sensor_m))
        _, self.R = KR5.frame_pose(HOME, "ft_sensor")
        self.sup.reset(HOME, CURRENTS, self.wrench(np.zeros(3)))
        self.nominal = np.full(6, 0.1)

    def wrench(self, force_world: np.ndarray) -> np.ndarray:
        reading = self.tool.weight_in_sensor(HOME)
        reading[:3] += self.R.T @ force_world
        return reading

    def step(self, force_world: np.ndarray | None = None,
             extra_current: np.ndarray | None = None):
        """One cycle. A force on the tool loads the drives by J^T f (the stiff servo resists
        it), so the currents carry |J^T f| / k_m on top of the gravity currents."""
        force = np.zeros(3) if force_world is None else force_world
        extra = np.zeros(6) if extra_current is None else extra_current
        J = KR5.frame_jacobian(HOME, "ft_sensor")
        loaded = CURRENTS + np.abs(J.T @ np.concatenate([force, np.zeros(3)])) / K_M
        return self.sup.step(HOME, loaded + extra, self.wrench(force), self.nominal)


def test_quiet_signals_pass_the_task_command() -> None:
    rig = Rig()
    for _ in range(50):
        out = rig.step()
        assert out.mode == "task" and out.detection == "none" and not out.overridden
        np.testing.assert_array_equal(out.command_rad_s, rig.nominal)


def test_force_impulse_is_an_ee_collision_then_resumes_after_the_quiet_time() -> None:
    rig = Rig()
    rig.step()
    out = rig.step(force_world=np.array([40.0, 0.0, 0.0]))
    assert out.detection == "ee_collision" and out.mode == "ee_collision_stop"
    np.testing.assert_array_equal(out.command_rad_s, 0.0)
    cycles = 0
    while rig.step().mode != "task":
        cycles += 1
        assert cycles < 200
    # Resumed once the force filters were quiet for resume_quiet_s (1 s = 84 cycles).
    assert PARAMS.resume_quiet_s / TC - 1 <= cycles <= PARAMS.resume_quiet_s / TC + 40


def test_slow_force_ramp_is_intentional_and_the_tool_yields() -> None:
    rig = Rig()
    out = None
    for k in range(100):  # 12 N reached over 1.2 s: no high-frequency content
        out = rig.step(force_world=np.array([0.0, -12.0 * min(1.0, k / 100), 0.0]))
        if out.detection != "none":
            break
    assert out is not None and out.detection == "intentional_contact"
    out = rig.step(force_world=np.array([0.0, -12.0, 0.0]))
    assert out.mode == "collaboration"
    J = KR5.frame_jacobian(HOME, "flange")[:3]
    velocity = J @ out.command_rad_s
    assert velocity[1] < -0.05 and abs(velocity[0]) < 0.02  # yields along -y
    # Released: the task resumes 4 s later (the paper's choice), not before.
    modes = [rig.step().mode for _ in range(int(4.0 / TC) + 5)]
    assert modes[0] == "release" and modes[int(3.5 / TC)] == "release" and modes[-1] == "task"


def test_current_spike_is_a_body_collision_and_extended_contact_keeps_it_stopped() -> None:
    rig = Rig()
    rig.step()
    out = rig.step(extra_current=np.array([0.8, 0, 0, 0, 0, 0]))
    assert out.detection == "body_collision" and out.mode == "body_collision_stop"
    # The contact persists (the 3-sample mean stays above its threshold): stays stopped.
    for _ in range(300):
        out = rig.step(extra_current=np.array([0.8, 0, 0, 0, 0, 0]))
        assert out.mode == "body_collision_stop"
    for _ in range(200):
        out = rig.step()
    assert out.mode == "task"


def test_residual_flags_a_body_collision_during_collaboration() -> None:
    rig = Rig()
    for k in range(100):
        out = rig.step(force_world=np.array([0.0, -12.0 * min(1.0, k / 100), 0.0]))
    assert rig.sup.mode == "collaboration"
    # The guiding force alone: the residual stays below eps_r. It is not zero: i_off, the
    # last currents before the collaboration (the paper's choice), already carried the ~7 N
    # that triggered it, so r = -|J^T f(7 N)| here (about -3 N m on joint 1).
    push = np.array([0.0, -12.0, 0.0])
    J = KR5.frame_jacobian(HOME, "ft_sensor")
    at_detection = np.abs(J.T @ np.concatenate([push * 0.6, np.zeros(3)]))[:3]
    for _ in range(20):
        out = rig.step(force_world=push)
        assert out.mode == "collaboration"
        np.testing.assert_allclose(np.abs(out.signals.residual_nm[:3]), at_detection,
                                   atol=0.1 * at_detection.max() + 1e-9)
    # A second person hits the arm: joint 1 carries 20 N m the wrench does not explain.
    out = rig.step(force_world=push, extra_current=np.array([20.0, 0, 0, 0, 0, 0]) / K_M)
    assert out.detection == "collision_during_collaboration"
    np.testing.assert_array_equal(out.command_rad_s, 0.0)


def test_collaboration_high_pass_separates_the_guiding_force_from_a_body_hit() -> None:
    """Our extension (``collaboration_current_hpf``): with the residual out of the way
    (eps_r huge), a current step the wrench explains (the guiding hand pushing 8 N harder)
    passes; the same current step with the wrench unchanged is a collision."""
    sensitive = VariableThreshold((0.08, 0.2, 0.2), (0.0,) * 3, (0.0,) * 3, (1.0,) * 3,
                                  (1.0,) * 3)
    params = SupervisorParams(current_hpf=sensitive, current_lpf=LPF, residual_threshold_nm=1e3)
    J = KR5.frame_jacobian(HOME, "ft_sensor")
    harder = np.array([0.0, -20.0, 0.0])
    step_a = (np.abs(J.T @ np.concatenate([harder, np.zeros(3)]))
              - np.abs(J.T @ np.concatenate([[0.0, -12.0, 0.0], np.zeros(3)])))[:3] / K_M[:3]
    assert step_a[0] > 1.5 * sensitive.tau_min_a[0]  # the step alone would cross (8)
    for explained in (True, False):
        rig = Rig()
        rig.sup = KR5Supervisor(KR5, params)
        rig.sup.reset(HOME, CURRENTS, rig.wrench(np.zeros(3)))
        for k in range(130):
            rig.step(force_world=np.array([0.0, -12.0 * min(1.0, k / 100), 0.0]))
        assert rig.sup.mode == "collaboration"
        outs = []
        for _ in range(10):
            if explained:
                outs.append(rig.step(force_world=harder))
            else:
                extra = np.concatenate([step_a, np.zeros(3)])
                outs.append(rig.step(force_world=np.array([0.0, -12.0, 0.0]),
                                     extra_current=extra))
        detections = [o.detection for o in outs if o.detection != "none"]
        assert detections == ([] if explained else ["collision_during_collaboration"])
        assert max(o.signals.force_hpf_norm_n for o in outs) < 0.5 * 10.0


def test_params_validation() -> None:
    with pytest.raises(ValueError, match="monitored joint"):
        SupervisorParams(current_hpf=THRESHOLD, current_lpf=LPF, monitored_joints=(0, 1))
    with pytest.raises(ValueError, match="force_hpf_threshold_n"):
        SupervisorParams(current_hpf=THRESHOLD, current_lpf=LPF, force_hpf_threshold_n=0.0)


def test_a_new_strike_on_the_stopped_robot_is_reported_once() -> None:
    rig = Rig()
    rig.step()
    spike = np.array([0.8, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert rig.step(extra_current=spike).detection == "body_collision"
    quiet = [rig.step() for _ in range(int(0.6 / TC))]
    assert all(o.mode == "body_collision_stop" and o.detection == "none" for o in quiet)
    # A second strike 0.6 s after the first: reported, the robot stays stopped.
    out = rig.step(extra_current=spike)
    assert out.detection == "body_collision" and out.mode == "body_collision_stop"
    # Its bounce 0.1 s later is the same strike: not reported again.
    outs = [rig.step() for _ in range(int(0.1 / TC))] + [rig.step(extra_current=spike)]
    assert all(o.detection == "none" for o in outs)
