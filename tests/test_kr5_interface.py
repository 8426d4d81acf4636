"""The KR5 as RSI shows it (robots/kr5.py): currents, F/T, latency, tracking, clipping."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from phri_envs.robots.kr5 import KR5Interface, KR5InterfaceParams
from phri_envs.robots.model import RobotModel
from phri_envs.robots.registry import make_world
from phri_envs.sim.limb_springs import SpringFrame
from phri_envs.sim.world import World

CYCLE_STEPS = 12  # 12 ms at the 1 ms physics step
HAND = "human0/hand_right"


def make(params: KR5InterfaceParams | None = None, seed: int = 0) -> tuple[World, KR5Interface]:
    world = make_world("kr5")
    world.reset()
    robot = KR5Interface(world, params)
    robot.reset(np.random.default_rng(seed))
    return world, robot


def cycle(world: World, robot: KR5Interface, command: np.ndarray | None = None):
    robot.send(np.zeros(6) if command is None else command)
    world.step(CYCLE_STEPS)
    return robot.read()


def human_robot_contact_torques(world: World) -> tuple[np.ndarray, np.ndarray]:
    """Ground truth: total force of the humans on the robot (N, world) and J^T f (N m)."""
    model, data = world.model, world.data
    robot_geoms = set(world.robot_geom_ids.tolist())
    human_geoms = set(world.human_geom_ids.tolist())
    f6 = np.zeros(6)
    jacp = np.zeros((3, model.nv))
    force_total = np.zeros(3)
    tau = np.zeros(len(world.joint_names))
    for i in range(data.ncon):
        c = data.contact[i]
        if c.geom1 in human_geoms and c.geom2 in robot_geoms:
            robot_geom, sign = c.geom2, 1.0  # the force on geom2 is along the normal
        elif c.geom2 in human_geoms and c.geom1 in robot_geoms:
            robot_geom, sign = c.geom1, -1.0
        else:
            continue
        mujoco.mj_contactForce(model, data, i, f6)
        f_world = sign * c.frame.reshape(3, 3).T @ f6[:3]
        mujoco.mj_jac(model, data, jacp, None, c.pos, model.geom_bodyid[robot_geom])
        force_total += f_world
        tau += (jacp.T @ f_world)[world.dof_adr]
    return force_total, tau


def palm_facing(normal: np.ndarray, along: np.ndarray) -> np.ndarray:
    """Quaternion of a hand whose palm side (its thin local y axis) points along ``normal``
    and whose length (local x) lies along ``along``."""
    y = normal / np.linalg.norm(normal)
    x = along - (along @ y) * y
    x /= np.linalg.norm(x)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.column_stack([x, y, np.cross(x, y)]).ravel())
    return quat


def place_hand(world: World, position: np.ndarray, quat: np.ndarray) -> int:
    """Put the free hand and its target at a pose; returns the target's mocap id."""
    model, data = world.model, world.data
    SpringFrame.of(model, model.body(HAND).id).set_pose(data, position, quat)
    mocap = int(model.body(f"{HAND}_target").mocapid[0])
    data.mocap_pos[mocap] = position
    data.mocap_quat[mocap] = quat
    world.prepare_physics()
    mujoco.mj_forward(model, data)
    return mocap


def press_on_capsule(world: World, robot: KR5Interface, geom: str, side: np.ndarray,
                     depth_m: float, along: np.ndarray | None = None, ramp_cycles: int = 30,
                     hold_cycles: int = 40) -> list:
    """The hand, palm toward a robot capsule from ``side`` (its length along the capsule, or
    ``along``), presses it with its target ``depth_m`` beyond first touch (force about
    K_limb * depth); readings and ground truth while holding."""
    model, data = world.model, world.data
    gid = model.geom(geom).id
    axis = data.geom_xmat[gid].reshape(3, 3)[:, 2]
    normal = side - (side @ axis) * axis
    normal /= np.linalg.norm(normal)
    hand_half_thickness = 0.02
    start = data.geom_xpos[gid] + normal * (model.geom_size[gid][0] + hand_half_thickness + 0.005)
    mocap = place_hand(world, start, palm_facing(-normal, axis if along is None else along))
    push = -normal * (depth_m + 0.005)
    held = []
    for k in range(ramp_cycles + hold_cycles):
        world.data.mocap_pos[mocap] = start + push * min(1.0, (k + 1) / ramp_cycles)
        readings = cycle(world, robot)
        if k >= ramp_cycles + 10:
            held.append((readings, *human_robot_contact_torques(world)))
    return held


