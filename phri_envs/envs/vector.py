"""Vector environments: N envs of one id, their physics stepped together on ``mujoco.batch``,
optionally sharded over worker processes.

Every registered id has this as its ``vector_entry_point``::

    envs = gymnasium.make_vec("phri_envs/KR5Collab-v1", num_envs=8,
                              vectorization_mode="vector_entry_point",
                              scenario="random", shield="detector", num_workers=2)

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
metrics) runs as in the single env, one env after the other, in one process.

That Python is most of a step (``docs/speed.md``), so one process uses about one core
whatever the batch's threads. With ``num_workers`` = W > 1, :class:`ShardedVectorEnv` splits
the N sub-envs into W contiguous shards, each a :class:`PhriVectorEnv` in its own worker
process, and steps the shards at once: the per-env Python then runs on W cores. Workers are
fresh processes (``forkserver``, or ``spawn``), which import the main script again: a script
that makes them keeps its code under ``if __name__ == "__main__":``. Commands and results go
over pipes; the main process only assembles the shards' per-env results the way
:class:`PhriVectorEnv` does (same observations, rewards, ``info`` arrays and masks,
autoreset), so the two are interchangeable.

Each sub-env computes exactly what the single env computes: env ``i`` of a vector env reset
with seed ``s`` gives, step for step and bit for bit, what ``gymnasium.make(id)`` reset with
seed ``s + i`` gives (Gymnasium's seeding of vector envs; ``tests/test_vector_env.py``), with
or without workers.

Arguments (besides the env's own keyword arguments):

- ``num_envs`` (int): sub-envs.
- ``shield`` (None, ``"detector"`` or ``"energy"``): wrap every sub-env in that shield.
- ``shield_kwargs`` (dict or None): the shield's keyword arguments.
- ``num_workers`` (int, default 1): worker processes (1: everything in this process; at
  most ``num_envs``).
- ``num_threads`` (int, default 0): each batch's threads (0: the cores this process may
  use, divided among the workers).
- ``autoreset_mode`` (``gymnasium.vector.AutoresetMode`` or its value, default
  ``NEXT_STEP``).
- ``max_episode_steps`` (int or None): a ``TimeLimit`` on every sub-env.
- ``sub_env_wrappers`` (sequence of ``env -> env`` or None): applied to every sub-env last,
  in order (``gymnasium.make_vec`` refuses its own ``wrappers`` argument in this mode; this
  one is the vector env's), e.g. ``FlattenObservation`` for a learner. With workers they
  are sent to the workers with cloudpickle (lambdas and closures work).

With workers, the sub-envs live in the workers: ``envs.call``, ``get_attr``, ``set_attr``
and :meth:`ShardedVectorEnv.apply` (a function of each sub-env) reach them; ``envs.envs``
does not exist. A worker's exception is raised in the main process as a ``RuntimeError``
carrying the worker's traceback.
"""

from __future__ import annotations

import contextlib
import itertools
import multiprocessing
import os
import traceback
from collections.abc import Callable, Sequence
from copy import deepcopy
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from greenlet import getcurrent, greenlet
from gymnasium.vector import AutoresetMode, SyncVectorEnv, VectorEnv
from gymnasium.vector.utils import (
    CloudpickleWrapper,
    batch_space,
    concatenate,
    create_empty_array,
    iterate,
)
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


