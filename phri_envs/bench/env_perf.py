"""Env steps per second against raw ``mj_step`` of the same simulated time, and the KR5
supervisor's compute per cycle.

Run as ``python -m phri_envs.bench.env_perf [--steps N] [--cases NAME ...]``. Targets:

- issue 5: ``KR5Collab-v1`` under ``DetectorShield`` driven by ``paper_policy``, scenario
  "paper": at least 4,000 env steps/s on one core and at most 2.0 times the physics time;
  ``KR5Supervisor`` at most 120 us per cycle (1 % of Tc);
- issue 6: ``LWR4Energy-v1`` under ``EnergyShield`` driven by ``paper_policy``: at least
  3,000 steps/s with oracle distance, at least 1,000 with depth sensing;
- issue 7: the adversary envs at least 1,500 env steps/s on 2 cores (750 per core);
- the perf issue (14): the LWR4 under ``EnergyShield`` at most 2.0 times the physics time
  with oracle distance, 3.0 with depth sensing (the KR5's 2.0 as issue 5).

How it is measured. Every case runs in this process, on one core, ``steps`` env steps in
blocks of ``block`` steps. Each block is timed twice, interleaved so that both share the
machine's load: (a) the env, each step being the policy's call and ``env.step`` (resets at
an episode's end are not timed); (b) the same block's physics alone, replayed with raw
``mujoco.mj_step`` on a second ``MjData`` of the same model: it starts from a copy of the
env's state at the block's start and, before each control period, takes the inputs the env
gave the physics for that period (``ctrl``, the mocap targets, ``eq_active``, ``qvel``,
which carries the wake-up nudges of sleeping human segments, and the model's
``qpos_spring``, the human limb springs' rest pose: ``phri_envs.sim.world``), recorded by a
hook on ``World.step``. The replay is the same trajectory (same contacts,
same solver work, same sleeping segments) without any Python; ``replay_max_qpos_error``
reports how exactly it followed the env's (0 when bit-exact). Both are timed with CPU
time (``time.process_time``: the machine is shared, and CPU time is what the process used)
and wall time. The hook's own cost (the input copies) is timed and taken out of the env's
time. The supervisor (``KR5Supervisor.step`` inside ``DetectorShield``) is timed per call
with ``time.thread_time_ns`` (CPU) and ``time.perf_counter_ns`` (wall); median and 99th
percentile in microseconds.

The ``rows`` function returns one dict per case (the future ``phri-bench`` "perf" suite,
``phri_envs.bench.suite``); ``main`` prints the table beside the targets.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

import phri_envs  # noqa: F401  (registers the ids)
from phri_envs.sim.world import World


@dataclass(frozen=True)
class EnvCase:
    """One env configuration to time.

    Attributes:
        name: row label.
        env_id: registered id.
        kwargs: ``gym.make`` keyword arguments.
        shield: ``"detector"``, ``"energy"`` or ``""`` (none).
        policy: ``"paper"`` (``phri_envs.control.paper_policy``) or ``"random"`` (seeded
            uniform samples of the action space, drawn before timing).
        target_steps_s: target env steps/s on one core (0: none).
        target_ratio: target env time over physics time (0: none).
        issue: the issue that sets the targets.
    """

    name: str
    env_id: str
    kwargs: dict[str, Any] = field(default_factory=dict)
    shield: str = ""
    policy: str = "paper"
    target_steps_s: float = 0.0
    target_ratio: float = 0.0
    issue: int = 0


CASES: tuple[EnvCase, ...] = (
    EnvCase("kr5_detector_paper", "phri_envs/KR5Collab-v1", {"scenario": "paper"},
            shield="detector", target_steps_s=4000.0, target_ratio=2.0, issue=5),
    EnvCase("lwr4_energy_oracle", "phri_envs/LWR4Energy-v1",
            {"scenario": "paper", "distance_sensing": "oracle"}, shield="energy",
            target_steps_s=3000.0, target_ratio=2.0, issue=6),
    EnvCase("lwr4_energy_depth", "phri_envs/LWR4Energy-v1",
            {"scenario": "paper", "distance_sensing": "depth"}, shield="energy",
            target_steps_s=1000.0, target_ratio=3.0, issue=6),
    EnvCase("kr5_adversary", "phri_envs/KR5HumanAdversary-v1",
            {"objective": "missed_detection"}, policy="random", target_steps_s=750.0, issue=7),
    EnvCase("lwr4_adversary", "phri_envs/LWR4HumanAdversary-v1",
            {"objective": "impact_energy"}, policy="random", target_steps_s=750.0, issue=7),
)
"""The cases of the issues' targets (issue 7's 1,500 steps/s on 2 cores is 750 per core)."""

SUPERVISOR_TARGET_US = 120.0
"""Issue 5: the supervisor's compute per cycle, at most 1 % of Tc = 12 ms."""