def test_currents_are_never_negative_under_random_motion() -> None:
    world, robot = make()
    rng = np.random.default_rng(1)
    for _ in range(150):
        readings = cycle(world, robot, rng.uniform(-0.5, 0.5, 6) * robot.speed_limits_rad_s)
        assert np.all(readings.motor_current_abs_a >= 0.0)
        assert np.all(np.isfinite(readings.motor_current_abs_a))


@pytest.mark.parametrize(
    "q", [(0, 0.2, 0.3, 0, 1.0708, 0), (0.5, 0.4, 0.1, 0.2, 1.0, 0), (-0.4, 0.0, 0.6, 0, 0.9, 0)]
)
def test_currents_at_rest_reflect_the_gravity_load(q: tuple[float, ...]) -> None:
    """|i_j| = |g_j(q)| / k_m,j up to what Coulomb friction may hold (frictionloss / k_m)."""
    world = make_world("kr5")
    world.reset()
    world.data.qpos[world.qpos_adr] = q
    world.data.act[:6] = q
    mujoco.mj_forward(world.model, world.data)
    robot = KR5Interface(world)
    robot.reset(np.random.default_rng(0))
    for _ in range(80):
        cycle(world, robot)
    currents = np.mean([cycle(world, robot).motor_current_abs_a for _ in range(20)], axis=0)
    gains = np.asarray(robot.params.drive_gain_nm_per_a)
    gravity = np.abs(RobotModel.for_robot("kr5").gravity(world.q_rad))
    friction = world.model.dof_frictionloss[world.dof_adr]
    noise = 3 * np.asarray(robot.params.current_noise_std_a) / np.sqrt(20) + 0.005
    assert np.all(currents <= (gravity + friction) / gains + noise)
    assert np.all(currents >= (gravity - friction) / gains - noise)
    assert currents[1] > currents[0] + 0.2  # joint 2 carries the arm, joint 1 nothing


def test_a_push_on_link4_raises_the_currents_of_joints_1_to_3() -> None:
    """The hand presses the forearm (~30 N, down and sideways): each of joints 1-3 must
    supply the contact's J^T f, less what Coulomb friction may take."""
    world, robot = make()
    for _ in range(40):
        before = cycle(world, robot).motor_current_abs_a
    before = np.mean([cycle(world, robot).motor_current_abs_a for _ in range(10)], axis=0)
    held = press_on_capsule(
        world, robot, "link4_forearm_collision", side=np.array([0.0, 0.5, 1.0]), depth_m=0.1
    )
    force = np.mean([h[1] for h in held], axis=0)
    tau_ext = np.mean([h[2] for h in held], axis=0)
    during = np.mean([h[0].motor_current_abs_a for h in held], axis=0)
    assert 20.0 < np.linalg.norm(force) < 40.0
    assert all(h[0] is not None and np.linalg.norm(h[1]) > 10.0 for h in held)  # kept pressing
    gains = np.asarray(robot.params.drive_gain_nm_per_a)
    friction = world.model.dof_frictionloss[world.dof_adr]
    rise = during - before
    for j in range(3):
        assert rise[j] > 0.05, f"joint {j + 1} current did not rise: {rise[j]:.3f} A"
        assert rise[j] <= (abs(tau_ext[j]) + friction[j]) / gains[j] + 0.02
        assert rise[j] >= (abs(tau_ext[j]) - friction[j]) / gains[j] - 0.02


