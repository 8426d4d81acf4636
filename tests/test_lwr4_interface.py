"""The LWR4 as FRI shows it (robots/lwr4.py): torques in, clipping, gravity, sensors."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from phri_envs.robots.lwr4 import LWR4Interface, LWR4InterfaceParams
from phri_envs.robots.model import RobotModel
from phri_envs.robots.registry import make_world
from phri_envs.sim.world import World

CYCLE_STEPS = 15


def make(params: LWR4InterfaceParams | None = None) -> tuple[World, LWR4Interface]:
    world = make_world("lwr4")
    world.reset()
    robot = LWR4Interface(world, params)
    robot.reset(np.random.default_rng(0))
    return world, robot


def cycle(world: World, robot: LWR4Interface, tau: np.ndarray, steps: int = CYCLE_STEPS):
    report = robot.send(tau)
    world.step(steps)
    return report, robot.read()


PIN = RobotModel.for_robot("lwr4")


def test_full_torques_by_default_so_zero_torque_lets_the_arm_fall() -> None:
    world, robot = make()
    q0 = world.q_rad.copy()
    for _ in range(10):
        cycle(world, robot, np.zeros(7))
    assert np.abs(world.q_rad - q0).max() > 0.05


def test_gravity_compensation_holds_the_arm_with_zero_command() -> None:
    world, robot = make(LWR4InterfaceParams(gravity_compensation=True))
    q0 = world.q_rad.copy()
    for _ in range(60):  # 0.9 s
        cycle(world, robot, np.zeros(7))
    assert np.abs(world.q_rad - q0).max() < 2e-3


def test_torque_sensors_read_the_held_gravity_load_within_noise() -> None:
    """Held by g(q) from the robot's model, the sensors read g(q) (noise 0.05, offset 0.05)."""
    world, robot = make()
    readings = robot.readings
    for _ in range(40):
        _, readings = cycle(world, robot, PIN.gravity(readings.q_rad))
    tau = np.mean([cycle(world, robot, PIN.gravity(readings.q_rad))[1].tau_measured_nm
                   for _ in range(20)], axis=0)
    np.testing.assert_allclose(tau, PIN.gravity(world.q_rad), atol=0.25)
    assert abs(tau[1]) > 20.0  # A2 carries the arm at home


def test_torque_sensors_see_an_external_push() -> None:
    """Held still by a joint PD (at 1 ms), the arm takes a 40 N push on the flange: at rest the
    motors supply g - J^T f, and the sensors (between motor and link) read that change."""
    world, robot = make(
        LWR4InterfaceParams(cycle_s=0.001, torque_noise_std_nm=0.0, torque_bias_std_nm=0.0)
    )
    q_hold = world.q_rad.copy()

    def hold() -> np.ndarray:
        q, v = world.q_rad, world.q_dot_rad_s
        return PIN.gravity(q) + 800.0 * (q_hold - q) - 40.0 * v

    for _ in range(300):
        _, before = cycle(world, robot, hold(), steps=1)
    flange = world.model.site("flange")
    body = flange.bodyid[0]
    push = np.array([0.0, 40.0, -20.0])
    point = world.data.site("flange").xpos.copy()
    world.data.xfrc_applied[body, :3] = push  # a test load, not a human contact
    world.data.xfrc_applied[body, 3:] = np.cross(point - world.data.xipos[body], push)
    for _ in range(1500):
        _, during = cycle(world, robot, hold(), steps=1)
    assert np.abs(world.q_dot_rad_s).max() < 1e-3
    jacp = np.zeros((3, world.model.nv))
    mujoco.mj_jacSite(world.model, world.data, jacp, None, flange.id)
    expected = -(jacp.T @ push)[world.dof_adr] + PIN.gravity(world.q_rad) - PIN.gravity(q_hold)
    change = during.tau_measured_nm - before.tau_measured_nm
    np.testing.assert_allclose(change, expected, atol=0.03 * np.abs(expected).max())
    assert np.abs(change).max() > 10.0


def test_out_of_range_torques_are_clipped_and_flagged() -> None:
    world, robot = make()
    limits = robot.torque_limits_nm
    np.testing.assert_allclose(limits, [176, 176, 100, 100, 100, 38, 38])
    report, _ = cycle(world, robot, np.array([300.0, 0, -150.0, 0, 0, 0, 40.0]))
    np.testing.assert_array_equal(report.clipped, [True, False, True, False, False, False, True])
    np.testing.assert_allclose(report.applied_nm[[0, 2, 6]], [176.0, -100.0, 38.0])
    np.testing.assert_allclose(world.data.ctrl, report.applied_nm)
    with pytest.raises(ValueError, match="7 finite"):
        robot.send(np.full(7, np.inf))


def test_flange_pose_matches_the_robot_model() -> None:
    world, robot = make()
    _, readings = cycle(world, robot, PIN.gravity(world.q_rad))
    p, R = PIN.frame_pose(readings.q_rad, "flange")
    np.testing.assert_allclose(readings.flange_pos_m, p, atol=1e-4)
    np.testing.assert_allclose(readings.flange_rot, R, atol=1e-4)


def test_speed_limit_flag() -> None:
    world, robot = make()
    tau = np.zeros(7)
    tau[0] = 176.0  # full torque on A1 spins it past its 110 deg/s
    flagged = False
    for _ in range(30):
        _, readings = cycle(world, robot, tau + PIN.gravity(world.q_rad))
        flagged |= bool(readings.speed_limit_exceeded[0])
    assert flagged


def test_one_millisecond_cycle() -> None:
    world, robot = make(LWR4InterfaceParams(cycle_s=0.001))
    for _ in range(200):
        _, readings = cycle(world, robot, PIN.gravity(robot.readings.q_rad), steps=1)
    assert np.abs(readings.q_dot_rad_s).max() < 0.05


def test_bad_parameters_name_the_field() -> None:
    with pytest.raises(ValueError, match="torque_noise_std_nm"):
        LWR4InterfaceParams(torque_noise_std_nm=-1.0)
    with pytest.raises(ValueError, match="cycle_s"):
        LWR4InterfaceParams(cycle_s=0.0)
