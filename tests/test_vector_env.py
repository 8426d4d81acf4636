"""The vector entry point of every id (``phri_envs.envs.vector``): Gymnasium's vector API
(spaces, seeding, autoreset modes, ``info`` as arrays with ``_key`` masks), checker-style
properties, and each sub-env equal, bit for bit, to the single env of the same seed while
their physics runs batched on ``mujoco.batch``, in this process or sharded over worker
processes (``num_workers``)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import phri_envs
from phri_envs.control import paper_policy
from phri_envs.shields import DetectorShield, EnergyShield

MODE = "vector_entry_point"
INFO_FLOATS = ("contact_force_n", "impact_force_n", "dissipated_energy_j", "kinetic_energy_j",
               "iso_force_ratio", "human_distance_m", "cost")


def _obs_i(obs: Any, i: int) -> Any:
    return {k: v[i] for k, v in obs.items()} if isinstance(obs, dict) else obs[i]


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    return np.asarray(a).tobytes() == np.asarray(b).tobytes()


@pytest.mark.parametrize("env_id", phri_envs.ENV_IDS)
def test_make_vec_gives_batched_spaces_and_checked_steps(env_id: str) -> None:
    envs = gym.make_vec(env_id, num_envs=2, vectorization_mode=MODE, num_threads=1)
    single = gym.make(env_id, disable_env_checker=True)
    try:
        assert envs.num_envs == 2
        assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
        assert envs.single_observation_space == single.observation_space
        assert envs.single_action_space == single.action_space
        obs, info = envs.reset(seed=3)
        assert obs in envs.observation_space
        again, _ = envs.reset(seed=3)
        assert _equal(obs, again)  # seeded resets repeat
        envs.action_space.seed(0)
        for _ in range(3):
            obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
            assert obs in envs.observation_space
            assert reward.shape == terminated.shape == truncated.shape == (2,)
            assert reward.dtype == np.float64 and terminated.dtype == np.bool_
            assert info["contact_force_n"].shape == (2,)
            assert info["_contact_force_n"].all()  # every sub-env gave the key
    finally:
        envs.close()
        single.close()


def _compare_with_singles(env_id: str, kwargs: dict[str, Any], shield: Any,
                          vec_kwargs: dict[str, Any], steps: int, seed: int = 7,
                          num_envs: int = 2) -> int:
    """Step a vector env and single envs (seeds ``seed``, ``seed + 1``, ...) with the papers'
    policy; every observation, reward and safety float identical. Returns the contact steps
    seen."""
    vec_kwargs = {"num_threads": 2, **vec_kwargs}
    envs = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode=MODE, **vec_kwargs,
                        **kwargs)
    singles = [gym.make(env_id, disable_env_checker=True, **kwargs) for _ in range(num_envs)]
    if shield is not None:
        singles = [shield(env) for env in singles]
    policies = [paper_policy(env) for env in singles]
    try:
        obs, _ = envs.reset(seed=seed)
        single_obs = [env.reset(seed=seed + i)[0] for i, env in enumerate(singles)]
        contact_steps = 0
        for step in range(steps):
            assert all(_equal(_obs_i(obs, i), single_obs[i]) for i in range(num_envs)), step
            actions = np.stack([policies[i](single_obs[i]) for i in range(num_envs)])
            obs, reward, terminated, truncated, info = envs.step(actions)
            for i, env in enumerate(singles):
                single_obs[i], r, te, tr, single_info = env.step(actions[i])
                assert reward[i] == r and terminated[i] == te and truncated[i] == tr, step
                for key in INFO_FLOATS:
                    assert info[key][i] == single_info[key], (step, key)
                contact_steps += int(single_info["contact_active"])
                if te or tr:
                    return contact_steps
        return contact_steps
    finally:
        envs.close()


def test_each_sub_env_equals_the_single_env_of_its_seed_kr5_shielded() -> None:
    """KR5 under DetectorShield, the tool hit (contact at 4 s): the batched physics and every
    shield, human, metric computation bit for bit the single envs'."""
    contacts = _compare_with_singles("phri_envs/KR5Collab-v1", {"scenario": "ee_hit"},
                                     DetectorShield, {"shield": "detector"}, steps=400)
    assert contacts > 0