def test_ft_reads_a_hand_push_on_the_tool_in_the_sensor_frame() -> None:
    """The hand pushes the tool sideways; with the pre-push reading (tool weight and bias)
    removed, the wrench equals the contact force in the sensor frame within 10 %."""
    world, robot = make()
    for _ in range(40):
        cycle(world, robot)
    rest = np.mean([cycle(world, robot).wrench_sensor[:3] for _ in range(10)], axis=0)
    # The tool points down at home: push its shaft from +x, along -x, hand held level.
    held = press_on_capsule(
        world, robot, "tool_shaft_collision", side=np.array([1.0, 0.0, 0.0]), depth_m=0.08,
        along=np.array([0.0, 1.0, 0.0]),
    )
    R_world_sensor = world.data.site("ft_sensor").xmat.reshape(3, 3)
    measured = np.mean([h[0].wrench_sensor[:3] for h in held], axis=0) - rest
    truth = R_world_sensor.T @ np.mean([h[1] for h in held], axis=0)
    assert np.linalg.norm(truth) > 15.0
    assert np.linalg.norm(measured - truth) < 0.10 * np.linalg.norm(truth)
    assert measured @ truth / (np.linalg.norm(measured) * np.linalg.norm(truth)) > 0.99


def test_ft_reads_the_tool_weight_and_saturates_at_the_mini45_range() -> None:
    world, robot = make(KR5InterfaceParams(ft_bias_std=(0.0,) * 6))
    for _ in range(50):
        readings = cycle(world, robot)
    assert readings.wrench_sensor[2] == pytest.approx(0.3 * 9.81, abs=0.2)
    # 400 N pressed along the tool axis reads at most the SI-145-5 range of 290 N.
    tool = world.model.body("tool").id
    world.data.xfrc_applied[tool, :3] = [0.0, 0.0, 400.0]  # test load only, not a human
    readings = cycle(world, robot)
    assert np.all(np.abs(readings.wrench_sensor) <= np.asarray(robot.params.ft_range) + 1e-9)


def test_a_command_step_reaches_the_joints_one_cycle_later() -> None:
    world, robot = make()
    for _ in range(20):
        cycle(world, robot)
    q0 = world.q_rad.copy()
    step = np.array([0.5, 0, 0, 0, 0, 0])
    cycle(world, robot, step)
    assert abs(world.q_rad[0] - q0[0]) < 1e-4  # still the old (zero) command
    cycle(world, robot, step)
    assert world.q_rad[0] - q0[0] > 0.5 * 0.012 * 0.3  # moving now

    world, robot = make(KR5InterfaceParams(latency_cycles=0))
    q0 = world.q_rad.copy()
    cycle(world, robot, step)
    assert world.q_rad[0] - q0[0] > 0.5 * 0.012 * 0.3


def test_readings_change_only_at_the_end_of_a_cycle() -> None:
    world, robot = make()
    robot.send(np.array([1.0, 0, 0, 0, 0, 0]))
    world.step(CYCLE_STEPS)
    first = robot.read()
    robot.send(np.array([1.0, 0, 0, 0, 0, 0]))
    world.step(5)  # mid-cycle: the interface still shows the last cycle's readings
    assert robot.readings is first
    np.testing.assert_array_equal(robot.readings.q_rad, first.q_rad)
    world.step(CYCLE_STEPS - 5)
    assert not np.array_equal(robot.read().q_rad, first.q_rad)


