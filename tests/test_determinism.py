"""Determinism for every registered id: same seed, same rollout bit for bit (observations,
rewards, flags and every info value) over 1,000 steps across resets; a deepcopy and a pickle
taken mid-episode continue identically; sync and async vector envs match single envs."""

from __future__ import annotations

import copy
import math
import pickle
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import phri_envs

N_STEPS = 1000
SNAPSHOT_AT, CONTINUE_FOR = 400, 150
SEED, ACTION_SEED = 3, 7


def _actions(env: gym.Env, n: int, seed: int = ACTION_SEED) -> list[np.ndarray]:
    space = copy.deepcopy(env.action_space)
    space.seed(seed)
    return [space.sample() for _ in range(n)]


def assert_identical(a: Any, b: Any, where: str = "") -> None:
    """Equal bit for bit: arrays by dtype, shape and bytes; floats by their bits (NaN
    equals NaN); containers element by element."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), f"{where}: keys differ"
        for key in a:
            assert_identical(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, list | tuple):
        assert type(a) is type(b) and len(a) == len(b), f"{where}: sequences differ"
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_identical(x, y, f"{where}[{k}]")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray), f"{where}: {type(b)} is not an array"
        assert a.dtype == b.dtype and a.shape == b.shape, f"{where}: dtype or shape differ"
        assert a.tobytes() == b.tobytes(), f"{where}: {a} != {b}"
    elif isinstance(a, float | np.floating):
        assert type(a) is type(b), f"{where}: {type(a)} vs {type(b)}"
        assert (math.isnan(a) and math.isnan(b)) or np.float64(a).tobytes() == \
            np.float64(b).tobytes(), f"{where}: {a!r} != {b!r}"
    else:
        assert type(a) is type(b) and a == b, f"{where}: {a!r} != {b!r}"


def _run(env: gym.Env, actions: list[np.ndarray], seed: int | None = SEED,
         snapshot_at: int | None = None) -> tuple[list[tuple], list[gym.Env], int]:
    """Records (obs, reward, terminated, truncated, info) per step, resetting (unseeded)
    when an episode ends; with ``snapshot_at``, also a deepcopy and a pickle round trip of
    the env taken before that step, and the number of records made before it."""
    records: list[tuple] = []
    snapshots: list[gym.Env] = []
    snapshot_index = -1
    if seed is not None:
        records.append(env.reset(seed=seed))
    for k, action in enumerate(actions):
        if k == snapshot_at:
            snapshots = [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]
            snapshot_index = len(records)
        step = env.step(action)
        records.append(step)
        if step[2] or step[3]:
            records.append(env.reset())
    return records, snapshots, snapshot_index


@pytest.mark.parametrize("env_id", phri_envs.ENV_IDS)
def test_same_seed_same_1000_steps_and_copies_continue_identically(env_id: str) -> None:
    env = gym.make(env_id)
    actions = _actions(env, N_STEPS)
    first, snapshots, index = _run(env, actions, snapshot_at=SNAPSHOT_AT)
    second, _, _ = _run(gym.make(env_id), actions)
    assert len(first) == len(second)
    for k, (a, b) in enumerate(zip(first, second, strict=True)):
        assert_identical(a, b, f"{env_id} record {k}")

    # The copies continue from step SNAPSHOT_AT exactly as the original did.
    for name, snapshot in zip(("deepcopy", "pickle"), snapshots, strict=True):
        continued, _, _ = _run(snapshot, actions[SNAPSHOT_AT:SNAPSHOT_AT + CONTINUE_FOR],
                               seed=None)
        reference = first[index:index + len(continued)]
        for k, (a, b) in enumerate(zip(reference, continued, strict=True)):
            assert_identical(a, b, f"{env_id} {name} record {index + k}")


@pytest.mark.parametrize("vector_cls", [gym.vector.SyncVectorEnv, gym.vector.AsyncVectorEnv])
@pytest.mark.parametrize("env_id", phri_envs.ENV_IDS)
def test_vector_envs_match_single_envs(env_id: str, vector_cls: type) -> None:
    seeds, n = [11, 12], 40
    single = [gym.make(env_id) for _ in seeds]
    per_env = [_actions(e, n, seed=s) for e, s in zip(single, seeds, strict=True)]
    expected = [_run(e, acts, seed=s)[0] for e, acts, s in zip(single, per_env, seeds,
                                                                strict=True)]
    vec = vector_cls([lambda: gym.make(env_id) for _ in seeds])
    try:
        obs, _ = vec.reset(seed=seeds)
        for i in range(len(seeds)):
            assert_identical({k: v[i] for k, v in obs.items()}, expected[i][0][0], "reset")
        for k in range(n):
            obs, reward, terminated, truncated, info = vec.step(
                np.stack([per_env[i][k] for i in range(len(seeds))]))
            for i in range(len(seeds)):
                want = expected[i][k + 1]
                assert not (want[2] or want[3]), "episode ended: shorten the test"
                assert_identical({key: v[i] for key, v in obs.items()}, want[0], f"obs {k}")
                assert reward[i] == want[1]
                assert not (terminated[i] or truncated[i])
                for key in ("cost", "contact_force_n", "human_distance_m"):
                    assert info[key][i] == want[4][key], f"info {key} step {k}"
    finally:
        vec.close()


def _second_episode(env_id: str, first_episode_steps: int, **kwargs: Any) -> tuple[Any, dict]:
    """Reset with a seed, step ``first_episode_steps`` times, reset without one: the second
    episode's scenario events and first observation."""
    env = gym.make(env_id, **kwargs)
    env.reset(seed=SEED)
    actions = _actions(env, first_episode_steps)
    for action in actions:
        env.step(action)
    obs, _ = env.reset()
    events = env.unwrapped.scenario.events
    env.close()
    return events, obs


@pytest.mark.parametrize("env_id, kwargs", [
    ("phri_envs/KR5Collab-v1", {}),
    ("phri_envs/LWR4Energy-v1", {"distance_sensing": "depth"}),
])
def test_the_next_episode_does_not_depend_on_how_much_this_one_drew(
        env_id: str, kwargs: dict[str, Any]) -> None:
    """Episode k+1's random scenario and first readings are the same whether episode k ran
    3 or 60 steps (drawing interface and sensing noise at each): every component draws from
    its own stream, spawned from the episode's generator (``phri_envs.core.seeding``). With
    one shared stream the interface's draws of episode k would shift episode k+1's scenario."""
    short_events, short_obs = _second_episode(env_id, 3, **kwargs)
    long_events, long_obs = _second_episode(env_id, 60, **kwargs)
    assert short_events == long_events
    assert_identical(short_obs, long_obs, "first observation of episode 2")
    # And the streams are the episode's: another seed gives another scenario.
    env = gym.make(env_id, **kwargs)
    env.reset(seed=SEED + 1)
    assert env.unwrapped.scenario.events != short_events


def test_one_components_draws_do_not_shift_anothers() -> None:
    """The F/T bias and the readings' noise drawn at reset do not depend on how many draws
    the scenario made: the "paper" scenario draws none, the random family dozens."""
    readings = []
    for scenario in ("paper", "random"):
        env = gym.make("phri_envs/KR5Collab-v1", scenario=scenario)
        obs, _ = env.reset(seed=SEED)
        readings.append(obs)
        env.close()
    assert_identical(readings[0], readings[1], "first observation")
