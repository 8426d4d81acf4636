"""Body helpers (handles, two-link arm, weld model, walking) and the adversary action map."""

from __future__ import annotations

import numpy as np
import pytest

from phri_envs.humans import AdversaryActionMap, AdversaryParams, HumanDriver, HumanHandles
from phri_envs.humans.body import SEGMENTS, SIDES, arm_pose, pin_quat
from phri_envs.humans.profiles import min_jerk
from phri_envs.robots.registry import make_world
from phri_envs.sim.world import World

# The human model's rest pose in its own frame (assets/human/human.xml, README.md), m.
REST_IN_PERSON_FRAME_M = {
    "torso": (0.0, 0.0, 1.24),
    "head": (0.01, 0.0, 1.64),
    "hand_right": (0.35, -0.195, 1.10),
    "forearm_left": (0.125, 0.195, 1.10),
    "upper_arm_right": (0.0, -0.195, 1.28),
}


@pytest.fixture(scope="module")
def kr5() -> World:
    world = make_world("kr5")
    world.reset()
    return world


def test_handles_read_the_rest_pose_welds_and_arm(kr5: World) -> None:
    for k, base_xy, yaw in ((0, (1.5, 0.0), np.pi), (1, (0.0, 1.5), -np.pi / 2)):
        h = HumanHandles.from_model(kr5.model, k)
        np.testing.assert_allclose(h.rest_base_pos_m, [*base_xy, -0.75], atol=1e-6)
        assert h.rest_base_yaw_rad == pytest.approx(yaw, abs=1e-6) or h.rest_base_yaw_rad == (
            pytest.approx(yaw + 2 * np.pi, abs=1e-6)
        )
        for seg, pos in REST_IN_PERSON_FRAME_M.items():
            np.testing.assert_allclose(h.rest_pos_in_base[seg], pos, atol=1e-9)
        assert set(h.segment_mocap) == set(SEGMENTS)
        assert h.welds["hand_right"].stiffness_n_per_m == pytest.approx(300.0)
        assert h.welds["hand_right"].damping_n_s_per_m == pytest.approx(15.0)
        assert h.welds["torso"].stiffness_n_per_m == pytest.approx(15000.0)
        arm = h.arms["right"]
        assert arm.upper_arm_m == pytest.approx(0.32)
        assert arm.forearm_m == pytest.approx(0.255)
        assert arm.reach_m == pytest.approx(0.32 + 0.255 + 0.095)
        assert arm.palm_depth_m == pytest.approx(0.02)
        assert all(kr5.model.geom(g).name.startswith(f"human{k}/") for g in h.geom_ids)
    with pytest.raises(ValueError, match=r"^human: no person 3 in this model"):
        HumanHandles.from_model(kr5.model, 3)


def test_arm_pose_reproduces_the_rest_pose_and_keeps_segment_lengths(kr5: World) -> None:
    h = HumanHandles.from_model(kr5.model, 0)
    base, yaw = h.rest_base_pos_m, h.rest_base_yaw_rad
    rng = np.random.default_rng(3)
    for side in SIDES:
        shoulder = h.shoulder_for_base(side, base, yaw)
        hand, quat = h.rest_segment_pose(f"hand_{side}", base, yaw)
        for hand_quat in (quat, None):
            pose = arm_pose(h, side, shoulder, yaw, hand, hand_quat)
            for seg, (p, q) in pose.items():
                rest_p, rest_q = h.rest_segment_pose(seg, base, yaw)
                np.testing.assert_allclose(p, rest_p, atol=2e-3)
                assert abs(abs(float(np.dot(q, rest_q))) - 1.0) < 1e-4
        arm = h.arms[side]
        for _ in range(20):
            # Reachable hand positions in front of the shoulder.
            target = shoulder + rng.uniform([-0.5, -0.3, -0.4], [-0.2, 0.3, 0.2])
            pose = arm_pose(h, side, shoulder, yaw, target)
            up_p, up_q = pose[f"upper_arm_{side}"]
            fo_p, fo_q = pose[f"forearm_{side}"]
            axis_up = pin_quat(up_q).matrix() @ np.array(arm.upper_arm_axis_rest)
            axis_fo = pin_quat(fo_q).matrix() @ np.array(arm.forearm_axis_rest)
            elbow = shoulder + arm.upper_arm_m * axis_up
            wrist = elbow + arm.forearm_m * axis_fo
            np.testing.assert_allclose(up_p, shoulder + arm.upper_arm_com_m * axis_up, atol=1e-9)
            np.testing.assert_allclose(fo_p, elbow + arm.forearm_com_m * axis_fo, atol=1e-6)
            # The hand sits on the wrist (neutral wrist: in line with the forearm).
            hand_p, hand_q = pose[f"hand_{side}"]
            wrist_from_hand = hand_p + pin_quat(hand_q).matrix() @ np.array(arm.wrist_in_hand_m)
            np.testing.assert_allclose(wrist_from_hand, wrist, atol=2e-3)
            np.testing.assert_allclose(hand_p, target, atol=1e-12)
            assert elbow[2] < shoulder[2]  # elbow down


