"""PPO on a batched vector env: stable-baselines3's ``VecEnv`` over ``phri_envs``' own.

The recipe::

    from policies.vector_env import make_vec_env, ppo_throughput
    venv = make_vec_env("phri_envs/KR5HumanAdversary-v1", n_envs=8,
                        env_kwargs={"objective": "missed_detection"})
    model = PPO("MlpPolicy", venv, ...)        # as policies.train_adversary.make_model
    model.learn(200_000)

``make_vec_env`` builds ``gymnasium.make_vec(id, n_envs, "vector_entry_point")``
(``phri_envs.envs.vector``: the sub-envs' physics on one ``mujoco.batch.Batch``, C++ threads)
with every sub-env wrapped as a learner sees it (``policies.common.make_wrapped_env``:
flattened observation, action in [-1, 1], optional action repeat), in Gymnasium's
``SAME_STEP`` autoreset mode, and adapts it to stable-baselines3 with :class:`SB3VecEnv`
(SB3's convention: a finished env's reset observation in the same step, the last one in
``info["terminal_observation"]``), under SB3's ``VecMonitor`` for episode statistics.
``policies.train_adversary --vec batch`` trains with it.
"""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.wrappers import FlattenObservation, RepeatAction, RescaleAction

import phri_envs  # noqa: F401  (registers the ids)


def _learner_wrappers(action_repeat: int) -> list[Any]:
    def rescale(env: gym.Env) -> gym.Env:
        return RescaleAction(env, np.float32(-1.0), np.float32(1.0))

    wrappers: list[Any] = [FlattenObservation, rescale]
    if action_repeat > 1:
        wrappers.append(lambda env: RepeatAction(env, action_repeat))
    return wrappers


def make_vector(env_id: str, n_envs: int, env_kwargs: dict[str, Any] | None = None,
                action_repeat: int = 1, num_threads: int = 0, **vector_kwargs: Any
                ) -> gym.vector.VectorEnv:
    """The Gymnasium vector env a learner steps (module docstring), ``SAME_STEP`` autoreset."""
    if not (isinstance(action_repeat, int) and action_repeat >= 1):
        raise ValueError(f"action_repeat: must be an integer >= 1, got {action_repeat!r}")
    return gym.make_vec(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point",
                        num_threads=num_threads, autoreset_mode=AutoresetMode.SAME_STEP,
                        sub_env_wrappers=_learner_wrappers(action_repeat),
                        **dict(env_kwargs or {}), **vector_kwargs)


def make_vec_env(env_id: str, n_envs: int, env_kwargs: dict[str, Any] | None = None,
                 action_repeat: int = 1, num_threads: int = 0, **vector_kwargs: Any) -> Any:
    """stable-baselines3's ``VecMonitor(SB3VecEnv(make_vector(...)))``."""
    from stable_baselines3.common.vec_env import VecMonitor

    return VecMonitor(SB3VecEnv(make_vector(env_id, n_envs, env_kwargs, action_repeat,
                                            num_threads, **vector_kwargs)))


def SB3VecEnv(vector_env: gym.vector.VectorEnv) -> Any:  # noqa: N802  (a class factory)
    """stable-baselines3's ``VecEnv`` over a Gymnasium vector env in ``SAME_STEP`` mode.

    A factory (SB3 is the optional ``rl`` extra): returns an instance of a
    ``stable_baselines3.common.vec_env.VecEnv`` subclass defined on first use.
    """
    return _adapter_class()(vector_env)


_ADAPTER: type | None = None


def _adapter_class() -> type:
    global _ADAPTER
    if _ADAPTER is not None:
        return _ADAPTER
    from stable_baselines3.common.vec_env import VecEnv

    class _SB3VecEnv(VecEnv):
        """See :func:`SB3VecEnv`."""

        def __init__(self, venv: gym.vector.VectorEnv) -> None:
            if venv.metadata.get("autoreset_mode") != AutoresetMode.SAME_STEP:
                raise ValueError("vector_env: needs autoreset_mode SAME_STEP (SB3's convention)")
            self.venv = venv
            super().__init__(venv.num_envs, venv.single_observation_space,
                             venv.single_action_space)
            self._actions: np.ndarray | None = None

        def reset(self) -> Any:
            seeds = [s if s is None else int(s) for s in self._seeds] if self._seeds else None
            obs, _ = self.venv.reset(seed=seeds)
            self._reset_seeds()
            return obs

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = np.asarray(actions)

        def step_wait(self) -> tuple[Any, np.ndarray, np.ndarray, list[dict[str, Any]]]:
            obs, reward, terminated, truncated, info = self.venv.step(self._actions)
            dones = np.logical_or(terminated, truncated)
            infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
            for i in np.flatnonzero(dones):
                infos[i]["terminal_observation"] = info["final_obs"][i]
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            return obs, reward.astype(np.float32), dones, infos

        def close(self) -> None:
            self.venv.close()

        def _apply(self, function: Any, indices: Any) -> list[Any]:
            """``function(env)`` of the sub-envs of ``indices``, wherever they live (this
            process, or a ``ShardedVectorEnv``'s workers)."""
            return list(self.venv.apply(function, list(self._get_indices(indices))))

        def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
            return self._apply(lambda env: env.get_wrapper_attr(attr_name), indices)

        def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
            self._apply(lambda env: setattr(env, attr_name, value), indices)

        def env_method(self, method_name: str, *method_args: Any, indices: Any = None,
                       **method_kwargs: Any) -> list[Any]:
            return self._apply(
                lambda env: env.get_wrapper_attr(method_name)(*method_args, **method_kwargs),
                indices)

        def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
            from stable_baselines3.common import env_util

            return self._apply(lambda env: env_util.is_wrapped(env, wrapper_class), indices)

    _ADAPTER = _SB3VecEnv
    return _ADAPTER


def ppo_throughput(env_id: str, n_envs: int, steps: int, env_kwargs: dict[str, Any] | None
                   = None, n_steps: int = 128, num_threads: int = 0, seed: int = 0,
                   num_workers: int = 1) -> dict[str, float]:
    """Time SB3 PPO ``learn()`` on the vector env: env steps per wall-clock second (the
    policy's forward passes, the rollouts and the gradient epochs included)."""
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    venv = make_vec_env(env_id, n_envs, env_kwargs, num_threads=num_threads,
                        num_workers=num_workers)
    model = PPO("MlpPolicy", venv, n_steps=n_steps, batch_size=min(256, n_steps * n_envs),
                n_epochs=4, policy_kwargs={"net_arch": [64, 64]}, seed=seed, device="cpu",
                verbose=0)
    w0, c0 = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=steps)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    done = int(model.num_timesteps)
    venv.close()
    return {"env_steps": float(done), "wall_s": wall, "cpu_s": cpu,
            "env_steps_per_s": done / wall}