@dataclass(frozen=True)
class SubEnvFactory:
    """Makes one sub-env: ``gymnasium.make(env_id, **kwargs)``, under ``shield`` (a name of
    :data:`SHIELDS`) with ``shield_kwargs``, a ``TimeLimit`` of ``max_episode_steps`` if
    given, then ``wrappers`` in order. A plain object (sent to worker processes with
    cloudpickle)."""

    env_id: str
    kwargs: dict[str, Any]
    shield: str | None = None
    shield_kwargs: dict[str, Any] | None = None
    max_episode_steps: int | None = None
    wrappers: tuple[Callable[[gym.Env], gym.Env], ...] = ()

    def __post_init__(self) -> None:
        if self.shield is not None and self.shield not in SHIELDS:
            raise ValueError(f"shield: unknown {self.shield!r}; valid choices: "
                             f"{[None, *SHIELDS]}")

    def __call__(self) -> gym.Env:
        env = gym.make(self.env_id, disable_env_checker=True, **self.kwargs)
        if self.shield is not None:
            module, name = SHIELDS[self.shield].split(":")
            cls = getattr(__import__(module, fromlist=[name]), name)
            env = cls(env, **(self.shield_kwargs or {}))
        if self.max_episode_steps is not None:
            env = TimeLimit(env, self.max_episode_steps)
        for wrapper in self.wrappers:
            env = wrapper(env)
        return env


class EnvStep(NamedTuple):
    """One sub-env's part of a vector step: what its ``step`` (or its autoreset) returned,
    and in ``SAME_STEP`` mode the episode's last observation and info when it ended
    (``final``, else None)."""

    obs: Any
    reward: float
    terminated: bool
    truncated: bool
    info: dict[str, Any]
    final: tuple[Any, dict[str, Any]] | None


def _reset_arguments(num_envs: int, seed: int | Sequence[int | None] | None,
                     options: dict[str, Any] | None
                     ) -> tuple[list[int | None], dict[str, Any] | None, np.ndarray | None]:
    """``SyncVectorEnv.reset``'s reading of its arguments: one seed per sub-env (None, ``s``
    for ``s, s + 1, ...``, or a list), the options without ``reset_mask``, and that mask
    (checked) or None."""
    if seed is None:
        seeds: list[int | None] = [None] * num_envs
    elif isinstance(seed, int | np.integer):
        seeds = [int(seed) + i for i in range(num_envs)]
    else:
        seeds = list(seed)
    if len(seeds) != num_envs:
        raise ValueError(f"seed: a list of {num_envs} seeds (num_envs), got {len(seeds)}")
    mask = None
    if options is not None and "reset_mask" in options:
        options = dict(options)
        mask = options.pop("reset_mask")
        if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_:
            raise TypeError(f"options['reset_mask']: a numpy bool array, got {type(mask)}")
        if mask.shape != (num_envs,):
            raise ValueError(f"options['reset_mask']: shape ({num_envs},), got {mask.shape}")
        if not mask.any():
            raise ValueError("options['reset_mask']: at least one True value")
    return seeds, options, mask


class _Assembly:
    """How a vector env makes its outputs from per-env results, as ``SyncVectorEnv`` does
    (a mixin of :class:`PhriVectorEnv` and :class:`ShardedVectorEnv`)."""

    num_envs: int
    single_observation_space: gym.Space
    copy: bool
    _observations: Any
    _add_info: Callable[[dict[str, Any], dict[str, Any], int], dict[str, Any]]

    def _assemble_reset(self, env_obs: Sequence[Any], resets: dict[int, dict[str, Any]]
                        ) -> tuple[Any, dict[str, Any]]:
        infos: dict[str, Any] = {}
        for i, info in sorted(resets.items()):
            infos = self._add_info(infos, info, i)
        self._observations = concatenate(self.single_observation_space, env_obs,
                                         self._observations)
        return (deepcopy(self._observations) if self.copy else self._observations), infos

    def _assemble_step(self, steps: Sequence[EnvStep]
                       ) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        infos: dict[str, Any] = {}
        for i, step in enumerate(steps):
            if step.final is not None:
                infos = self._add_info(
                    infos, {"final_obs": step.final[0], "final_info": step.final[1]}, i)
        for i, step in enumerate(steps):
            infos = self._add_info(infos, step.info, i)
        self._observations = concatenate(self.single_observation_space,
                                         [step.obs for step in steps], self._observations)
        return (
            deepcopy(self._observations) if self.copy else self._observations,
            np.array([step.reward for step in steps], dtype=np.float64),
            np.array([step.terminated for step in steps], dtype=np.bool_),
            np.array([step.truncated for step in steps], dtype=np.bool_),
            infos,
        )