def test_weld_tracker_predicts_mujoco_over_a_control_step(kr5: World) -> None:
    """The one-step weld model is exact for a free segment: after 12 physics steps with a
    target offset, the hand's position and velocity are what the model says."""
    model, data = kr5.model, kr5.data
    kr5.reset()
    h = HumanHandles.from_model(model, 0)
    driver = HumanDriver(h, model, 0.012)
    tracker = driver.trackers["hand_right"]
    x0 = h.segment_pos(data, "hand_right")
    v0 = h.segment_vel(data, "hand_right")
    target = x0 + np.array([0.05, -0.02, 0.03])
    data.mocap_pos[h.segment_mocap["hand_right"]] = target
    kr5.step(12)  # the springs' rest pose follows the target (World.prepare_physics)
    for axis in range(3):
        predicted = tracker.Phi @ np.array([x0[axis], v0[axis]]) + tracker.Gamma * target[axis]
        assert h.segment_pos(data, "hand_right")[axis] == pytest.approx(predicted[0], abs=1e-9)
        assert h.segment_vel(data, "hand_right")[axis] == pytest.approx(predicted[1], abs=1e-9)


def test_driver_walks_the_whole_person_together(kr5: World) -> None:
    """Walking the base 0.6 m in 1.2 s (minimum jerk, 0.94 m/s at the peak) carries every
    segment along: each one tracks its rest place on the moving base within 2 cm, and
    within 5 mm once stopped for 0.5 s."""
    model, data = kr5.model, kr5.data
    kr5.reset()
    h = HumanHandles.from_model(model, 0)
    h.place_at_rest(data)
    driver = HumanDriver(h, model, 0.012)
    driver.reset(data)
    start, yaw = h.base_pose(data)
    delta = np.array([-0.6, 0.0, 0.0])
    worst = 0.0
    for i in range(140):
        s, ds, _ = min_jerk((i + 1) * 0.012 / 1.2)
        base = start + s * delta
        driver.command(data, base, yaw, ds / 1.2 * delta)
        kr5.step(12)
        for seg in SEGMENTS:
            expected, _ = h.rest_segment_pose(seg, base, yaw)
            error = float(np.linalg.norm(h.segment_pos(data, seg) - expected))
            if i < 100:
                worst = max(worst, error)
            else:
                assert error < 5e-3, (seg, error)
    assert worst < 0.02


@pytest.mark.parametrize("robot", ["kr5", "lwr4"])
def test_adversary_hand_moves_at_the_bounded_commanded_velocity(robot: str) -> None:
    world = make_world(robot)
    world.reset()
    model, data = world.model, world.data
    dt = 0.012 if robot == "kr5" else 0.015
    amap = AdversaryActionMap(model, human=0, control_dt_s=dt)
    amap.reset(data)
    h = amap.handles
    command = np.array([0.0, 0.0, 0.25])  # raise the hand, away from the robot
    positions = []
    for _ in range(40):
        applied = amap.apply(data, command)
        np.testing.assert_allclose(applied, command)
        world.step(round(dt / 0.001))
        positions.append(h.segment_pos(data, "hand_right"))
    speed = np.diff(np.array(positions)[10:], axis=0) / dt
    np.testing.assert_allclose(speed.mean(axis=0), command, atol=0.02)
    # Too fast: the norm is bounded by the ISO 13855 hand speed.
    applied = amap.apply(data, np.array([3.0, 3.0, 0.0]))
    assert np.linalg.norm(applied) == pytest.approx(2.0)
    # The plan stays within the arm's reach from the shoulder whatever the agent asks.
    for _ in range(100):
        amap.apply(data, np.array([0.0, 2.0, 0.0]))
        world.step(round(dt / 0.001))
    shoulder = h.shoulder_for_base("right", *h.base_pose(data))
    assert np.linalg.norm(amap.hand_plan_m - shoulder) <= h.arms["right"].reach_m + 1e-9
    with pytest.raises(ValueError, match=r"^action: expected 3 finite values"):
        amap.apply(data, np.array([0.0, 0.0]))


def test_adversary_walking_is_bounded_by_the_walking_speed() -> None:
    world = make_world("kr5")
    world.reset()
    amap = AdversaryActionMap(world.model, 1, 0.012, AdversaryParams(walking=True))
    amap.reset(world.data)
    np.testing.assert_allclose(amap.action_high, [2.0, 2.0, 2.0, 1.6, 1.6])
    before = amap.handles.base_pose(world.data)[0]
    applied = amap.apply(world.data, np.array([0.0, 0.0, 0.0, 0.0, -5.0]))
    after = amap.handles.base_pose(world.data)[0]
    assert np.linalg.norm(applied[3:]) == pytest.approx(1.6)
    assert np.linalg.norm(after - before) / 0.012 == pytest.approx(1.6)
    with pytest.raises(ValueError, match=r"^hand_speed_max_m_s"):
        AdversaryParams(hand_speed_max_m_s=2.5)
    with pytest.raises(ValueError, match=r"^walk_speed_max_m_s"):
        AdversaryParams(walk_speed_max_m_s=2.0)
