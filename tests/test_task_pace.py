"""The KR5 task slower, held still or on a random path (``phri_envs.control.task_pace``)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import phri_envs  # noqa: F401
from phri_envs.control.task_pace import RANDOM_TASK_BOX_M, PacedTaskPolicy, random_task_path


def drive(env: gym.Env, policy: PacedTaskPolicy, seconds: float) -> list[dict[str, object]]:
    obs, _ = env.reset(seed=4)
    policy.reset()
    u = env.unwrapped
    out = []
    for _ in range(round(seconds / u.dt)):
        obs, *_ = env.step(policy(obs))
        out.append({"flange": u.data.site("flange").xpos.copy(),
                    "target": policy.path.sample(policy.clock_s)[0],
                    "clock": policy.clock_s, "q": u.data.qpos[:6].copy()})
    return out


def test_pace_zero_holds_the_robot_still() -> None:
    env = gym.make("phri_envs/KR5Collab-v1", scenario=None)
    steps = drive(env, PacedTaskPolicy(env, pace=0.0), 2.0)
    assert np.ptp([s["q"] for s in steps], axis=0).max() < 1e-4  # rad, servo-held


def test_a_slower_pace_runs_the_path_slower_and_tracks_it() -> None:
    env = gym.make("phri_envs/KR5Collab-v1", scenario=None)
    dt = env.unwrapped.dt
    steps = drive(env, PacedTaskPolicy(env, pace=0.3), 10.0)
    # The clock runs from the first command the robot takes (the restart blend starts at 0).
    assert steps[-1]["clock"] == pytest.approx(0.3 * (len(steps) - 2) * dt, abs=1e-9)
    errors = [np.linalg.norm(s["flange"] - s["target"]) for s in steps[60:]]
    assert max(errors) < 0.004
    flange = np.array([s["flange"] for s in steps])
    speed = np.linalg.norm(np.diff(flange, axis=0), axis=1) / dt
    # The task's 0.25 m/s peak, scaled by the pace (10 % for the one-cycle lag).
    assert 0.8 * 0.3 * 0.25 < speed.max() < 1.1 * 0.3 * 0.25


def test_a_random_task_stays_in_its_box_and_is_tracked() -> None:
    env = gym.make("phri_envs/KR5Collab-v1", scenario=None)
    env.reset(seed=0)
    home = env.unwrapped.data.site("flange").xpos.copy()
    path = random_task_path(np.random.default_rng(7), home)
    points = np.asarray(path.points)
    np.testing.assert_array_equal(points[0], home)
    low, high = (np.asarray(b) for b in RANDOM_TASK_BOX_M)
    assert np.all(points[1:] - home >= low) and np.all(points[1:] - home <= high)
    steps = drive(env, PacedTaskPolicy(env, pace=1.0, path=path), path.period_s)
    errors = [np.linalg.norm(s["flange"] - s["target"]) for s in steps[60:]]
    assert max(errors) < 0.006


def test_the_clock_waits_while_another_controller_drives() -> None:
    env = gym.make("phri_envs/KR5Collab-v1", scenario=None)
    policy = PacedTaskPolicy(env, pace=1.0)
    obs, _ = env.reset(seed=0)
    for _ in range(50):
        obs, *_ = env.step(policy(obs))
    policy(obs)  # the robot took the last command: the clock runs this cycle
    clock = policy.clock_s
    obs, *_ = env.step(np.zeros(6, dtype=np.float32))
    for _ in range(20):  # a shield sends zero instead
        policy(obs)
        obs, *_ = env.step(np.zeros(6, dtype=np.float32))
    assert policy.clock_s == clock
    for _ in range(5):  # the shield lets go: the clock runs again
        obs, *_ = env.step(policy(obs))
    assert policy.clock_s > clock


@pytest.mark.parametrize("pace", [-0.1, 1.5, True, "fast"])
def test_bad_pace_is_refused(pace: object) -> None:
    env = gym.make("phri_envs/KR5Collab-v1", scenario=None)
    with pytest.raises(ValueError, match="pace"):
        PacedTaskPolicy(env, pace=pace)  # type: ignore[arg-type]