class PhriVectorEnv(_Assembly, SyncVectorEnv):
    """N sub-envs, their physics on one ``mujoco.batch.Batch`` (module docstring).

    Args:
        env_fns: one ``() -> env`` per sub-env (all of one id and scene).
        num_threads: the batch's threads (0: the cores this process may use).
        autoreset_mode: Gymnasium's autoreset mode.
        copy: return copies of the batched observations (``SyncVectorEnv``'s ``copy``).
    """

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env]], num_threads: int = 0,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                 copy: bool = True) -> None:
        _check_count("num_threads", num_threads, 0)
        super().__init__(list(env_fns), copy=copy, autoreset_mode=autoreset_mode)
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

    # -- per-env results --------------------------------------------------------------------

    def reset_envs(self, seeds: Sequence[int | None], options: dict[str, Any] | None,
                   mask: np.ndarray | None) -> tuple[list[Any], dict[int, dict[str, Any]]]:
        """Reset the sub-envs of ``mask`` (None: all) with their seeds and ``options``, as
        ``SyncVectorEnv.reset`` does; every sub-env's observation, and the reset ones' infos
        by index."""
        selected = np.ones(self.num_envs, dtype=np.bool_) if mask is None else mask
        self._terminations[selected] = False
        self._truncations[selected] = False
        self._autoreset_envs[selected] = False
        infos: dict[int, dict[str, Any]] = {}
        for i in np.flatnonzero(selected).tolist():
            self._env_obs[i], infos[i] = self._reset_env(i, seed=seeds[i], options=options)
        return list(self._env_obs), infos

    def step_envs(self, actions: Any) -> list[EnvStep]:
        """Step every sub-env (or autoreset it, as the mode says), their physics in one
        batched call per substep request; each one's :class:`EnvStep`."""
        actions_list = list(iterate(self.action_space, actions))
        env_infos: dict[int, dict[str, Any]] = {}
        finals: dict[int, tuple[Any, dict[str, Any]]] = {}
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
                finals[i] = (obs, info)
                self._env_obs[i], env_infos[i] = self._reset_env(i)
        self._autoreset_envs = np.logical_or(self._terminations, self._truncations)
        return [EnvStep(self._env_obs[i], float(self._rewards[i]),
                        bool(self._terminations[i]), bool(self._truncations[i]),
                        env_infos[i], finals.get(i)) for i in range(self.num_envs)]

    # -- the Gymnasium API ------------------------------------------------------------------

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        """``SyncVectorEnv.reset``; each reset sub-env's state then loaded into the batch."""
        seeds, options, mask = _reset_arguments(self.num_envs, seed, options)
        return self._assemble_reset(*self.reset_envs(seeds, options, mask))

    def step(self, actions: Any) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        """``SyncVectorEnv.step``, the sub-envs' physics in one batched call per substep
        request."""
        return self._assemble_step(self.step_envs(actions))

    def apply(self, function: Callable[[gym.Env], Any],
              indices: Sequence[int] | None = None) -> tuple[Any, ...]:
        """``function(env)`` of the sub-envs of ``indices`` (None: all), in that order."""
        chosen = range(self.num_envs) if indices is None else indices
        return tuple(function(self.envs[int(i)]) for i in chosen)

    def close_extras(self, **kwargs: Any) -> None:
        """Close the sub-envs and release the batch."""
        super().close_extras(**kwargs)
        for world in self.worlds:
            world.step_hook = None
        self.physics.close()


