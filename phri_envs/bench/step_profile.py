"""Where one control step's time goes: CPU time per component, against raw physics.

Run as ``python -m phri_envs.bench.step_profile [--steps N] [--cases NAME ...]``.

Each case (:data:`CASES`) is stepped ``steps`` times in blocks, as ``env_perf`` does: the
physics of each block is replayed with raw ``mujoco.mj_step`` on a second ``MjData`` of the
same model from the same state and inputs, so that every figure can be read as a multiple of
the physics of the same scene in the same run (the ratios are what to compare between runs
on a loaded machine). The named components are timed with ``time.thread_time_ns`` (CPU time
of this thread) by wrapping the methods below for the duration of the run:

- ``policy``: the policy's call (``paper_policy`` or the random actions' lookup), all of it: a
  component's code it runs (the LWR4 task QP's ``EnergyQP.solve``) counts here only;
- ``shield``: ``KR5Supervisor.step`` / ``EnergyQP.solve`` inside the shields;
- ``humans``: ``ScenarioRunner.before_step`` (behaviours and the human driver);
- ``physics``: ``World.step`` (the substeps, and whatever runs inside them);
- ``observers``: the part of ``physics`` spent in the per-substep observers, when the env
  has them (``PhriEnv._observe_substep``);
- ``record``: the per-step reduction of the substeps' recorded signals, when the env has
  it (``PhriEnv._observe_step``);
- ``robot_io``: the robot interface's ``send`` and ``read``;
- ``sensing``: the LWR4 env's distance sensing (``LWR4EnergyEnv._sense``);
- ``metrics``: ``SafetyMetrics.end_step`` (the safety info);
- ``other``: the rest of the wrapped ``env.step`` (observation, info, wrappers).

``raw physics`` is the replay's time per control step; ``env`` the whole step (policy
included). The wrappers cost about a microsecond each, which inflates ``other`` slightly.
"""

from __future__ import annotations

import importlib
import time
from collections import defaultdict
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import mujoco

from phri_envs.bench.env_perf import (
    EnvCase,
    _make,
    _PhysicsRecorder,
    _replay,
    parse_case_args,
)

#: (component, "module:Class.method") pairs wrapped for timing; absent ones are skipped.
COMPONENTS: tuple[tuple[str, str], ...] = (
    ("shield", "phri_envs.control.supervisor:KR5Supervisor.step"),
    ("shield", "phri_envs.control.energy_qp:EnergyQP.solve"),
    ("humans", "phri_envs.humans.scenario:ScenarioRunner.before_step"),
    ("physics", "phri_envs.sim.world:World.step"),
    ("observers", "phri_envs.envs.base:PhriEnv._observe_substep"),
    ("record", "phri_envs.envs.base:PhriEnv._observe_step"),
    ("robot_io", "phri_envs.robots.kr5:KR5Interface.send"),
    ("robot_io", "phri_envs.robots.kr5:KR5Interface.read"),
    ("robot_io", "phri_envs.robots.lwr4:LWR4Interface.send"),
    ("robot_io", "phri_envs.robots.lwr4:LWR4Interface.read"),
    ("sensing", "phri_envs.envs.lwr4_energy:LWR4EnergyEnv._sense"),
    ("metrics", "phri_envs.metrics.safety_info:SafetyMetrics.end_step"),
)

#: Components nested in another one (subtracted from it when computing ``other``).
NESTED = {"observers": "physics"}

CASES: tuple[EnvCase, ...] = (
    EnvCase("kr5_detector_paper", "phri_envs/KR5Collab-v1", {"scenario": "paper"},
            shield="detector"),
    EnvCase("kr5_random_bare", "phri_envs/KR5Collab-v1", {"scenario": "random"},
            policy="random"),
    EnvCase("lwr4_energy_oracle", "phri_envs/LWR4Energy-v1",
            {"scenario": "paper", "distance_sensing": "oracle"}, shield="energy"),
    EnvCase("lwr4_energy_depth", "phri_envs/LWR4Energy-v1",
            {"scenario": "paper", "distance_sensing": "depth"}, shield="energy"),
)
"""The four cases of the perf issue's breakdown."""


@dataclass
class _Clock:
    """CPU nanoseconds and calls per component; while ``in_policy`` (the policy's own call,
    which may run a component's code, e.g. the LWR4 task QP's ``EnergyQP.solve``) nothing
    is counted to a component: it is the policy's."""

    ns: defaultdict[str, int]
    calls: defaultdict[str, int]
    in_policy: bool = False


def _resolve(path: str) -> tuple[type, str] | None:
    module_name, _, qual = path.partition(":")
    cls_name, _, method = qual.partition(".")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError:
        return None
    cls = getattr(module, cls_name, None)
    if cls is None or not hasattr(cls, method):
        return None
    return cls, method


