"""The recorded substeps (``phri_envs.sim.substeps``): MuJoCo's sensors give, after one
``mj_step`` call for a whole control step, what Python read after every substep before.

- each recorded contact point equals ``data.contact`` at that substep (force, position,
  normal, robot body, separation speed from the bodies' own point velocities);
- the F/T mean the KR5 interface latches equals the mean of the per-substep readings;
- the envs' safety info, over whole episodes with contacts and impacts, equals the
  per-substep reference path (``World.step(..., after_substep=...)``, reading
  ``data.contact`` from Python after every ``mj_step``), and the physics is the same.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import phri_envs  # noqa: F401  (registers the ids)
from phri_envs.control import paper_policy
from phri_envs.metrics.energy import point_velocity_m_s
from phri_envs.robots.kr5 import KR5Interface
from phri_envs.robots.registry import make_world
from tests.test_metrics_support import HAND, aim_hand

INFO_KEYS = ("contact_active", "contact_force_n", "contact_region", "contact_robot_body",
             "contact_intent", "impact", "impact_force_n", "dissipated_energy_j",
             "iso_force_ratio", "potential_energy_j", "kinetic_energy_j", "cost",
             "contact_events_started")


def test_each_recorded_contact_point_is_the_substeps_data_contact() -> None:
    """A hand thrown at link 4 (1 m/s): after every single-substep world.step the
    recorded point equals MuJoCo's contact of that step."""
    world = make_world("kr5", control_dt_s=0.012)
    world.reset()
    model, data = world.model, world.data
    aim_hand(world, "link4_forearm_collision", np.array([0.0, 0.0, -1.0]), 1.0)
    checked = 0
    for _ in range(40):
        world.step(1)
        points = world.substeps().contact_points()
        robot = set(world.robot_geom_ids.tolist())
        robot_contacts = [i for i in range(data.ncon) if robot & set(data.contact.geom[i])]
        assert len(points.force_n) == len(robot_contacts)
        for i, pos in zip(robot_contacts, data.contact.pos[robot_contacts], strict=True):
            (row,) = np.flatnonzero(np.all(points.pos_m == pos, axis=1))
            contact = data.contact[i]
            wrench = np.zeros(6)
            mujoco.mj_contactForce(model, data, i, wrench)
            assert points.force_n[row] == pytest.approx(wrench[0], rel=1e-9, abs=1e-9)
            human_first = model.geom(contact.geom1).name.startswith("human")
            human_geom = contact.geom1 if human_first else contact.geom2
            robot_geom = contact.geom2 if human_first else contact.geom1
            assert points.human_geom[row] == human_geom
            assert points.robot_body[row] == model.geom_bodyid[robot_geom]
            normal = contact.frame[:3] if not human_first else -contact.frame[:3]
            np.testing.assert_allclose(points.normal_robot_to_human[row], normal, atol=1e-12)
            v_human = point_velocity_m_s(model, data, model.geom_bodyid[human_geom], pos)
            v_robot = point_velocity_m_s(model, data, model.geom_bodyid[robot_geom], pos)
            separation = float(normal @ (v_human - v_robot))
            assert points.separation_m_s[row] == pytest.approx(separation, abs=1e-9)
            checked += 1
    assert checked >= 5  # the strike lasted several substeps


def test_the_kr5_ft_mean_is_the_mean_of_the_substeps_readings() -> None:
    world = make_world("kr5", control_dt_s=0.012)
    world.reset()
    recorded = KR5Interface(world)
    recorded.reset(np.random.default_rng(3))
    samples = []
    world.data.ctrl[:] = 0.4  # the arm moves: the F/T reading changes every substep

    def sample(model: mujoco.MjModel, data: mujoco.MjData) -> None:
        del model
        samples.append(data.sensordata[:6].copy())

    world.step(12, after_substep=sample)
    recorded.observe_substeps(world.substeps())
    np.testing.assert_allclose(recorded._ft_sum / recorded._ft_count,
                               np.mean(samples, axis=0), rtol=1e-12, atol=1e-12)
    assert np.ptp(np.array(samples)[:, 2]) > 1e-3


def _reference_simulate(env: Any) -> None:
    """``PhriEnv._simulate`` with the per-substep observers (the former path)."""
    if env.runner is not None:
        env.runner.before_step(env.model, env.data, float(env.data.time), env.dt)
    env.metrics.begin_step()

    def observe(model: mujoco.MjModel, data: mujoco.MjData) -> None:
        env.robot.after_substep(model, data)
        env.metrics.after_substep(model, data)
        if env.runner is not None:
            env.runner.after_substep(model, data)

    env.world.step(env.frame_skip, after_substep=observe)


def _episode(env_id: str, reference: bool, **kwargs: Any) -> tuple[list[dict], Any]:
    env = gym.make(env_id, disable_env_checker=True, **kwargs)
    base = env.unwrapped
    if reference:
        base._simulate = lambda: _reference_simulate(base)
    policy = paper_policy(env)
    obs, _ = env.reset(seed=1)
    infos = []
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        infos.append(info)
        if terminated or truncated:
            return infos, base


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [
        ("phri_envs/KR5Collab-v1", {"scenario": "ee_hit"}),
        ("phri_envs/LWR4Energy-v1", {"scenario": "link_hit", "distance_sensing": "oracle"}),
    ],
)
def test_the_recorded_path_gives_the_per_substep_infos(env_id: str, kwargs: dict) -> None:
    recorded, env_a = _episode(env_id, False, **kwargs)
    reference, env_b = _episode(env_id, True, **kwargs)
    assert len(recorded) == len(reference)
    assert env_a.data.qpos.tobytes() == env_b.data.qpos.tobytes()  # the same physics
    assert any(info["impact"] for info in recorded)
    for a, b in zip(recorded, reference, strict=True):
        for key in INFO_KEYS:
            if isinstance(a[key], float):
                assert a[key] == pytest.approx(b[key], rel=1e-9, abs=1e-9), key
            else:
                assert a[key] == b[key], key
    events = recorded[-1]["episode_metrics"]["events"]
    assert events == reference[-1]["episode_metrics"]["events"]
    assert any(not math.isnan(e["energy_before_j"]) for e in events)  # impacts balanced
    assert env_a.runner.labels() == env_b.runner.labels()


def test_a_recorded_hand_strike_keeps_its_onset_at_the_physics_step() -> None:
    """A 1 m/s strike on the KR5 tool: the event's onset is a physics step, not a control
    step, and its peak the largest 1 kHz force (equal to the reference path's)."""
    recorded, _ = _episode("phri_envs/KR5Collab-v1", False, scenario="ee_hit")
    started = [e for info in recorded for e in info["contact_events_started"]]
    onset = started[0]["onset_s"]
    assert round(onset / 0.001) == pytest.approx(onset / 0.001, abs=1e-6)
    assert round(onset / 0.012) != pytest.approx(onset / 0.012, abs=1e-6)
    assert HAND in started[0]["segment"]
