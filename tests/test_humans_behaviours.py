"""Scripted humans on the simulator: SoftPush holds its force, Hit lands at its speed, Approach
stops where asked. The robots are driven here (``test_humans_support.Rig``) and every force
is measured with ``mj_contactForce`` independently of ``phri_envs.humans``."""

from __future__ import annotations

import numpy as np
import pytest

from phri_envs.humans import Approach, Hit, SoftPush
from phri_envs.humans.behaviours import HOLD_RAMP_S, WALK_SPEED_MAX_M_S
from phri_envs.humans.feasibility import PUSH_NORMAL_ANGLE_MAX_RAD
from phri_envs.humans.profiles import plateau
from tests.test_humans_support import Rig, kr5_tool_velocity

FORCE_TOLERANCE = 0.15  # the requirement on the push's steady phase
SPEED_TOLERANCE = 0.10  # the requirement on the hit's speed at contact onset
STOP_TOLERANCE_M = 0.03  # the requirement on Approach


def _steady_window(rig: Rig, push: SoftPush, human: int = 0) -> tuple[float, float]:
    """The push's steady phase: after the ramp up, before the ramp down (from the touch
    the label reports), with a 0.1 s margin on each side."""
    label = rig.runner.labels()[0]
    assert label.contact_start_s is not None
    t0 = label.contact_start_s + push.ramp_s + 0.1
    t1 = label.contact_start_s + push.duration_s - push.ramp_s - 0.1
    assert t1 - t0 > 1.0
    return t0, t1


def _push_rig(robot: str, direction: tuple[float, float, float], command=None) -> tuple:
    push = SoftPush(
        t_start_s=0.0,
        duration_s=3.5,
        force_n=15.0,
        direction=direction,
        walk_s=1.0,
        reach_s=0.8,
        return_to_rest=False,
    )
    rig = Rig(robot, [push], command=command).run()
    return rig, push


def _assert_push(rig: Rig, push: SoftPush, max_perp_ratio: float) -> dict[str, float]:
    d = np.array(push.direction)
    t0, t1 = _steady_window(rig, push)
    t = rig.times()
    f = rig.forces(0)
    sel = (t > t0) & (t < t1)
    along = f[sel] @ d
    perp = np.linalg.norm(f[sel] - np.outer(along, d), axis=1)
    error = np.abs(along - push.force_n) / push.force_n
    assert error.max() < FORCE_TOLERANCE, (along.min(), along.max())
    assert np.all(rig.active(0)[sel])
    assert perp.max() < max_perp_ratio * push.force_n, perp.max()
    # It lets go: no contact once the hand has withdrawn.
    label = rig.runner.labels()[0]
    assert label.finished and label.contact_end_s is not None
    assert not rig.active(0)[t > label.contact_end_s + 0.05].any()
    assert label.contact_end_s < label.contact_start_s + push.duration_s + 0.2
    return {"max_error": float(error.max()), "max_perp_n": float(perp.max())}


@pytest.mark.parametrize(
    ("robot", "direction"),
    [
        ("kr5", (-1.0, 0.0, 0.0)),
        ("kr5", (-1.0, 0.0, 0.3)),  # across the T handle's bar, tilted up
        ("lwr4", (-1.0, 0.0, 0.0)),
        ("lwr4", (-1.0, 0.4, 0.0)),  # across the tool's cylinder, turned
    ],
)
def test_soft_push_holds_its_force_on_a_still_robot(robot, direction) -> None:
    """Robot still (KR5: zero velocity references; LWR4: gravity compensation and a soft
    joint PD, so the arm gives a few centimetres under the push). Directions lie across the
    tool's bar or cylinder: pushed along a bar's axis, the palm creeps along it (MuJoCo's
    soft friction) and the force turns to the bar's normal, keeping its share along the
    push."""
    rig, push = _push_rig(robot, direction)
    measured = _assert_push(rig, push, max_perp_ratio=0.3)
    assert measured["max_error"] < 0.05  # in practice far better than the 15 % asked
    label = rig.runner.labels()[0]
    assert label.robot_bodies == ("tool",)
    assert label.intent == "intentional" and label.contact_class == "intentional_contact"


def test_soft_push_follows_a_kr5_turning_about_joint_1() -> None:
    """Joint 1 turns at 0.15 rad/s for 1.5 s of the steady phase: the tool's handle sweeps
    sideways past the palm and the hand goes with it. The handle (a bar) turns with the
    tool, so its surface normal, hence the contact force, turns away from the push by up
    to the 0.225 rad turned: the force across the push is bounded by tan(0.225) of it."""
    start = {}

    def turn(rig: Rig, t: float) -> np.ndarray:
        label = rig.runner.labels()[0]
        qdot = np.zeros(6)
        if label.contact_start_s is not None:
            start.setdefault("t", label.contact_start_s + 1.0)
            if start["t"] <= t < start["t"] + 1.5:
                qdot[0] = 0.15
        return qdot

    rig, push = _push_rig("kr5", (-1.0, 0.0, 0.0), command=turn)
    moved = np.linalg.norm(rig.world.q_rad - rig.q0)
    assert moved > 0.2  # the robot did turn
    _assert_push(rig, push, max_perp_ratio=np.tan(0.225) + 0.1)


