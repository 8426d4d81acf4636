"""Strikes land where aimed: over a representative grid of (robot, person, target, speed)
that feasibility accepts, the robot running its task under its paper controller and each
seed moving the strike through the task's cycle, the first contact is on the target body
in at least 95 % of the strikes (the full grid is the ``behaviours`` bench suite); a strike
that misses is labelled so and counted in ``episode_metrics``."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from baselines.suite_behaviours import AIM_TARGET, strike_job
from phri_envs.humans import Hit, Scenario
from tests.test_humans_support import Rig

AIM_GRID = [
    # robot, human, target, speed (m/s)
    ("kr5", 0, "tool", 1.0),
    ("kr5", 0, "link5", 1.5),
    ("kr5", 1, "link4", 1.0),
    ("kr5", 1, "link3", 0.5),
    ("lwr4", 0, "tool", 1.0),
    ("lwr4", 1, "link4", 0.8),
]
SEEDS = (0, 1, 2, 3)


def test_strikes_land_on_their_target() -> None:
    rows = [strike_job({"robot": robot, "human": human, "target": target, "speed_m_s": speed,
                        "direction": None, "seed": seed})
            for robot, human, target, speed in AIM_GRID for seed in SEEDS]
    assert all(r["status"] == "served" for r in rows), [r["note"] for r in rows]
    on_target = [r["on_target"] == 1.0 for r in rows]
    assert np.mean(on_target) >= AIM_TARGET, [
        (r["robot"], r["human"], r["target"], r["seed"], r["first_bodies"])
        for r, ok in zip(rows, on_target, strict=True) if not ok]


def test_a_strike_that_misses_is_labelled_and_counted() -> None:
    """The KR5 pitches its wrist (joint 5 at 2.5 rad/s) as a strike at the tool starts: the
    wrist (link 5) comes into the hand's path and takes the first contact; the label says
    the strike missed and the runner's count has it. Unperturbed, it lands on the tool."""
    hit = Hit(t_start_s=0.0, target="tool", speed_m_s=0.6, walk_s=1.0, reach_s=0.8,
              return_to_rest=False)

    def pitch(rig: Rig, t: float) -> np.ndarray:
        qdot = np.zeros(6)
        runtime = rig.runner._people[0].current
        if runtime is not None and runtime.phase == "contact":
            qdot[4] = 2.5
        return qdot

    rig = Rig("kr5", [hit], command=pitch).run()
    (label,) = rig.runner.labels()
    assert label.finished and label.missed_target is True
    assert rig.runner._records[0].first_contact_bodies == {"link5"}
    assert label.contact_class == "body_collision"  # classed by where it landed
    assert rig.runner.behaviour_summary() == {"behaviours_missed_target": 1,
                                              "behaviours_without_contact": 0}
    rig = Rig("kr5", [hit]).run()
    (label,) = rig.runner.labels()
    assert label.missed_target is False and label.robot_bodies == ("tool",)
    assert rig.runner.behaviour_summary()["behaviours_missed_target"] == 0


@pytest.mark.parametrize("env_id", ["phri_envs/KR5Collab-v1", "phri_envs/LWR4Energy-v1"])
def test_episode_metrics_count_missed_targets(env_id: str) -> None:
    """``episode_metrics`` carries the runner's counts (0 here: the hit lands)."""
    hit = Hit.striking_at(3.0, target="tool", speed_m_s=0.8, walk_s=1.0, reach_s=0.8)
    env = gym.make(env_id, scenario=Scenario([hit], duration_s=hit.nominal_end_s + 0.5))
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    while True:
        *_, truncated, info = env.step(zero)
        if truncated:
            break
    metrics = info["episode_metrics"]
    assert metrics["behaviours_missed_target"] == 0
    assert metrics["behaviours_without_contact"] == 0
    label = env.unwrapped.runner.labels()[0]
    assert label.contact_start_s is not None and label.missed_target is False
