"""Observability of a strike in the KR5's motor currents (``baselines.detection_trials``).

The contact torques the trial recorder keeps are ground truth: ``J_c^T f`` of every
robot-human contact point. Checked here against geometry (a force through the joint-1 axis
gives no joint-1 torque, a tangential one r x F), against MuJoCo's own constraint forces
on simulated strikes (``efc_J^T efc_force`` of the contacts, at a step's last substep,
friction included, for either geom order of a contact), and the observability figure
against the interface's drive gains and noise.
"""

from __future__ import annotations

import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import phri_envs  # noqa: F401
from baselines import detection_trials as dt
from phri_envs.robots.kr5 import KR5InterfaceParams
from phri_envs.sim.world import robot_body_ids


@pytest.fixture(scope="module")
def env() -> gym.Env:
    e = gym.make("phri_envs/KR5Collab-v1", scenario=None)
    e.reset(seed=0)
    yield e
    e.close()


def test_a_force_through_the_joint1_axis_gives_no_joint1_torque(env: gym.Env) -> None:
    world = env.unwrapped.world
    model, data = world.model, world.data
    probe = dt.ContactTorques(world)
    link1 = model.body("link1").id
    axis_point = data.xanchor[model.joint("joint1").id].copy()
    axis = data.xaxis[model.joint("joint1").id].copy()
    assert np.allclose(np.abs(axis), [0.0, 0.0, 1.0], atol=1e-9)  # the vertical axis
    r_m, force_n = 0.15, 80.0
    point = axis_point + np.array([0.0, r_m, 0.3])  # on link1's column, 0.15 m off the axis
    radial = np.array([0.0, -force_n, 0.0])  # toward the axis, through it
    tau = probe.point_torque_nm(data, link1, point, radial)
    assert abs(tau[0]) < 1e-9 and np.allclose(tau[1:], 0.0)  # link1 hangs on joint 1 only
    tangential = np.array([force_n, 0.0, 0.0])
    tau = probe.point_torque_nm(data, link1, point, tangential)
    expected = np.cross(point - axis_point, tangential).dot(axis)  # (r x F) . z = -r F
    assert tau[0] == pytest.approx(expected, rel=1e-9) and abs(tau[0]) == pytest.approx(
        r_m * force_n, rel=1e-9)
    # A vertical force on link1 (along the axis) gives none either.
    assert abs(probe.point_torque_nm(data, link1, point, np.array([0, 0, -force_n]))[0]) < 1e-9


def test_the_contact_frame_tangent_is_the_same_for_either_normal_sign() -> None:
    for n in (np.array([0.0, 1.0, 0.0]), np.array([0.6, 0.0, 0.8]), np.array([0.0, 0.3, -1.0])):
        n = n / np.linalg.norm(n)
        t = dt.contact_frame_tangent(n)
        assert abs(t.dot(n)) < 1e-12 and np.linalg.norm(t) == pytest.approx(1.0)
        np.testing.assert_allclose(dt.contact_frame_tangent(-n), t, atol=1e-15)


def _constraint_torques_nm(model: mujoco.MjModel, data: mujoco.MjData, dof: np.ndarray
                           ) -> np.ndarray:
    """The robot's joint torques of its contacts with people at the last substep, from
    MuJoCo's constraint rows (efc_J^T efc_force), independent of frames and geom order."""
    robot = set(robot_body_ids(model))
    forces = np.zeros(data.nefc)
    for j in range(data.ncon):
        c = data.contact[j]
        one, two = model.geom_bodyid[c.geom1] in robot, model.geom_bodyid[c.geom2] in robot
        if one != two and c.efc_address >= 0:
            rows = slice(c.efc_address, c.efc_address + c.dim)
            forces[rows] = data.efc_force[rows]
    qfrc = np.zeros(model.nv)
    mujoco.mj_mulJacTVec(model, data, qfrc, forces)
    return qfrc[dof]


#: Strikes whose contacts cover both geom orders (the hand's ellipsoid comes second against
#: the links' capsules, first against link 3's box head, met from above) and a body with
#: two collision geoms (link 3).
EFC_STRIKES = [
    dt.StrikeTrial("link4", "side", 1.0, "task", 910_001),
    dt.StrikeTrial("link1", "side", 1.0, "task", 600_001),
    dt.StrikeTrial("link3", "above", 0.8, "task", 910_027),
]