def test_soft_push_follows_a_yielding_kr5() -> None:
    """The robot yields along the push (an admittance would), its tool reaching 5 cm/s
    with smooth 0.3 s ramps, for 1.5 s: the hand follows it and keeps the force."""
    start = {}

    def yield_(rig: Rig, t: float) -> np.ndarray:
        label = rig.runner.labels()[0]
        if label.contact_start_s is None:
            return np.zeros(6)
        start.setdefault("t", label.contact_start_s + 1.0)
        speed = 0.05 * plateau(t - start["t"], 1.5, 0.3)
        return kr5_tool_velocity(rig, np.array([-speed, 0.0, 0.0]))

    rig, push = _push_rig("kr5", (-1.0, 0.0, 0.0), command=yield_)
    tool_before = rig.pin.frame_pose(rig.q0, "tool_handle")[0]
    tool_after = rig.data.site("tool_handle").xpos
    assert tool_before[0] - tool_after[0] > 0.05  # the tool gave 6 cm along the push
    # Across the push the palm's lateral hold rides the moving, turning handle: the force
    # across it stays within feasibility's normal-angle bound.
    _assert_push(rig, push, max_perp_ratio=np.tan(PUSH_NORMAL_ANGLE_MAX_RAD) + 0.1)


HIT_CASES = [
    # robot, target, speed, human, joint-1 speed of the robot (rad/s)
    ("kr5", "tool", 1.0, 0, 0.0),
    ("kr5", "tool", 2.0, 0, 0.0),
    ("kr5", "tool", 0.3, 0, 0.0),
    ("kr5", "link4", 0.6, 1, 0.0),
    ("kr5", "link4", 1.5, 1, 0.0),
    ("kr5", "tool", 1.0, 0, 0.3),
    ("kr5", "link4", 1.0, 1, -0.2),
    ("lwr4", "tool", 1.5, 0, 0.0),
    ("lwr4", "link4", 0.8, 1, 0.0),
]


@pytest.mark.parametrize(("robot", "target", "speed", "human", "omega"), HIT_CASES)
def test_hit_lands_at_its_speed_on_its_target(robot, target, speed, human, omega) -> None:
    def turn(rig: Rig, t: float) -> np.ndarray | None:
        if robot != "kr5":
            return None
        qdot = np.zeros(6)
        qdot[0] = omega if t > 1.0 else 0.0
        return qdot

    hit = Hit(t_start_s=0.0, target=target, speed_m_s=speed, human=human, walk_s=1.0, reach_s=0.8)
    rig = Rig(robot, [hit], command=turn).run(hit.nominal_end_s + 0.5)
    if omega:
        assert np.linalg.norm(rig.world.q_dot_rad_s) > 0.5 * abs(omega)  # still moving
    i = rig.first_contact(human)
    label = rig.runner.labels()[0]
    direction = np.array(label.direction)
    onset_speed = float(rig.samples[i - 1].hand_vel_m_s[human] @ direction)
    assert abs(onset_speed - speed) / speed < SPEED_TOLERANCE, onset_speed
    assert rig.samples[i].bodies[human] == {target}
    assert label.kind == "hit" and label.intent == "accidental"
    assert label.contact_start_s == pytest.approx(rig.samples[i].t_s, abs=rig.dt_s + 1e-9)
    # An impulsive hit: the hand is off again within 0.1 s and does not come back.
    on = rig.active(human)
    t = rig.times()
    assert not on[(t > t[i] + 0.1)].any()


def test_hit_with_hold_stays_pressed_for_hold_s() -> None:
    hold = Hit(
        t_start_s=0.0,
        target="tool",
        speed_m_s=0.6,
        hold_s=2.0,
        hold_force_n=20.0,
        walk_s=1.0,
        reach_s=0.8,
    )
    rig = Rig("kr5", [hold]).run()
    i = rig.first_contact(0)
    t, on, f = rig.times(), rig.active(0), rig.forces(0)
    t_c = t[i]
    pressed = (t > t_c + 0.3) & (t < t_c + hold.hold_s - 0.1)
    assert on[pressed].mean() > 0.95
    steady = (t > t_c + HOLD_RAMP_S + 0.3) & (t < t_c + hold.hold_s - HOLD_RAMP_S - 0.1)
    along = f[steady] @ np.array(rig.runner.labels()[0].direction)
    assert abs(np.mean(along) - 20.0) < 0.15 * 20.0
    label = rig.runner.labels()[0]
    assert label.contact_end_s - label.contact_start_s == pytest.approx(hold.hold_s, abs=0.15)
    assert not on[t > t_c + hold.hold_s + 0.2].any()


@pytest.mark.parametrize(
    ("robot", "speed", "stop", "human"),
    [("kr5", 1.6, 0.3, 0), ("kr5", 0.8, 0.15, 1), ("lwr4", 1.6, 0.5, 0)],
)
def test_approach_stops_at_the_distance_never_faster_than_asked(robot, speed, stop, human):
    walk = Approach(t_start_s=0.2, speed_m_s=speed, stop_distance_m=stop, human=human)
    rig = Rig(robot, [walk], duration_s=6.0).run()
    assert abs(rig.distance_m(human) - stop) < STOP_TOLERANCE_M
    times = np.array([t for t, _ in rig.base_log])
    bases = np.array([b[human] for _, b in rig.base_log])
    speeds = np.linalg.norm(np.diff(bases, axis=0), axis=1) / np.diff(times)
    assert speeds.max() <= min(speed, WALK_SPEED_MAX_M_S) + 1e-9
    assert speeds.max() > 0.3 * speed  # it walked
    label = rig.runner.labels()[0]
    assert label.finished and label.contact_start_s is None
    assert label.kind == "approach" and label.intent == "none"
    # Standing still at the end.
    assert speeds[-20:].max() < 1e-9