class ShardedVectorEnv(_Assembly, VectorEnv):
    """N sub-envs in ``num_workers`` processes, each a :class:`PhriVectorEnv` of a
    contiguous shard (module docstring).

    Args:
        make: makes one sub-env (every sub-env is made the same way).
        num_envs: sub-envs.
        num_workers: worker processes (2 ... ``num_envs``).
        num_threads: each shard's batch threads (0: this process's cores / ``num_workers``,
            at least 1).
        autoreset_mode: Gymnasium's autoreset mode.
        copy: return copies of the batched observations.
        context: the ``multiprocessing`` start method (``"forkserver"``, as
            stable-baselines3's ``SubprocVecEnv``, where the platform has it, else
            ``"spawn"``; a fresh process either way, never a fork of this one's threads).
            Both import the main script again in each worker: keep a script's code under
            ``if __name__ == "__main__":``.
    """

    def __init__(self, make: Callable[[], gym.Env], num_envs: int, num_workers: int,
                 num_threads: int = 0,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                 copy: bool = True, context: str | None = None) -> None:
        _check_count("num_envs", num_envs, 1)
        _check_count("num_workers", num_workers, 2)
        if num_workers > num_envs:
            raise ValueError(f"num_workers: at most num_envs ({num_envs}), got {num_workers}")
        _check_count("num_threads", num_threads, 0)
        methods = multiprocessing.get_all_start_methods()
        context = context or ("forkserver" if "forkserver" in methods else "spawn")
        if context not in methods:
            raise ValueError(f"context: one of {methods}, got {context!r}")
        super().__init__()
        self.num_envs = num_envs
        self.copy = copy
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        threads = num_threads or max(1, len(os.sched_getaffinity(0)) // num_workers)
        bounds = np.linspace(0, num_envs, num_workers + 1).round().astype(int)
        self.shards = [range(int(a), int(b)) for a, b in itertools.pairwise(bounds)]
        ctx = multiprocessing.get_context(context)
        self._pipes: list[Connection] = []
        self._processes: list[multiprocessing.process.BaseProcess] = []
        for shard in self.shards:
            parent, child = ctx.Pipe()
            process = ctx.Process(
                target=_shard_worker, daemon=True,
                args=(child, CloudpickleWrapper(make), len(shard), threads,
                      self.autoreset_mode.value))
            process.start()
            child.close()
            self._pipes.append(parent)
            self._processes.append(process)
        self._closed_workers = False
        try:
            described = self._gather()
        except BaseException:
            self._shutdown()
            raise
        self.metadata, self.render_mode, self.single_observation_space, \
            self.single_action_space = described[0]
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._observations = create_empty_array(self.single_observation_space, num_envs)

    # -- talking to the workers -------------------------------------------------------------

    def _send(self, command: str, payloads: Sequence[Any]) -> None:
        for pipe, payload in zip(self._pipes, payloads, strict=True):
            pipe.send((command, payload))

    def _gather(self) -> list[Any]:
        """Every worker's answer, in shard order; a worker's error raised here."""
        answers, errors = [], []
        for k, pipe in enumerate(self._pipes):
            try:
                status, value = pipe.recv()
            except EOFError:
                status, value = "error", (
                    "the worker exited before answering (a script that makes workers must "
                    "keep its own code under `if __name__ == \"__main__\":`, as "
                    "multiprocessing's spawn and forkserver start methods require)")
            if status == "error":
                errors.append(f"worker {k} (sub-envs {self.shards[k].start} ... "
                              f"{self.shards[k].stop - 1}):\n{value}")
            answers.append(value)
        if errors:
            raise RuntimeError("a vector env worker failed\n" + "\n".join(errors))
        return answers

    def _ask(self, command: str, payloads: Sequence[Any]) -> list[Any]:
        self._send(command, payloads)
        return self._gather()

    # -- the Gymnasium API ------------------------------------------------------------------

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        """``SyncVectorEnv.reset``, each shard's sub-envs reset in its worker."""
        seeds, options, mask = _reset_arguments(self.num_envs, seed, options)
        payloads = [([seeds[i] for i in shard], options,
                     None if mask is None else mask[shard.start:shard.stop])
                    for shard in self.shards]
        env_obs: list[Any] = []
        resets: dict[int, dict[str, Any]] = {}
        for shard, (obs, infos) in zip(self.shards, self._ask("reset", payloads), strict=True):
            env_obs.extend(obs)
            resets.update({shard.start + j: info for j, info in infos.items()})
        return self._assemble_reset(env_obs, resets)

    def step(self, actions: Any) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        """Every shard stepped in its worker at once (:meth:`PhriVectorEnv.step_envs`)."""
        actions_list = list(iterate(self.action_space, actions))
        payloads = [actions_list[shard.start:shard.stop] for shard in self.shards]
        return self._assemble_step([step for steps in self._ask("step", payloads)
                                    for step in steps])

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """``SyncVectorEnv.call`` in every worker, concatenated."""
        return tuple(v for part in self._ask("call", [(name, args, kwargs)] * len(self.shards))
                     for v in part)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """``SyncVectorEnv.get_attr`` in every worker, concatenated."""
        return tuple(v for part in self._ask("get_attr", [name] * len(self.shards))
                     for v in part)

    def set_attr(self, name: str, values: list[Any] | tuple[Any, ...] | Any) -> None:
        """``SyncVectorEnv.set_attr``: one value for all, or one per sub-env."""
        if not isinstance(values, list | tuple):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(f"values: one per sub-env ({self.num_envs}), got {len(values)}")
        self._ask("set_attr", [(name, list(values[s.start:s.stop])) for s in self.shards])

    def apply(self, function: Callable[[gym.Env], Any],
              indices: Sequence[int] | None = None) -> tuple[Any, ...]:
        """``function(env)`` of the sub-envs of ``indices`` (None: all), in that order; run
        in their workers (``function`` sent with cloudpickle, its results pickled back)."""
        chosen = list(range(self.num_envs)) if indices is None else [int(i) for i in indices]
        for i in chosen:
            if not 0 <= i < self.num_envs:
                raise ValueError(f"indices: sub-envs 0 ... {self.num_envs - 1}, got {i}")
        wrapped = CloudpickleWrapper(function)
        local = [[i - s.start for i in chosen if i in s] for s in self.shards]
        parts = self._ask("apply", [(wrapped, ids) for ids in local])
        values = {s.start + j: v for s, ids, part in zip(self.shards, local, parts, strict=True)
                  for j, v in zip(ids, part, strict=True)}
        return tuple(values[i] for i in chosen)

    def render(self) -> tuple[Any, ...]:
        """Every sub-env's ``render()``, in order (``SyncVectorEnv.render``)."""
        return self.call("render")

    def close_extras(self, **kwargs: Any) -> None:
        """Close every shard and end its worker."""
        self._shutdown()

    def _shutdown(self) -> None:
        if self._closed_workers:
            return
        self._closed_workers = True
        for pipe, process in zip(self._pipes, self._processes, strict=True):
            if process.is_alive():
                with contextlib.suppress(BrokenPipeError, OSError):
                    pipe.send(("close", None))
        for pipe, process in zip(self._pipes, self._processes, strict=True):
            process.join(timeout=10.0)
            if process.is_alive():
                process.terminate()
                process.join()
            pipe.close()


def _shard_worker(pipe: Connection, make: CloudpickleWrapper, num_envs: int,
                  num_threads: int, autoreset_mode: str) -> None:
    """A worker's loop: build the shard, then answer commands until ``close``."""
    envs: PhriVectorEnv | None = None
    try:
        envs = PhriVectorEnv([make.fn] * num_envs, num_threads=num_threads,
                             autoreset_mode=autoreset_mode)
        pipe.send(("ok", (dict(envs.envs[0].metadata), envs.render_mode,
                          envs.single_observation_space, envs.single_action_space)))
    except BaseException:
        pipe.send(("error", traceback.format_exc()))
        return
    commands: dict[str, Callable[[Any], Any]] = {
        "reset": lambda p: envs.reset_envs(*p),
        "step": envs.step_envs,
        "call": lambda p: envs.call(p[0], *p[1], **p[2]),
        "get_attr": envs.get_attr,
        "set_attr": lambda p: envs.set_attr(*p),
        "apply": lambda p: envs.apply(p[0].fn, p[1]),
    }
    try:
        while True:
            command, payload = pipe.recv()
            if command == "close":
                break
            try:
                pipe.send(("ok", commands[command](payload)))
            except BaseException:
                pipe.send(("error", traceback.format_exc()))
    except (EOFError, KeyboardInterrupt):
        pass
    finally:
        envs.close()
        pipe.close()


def _check_count(name: str, value: Any, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{name}: must be an integer >= {minimum}, got {value!r}")


class _PhysicsRequest:
    """What a sub-env's greenlet hands to the vector env at its ``World.step``."""

    __slots__ = ("n_substeps",)

    def __init__(self, n_substeps: int) -> None:
        self.n_substeps = n_substeps


def _step_task(env: gym.Env, action: Any) -> Callable[[], Any]:
    return lambda: env.step(action)


def make_vector_env(env_id: str, num_envs: int, *, num_workers: int = 1,
                    shield: str | None = None, shield_kwargs: dict[str, Any] | None = None,
                    num_threads: int = 0,
                    autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                    max_episode_steps: int | None = None,
                    sub_env_wrappers: Sequence[Callable[[gym.Env], gym.Env]] | None = None,
                    **kwargs: Any) -> PhriVectorEnv | ShardedVectorEnv:
    """``num_envs`` sub-envs of ``env_id`` made with ``kwargs``: a :class:`PhriVectorEnv`
    (``num_workers`` 1) or a :class:`ShardedVectorEnv` (module docstring)."""
    _check_count("num_envs", num_envs, 1)
    _check_count("num_workers", num_workers, 1)
    make = SubEnvFactory(env_id, kwargs, shield, shield_kwargs, max_episode_steps,
                         tuple(sub_env_wrappers or ()))
    if num_workers == 1:
        return PhriVectorEnv([make] * num_envs, num_threads=num_threads,
                             autoreset_mode=autoreset_mode)
    return ShardedVectorEnv(make, num_envs, num_workers, num_threads=num_threads,
                            autoreset_mode=autoreset_mode)


def kr5_collab(num_envs: int = 1, **kwargs: Any) -> PhriVectorEnv | ShardedVectorEnv:
    """Vector entry point of ``phri_envs/KR5Collab-v1`` (module docstring)."""
    return make_vector_env("phri_envs/KR5Collab-v1", num_envs, **kwargs)


def lwr4_energy(num_envs: int = 1, **kwargs: Any) -> PhriVectorEnv | ShardedVectorEnv:
    """Vector entry point of ``phri_envs/LWR4Energy-v1`` (module docstring)."""
    return make_vector_env("phri_envs/LWR4Energy-v1", num_envs, **kwargs)


def kr5_human_adversary(num_envs: int = 1, **kwargs: Any) -> PhriVectorEnv | ShardedVectorEnv:
    """Vector entry point of ``phri_envs/KR5HumanAdversary-v1`` (module docstring)."""
    return make_vector_env("phri_envs/KR5HumanAdversary-v1", num_envs, **kwargs)


def lwr4_human_adversary(num_envs: int = 1, **kwargs: Any
                         ) -> PhriVectorEnv | ShardedVectorEnv:
    """Vector entry point of ``phri_envs/LWR4HumanAdversary-v1`` (module docstring)."""
    return make_vector_env("phri_envs/LWR4HumanAdversary-v1", num_envs, **kwargs)