def test_contact_torques_equal_mujocos_constraint_forces() -> None:
    """At every step whose last substep has a robot-human contact, on strikes covering both
    geom orders: the recorder's tau_c of that substep equals MuJoCo's, and MuJoCo's contact
    frames have the tangent :func:`contact_frame_tangent` rebuilds."""
    orders: set[bool] = set()
    for trial in EFC_STRIKES:
        scenario, make_policy, _ = dt.strike_setup(trial)
        e = gym.make("phri_envs/KR5Collab-v1", scenario=scenario)
        policy = make_policy(e)
        obs, _ = e.reset(seed=trial.seed)
        world = e.unwrapped.world
        model, data = world.model, world.data
        robot = set(robot_body_ids(model))
        probe = dt.ContactTorques(world)
        compared = 0
        for _ in range(900):
            obs, _, terminated, truncated, _ = e.step(policy(obs))
            tau = probe.step()
            if tau is not None and world.substeps().robot_contacts()[-1] > 0:
                gt = _constraint_torques_nm(model, data, np.asarray(world.dof_adr))
                scale = max(1.0, float(np.abs(gt).max()))
                np.testing.assert_allclose(tau[-1], gt, atol=2e-3 * scale,
                                           err_msg=f"{trial}")
                compared += 1
                for j in range(data.ncon):
                    c = data.contact[j]
                    first_robot = model.geom_bodyid[c.geom1] in robot
                    if first_robot != (model.geom_bodyid[c.geom2] in robot):
                        orders.add(bool(first_robot))
                        np.testing.assert_allclose(dt.contact_frame_tangent(c.frame[:3]),
                                                   c.frame[3:6], atol=1e-9)
            if terminated or truncated:
                break
        e.close()
        assert compared >= 1 and probe.unattributed_points == 0, trial
    assert orders == {True, False}  # the robot's geom first, and second


def test_observability_scales_the_torque_by_the_drive_gain_and_noise() -> None:
    p = dt.CurrentObservability.of_interface()
    iface = KR5InterfaceParams()
    assert p.drive_gain_nm_per_a == tuple(iface.drive_gain_nm_per_a)
    np.testing.assert_allclose(p.noise_a, np.sqrt(np.asarray(iface.current_noise_std_a) ** 2
                                                  + iface.current_quantum_a ** 2 / 12))
    n = 100
    rec = dt.Recording({}, np.zeros((n, 6), np.float32), 0.012,
                       [{"onset_s": 0.4925, "robot_body": "link1", "human": 1,
                         "segment": "h", "intent": "accidental"}], {"kind": "strike"},
                       contact_torque_peak_nm=np.zeros((n, 6), np.float32),
                       contact_torque_mean_nm=np.zeros((n, 6), np.float32))
    # Joint 1: 2 noise standard deviations at its peak: not observable.
    tau1 = 2.0 * p.noise_a[0] * p.drive_gain_nm_per_a[0]
    rec.contact_torque_peak_nm[41, 0] = tau1
    rec.contact_torque_mean_nm[41, 0] = -tau1 / 4
    out = dt.observability(rec, p)
    assert out["observable"] is False and out["snr_peak"] == pytest.approx(2.0, rel=1e-5)
    assert out["snr_cycle"] == pytest.approx(0.5, rel=1e-5) and out["joint"] == 1
    # Before the onset's cycle it does not count; a 4-sigma one on joint 5 after it does.
    rec.contact_torque_peak_nm[40, 0] = 100.0
    assert dt.observability(rec, p)["snr_peak"] == pytest.approx(2.0, rel=1e-5)
    rec.contact_torque_peak_nm[60, 4] = 4.0 * p.noise_a[4] * p.drive_gain_nm_per_a[4]
    out = dt.observability(rec, p)
    assert out["observable"] is True and out["joint"] == 5
    # Measured on a still robot only: the drives' change from their value before the onset.
    assert math.isnan(out["snr_measured"])
    rec.spec = {"kind": "strike", "activity": "stopped"}
    rec.actuator_torque_nm = np.full((n, 6), 5.0, np.float32)
    rec.actuator_torque_nm[45, 1] += 2.5 * p.noise_a[1] * p.drive_gain_nm_per_a[1]
    assert dt.observability(rec, p)["snr_measured"] == pytest.approx(2.5, rel=1e-4)
    # Without a contact or without torques: unknown.
    assert dt.observability(dt.Recording({}, np.zeros((n, 6)), 0.012))["observable"] is None
    rec.contact_torque_peak_nm = None
    assert dt.observability(rec, p)["observable"] is None
    assert math.isnan(dt.observability(rec, p)["snr_peak"])


def test_a_recorded_strike_on_the_forearm_is_observable() -> None:
    rec = dt.run_strike(EFC_STRIKES[0])
    assert rec.first_contact()["robot_body"] == "link4"
    out = dt.observability(rec)
    assert out["observable"] is True and out["snr_peak"] > 10.0
    # Nothing before the cycle holding the onset (the end of the first substep in contact),
    # something in it.
    k0 = math.ceil(rec.first_contact()["onset_s"] / rec.dt_s - 1e-9) - 1
    assert not rec.contact_torque_peak_nm[:k0].any() and rec.contact_torque_peak_nm[k0].any()
