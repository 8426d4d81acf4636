"""The LWR4 paper policy (task QP) and EnergyShield on LWR4Energy-v1."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import phri_envs  # noqa: F401
from phri_envs.control.paper_policies import paper_policy
from phri_envs.shields import EnergyShield


def test_paper_policy_tracks_the_a_b_shuttle() -> None:
    env = gym.make("phri_envs/LWR4Energy-v1", scenario=None, distance_sensing="oracle")
    policy = paper_policy(env)
    obs, _ = env.reset(seed=0)
    errors, speeds = [], []
    for _ in range(600):  # 9 s: lead-in, then A-B-A at up to 1.5 m/s
        obs, reward, *_ = env.step(policy(obs))
        errors.append(-reward)
        speeds.append(np.linalg.norm(obs["task_target_vel_m_s"]))
    assert max(speeds) > 1.4
    assert np.mean(errors) < 0.01 and max(errors) < 0.03


def run_paper(shielded: bool) -> dict:
    env = gym.make("phri_envs/LWR4Energy-v1", scenario="paper", distance_sensing="oracle")
    if shielded:
        env = EnergyShield(env)
    policy = paper_policy(env)
    obs, info = env.reset(seed=0)
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        # A hand entering the path can make the QP infeasible for a step: it brakes then.
        assert info.get("shield_qp_status", "optimal") in ("optimal", "infeasible_braking")
        if terminated or truncated:
            return info["episode_metrics"]


def test_shield_lowers_the_energy_dissipated_at_impact() -> None:
    """The paper scenario (a person blocks the middle of the A-B path), oracle distance:
    without the energy constraints the robot strikes the person (measured: 2.8 J kinetic
    energy toward them, 1.34 J dissipated, 265 N); with them 0.06 J and 47 N. The paper:
    2.8 J, 2 J, and 0.02 J with the constraints. Issue 6: at least ten times less."""
    free = run_paper(shielded=False)
    shielded = run_paper(shielded=True)
    assert free["n_contact_events"] >= 1 and free["peak_dissipated_energy_j"] > 0.5
    assert shielded["peak_dissipated_energy_j"] <= 0.1 * free["peak_dissipated_energy_j"]
    assert shielded["peak_impact_force_n"] < 0.5 * free["peak_impact_force_n"]


def test_shielded_env_passes_the_checkers() -> None:
    from gymnasium.utils.env_checker import check_env

    env = EnergyShield(gym.make("phri_envs/LWR4Energy-v1", scenario="approach",
                                distance_sensing="oracle"))
    check_env(env, skip_render_check=True)
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    sb3.check_env(env, warn=False)


def test_the_paper_scenario_blocks_the_middle_of_the_envs_path() -> None:
    from phri_envs.humans.scenarios import LWR4_PATH_MIDPOINT_M

    env = gym.make("phri_envs/LWR4Energy-v1", scenario=None)
    path = env.unwrapped.task_path
    midpoint = 0.5 * (np.asarray(path.points[0]) + np.asarray(path.points[1]))
    np.testing.assert_allclose(midpoint, LWR4_PATH_MIDPOINT_M, atol=1e-3)


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="distance_sensing"):
        gym.make("phri_envs/LWR4Energy-v1", distance_sensing="lidar")
    with pytest.raises(ValueError, match="LWR4"):
        EnergyShield(gym.make("phri_envs/KR5Collab-v1", scenario=None))
    env = EnergyShield(gym.make("phri_envs/LWR4Energy-v1", scenario=None))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.full(7, np.nan))


def test_non_finite_distance_frames_hold_the_last_reading() -> None:
    """A dropped distance frame (NaN) neither raises nor reads as "nobody sensed": the
    shield holds the last finite reading and says so."""

    class DropDistance(gym.ObservationWrapper):
        def __init__(self, env: gym.Env) -> None:
            super().__init__(env)
            self.k = 0

        def observation(self, obs):  # type: ignore[no-untyped-def]
            self.k += 1
            if 20 <= self.k < 30:
                obs = dict(obs)
                obs["human_distance_m"] = np.array([np.nan], dtype=np.float32)
                obs["human_direction"] = np.full(3, np.nan, dtype=np.float32)
            return obs

    inner = gym.make("phri_envs/LWR4Energy-v1", scenario="paper", distance_sensing="oracle")
    env = EnergyShield(DropDistance(inner))
    policy = paper_policy(env)
    obs, _ = env.reset(seed=0)
    held = []
    for _ in range(40):
        obs, _, _, _, info = env.step(policy(obs))
        held.append(info["sensing_held"])
        assert np.isfinite(info["kinetic_energy_limit_j"])  # a human is still sensed
    assert held[19:29] == [True] * 10 and not any(held[:19]) and not any(held[29:])


@pytest.mark.parametrize("who", ["shield", "policy"])
def test_the_sensed_point_reaches_the_qp_through_the_observation(who: str) -> None:
    """``human_point_m`` (with ``human_point_valid``) is what EnergyShield and
    ``LWR4PaperPolicy(energy_constraints=True)`` hand the QP as the nearest human point (so
    C of eq. (2) is the tool point nearest it, not the flange); its info copy agrees."""
    from phri_envs.control.paper_policies import LWR4PaperPolicy

    env = gym.make("phri_envs/LWR4Energy-v1", scenario="approach", distance_sensing="depth")
    base = env.unwrapped
    if who == "shield":
        env = EnergyShield(env)
        policy = paper_policy(env)
        qp = env.qp
    else:
        policy = LWR4PaperPolicy(base.dt, base.action_space.low, base.action_space.high,
                                 energy_constraints=True)
        qp = policy.qp
    seen: list = []
    original = qp.solve

    def solve(*args, **kwargs):  # type: ignore[no-untyped-def]
        seen.append(kwargs.get("human"))
        return original(*args, **kwargs)

    qp.solve = solve  # type: ignore[method-assign]
    obs, info = env.reset(seed=0)
    sensed = 0
    for _ in range(400):  # the person walks up within 6 s
        before = obs
        obs, _, _, _, info = env.step(policy(before))
        human = seen[-1]
        if before["human_point_valid"][0] == 1.0:
            sensed += 1
            assert human is not None and human.point_m is not None
            np.testing.assert_array_equal(human.point_m, before["human_point_m"])
        else:
            np.testing.assert_array_equal(before["human_point_m"], 0.0)
            assert human is None or human.point_m is None
        if info["sensed_human_point_m"] is None:
            assert obs["human_point_valid"][0] == 0.0
        else:
            np.testing.assert_allclose(obs["human_point_m"], info["sensed_human_point_m"],
                                       atol=1e-5)
    assert sensed > 50
