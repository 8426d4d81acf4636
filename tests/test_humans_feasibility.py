"""The contact planner's rules (``phri_envs.humans.feasibility``), checked on the planner
itself (no episode run): what it refuses and why, what it serves and how, and that the
documentation states the values the code uses."""

from __future__ import annotations

import math
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

from phri_envs.humans import Block, Hit, Scenario, ScenarioRunner, SoftPush
from phri_envs.humans.behaviours import PUSH_FORCE_MAX_N, contact_request
from phri_envs.humans.body import HumanHandles
from phri_envs.humans.feasibility import (
    ARM_PUSH_FORCE_MAX_N,
    PALM_PRESS_FORCE_MAX_N,
    PUSH_NORMAL_ANGLE_MAX_RAD,
    STANCE_MIN_FROM_ROBOT_AXIS_M,
    ContactPlanner,
    InfeasibleError,
)
from phri_envs.humans.robot_view import RobotView
from phri_envs.robots.registry import make_world
from phri_envs.sim.world import World

DOCS = Path(__file__).resolve().parents[1] / "docs"


def _scene(robot: str) -> tuple[World, ContactPlanner]:
    world = make_world(robot)
    world.reset()
    for k in (0, 1):
        HumanHandles.from_model(world.model, k).place_at_rest(world.data)
    mujoco.mj_forward(world.model, world.data)
    return world, ContactPlanner(world.model, RobotView(world.model, robot))


@pytest.fixture(scope="module")
def kr5() -> tuple[World, ContactPlanner]:
    return _scene("kr5")


def test_the_documented_values_are_the_codes() -> None:
    page = (DOCS / "humans.md").read_text()
    assert f"| {ARM_PUSH_FORCE_MAX_N:g} N |" in page and PUSH_FORCE_MAX_N == 110.0
    assert f"| {PALM_PRESS_FORCE_MAX_N:g} N |" in page
    assert f"| {math.degrees(PUSH_NORMAL_ANGLE_MAX_RAD):.1f} deg |" in page
    assert f"| {STANCE_MIN_FROM_ROBOT_AXIS_M:g} m |" in page
    reach = HumanHandles.from_model(make_world("kr5").model, 0).arms["right"].reach_m
    assert f"| {reach:.2f} m" in page


def test_a_downward_push_on_the_kr5_rests_on_the_bar_end_beside_the_shaft(kr5) -> None:
    """The T handle's bar is 12 cm long with the shaft in its middle: a palm pressing down
    fits only over the bar's end, facing down, its contact normal near the vertical."""
    world, planner = kr5
    h = HumanHandles.from_model(world.model, 0)
    push = SoftPush(0.0, 2.0, 10.0, (0.0, 0.0, -1.0))
    plan = planner.plan(world.data, h, contact_request(push))
    assert abs(plan.aim_in_body_m[1]) > 0.06  # along the bar, beyond the shaft (2 cm)
    assert plan.normal_angle_rad < PUSH_NORMAL_ANGLE_MAX_RAD
    assert plan.approach_m < 0.05  # the close-in starts nearer: the sensor is above
    palm_normal = np.array(h.arms["right"].palm_normal_in_hand)  # in the hand's frame
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.array(plan.hand_quat))
    assert (R.reshape(3, 3) @ palm_normal) @ np.array([0.0, 0.0, -1.0]) > 0.99


def test_the_plan_moves_with_the_robot(kr5) -> None:
    """The aim point is held in the target's frame: turn the robot and it turns along."""
    world, planner = kr5
    h = HumanHandles.from_model(world.model, 1)
    plan = planner.plan(world.data, h, contact_request(Hit(0.0, "link4", 1.0, human=1)))
    body = world.model.body("link4").id
    world.data.qpos[0] += 0.3
    mujoco.mj_kinematics(world.model, world.data)
    aim = world.data.xpos[body] + world.data.xmat[body].reshape(3, 3) @ plan.aim_in_body_m
    world.data.qpos[0] -= 0.3
    mujoco.mj_kinematics(world.model, world.data)
    before = world.data.xpos[body] + world.data.xmat[body].reshape(3, 3) @ plan.aim_in_body_m
    # About the base axis (z through the origin): the same radius, turned by 0.3 rad.
    assert np.linalg.norm(aim[:2]) == pytest.approx(np.linalg.norm(before[:2]), abs=1e-9)
    turned = math.atan2(aim[1], aim[0]) - math.atan2(before[1], before[0])
    assert turned == pytest.approx(0.3, abs=1e-6)


def test_a_strike_without_direction_comes_from_where_it_can_and_says_so(kr5) -> None:
    """Person 0 (on the robot's +x side) at link 4, behind the wrist from there: the strike
    comes from another heading, and the plan's note says from which."""
    world, planner = kr5
    h = HumanHandles.from_model(world.model, 0)
    plan = planner.plan(world.data, h, contact_request(Hit(0.0, "link4", 1.0)))
    assert re.match(r"^struck from heading -?\d+ deg, \d+ deg round from the person's "
                    r"bearing", plan.note)
    assert abs(plan.direction[2]) < 1e-9  # horizontal, as documented
    # The same strike with the bearing's direction given is refused instead (no choice).
    request = contact_request(Hit(0.0, "link4", 1.0, direction=(-1.0, 0.0, 0.0)))
    with pytest.raises(InfeasibleError):
        planner.plan(world.data, h, request)


def test_refusals_name_the_argument_and_what_is_possible() -> None:
    world = make_world("kr5")
    world.reset()
    cases = [
        (Block(0.0, 2.0, point_m=(0.5, 0.0, 1.8)), r"^point_m: events\[0\] \(Block, human "
         r"0\): the hand cannot be put at .*out of reach.*a point within the arm's reach"),
        (Hit(0.0, "link4", 1.0, direction=(-1.0, 0.0, 0.0)),
         r"^direction: events\[0\] \(Hit, human 0\): a strike at 'link4' along .* is not "
         r"possible: .*feasible directions for 'link4' here .*; targets this direction "
         r"reaches: \["),
        (Hit(0.0, "tool", 0.5, hold_s=1.0, hold_force_n=60.0),
         r"^hold_force_n: events\[0\] \(Hit, human 0\): 60 N is more than a palm presses"),
    ]
    for event, message in cases:
        with pytest.raises(ValueError, match=message):
            ScenarioRunner(Scenario([event], event.nominal_end_s + 1.0), robot="kr5").reset(
                world.model, world.data)


def test_a_hold_is_planned_as_a_press_a_strike_as_a_strike() -> None:
    strike = contact_request(Hit(0.0, "tool", 1.8))
    hold = contact_request(Hit(0.0, "tool", 0.5, hold_s=1.0, hold_force_n=20.0))
    push = contact_request(SoftPush(0.0, 2.0, 12.0, (-1.0, 0.0, 0.0)))
    assert strike.kind == "strike" and strike.force_n == 0.0 and strike.direction is None
    # The strike's last approach: the velocity ramp plus the cruise, clear of the robot.
    assert strike.approach_m == pytest.approx(0.5 * 1.8 * Hit(0.0, "tool", 1.8).ramp_s + 0.04)
    assert hold.kind == "push" and hold.force_n == 20.0
    assert push.kind == "push" and push.force_n == 12.0 and push.target == "tool"
    assert contact_request(Block(0.0, 1.0)) is None