def test_rest_to_rest_trajectory_at_half_speed_tracks_within_the_derived_bound() -> None:
    """All six joints follow a trapezoidal rest-to-rest profile at half their speed limits.

    The servo error e = q_ref - q (q_ref the integrated command, one cycle late) of joint i
    obeys kp_i e_i + (kv_i + d_i) e_i' = (M q'')_i + (C q')_i + g_i + d_i q_ref,i' + f_c,i (the
    velocity feed-forward cancels kv's drag), so quasi-statically
    |e_i| <= (sum_j |M_ij| a_j + |(C(q, v) v)_i| + |g_i| + d_i v_i + f_c,i) / kp_i, with a
    factor 1.5 for the servo's transients at the acceleration steps.
    """
    world, robot = make(KR5InterfaceParams(current_noise_std_a=(0.0,) * 6))
    model = world.model
    pin = RobotModel.for_robot("kr5")
    # Directions keep every joint inside its range from `home` (travel 0.65-1.4 rad).
    v_peak = 0.5 * robot.speed_limits_rad_s * np.array([1.0, 1.0, -1.0, 1.0, -1.0, 1.0])
    ramp_s, cruise_s = 0.15, 0.1
    a_peak = v_peak / ramp_s
    kp = model.actuator_gainprm[[model.actuator(f"actuator{i + 1}").id for i in range(6)], 0]
    damping = model.dof_damping[world.dof_adr]
    friction = model.dof_frictionloss[world.dof_adr]
    dt = robot.cycle_s
    n = int((2 * ramp_s + cruise_s) / dt) + 20
    sent = []
    worst = np.zeros(6)
    bound = np.zeros(6)
    peak_torque = np.zeros(6)
    for k in range(n):
        t = k * dt
        if t < ramp_s:
            v = v_peak * t / ramp_s
        elif t < ramp_s + cruise_s:
            v = v_peak
        elif t < 2 * ramp_s + cruise_s:
            v = v_peak * (2 * ramp_s + cruise_s - t) / ramp_s
        else:
            v = np.zeros(6)
        sent.append(v)
        cycle(world, robot, v)
        peak_torque = np.maximum(peak_torque, np.abs(world.data.qfrc_actuator[world.dof_adr]))
        q = world.q_rad
        q_ref = world.data.act[:6]  # the servos' integrated reference (one cycle late)
        worst = np.maximum(worst, np.abs(q_ref - q))
        M = pin.mass_matrix(q)
        g = pin.gravity(q)
        coriolis = np.abs(pin.bias_forces(q, v_peak) - g)
        load = np.abs(M) @ np.abs(a_peak) + coriolis + np.abs(g) + damping * np.abs(v_peak)
        load += friction
        bound = np.maximum(bound, load / kp)
    assert np.all(worst <= 1.5 * bound), (worst, bound)
    # The reference really moved the arm: joint 1 turned by v_peak * (ramp + cruise).
    expected_travel = v_peak[0] * (ramp_s + cruise_s)
    assert world.q_rad[0] == pytest.approx(expected_travel, rel=0.05)
    # ... without ever saturating a motor (the bound assumes unsaturated servos).
    assert np.all(peak_torque < robot_torque_limits(world))


def robot_torque_limits(world: World) -> np.ndarray:
    """The motors' torque limits (the joints' actuatorfrcrange), N m."""
    ids = [world.model.joint(n).id for n in world.joint_names]
    return world.model.jnt_actfrcrange[ids, 1]


def test_out_of_range_commands_are_clipped_and_flagged() -> None:
    _, robot = make()
    too_fast = robot.speed_limits_rad_s * np.array([2.0, 0.5, -3.0, 0, 0, 1.0])
    report = robot.send(too_fast)
    np.testing.assert_array_equal(report.clipped, [True, False, True, False, False, False])
    assert report.any_clipped
    np.testing.assert_allclose(
        robot.last_command_rad_s,
        robot.speed_limits_rad_s * np.array([1.0, 0.5, -1.0, 0, 0, 1.0]),
    )
    with pytest.raises(ValueError, match="6 finite"):
        robot.send(np.array([np.nan, 0, 0, 0, 0, 0]))


def test_position_mode_reaches_the_reference() -> None:
    world, robot = make(KR5InterfaceParams(command_mode="position"))
    target = world.q_rad + np.array([0.05, -0.03, 0.02, 0.1, -0.1, 0.2])
    for _ in range(60):
        cycle(world, robot, target)
    np.testing.assert_allclose(world.q_rad, target, atol=5e-3)


def test_bad_parameters_name_the_field() -> None:
    with pytest.raises(ValueError, match="drive_gain_nm_per_a"):
        KR5InterfaceParams(drive_gain_nm_per_a=(1.0,) * 5)
    with pytest.raises(ValueError, match="command_mode"):
        KR5InterfaceParams(command_mode="torque")
    with pytest.raises(ValueError, match="latency_cycles"):
        dataclasses.replace(KR5InterfaceParams(), latency_cycles=-1)
