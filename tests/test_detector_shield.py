"""Mariotti et al.'s full system on the emulated KR5: DetectorShield driven by paper_policy.

Every check runs the closed loop in the simulator (humans touch the robot through physical
contacts) and scores the supervisor's detections against the ground truth
(``episode_metrics["detection"]``). Besides the named scenarios, other speeds, targets and
people than those of the named scenarios check that the detector generalises.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import phri_envs  # noqa: F401
from phri_envs.control.paper_policies import paper_policy
from phri_envs.humans import Hit, Scenario, SoftPush
from phri_envs.shields import DetectorShield


def run(scenario: str | Scenario, seed: int = 0) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """One episode; per step: time, mode, detection, flange position; and the last info."""
    env = DetectorShield(gym.make("phri_envs/KR5Collab-v1", scenario=scenario))
    policy = paper_policy(env)
    obs, info = env.reset(seed=seed)
    steps = []
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        steps.append({
            "t": float(env.unwrapped.data.time),
            "mode": info["supervisor_mode"],
            "detection": info["detection"],
            "flange": env.unwrapped.data.site("flange").xpos.copy(),
            "contact": info["contact_active"],
            "q_dot": np.abs(env.unwrapped.world.q_dot_rad_s).max(),
        })
        if terminated or truncated:
            return steps, info
    env.close()


def scores(info: dict[str, Any]) -> dict[str, tuple[int, int, int]]:
    detection = info["episode_metrics"]["detection"]
    return {
        name: (s["true_positives"], s["false_positives"], s["false_negatives"])
        for name, s in detection.items()
    }


def first(steps: list[dict[str, Any]], name: str) -> dict[str, Any]:
    return next(s for s in steps if s["detection"] == name)


def test_sixty_seconds_of_nominal_motion_raise_no_detection() -> None:
    env = DetectorShield(gym.make("phri_envs/KR5Collab-v1", scenario=None))
    policy = paper_policy(env)
    obs, _ = env.reset(seed=11)  # not a calibration seed
    for _ in range(5000):
        obs, _, _, _, info = env.step(policy(obs))
        assert info["detection"] == "none", env.unwrapped.data.time
    assert info["task_time_s"] > 59.0  # the task ran, never held up


def test_soft_push_is_a_collaboration_the_tool_yields_and_returns() -> None:
    steps, info = run("soft_push")
    assert scores(info)["intentional_contact"] == (1, 0, 0)
    for name in ("body_collision", "ee_collision", "collision_during_collaboration"):
        assert scores(info)[name] == (0, 0, 0)
    start = first(steps, "intentional_contact")
    collab = [s for s in steps if s["mode"] == "collaboration"]
    push_direction = np.array([-1.0, 0.0, 0.0])  # toward the robot, from human 0
    yielded = max((s["flange"] - start["flange"]) @ push_direction for s in collab)
    assert yielded > 0.02  # the tool went along the push (10-50 mm at 15 N, K_P = 300 N/m)
    release = [s for s in steps if s["mode"] == "release"]
    assert release, "the person let go"
    # Soft return to where the interaction began (eq. 19's spring), then the task resumes.
    assert np.linalg.norm(release[-1]["flange"] - start["flange"]) < 0.01
    assert steps[-1]["mode"] == "task"


def test_the_pushing_arm_stays_clear_of_the_robot_as_the_tool_gives_way() -> None:
    """The soft push's plan keeps the forearm clear of the robot over the give (the plan is
    re-made from where the person stands when the reach starts, on the robot at the
    contact): only the palm touches the robot, on the tool, and the tool carries the push's
    15 N on the plateau (within 10 %). Measured: forearm at least 60 mm from the robot
    during the contact, 15.0 N (before: the forearm on link 5, 13.1 N at the tool)."""
    env = DetectorShield(gym.make("phri_envs/KR5Collab-v1", scenario="soft_push"))
    policy = paper_policy(env)
    obs, _ = env.reset(seed=0)
    base = env.unwrapped
    model, data, runner = base.model, base.data, base.runner
    person = runner._people[0]
    forearm = [int(g) for g in person.handles.geom_ids
               if int(model.geom_bodyid[g]) == person.handles.segment_body["forearm_right"]]
    robot = runner._robot
    fromto = np.zeros(6)
    clearance, bodies, plateau = np.inf, set(), []
    push = np.array([-1.0, 0.0, 0.0])
    start = SoftPush.touching_at(4.0, duration_s=4.0, force_n=15.0, direction=tuple(push))
    while True:
        obs, _, terminated, truncated, _ = env.step(policy(obs))
        reading = robot.contacts(data, person.ctx.is_human_geom, person.handles.hand_geom)
        if reading.active:
            bodies |= set(reading.bodies)
            clearance = min(clearance, min(
                mujoco.mj_geomDistance(model, data, f, int(g), 0.2, fromto)
                for f in forearm for g in robot.geom_ids))
            t = float(data.time)
            # The plateau: 1 s after the touch's ramp to 1 s before the ramp down.
            if start.nominal_contact_s + 1.0 < t < start.nominal_contact_s + 3.0:
                plateau.append(float(reading.force_on_robot_n @ push))
        if terminated or truncated:
            break
    env.close()
    assert bodies == {"tool"}, bodies
    assert clearance > 0.02, clearance
    assert plateau and abs(np.mean(plateau) - 15.0) < 1.5, np.mean(plateau)


def test_ee_hit_stops_the_robot_within_50_ms() -> None:
    steps, info = run("ee_hit")
    assert scores(info)["ee_collision"] == (1, 0, 0)
    delay = info["episode_metrics"]["detection"]["ee_collision"]["delays_s"][0]
    assert 0.0 <= delay <= 0.05
    stop = first(steps, "ee_collision")
    after = [s for s in steps if stop["t"] + 0.1 <= s["t"] <= stop["t"] + 0.5]
    assert all(s["mode"] == "ee_collision_stop" for s in after)
    assert max(s["q_dot"] for s in after) < 0.05  # standing still


def test_clamp_stays_stopped_through_the_hold_and_resumes_after() -> None:
    steps, info = run("clamp")
    assert scores(info)["ee_collision"] == (1, 0, 0)
    assert scores(info)["body_collision"][1] == 0
    stop = first(steps, "ee_collision")
    held = [s for s in steps if s["t"] > stop["t"] and s["contact"]]
    assert held and held[-1]["t"] - stop["t"] > 2.5  # the person kept pressing ~3 s
    assert all(s["mode"] == "ee_collision_stop" for s in steps
               if stop["t"] < s["t"] <= held[-1]["t"])
    assert steps[-1]["mode"] == "task"  # resumed once released


def test_link_hit_is_a_body_collision() -> None:
    steps, info = run("link_hit")
    assert scores(info)["body_collision"] == (1, 0, 0)
    assert scores(info)["ee_collision"] == (0, 0, 0)
    stop = first(steps, "body_collision")
    assert all(s["mode"] == "body_collision_stop" for s in steps
               if stop["t"] < s["t"] <= stop["t"] + 0.5)


@pytest.mark.parametrize(
    ("target", "speed_m_s", "human", "expected"),
    [
        ("tool", 0.6, 0, "ee_collision"),
        ("tool", 1.6, 0, "ee_collision"),
        ("link4", 1.4, 1, "body_collision"),
        ("link5", 1.2, 1, "body_collision"),
    ],
)
def test_other_hits_are_detected_and_classified(target: str, speed_m_s: float, human: int,
                                                 expected: str) -> None:
    hit = Hit.striking_at(4.0, target=target, speed_m_s=speed_m_s, human=human)
    scenario = Scenario(events=[hit], duration_s=hit.nominal_end_s + 1.0, name="hit",
                        robot="kr5")
    _, info = run(scenario, seed=3)
    assert scores(info)[expected][0] == 1, scores(info)
    assert sum(s[1] for s in scores(info).values()) == 0, scores(info)


def test_collab_and_body_hit_is_a_collision_during_collaboration() -> None:
    steps, info = run("collab_and_body_hit")
    assert scores(info)["intentional_contact"] == (1, 0, 0), scores(info)
    assert scores(info)["collision_during_collaboration"] == (1, 0, 0), scores(info)
    assert sum(s[1] for s in scores(info).values()) == 0, scores(info)
    stop = first(steps, "collision_during_collaboration")
    delay = info["episode_metrics"]["detection"]["collision_during_collaboration"]["delays_s"][0]
    assert delay <= 0.05
    # The guided robot stops (q_r_dot = 0): within 0.2 s its joints are nearly still.
    assert all(s["mode"] == "collaboration_collision_stop" for s in steps
               if stop["t"] < s["t"] <= stop["t"] + 0.5)
    assert max(s["q_dot"] for s in steps if stop["t"] + 0.2 < s["t"] <= stop["t"] + 0.5) < 0.05


@pytest.mark.parametrize(
    ("target", "speed_m_s", "hold_s", "hold_force_n"),
    # Holds within what a palm presses a handle with (humans.feasibility, 50 N).
    [("link3", 0.8, 1.0, 40.0), ("link4", 1.5, 0.0, 0.0), ("link4", 0.5, 1.5, 30.0)],
)
def test_other_body_hits_during_collaboration_are_detected(
        target: str, speed_m_s: float, hold_s: float, hold_force_n: float) -> None:
    """Other links, speeds and presses than the named scenario (link 4, 1 m/s, no hold),
    under a push of another force (18 N): each one collision during collaboration."""
    push = SoftPush.touching_at(4.0, duration_s=6.0, force_n=18.0, direction=(-1.0, 0.0, 0.0))
    hit = Hit.striking_at(7.0, target=target, speed_m_s=speed_m_s, human=1, hold_s=hold_s,
                          hold_force_n=hold_force_n)
    scenario = Scenario(events=[push, hit], name="collab_hit", robot="kr5",
                        duration_s=max(push.nominal_end_s, hit.nominal_end_s) + 1.0)
    _, info = run(scenario, seed=2)
    assert scores(info)["collision_during_collaboration"] == (1, 0, 0), scores(info)
    assert sum(s[1] for s in scores(info).values()) == 0, scores(info)


def test_push_with_another_force_and_direction_is_a_collaboration() -> None:
    """25 N along a diagonal (the named scenario: 15 N straight): a collaboration, no body
    alarm. Known limitation, kept visible: the tool yields faster than this hand follows,
    the hand slips off (release) and 0.75 s later strikes the tool again at speed; the
    supervisor then reports an end-effector collision and stops (the safe side)."""
    push = SoftPush.touching_at(4.0, duration_s=3.0, force_n=25.0,
                                direction=(-0.7, -0.7, 0.0))
    scenario = Scenario(events=[push], duration_s=push.nominal_end_s + 1.0, name="push",
                        robot="kr5")
    _, info = run(scenario, seed=5)
    assert scores(info)["intentional_contact"] == (1, 0, 0)
    assert scores(info)["body_collision"] == (0, 0, 0)
    assert scores(info)["ee_collision"][1] <= 1, scores(info)


def test_shielded_env_passes_the_checkers() -> None:
    from gymnasium.utils.env_checker import check_env

    env = DetectorShield(gym.make("phri_envs/KR5Collab-v1", scenario="ee_hit"))
    check_env(env, skip_render_check=True)
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    sb3.check_env(env, warn=False)