@contextmanager
def _timed(clock: _Clock) -> Iterator[None]:
    """Wrap every resolvable method of :data:`COMPONENTS` for the duration of the block."""
    restore: list[tuple[type, str, Any]] = []
    try:
        for name, path in COMPONENTS:
            resolved = _resolve(path)
            if resolved is None:
                continue
            cls, method = resolved
            inner = cls.__dict__.get(method)
            if inner is None:  # inherited: wrap on the class that defines it
                continue
            restore.append((cls, method, inner))
            setattr(cls, method, _wrap(inner, name, clock))
        yield
    finally:
        for cls, method, inner in reversed(restore):
            setattr(cls, method, inner)


def _wrap(inner: Callable[..., Any], name: str, clock: _Clock) -> Callable[..., Any]:
    def timed(*args: Any, **kwargs: Any) -> Any:
        if clock.in_policy:
            return inner(*args, **kwargs)
        c0 = time.thread_time_ns()
        try:
            return inner(*args, **kwargs)
        finally:
            clock.ns[name] += time.thread_time_ns() - c0
            clock.calls[name] += 1

    return timed


def measure(case: EnvCase, steps: int = 2000, block: int = 200, seed: int = 0,
            warmup: int = 50) -> dict[str, Any]:
    """One case: mean CPU microseconds per control step by component, and raw physics."""
    clock = _Clock(defaultdict(int), defaultdict(int))
    with _timed(clock):  # before the env is made: the physics recorder wraps World.step
        env, policy, _ = _make(case, seed)
        world = env.unwrapped.world
        model = world.model
        raw = mujoco.MjData(model)
        recorder = _PhysicsRecorder(world)
        recorder.install()
        obs, _ = env.reset(seed=seed)
        for _ in range(warmup):
            obs, _, terminated, truncated, _ = env.step(policy(obs))
            if terminated or truncated:
                obs, _ = env.reset()
        clock.ns.clear()
        clock.calls.clear()
        env_ns = policy_ns = 0
        raw_cpu = 0.0
        done = 0
        while done < steps:
            recorder.clear()
            mujoco.mj_copyData(raw, model, world.data)
            ended = False
            for _ in range(min(block, steps - done)):
                c0 = time.thread_time_ns()
                clock.in_policy = True
                action = policy(obs)
                clock.in_policy = False
                c1 = time.thread_time_ns()
                obs, _, terminated, truncated, _ = env.step(action)
                c2 = time.thread_time_ns()
                policy_ns += c1 - c0
                env_ns += c2 - c0
                done += 1
                if terminated or truncated:
                    ended = True
                    break
            hook = recorder.cpu_s
            cpu, _ = _replay(model, raw, recorder)
            raw_cpu += cpu
            # The recorder's own copies ran inside World.step: take them out of it.
            clock.ns["physics"] -= round(hook * 1e9)
            env_ns -= round(hook * 1e9)
            if ended:
                obs, _ = env.reset()
    env.close()
    us = {name: ns / 1e3 / done for name, ns in clock.ns.items()}
    env_us = env_ns / 1e3 / done
    inside = sum(v for k, v in us.items() if k not in NESTED)  # parents include children
    us["policy"] = policy_ns / 1e3 / done
    us["other"] = env_us - us["policy"] - inside
    for child, parent in NESTED.items():
        if child in us and parent in us:
            us[parent] -= us[child]
    raw_us = raw_cpu * 1e6 / done
    return {"case": case.name, "steps": done, "env_us": env_us, "raw_physics_us": raw_us,
            "env_over_physics": env_us / raw_us, "components_us": us}


ORDER = ("policy", "shield", "humans", "physics", "observers", "record", "robot_io",
         "sensing", "metrics", "other")


def format_table(rows: list[dict[str, Any]]) -> str:
    """Markdown: one row per case, us per step (and the multiple of raw physics)."""
    head = ["case", "env us", "raw physics us", "env/physics", *ORDER]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        raw = r["raw_physics_us"]
        cells = [r["case"], f"{r['env_us']:.0f}", f"{raw:.0f}", f"{r['env_over_physics']:.2f}"]
        for name in ORDER:
            v = r["components_us"].get(name)
            cells.append("-" if v is None else f"{v:.0f} ({v / raw:.2f}x)")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """Print the breakdown table."""
    args, chosen = parse_case_args(argv, __doc__.splitlines()[0], CASES, default_steps=2000)
    print(format_table([measure(c, steps=args.steps, seed=args.seed) for c in chosen]))


if __name__ == "__main__":
    main()