@dataclass
class _PhysicsRecorder:
    """Hook on ``World.step``: records what the physics of each control period got."""

    world: World
    inputs: list[tuple[np.ndarray, ...]] = field(default_factory=list)
    n_substeps: list[int] = field(default_factory=list)
    cpu_s: float = 0.0

    def install(self) -> None:
        inner = self.world.step

        def step(n_substeps: int = 1, after_substep: Any = None) -> None:
            t0 = time.process_time()
            prepare = getattr(self.world, "prepare_physics", None)
            if prepare is not None:
                prepare()
            d = self.world.data
            self.inputs.append((d.ctrl.copy(), d.mocap_pos.copy(), d.mocap_quat.copy(),
                                d.eq_active.copy(), d.qvel.copy(),
                                self.world.model.qpos_spring.copy()))
            self.n_substeps.append(n_substeps)
            self.cpu_s += time.process_time() - t0
            inner(n_substeps, after_substep)

        self.world.step = step  # type: ignore[method-assign]

    def clear(self) -> None:
        self.inputs.clear()
        self.n_substeps.clear()
        self.cpu_s = 0.0


def _replay(model: mujoco.MjModel, data: mujoco.MjData,
            recorder: _PhysicsRecorder) -> tuple[float, float]:
    """Raw ``mj_step`` of the recorded periods; (cpu_s, wall_s)."""
    springs = model.qpos_spring.copy()  # the env's: restored after the replay
    w0, c0 = time.perf_counter(), time.process_time()
    for (ctrl, mpos, mquat, eq, qvel, spring), n in zip(recorder.inputs, recorder.n_substeps,
                                                         strict=True):
        data.ctrl[:] = ctrl
        data.mocap_pos[:] = mpos
        data.mocap_quat[:] = mquat
        data.eq_active[:] = eq
        data.qvel[:] = qvel
        model.qpos_spring[:] = spring
        mujoco.mj_step(model, data, nstep=n)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    model.qpos_spring[:] = springs
    return cpu, wall


def _make(case: EnvCase, seed: int) -> tuple[gym.Env, Callable[[Any], np.ndarray], Any]:
    """The env (wrapped as the case says), its policy, and the shield's supervisor or None."""
    from phri_envs.control import paper_policy
    from phri_envs.shields import DetectorShield, EnergyShield

    env: gym.Env = gym.make(case.env_id, disable_env_checker=True, **case.kwargs)
    supervisor = None
    if case.shield == "detector":
        env = DetectorShield(env)
        supervisor = env.supervisor
    elif case.shield == "energy":
        env = EnergyShield(env)
    if case.policy == "paper":
        policy = paper_policy(env)
    elif case.policy == "random":
        rng = np.random.default_rng(seed)
        low, high = env.action_space.low, env.action_space.high
        actions = rng.uniform(low, high, size=(997, *env.action_space.shape)).astype(
            env.action_space.dtype)
        counter = iter(range(10**12))

        def policy(obs: Any) -> np.ndarray:
            return actions[next(counter) % len(actions)]
    else:
        raise ValueError(f"policy: unknown {case.policy!r}; valid: ('paper', 'random')")
    return env, policy, supervisor


def _timed_supervisor(supervisor: Any, cpu_ns: list[int], wall_ns: list[int]) -> None:
    """Wrap ``supervisor.step`` to time every call (instance attribute, this run only)."""
    inner = supervisor.step

    def step(*args: Any, **kwargs: Any) -> Any:
        w0, c0 = time.perf_counter_ns(), time.thread_time_ns()
        out = inner(*args, **kwargs)
        cpu_ns.append(time.thread_time_ns() - c0)
        wall_ns.append(time.perf_counter_ns() - w0)
        return out

    supervisor.step = step