def test_each_sub_env_equals_the_single_env_of_its_seed_lwr4_shielded() -> None:
    contacts = _compare_with_singles(
        "phri_envs/LWR4Energy-v1", {"scenario": "link_hit", "distance_sensing": "oracle"},
        EnergyShield, {"shield": "energy"}, steps=320)
    assert contacts > 0


def test_each_sub_env_equals_the_single_env_of_its_seed_sharded_over_workers() -> None:
    """Three KR5 sub-envs under DetectorShield in two worker processes (shards of two and
    one): the same rollouts, bit for bit, as three single envs."""
    contacts = _compare_with_singles("phri_envs/KR5Collab-v1", {"scenario": "ee_hit"},
                                     DetectorShield, {"shield": "detector", "num_workers": 2,
                                                      "num_threads": 1},
                                     steps=400, num_envs=3)
    assert contacts > 0


@pytest.mark.parametrize("num_workers", [1, 2])
def test_next_step_autoreset_resets_on_the_step_after_the_end(num_workers: int) -> None:
    envs = gym.make_vec("phri_envs/KR5Collab-v1", num_envs=2, vectorization_mode=MODE,
                        scenario=None, max_episode_steps=3, num_threads=1,
                        num_workers=num_workers)
    first, _ = envs.reset(seed=0)
    zero = np.zeros((2, 6), dtype=np.float32)
    for _ in range(2):
        _, _, _, truncated, _ = envs.step(zero)
        assert not truncated.any()
    _, _, _, truncated, _ = envs.step(zero)
    assert truncated.all()
    obs, reward, terminated, truncated, _ = envs.step(zero)  # the reset step
    assert not (terminated.any() or truncated.any()) and np.all(reward == 0.0)
    np.testing.assert_array_equal(obs["task_target_m"], first["task_target_m"])
    envs.close()


@pytest.mark.parametrize("num_workers", [1, 2])
def test_same_step_autoreset_gives_the_final_observation_in_info(num_workers: int) -> None:
    envs = gym.make_vec("phri_envs/KR5Collab-v1", num_envs=2, vectorization_mode=MODE,
                        scenario=None, max_episode_steps=2, num_threads=1,
                        autoreset_mode=AutoresetMode.SAME_STEP, num_workers=num_workers)
    first, _ = envs.reset(seed=0)
    turn = np.full((2, 6), 0.5, dtype=np.float32)  # the arm moves: the end differs from a start
    envs.step(turn)
    obs, _, _, truncated, info = envs.step(turn)
    assert truncated.all() and info["_final_obs"].all()
    final = info["final_obs"][0]
    assert set(final) == set(first)
    assert not np.array_equal(final["q_rad"], obs["q_rad"][0])  # obs is the new episode's
    np.testing.assert_array_equal(obs["q_rad"], first["q_rad"])
    assert info["final_info"]["_contact_force_n"].all()
    envs.close()


def test_sharded_reset_mask_and_sub_env_access() -> None:
    """A ``reset_mask`` resets only its sub-envs, across shards; ``get_attr``, ``call``,
    ``set_attr`` and ``apply`` reach the sub-envs in their workers, in order."""
    envs = gym.make_vec("phri_envs/KR5Collab-v1", num_envs=3, vectorization_mode=MODE,
                        scenario=None, num_threads=1, num_workers=2)
    try:
        first, _ = envs.reset(seed=0)
        turn = np.full((3, 6), 0.5, dtype=np.float32)
        for _ in range(5):
            moved, *_ = envs.step(turn)
        mask = np.array([False, False, True])
        obs, info = envs.reset(seed=[None, None, 2], options={"reset_mask": mask})
        np.testing.assert_array_equal(obs["q_rad"][:2], moved["q_rad"][:2])
        np.testing.assert_array_equal(obs["q_rad"][2], first["q_rad"][2])
        assert info["_human_distance_m"].tolist() == [False, False, True]
        assert envs.get_attr("dt") == (0.012, 0.012, 0.012) == envs.call("dt")
        envs.set_attr("probe_value", [1, 2, 3])
        assert envs.apply(lambda env: env.get_wrapper_attr("probe_value")) == (1, 2, 3)
        assert envs.apply(lambda env: env.unwrapped.dt * 2, [2, 0]) == (0.024, 0.024)
        with pytest.raises(ValueError, match=r"^indices"):
            envs.apply(len, [3])
    finally:
        envs.close()


