"""Vector environments: N envs of one id, their physics stepped together on ``mujoco.batch``.

Every registered id has this as its ``vector_entry_point``::

    envs = gymnasium.make_vec("phri_envs/KR5Collab-v1", num_envs=8,
                              vectorization_mode="vector_entry_point",
                              scenario="random", shield="detector", num_threads=2)

:class:`PhriVectorEnv` is a :class:`gymnasium.vector.SyncVectorEnv` (its spaces, seeding,
``reset_mask``, autoreset modes and ``info`` conventions: a dict of arrays with ``_key``
masks, ``final_obs``/``final_info`` in ``SAME_STEP`` mode) whose sub-envs are the single
envs, wrapped as asked (``shield``: each sub-env under its own ``DetectorShield`` or
``EnergyShield``, the shield's semantics per env). What differs is where the physics runs:
each sub-env's ``step`` runs in a greenlet up to its ``World.step``, whose substeps are
handed to the vector env (``World.step_hook``); once every sub-env has asked, one
``mujoco.batch.Batch.step`` call steps them all on the batch's threads (C++, the GIL
released: ``phri_envs.sim.batch_physics``), and each sub-env's step then resumes where it
stopped. The per-env Python (the humans, the robot interface, the shield, the ground-truth
metrics) runs as in the single env, one env after the other; the physics, the largest part
of a step, runs on all cores. Each sub-env computes exactly what the single env computes:
env ``i`` of a vector env reset with seed ``s`` gives, step for step and bit for bit, what
``gymnasium.make(id)`` reset with seed ``s + i`` gives (Gymnasium's seeding of vector
envs; ``tests/test_vector_env.py``).

Arguments (besides the env's own keyword arguments):

- ``num_envs`` (int): sub-envs.
- ``shield`` (None, ``"detector"`` or ``"energy"``): wrap every sub-env in that shield.
- ``shield_kwargs`` (dict or None): the shield's keyword arguments.
- ``num_threads`` (int, default 0): the batch's threads (0: the cores this process may use).
- ``autoreset_mode`` (``gymnasium.vector.AutoresetMode`` or its value, default
  ``NEXT_STEP``).
- ``max_episode_steps`` (int or None): a ``TimeLimit`` on every sub-env.
- ``sub_env_wrappers`` (sequence of ``env -> env`` or None): applied to every sub-env last,
  in order (``gymnasium.make_vec`` refuses its own ``wrappers`` argument in this mode; this
  one is the vector env's), e.g. ``FlattenObservation`` for a learner.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from greenlet import getcurrent, greenlet
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import concatenate, iterate
from gymnasium.wrappers import TimeLimit

from phri_envs.sim.batch_physics import BatchPhysics
from phri_envs.sim.world import World

#: Shields by name, as ``"module:class"``.
SHIELDS: dict[str, str] = {
    "detector": "phri_envs.shields:DetectorShield",
    "energy": "phri_envs.shields:EnergyShield",
}


def world_of(env: gym.Env) -> World:
    """The ``World`` an env steps (the robot env's, inside an adversary env)."""
    base = env.unwrapped
    world = getattr(base, "world", None)
    if world is None:  # the adversary envs hold the robot env in their robot system
        world = base.robot.env.world
    if not isinstance(world, World):
        raise ValueError(f"env: {type(base).__name__} has no World")
    return world


def _sub_env_factory(env_id: str, kwargs: dict[str, Any], shield: str | None,
                     shield_kwargs: dict[str, Any] | None, max_episode_steps: int | None,
                     wrappers: Sequence[Callable[[gym.Env], gym.Env]] = ()
                     ) -> Callable[[], gym.Env]:
    if shield is not None and shield not in SHIELDS:
        raise ValueError(f"shield: unknown {shield!r}; valid choices: {[None, *SHIELDS]}")

    def make() -> gym.Env:
        env = gym.make(env_id, disable_env_checker=True, **kwargs)
        if shield is not None:
            module, name = SHIELDS[shield].split(":")
            cls = getattr(__import__(module, fromlist=[name]), name)
            env = cls(env, **(shield_kwargs or {}))
        if max_episode_steps is not None:
            env = TimeLimit(env, max_episode_steps)
        for wrapper in wrappers:
            env = wrapper(env)
        return env

    return make


class PhriVectorEnv(SyncVectorEnv):
    """N sub-envs, their physics on one ``mujoco.batch.Batch`` (module docstring).

    Args:
        env_fns: one ``() -> env`` per sub-env (all of one id and scene).
        num_threads: the batch's threads (0: the cores this process may use).
        autoreset_mode: Gymnasium's autoreset mode.
        copy: return copies of the batched observations (``SyncVectorEnv``'s ``copy``).
    """

    def __init__(self, env_fns: list[Callable[[], gym.Env]], num_threads: int = 0,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                 copy: bool = True) -> None:
        if isinstance(num_threads, bool) or not isinstance(num_threads, int) or num_threads < 0:
            raise ValueError(f"num_threads: must be an integer >= 0, got {num_threads!r}")
        super().__init__(env_fns, copy=copy, autoreset_mode=autoreset_mode)
        self.worlds = [world_of(env) for env in self.envs]
        threads = num_threads or len(os.sched_getaffinity(0))
        self.physics = BatchPhysics(self.worlds, nthread=threads)
        self._index = {id(world): i for i, world in enumerate(self.worlds)}
        for world in self.worlds:
            world.step_hook = self._physics_hook
        self._main = getcurrent()
        self._local = [False] * self.num_envs  # stepped outside the batch since loaded

    # -- the physics, batched ---------------------------------------------------------------

    def _physics_hook(self, world: World, n_substeps: int) -> None:
        """``World.step_hook``: from a sub-env's greenlet, wait for the batched step; outside
        one (a reset's own physics), step locally and reload the batch's simulation later."""
        current = getcurrent()
        if current is self._main or current.parent is None:
            import mujoco

            mujoco.mj_step(world.model, world.data, nstep=n_substeps)
            self._local[self._index[id(world)]] = True
            return
        current.parent.switch(_PhysicsRequest(n_substeps))

    def _run(self, tasks: dict[int, Callable[[], Any]]) -> dict[int, Any]:
        """Run each task (a sub-env's step) in a greenlet, batching their physics requests;
        the tasks' results by env index."""
        results: dict[int, Any] = {}
        waiting: dict[int, tuple[greenlet, int]] = {}

        def advance(i: int, g: greenlet) -> None:
            out = g.switch()
            if isinstance(out, _PhysicsRequest):
                waiting[i] = (g, out.n_substeps)
            else:
                results[i] = out

        for i, task in tasks.items():
            advance(i, greenlet(task))
        while waiting:
            for i in [i for i in waiting if self._local[i]]:
                self.physics.load(i)
                self._local[i] = False
            by_n: dict[int, list[int]] = {}
            for i, (_, n) in waiting.items():
                by_n.setdefault(n, []).append(i)
            for n, ids in by_n.items():
                self.physics.step(ids, n)
            resumed = [(i, g) for i, (g, _) in waiting.items()]
            waiting.clear()
            for i, g in resumed:
                advance(i, g)
        return results

    def _reset_env(self, i: int, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.envs[i].reset(**kwargs)
        self.physics.load(i)
        self._local[i] = False
        return obs, info

    # -- the Gymnasium API ------------------------------------------------------------------

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        """``SyncVectorEnv.reset``; each reset sub-env's state then loaded into the batch."""
        mask = None if options is None else options.get("reset_mask")
        out = super().reset(seed=seed, options=options)
        for i in range(self.num_envs):
            if mask is None or mask[i]:
                self.physics.load(i)
                self._local[i] = False
        return out

    def step(self, actions: Any) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        """``SyncVectorEnv.step``, the sub-envs' physics in one batched call per substep
        request."""
        actions_list = list(iterate(self.action_space, actions))
        infos: dict[str, Any] = {}
        env_infos: dict[int, dict[str, Any]] = {}
        tasks: dict[int, Callable[[], Any]] = {}
        for i, action in enumerate(actions_list):
            if self.autoreset_mode == AutoresetMode.NEXT_STEP and self._autoreset_envs[i]:
                self._env_obs[i], env_infos[i] = self._reset_env(i)
                self._rewards[i] = 0.0
                self._terminations[i] = False
                self._truncations[i] = False
                continue
            if self.autoreset_mode == AutoresetMode.DISABLED:
                assert not self._autoreset_envs[i], f"{self._autoreset_envs=}"
            tasks[i] = _step_task(self.envs[i], action)
        for i, (obs, reward, terminated, truncated, info) in self._run(tasks).items():
            self._env_obs[i] = obs
            self._rewards[i] = reward
            self._terminations[i] = terminated
            self._truncations[i] = truncated
            env_infos[i] = info
            if self.autoreset_mode == AutoresetMode.SAME_STEP and (terminated or truncated):
                infos = self._add_info(infos, {"final_obs": obs, "final_info": info}, i)
                self._env_obs[i], env_infos[i] = self._reset_env(i)
        for i in range(self.num_envs):
            infos = self._add_info(infos, env_infos[i], i)
        self._observations = concatenate(self.single_observation_space, self._env_obs,
                                         self._observations)
        self._autoreset_envs = np.logical_or(self._terminations, self._truncations)
        return (
            _copy(self._observations) if self.copy else self._observations,
            np.copy(self._rewards),
            np.copy(self._terminations),
            np.copy(self._truncations),
            infos,
        )

    def close_extras(self, **kwargs: Any) -> None:
        """Close the sub-envs and release the batch."""
        super().close_extras(**kwargs)
        for world in self.worlds:
            world.step_hook = None
        self.physics.close()

    @classmethod
    def from_id(cls, env_id: str, num_envs: int, *, shield: str | None = None,
                shield_kwargs: dict[str, Any] | None = None, num_threads: int = 0,
                autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                max_episode_steps: int | None = None,
                sub_env_wrappers: Sequence[Callable[[gym.Env], gym.Env]] | None = None,
                **kwargs: Any) -> PhriVectorEnv:
        """``num_envs`` sub-envs of ``env_id`` made with ``kwargs`` (module docstring)."""
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs: must be an integer >= 1, got {num_envs!r}")
        make = _sub_env_factory(env_id, kwargs, shield, shield_kwargs, max_episode_steps,
                                tuple(sub_env_wrappers or ()))
        return cls([make] * num_envs, num_threads=num_threads, autoreset_mode=autoreset_mode)


class _PhysicsRequest:
    """What a sub-env's greenlet hands to the vector env at its ``World.step``."""

    __slots__ = ("n_substeps",)

    def __init__(self, n_substeps: int) -> None:
        self.n_substeps = n_substeps


def _step_task(env: gym.Env, action: Any) -> Callable[[], Any]:
    return lambda: env.step(action)


def _copy(observations: Any) -> Any:
    from copy import deepcopy

    return deepcopy(observations)


def kr5_collab(num_envs: int = 1, **kwargs: Any) -> PhriVectorEnv:
    """Vector entry point of ``phri_envs/KR5Collab-v1`` (module docstring)."""
    return PhriVectorEnv.from_id("phri_envs/KR5Collab-v1", num_envs, **kwargs)


def lwr4_energy(num_envs: int = 1, **kwargs: Any) -> PhriVectorEnv:
    """Vector entry point of ``phri_envs/LWR4Energy-v1`` (module docstring)."""
    return PhriVectorEnv.from_id("phri_envs/LWR4Energy-v1", num_envs, **kwargs)


def kr5_human_adversary(num_envs: int = 1, **kwargs: Any) -> PhriVectorEnv:
    """Vector entry point of ``phri_envs/KR5HumanAdversary-v1`` (module docstring)."""
    return PhriVectorEnv.from_id("phri_envs/KR5HumanAdversary-v1", num_envs, **kwargs)


def lwr4_human_adversary(num_envs: int = 1, **kwargs: Any) -> PhriVectorEnv:
    """Vector entry point of ``phri_envs/LWR4HumanAdversary-v1`` (module docstring)."""
    return PhriVectorEnv.from_id("phri_envs/LWR4HumanAdversary-v1", num_envs, **kwargs)
