"""The KR5 sixx R650 model against the DH table of Mariotti et al. (Fig. 1) and its data
(docs/sources/kr5.md)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from tests.conftest import load, robot_file, scene_file

# Mariotti et al., Fig. 1: (alpha_i, d_i, a_i, theta offset_i), theta_i = q_i + offset_i.
DH_TABLE = (
    (-np.pi / 2, 0.132, 0.075, 0.0),
    (0.0, 0.0, 0.270, -np.pi / 2),
    (np.pi / 2, 0.0, 0.090, 0.0),
    (-np.pi / 2, -0.295, 0.0, 0.0),
    (np.pi / 2, 0.0, 0.0, 0.0),
    (np.pi, -0.080, 0.0, 0.0),
)

# docs/sources/kr5.md, KUKA convention (deg); the paper's q is q2 = A2 + 90, q3 = A3 - 90
# (derived in the model README: at q = 0 the upper arm is vertical and the forearm horizontal,
# KUKA's
# A2 = -90, A3 = +90), the other axes q = A (symmetric ranges: their sign does not matter).
KUKA_RANGES_DEG = ((-170, 170), (-190, 45), (-119, 165), (-190, 190), (-120, 120), (-358, 358))
Q_OFFSET_FROM_KUKA_DEG = (0, 90, -90, 0, 0, 0)
MAX_SPEED_DEG_S = (375, 300, 375, 410, 410, 660)

# docs/sources/kr5.md link masses (public URDF), kg.
LINK_MASSES_KG = (5.772, 4.650, 4.359, 2.068, 0.328, 0.079)


def dh_transform(alpha: float, d: float, a: float, theta: float) -> np.ndarray:
    """Standard DH: Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def dh_forward_kinematics(q: np.ndarray) -> np.ndarray:
    """Pose of DH frame 6 in DH frame 0."""
    T = np.eye(4)
    for (alpha, d, a, offset), qi in zip(DH_TABLE, q, strict=True):
        T = T @ dh_transform(alpha, d, a, qi + offset)
    return T


def site_pose(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = data.site(name).xmat.reshape(3, 3)
    T[:3, 3] = data.site(name).xpos
    return T


def test_flange_relative_to_dh_base_equals_dh_table() -> None:
    model, data = load(robot_file("kr5"))
    rng = np.random.default_rng(1)
    lo, hi = model.jnt_range[:, 0], model.jnt_range[:, 1]
    for _ in range(60):
        q = rng.uniform(lo, hi)
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        T_base_flange = np.linalg.inv(site_pose(model, data, "dh_base")) @ site_pose(
            model, data, "flange"
        )
        T_dh = dh_forward_kinematics(q)
        np.testing.assert_allclose(T_base_flange[:3, 3], T_dh[:3, 3], atol=1e-6)
        np.testing.assert_allclose(T_base_flange[:3, :3], T_dh[:3, :3], atol=1e-6)


def test_dh_base_is_203_mm_above_base_plate() -> None:
    model, data = load(robot_file("kr5"))
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(data.site("dh_base").xpos, [0.0, 0.0, 0.203], atol=1e-12)
    np.testing.assert_allclose(data.site("dh_base").xmat.reshape(3, 3), np.eye(3), atol=1e-12)


def test_joint_ranges_and_speed_limits_match_reference() -> None:
    model, _ = load(robot_file("kr5"))
    for i in range(6):
        joint = model.joint(f"joint{i + 1}")
        expected = np.deg2rad(np.array(KUKA_RANGES_DEG[i]) + Q_OFFSET_FROM_KUKA_DEG[i])
        np.testing.assert_allclose(joint.range, expected, atol=1e-5)
        actuator = model.actuator(f"actuator{i + 1}")
        v_max = np.deg2rad(MAX_SPEED_DEG_S[i])
        np.testing.assert_allclose(actuator.ctrlrange, [-v_max, v_max], atol=1e-5)
        np.testing.assert_allclose(actuator.actrange, expected, atol=1e-5)


def test_link_masses_match_reference_and_sum_to_17_26_kg() -> None:
    model, _ = load(robot_file("kr5"))
    masses = [float(model.body(f"link{i + 1}").mass[0]) for i in range(6)]
    np.testing.assert_allclose(masses, LINK_MASSES_KG, atol=1e-9)
    assert sum(masses) == pytest.approx(17.26, abs=0.005)
    assert float(model.body("mini45").mass[0]) == pytest.approx(0.092)


def test_joints_have_friction_and_damping() -> None:
    model, _ = load(robot_file("kr5"))
    assert np.all(model.dof_damping > 0)
    assert np.all(model.dof_frictionloss > 0)
    # Non-negligible: the proximal axes' Coulomb friction is a few N m.
    assert model.dof_frictionloss[:3].min() >= 1.0


def test_ft_sensor_at_home_reads_the_tool_weight_in_its_frame() -> None:
    """Robot at rest at `home`: the sensor reads the tool's weight, in the ft_sensor frame.

    MuJoCo's force/torque sensors give what the sensor body exerts on the tool; the wrench
    the outside world applies to the tool (the package's convention) is their negative.
    """
    model, data = load(scene_file("kr5"))
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_step(model, data, nstep=2000)
    assert np.abs(data.qvel[:6]).max() < 1e-6
    R_world_sensor = data.site("ft_sensor").xmat.reshape(3, 3)
    tool = model.body("tool")
    weight_world = tool.mass[0] * model.opt.gravity
    expected_force = R_world_sensor.T @ weight_world
    lever_world = data.xipos[tool.id] - data.site("ft_sensor").xpos
    expected_torque = R_world_sensor.T @ np.cross(lever_world, weight_world)
    force = -data.sensor("ft_force").data
    torque = -data.sensor("ft_torque").data
    assert np.linalg.norm(force - expected_force) < 0.01 * np.linalg.norm(expected_force)
    assert np.linalg.norm(force) == pytest.approx(0.3 * 9.81, rel=0.01)
    assert np.linalg.norm(torque - expected_torque) < 0.01 * np.linalg.norm(expected_torque)
    # The tool points down at home: the weight pulls along the sensor's +z (outward).
    assert force[2] > 0.99 * np.linalg.norm(force)