def test_a_workers_error_reaches_the_main_process_with_its_traceback() -> None:
    with pytest.raises(RuntimeError, match=r"(?s)worker 0 .*ValueError: scenario"):
        gym.make_vec("phri_envs/KR5Collab-v1", num_envs=2, vectorization_mode=MODE,
                     scenario="no_such_scenario", num_workers=2)


def test_bad_vector_arguments_are_value_errors() -> None:
    with pytest.raises(ValueError, match=r"^shield"):
        gym.make_vec("phri_envs/KR5Collab-v1", num_envs=2, vectorization_mode=MODE,
                     shield="nonsense")
    with pytest.raises(ValueError, match=r"^num_threads"):
        gym.make_vec("phri_envs/KR5Collab-v1", num_envs=2, vectorization_mode=MODE,
                     num_threads=-1)
    with pytest.raises(ValueError, match=r"^num_envs"):
        gym.make_vec("phri_envs/KR5Collab-v1", num_envs=0, vectorization_mode=MODE)
    with pytest.raises(ValueError, match=r"^num_workers"):
        gym.make_vec("phri_envs/KR5Collab-v1", num_envs=2, vectorization_mode=MODE,
                     num_workers=0)
    with pytest.raises(ValueError, match=r"^num_workers: at most num_envs"):
        gym.make_vec("phri_envs/KR5Collab-v1", num_envs=2, vectorization_mode=MODE,
                     num_workers=3)


@pytest.mark.parametrize("num_workers", [1, 2])
def test_the_sb3_adapter_follows_sb3s_vecenv_convention_and_ppo_learns_on_it(
        num_workers: int) -> None:
    """SB3's VecEnv over the batched adversary env: flattened observations, a finished
    env's reset observation at once and its last one in ``terminal_observation``; its
    sub-env access reaches the workers' sub-envs."""
    pytest.importorskip("stable_baselines3")
    from gymnasium.wrappers import FlattenObservation
    from stable_baselines3 import PPO

    from policies.vector_env import make_vec_env

    venv = make_vec_env("phri_envs/KR5HumanAdversary-v1", n_envs=2,
                        env_kwargs={"objective": "missed_detection",
                                    "episode_duration_s": 0.06}, num_threads=1,
                        num_workers=num_workers)
    assert venv.get_attr("dt") == [0.012, 0.012]
    assert venv.env_is_wrapped(FlattenObservation, indices=[1]) == [True]
    venv.set_attr("probe_value", 5, indices=0)
    assert venv.env_method("get_wrapper_attr", "probe_value", indices=[0]) == [5]
    obs = venv.reset()
    assert obs.shape == (2, *venv.observation_space.shape)
    ends = 0
    for _ in range(12):
        actions = np.stack([venv.action_space.sample() for _ in range(2)])
        obs, rewards, dones, infos = venv.step(actions)
        assert obs.shape == (2, *venv.observation_space.shape) and rewards.dtype == np.float32
        for done, info in zip(dones, infos, strict=True):
            if done:
                ends += 1
                assert info["terminal_observation"].shape == venv.observation_space.shape
                assert "episode" in info  # VecMonitor's statistics
    assert ends >= 2
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, device="cpu",
                seed=0)
    model.learn(total_timesteps=128)
    assert model.num_timesteps >= 128
    venv.close()