def measure(case: EnvCase, steps: int = 3000, block: int = 250, seed: int = 0,
            warmup: int = 50) -> dict[str, Any]:
    """Time one case (module docstring); one row dict, units in the keys."""
    env, policy, supervisor = _make(case, seed)
    base = env.unwrapped
    inner_env = getattr(base, "robot", None)
    # The adversary envs hold the robot env inside their robot system.
    world_env = base if hasattr(base, "world") else inner_env.env
    world: World = world_env.world
    model = world.model
    raw = mujoco.MjData(model)
    recorder = _PhysicsRecorder(world)
    recorder.install()
    sup_cpu: list[int] = []
    sup_wall: list[int] = []
    obs, _ = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    for _ in range(warmup):
        obs, _, terminated, truncated, _ = env.step(policy(obs))
        if terminated or truncated:
            obs, _ = env.reset()
            if hasattr(policy, "reset"):
                policy.reset()
    if supervisor is not None:
        _timed_supervisor(supervisor, sup_cpu, sup_wall)
    env_cpu = env_wall = raw_cpu = raw_wall = hook_cpu = 0.0
    done_steps = 0
    physics_periods = 0
    resets = 0
    replay_error = 0.0
    while done_steps < steps:
        n = min(block, steps - done_steps)
        recorder.clear()
        mujoco.mj_copyData(raw, model, world.data)
        w0, c0 = time.perf_counter(), time.process_time()
        taken = 0
        for _ in range(n):
            obs, _, terminated, truncated, _ = env.step(policy(obs))
            taken += 1
            if terminated or truncated:
                break
        env_cpu += time.process_time() - c0
        env_wall += time.perf_counter() - w0
        hook_cpu += recorder.cpu_s
        c, w = _replay(model, raw, recorder)
        raw_cpu, raw_wall = raw_cpu + c, raw_wall + w
        replay_error = max(replay_error, float(np.max(np.abs(raw.qpos - world.data.qpos))))
        physics_periods += len(recorder.inputs)
        done_steps += taken
        if terminated or truncated:
            obs, _ = env.reset()
            resets += 1
            if hasattr(policy, "reset"):
                policy.reset()
    env.close()
    env_cpu -= hook_cpu
    env_wall -= hook_cpu
    row: dict[str, Any] = {
        "case": case.name,
        "env_id": case.env_id,
        "steps": done_steps,
        "episode_resets": resets,
        "steps_per_s_cpu": done_steps / env_cpu,
        "steps_per_s_wall": done_steps / env_wall,
        "physics_periods_per_s_cpu": physics_periods / raw_cpu,
        "env_over_physics_cpu": env_cpu / raw_cpu,
        "env_over_physics_wall": env_wall / raw_wall,
        "env_us_per_step_cpu": 1e6 * env_cpu / done_steps,
        "physics_us_per_step_cpu": 1e6 * raw_cpu / max(physics_periods, 1),
        "replay_max_qpos_error": replay_error,
        "target_steps_per_s": case.target_steps_s,
        "target_env_over_physics": case.target_ratio,
        "supervisor_median_us_cpu": float("nan"),
        "supervisor_p99_us_cpu": float("nan"),
        "supervisor_median_us_wall": float("nan"),
        "supervisor_p99_us_wall": float("nan"),
        "target_supervisor_us": SUPERVISOR_TARGET_US if supervisor is not None else 0.0,
        "issue": case.issue,
    }
    if sup_cpu:
        row["supervisor_median_us_cpu"] = statistics.median(sup_cpu) / 1e3
        row["supervisor_p99_us_cpu"] = float(np.percentile(sup_cpu, 99)) / 1e3
        row["supervisor_median_us_wall"] = statistics.median(sup_wall) / 1e3
        row["supervisor_p99_us_wall"] = float(np.percentile(sup_wall, 99)) / 1e3
    return row


def select_cases(cases: Sequence[EnvCase], names: Sequence[str] | None) -> list[EnvCase]:
    """The cases named (all of them for None), in their order.

    Raises:
        ValueError: a name that is no case's (the valid choices named).
    """
    valid = [c.name for c in cases]
    unknown = [n for n in (names or ()) if n not in valid]
    if unknown:
        raise ValueError(f"cases: unknown {unknown}; valid choices: {valid}")
    return [c for c in cases if names is None or c.name in names]


def rows(steps: int = 3000, cases: tuple[str, ...] | None = None,
         seed: int = 0) -> list[dict[str, Any]]:
    """One row per case (all of :data:`CASES`, or those named)."""
    return [measure(case, steps=steps, seed=seed) for case in select_cases(CASES, cases)]


def parse_case_args(argv: list[str] | None, description: str, cases: Sequence[EnvCase],
                    default_steps: int) -> tuple[argparse.Namespace, list[EnvCase]]:
    """The command line of a per-case perf script (``--steps``, ``--cases``, ``--seed``)
    and the cases it chose; a bad value ends it with the parser's error."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--steps", type=int, default=default_steps,
                        help="timed env steps per case")
    parser.add_argument("--cases", nargs="*", default=None,
                        help=f"cases to run (default all): {[c.name for c in cases]}")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error("--steps must be >= 1")
    try:
        chosen = select_cases(cases, args.cases or None)
    except ValueError as error:
        parser.error(str(error))
    return args, chosen


def _target(sign: str, value: float, digits: int) -> str:
    return f"{sign} {value:.{digits}f}" if value else "-"


def format_table(table: list[dict[str, Any]]) -> str:
    """The rows beside their targets, as a Markdown table."""
    lines = [
        "| case | steps/s (CPU) | steps/s (wall) | target | env/physics (CPU) | target | "
        "env us/step | physics us/step | supervisor median / p99 us (CPU) | target |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in table:
        sup = (f"{r['supervisor_median_us_cpu']:.0f} / {r['supervisor_p99_us_cpu']:.0f}"
               if r["target_supervisor_us"] else "-")
        cells = [
            r["case"],
            f"{r['steps_per_s_cpu']:.0f}",
            f"{r['steps_per_s_wall']:.0f}",
            _target(">=", r["target_steps_per_s"], 0),
            f"{r['env_over_physics_cpu']:.2f}",
            _target("<=", r["target_env_over_physics"], 1),
            f"{r['env_us_per_step_cpu']:.0f}",
            f"{r['physics_us_per_step_cpu']:.0f}",
            sup,
            _target("<=", r["target_supervisor_us"], 0),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """Print the table."""
    args, chosen = parse_case_args(argv, __doc__.splitlines()[0], CASES, default_steps=3000)
    print(format_table([measure(c, steps=args.steps, seed=args.seed) for c in chosen]))


if __name__ == "__main__":
    main()
