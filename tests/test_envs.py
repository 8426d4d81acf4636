"""Generic checks over the registry: Gymnasium's and SB3's checkers, seeding, bad input."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import phri_envs


@pytest.fixture(params=phri_envs.ENV_IDS)
def env_id(request: pytest.FixtureRequest) -> str:
    return str(request.param)


def test_registry_lists_the_four_design_ids() -> None:
    assert set(phri_envs.ENV_IDS) == {
        "phri_envs/KR5Collab-v1",
        "phri_envs/LWR4Energy-v1",
        "phri_envs/KR5HumanAdversary-v1",
        "phri_envs/LWR4HumanAdversary-v1",
    }
    for env_id in phri_envs.ENV_IDS:
        assert env_id in gym.registry


def test_gymnasium_check_env(env_id: str) -> None:
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_stable_baselines3_check_env(env_id: str) -> None:
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(env_id)
    sb3_checker.check_env(env.unwrapped, warn=False)
    env.close()


def test_same_seed_same_rollout_bit_for_bit(env_id: str) -> None:
    def rollout() -> list[np.ndarray]:
        env = gym.make(env_id)
        env.action_space.seed(7)
        obs, _ = env.reset(seed=3)
        frames = [np.concatenate([np.ravel(v) for v in obs.values()])]
        for _ in range(40):
            obs, reward, *_ = env.step(env.action_space.sample())
            frames.append(np.concatenate([np.ravel(v) for v in obs.values()] + [[reward]]))
        env.close()
        return frames

    first, second = rollout(), rollout()
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)


def test_dt_is_the_control_period() -> None:
    assert gym.make("phri_envs/KR5Collab-v1").unwrapped.dt == pytest.approx(0.012)
    assert gym.make("phri_envs/LWR4Energy-v1").unwrapped.dt == pytest.approx(0.015)
    assert gym.make("phri_envs/LWR4Energy-v1", control_dt_s=0.001).unwrapped.dt == 0.001


def test_bad_arguments_fail_at_make_naming_the_argument() -> None:
    with pytest.raises(ValueError, match="control_dt_s"):
        gym.make("phri_envs/KR5Collab-v1", control_dt_s=0.0125)
    with pytest.raises(ValueError, match="objective"):
        gym.make("phri_envs/KR5HumanAdversary-v1", objective="win")
    with pytest.raises(ValueError, match="render_mode"):
        gym.make("phri_envs/LWR4Energy-v1", render_mode="ascii")


def test_bad_actions_raise(env_id: str) -> None:
    env = gym.make(env_id)
    env.reset(seed=0)
    n = env.action_space.shape[0]
    with pytest.raises(ValueError, match="action"):
        env.step(np.full(n, np.nan))
    with pytest.raises(ValueError, match="action"):
        env.step(np.zeros(n + 1))
    env.close()


def test_kr5_velocity_reference_moves_the_joint() -> None:
    """A constant 0.2 rad/s reference on joint 1 for 0.6 s turns it by about 0.12 rad."""
    env = gym.make("phri_envs/KR5Collab-v1")
    obs, _ = env.reset(seed=0)
    q0 = obs["q_rad"].copy()
    action = np.zeros(6, dtype=np.float32)
    action[0] = 0.2
    for _ in range(50):
        obs, *_ = env.step(action)
    assert obs["q_rad"][0] - q0[0] == pytest.approx(0.2 * 50 * 0.012, abs=0.01)
    np.testing.assert_allclose(obs["q_rad"][1:], q0[1:], atol=5e-3)


def test_adversary_hand_follows_its_velocity_command() -> None:
    """0.5 m/s toward the robot for 0.24 s moves the hand about 0.12 m (within the arm's
    reach; the weld's lag is made up once the command stops)."""
    env = gym.make("phri_envs/KR5HumanAdversary-v1")
    obs, _ = env.reset(seed=0)
    start = obs["hand_pos_m"].copy()
    for _ in range(20):
        obs, *_ = env.step(np.array([-0.5, 0.0, 0.0], dtype=np.float32))
    for _ in range(40):
        obs, *_ = env.step(np.zeros(3, dtype=np.float32))
    moved = obs["hand_pos_m"] - start
    assert moved[0] == pytest.approx(-0.12, abs=0.012)
    assert abs(moved[1]) < 0.02 and abs(moved[2]) < 0.02
