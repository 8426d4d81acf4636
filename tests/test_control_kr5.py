"""The KR5 algorithms of Mariotti et al. in control/: filters, thresholds, task, admittance."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from phri_envs.control.admittance import CartesianAdmittance
from phri_envs.control.filters import (
    CHEBYSHEV_HPF_COEFFS,
    chebyshev_current_highpass,
    first_order_highpass,
    moving_average_3,
    rc_alpha,
    rc_lowpass,
)
from phri_envs.control.ft_compensation import ToolCompensation
from phri_envs.control.kinematic_control import KinematicTaskController
from phri_envs.control.residual import CollaborationResidual
from phri_envs.control.thresholds import VariableThreshold, fit_threshold
from phri_envs.control.trajectories import RestToRestPath
from phri_envs.robots.model import RobotModel

KR5 = RobotModel.for_robot("kr5")
HOME = np.array([0.0, 0.2, 0.3, 0.0, 1.0708, 0.0])


def run(filt, x: np.ndarray) -> np.ndarray:
    filt.reset(0.0)
    return np.array([filt(sample) for sample in x])


@pytest.fixture
def noise() -> np.ndarray:
    return np.random.default_rng(0).normal(size=(400, 3))


def test_paper_alphas() -> None:
    """Eq. (15): 0.2738 at 5 Hz; eq. (12): 0.5307 at 15 Hz; Tc = 12 ms."""
    assert rc_alpha(5.0) == pytest.approx(0.2738, abs=5e-5)
    assert rc_alpha(15.0) == pytest.approx(0.5307, abs=5e-5)


def test_filters_equal_scipy_lfilter_with_the_same_coefficients(noise: np.ndarray) -> None:
    a_lp, a_hp = rc_alpha(5.0), rc_alpha(15.0)
    cases = [
        (chebyshev_current_highpass(3), CHEBYSHEV_HPF_COEFFS, [1.0]),
        (moving_average_3(3), [1 / 3] * 3, [1.0]),
        (rc_lowpass(3), [a_lp], [1.0, a_lp - 1.0]),
        (first_order_highpass(3), [1 - a_hp, a_hp - 1], [1.0, a_hp - 1.0]),
    ]
    for filt, b, a in cases:
        np.testing.assert_allclose(run(filt, noise), signal.lfilter(b, a, noise, axis=0),
                                   atol=1e-12)


def test_corrected_highpass_is_signal_minus_lowpass_at_its_cutoff(noise: np.ndarray) -> None:
    """Eq. (11) corrected equals f minus the RC low-pass (13) at 15 Hz (docs/sources/papers.md)."""
    hp = run(first_order_highpass(3), noise)
    lp = run(rc_lowpass(3, cutoff_hz=15.0), noise)
    np.testing.assert_allclose(hp, noise - lp, atol=1e-12)


def test_frequency_responses() -> None:
    """The high-passes block DC and pass fast changes; the low-passes the opposite."""
    fs = 1 / 0.012
    _, h_cheb = signal.freqz(CHEBYSHEV_HPF_COEFFS, [1.0], worN=[0.0, 30.0], fs=fs)
    assert abs(h_cheb[0]) < 1e-6 and abs(h_cheb[1]) > 1.0
    a = rc_alpha(5.0)
    _, h_lp = signal.freqz([a], [1, a - 1], worN=[0.0, 5.0], fs=fs)
    assert abs(h_lp[0]) == pytest.approx(1.0)
    assert abs(h_lp[1]) == pytest.approx(1 / math.sqrt(2), abs=0.08)  # about -3 dB at f_co


def test_reset_starts_in_steady_state() -> None:
    """Started on a constant input (a tool weight), no filter rings (eq. 7's printed
    coefficients sum to 3e-7, not exactly 0: its output holds at 3e-7 times the input)."""
    for filt, expected in ((first_order_highpass(3), 0.0), (rc_lowpass(3), 2.94),
                           (chebyshev_current_highpass(3), 0.0), (moving_average_3(3), 2.94)):
        filt.reset(2.94)
        for _ in range(5):
            np.testing.assert_allclose(filt(np.full(3, 2.94)), expected, atol=1e-6)


def test_variable_threshold_matches_eq_8() -> None:
    thr = VariableThreshold((0.1, 0.18, 0.16), (0.1, 0.35, 0.25), (0.2, 0.2, 0.2),
                            (2.0, 2.0, 2.0), (10.0, 10.0, 10.0))
    out = thr(np.array([1.0, -2.0, 0.0]), np.array([0.0, 5.0, -10.0]))
    np.testing.assert_allclose(out, [0.1 + 0.05, 0.18 + 0.35 + 0.1, 0.16 + 0.2])
    with pytest.raises(ValueError, match="tau_min_a"):
        VariableThreshold((0.0,), (0.1,), (0.1,), (1.0,), (1.0,))


def test_fit_threshold_is_tight_and_never_exceeded() -> None:
    rng = np.random.default_rng(3)
    v = rng.uniform(-2, 2, (500, 2))
    a = rng.uniform(-10, 10, (500, 2))
    sig = 0.1 + 0.3 * np.abs(v) / 2 + rng.uniform(0, 0.05, (500, 2))
    thr = fit_threshold(sig, v, a, (2.0, 2.0), (10.0, 10.0), margin=1.1)
    values = np.array([thr(v[t], a[t]) for t in range(500)])
    assert np.all(values >= 1.1 * sig - 1e-9)
    # Tight: the constant part cannot drop without a violation, and k_v found the slope.
    assert np.all(np.asarray(thr.k_v_a) > 0.2)
    assert np.max(values - 1.1 * sig) < 0.2


def test_rest_to_rest_path() -> None:
    corners = np.array([[0.4, 0, 0.4], [0.4, 0.2, 0.4], [0.4, 0.2, 0.25], [0.4, 0, 0.25]])
    path = RestToRestPath.through(corners, 0.25, 1.0, dwell_s=0.25)
    for k, corner in enumerate(corners):
        t = sum(path.segment_times_s[:k]) + 0.25 * k
        p, v, _ = path.sample(t)
        np.testing.assert_allclose(p, corner, atol=1e-12)
        np.testing.assert_allclose(v, 0.0, atol=1e-12)
    ts = np.linspace(0, path.period_s, 4000)
    samples = [path.sample(t) for t in ts]
    speeds = [np.linalg.norm(s[1]) for s in samples]
    accels = [np.linalg.norm(s[2]) for s in samples]
    assert max(speeds) <= 0.25 + 1e-9 and max(accels) <= 1.0 + 1e-6
    # Velocity is the derivative of position.
    dt = ts[1] - ts[0]
    numeric = np.diff([s[0] for s in samples], axis=0) / dt
    np.testing.assert_allclose(numeric[1:-1], [s[1] for s in samples[1:-2]], atol=2e-3)
    np.testing.assert_allclose(path.sample(path.period_s + 0.1)[0], path.sample(0.1)[0])


def test_kinematic_control_converges_on_the_model() -> None:
    """Integrating q_r_dot of eqs. (5)-(6) drives the flange to a fixed target; the task's
    null-space term (20) keeps q near q_d without disturbing the task (up to the damped
    pseudoinverse's bias: lambda = 0.01 m leaves tens of micrometres)."""
    ctrl = KinematicTaskController(KR5)
    q = HOME.copy()
    ctrl.reset(q)
    p0, _ = KR5.frame_pose(q, "flange")
    target = p0 + np.array([0.02, 0.05, -0.04])
    for _ in range(400):
        q = q + 0.012 * ctrl(q, target, np.zeros(3))
    p, _ = KR5.frame_pose(q, "flange")
    np.testing.assert_allclose(p, target, atol=1e-4)
    # Null-space motion alone does not move the task point (eq. 5's projector).
    J = KR5.frame_jacobian(q, "flange")[:3]
    ctrl.q_d = q + 0.1
    q_dot = ctrl(q, p, np.zeros(3))
    np.testing.assert_allclose(J @ q_dot, 0.0, atol=1e-3)
    assert np.linalg.norm(q_dot) > 0.01


def test_admittance_yields_along_the_force_and_returns() -> None:
    adm = CartesianAdmittance(KR5)
    q = HOME.copy()
    adm.start(q)
    p_start, _ = KR5.frame_pose(q, "flange")
    push = np.array([0.0, -10.0, 0.0])
    for _ in range(100):
        q = q + 0.012 * adm(q, push)
    p, _ = KR5.frame_pose(q, "flange")
    # Steady state of eq. (19): f + K_P e = 0 -> displacement f / K_P = 33 mm along -y.
    np.testing.assert_allclose(p - p_start, push / 300.0, atol=2e-3)
    for _ in range(300):
        q = q + 0.012 * adm(q, np.zeros(3))
    p, _ = KR5.frame_pose(q, "flange")
    np.testing.assert_allclose(p, p_start, atol=1e-4)


def test_residual_is_zero_for_an_end_effector_wrench_alone() -> None:
    """Currents that carry exactly J^T F on top of i_off give r = 0; an extra joint torque
    (a body collision) shows on its joint."""
    k_m = np.array([25.0, 25.0, 16.0, 8.0, 8.0, 5.0])
    res = CollaborationResidual(KR5, tuple(k_m))
    i_off = np.array([0.5, 0.5, 0.4, 0.3, 0.3, 0.3])  # currents keep their sign here
    res.start(i_off)
    wrench = np.array([5.0, -8.0, 3.0, 0.2, -0.1, 0.05])
    J = KR5.frame_jacobian(HOME, "ft_sensor")
    currents = i_off + (J.T @ wrench) / k_m
    np.testing.assert_allclose(res(HOME, np.abs(currents), wrench), 0.0, atol=1e-9)
    bumped = currents + np.array([30.0, 0, 0, 0, 0, 0]) / k_m
    tau0 = (J.T @ wrench)[0]
    r = res(HOME, np.abs(bumped), wrench)
    assert r[0] == pytest.approx(abs(tau0 + 30.0) - abs(tau0), abs=1e-6)
    assert r[0] > 20.0
    np.testing.assert_allclose(r[1:], 0.0, atol=1e-9)


def test_tool_compensation_removes_weight_and_bias() -> None:
    comp = ToolCompensation(KR5, 0.3, np.array([0.0, 0.0, 0.0685]))
    bias = np.array([0.3, -0.2, 0.1, 0.01, 0.0, -0.01])
    comp.zero(HOME, comp.weight_in_sensor(HOME) + bias)
    q = HOME + np.array([0.3, -0.2, 0.1, 0.5, -0.4, 0.2])
    _, R = KR5.frame_pose(q, "ft_sensor")
    push_world = np.array([1.0, 2.0, -3.0])
    reading = comp.weight_in_sensor(q) + bias + np.concatenate([R.T @ push_world, np.zeros(3)])
    np.testing.assert_allclose(comp.external_in_world(q, reading)[:3], push_world, atol=1e-12)
    # The weight along the sensor's z reads +m g when the tool points straight down.
    w = comp.weight_in_sensor(HOME)
    assert w[2] == pytest.approx(0.3 * 9.81, rel=1e-3)
