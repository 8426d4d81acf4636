"""Vector env throughput: aggregate env steps per second of ``gymnasium.make_vec(id, N,
"vector_entry_point")`` (``phri_envs.envs.vector``), by batch threads and worker processes.

Run as ``python -m phri_envs.bench.vector_perf [--steps N] [--num-envs N]``. Each case steps
a vector env of ``num_envs`` sub-envs with seeded random actions (drawn before timing) for
``steps`` vector steps after a warm-up, in each configuration of :data:`CONFIGS` (one
process with 1 and with 2 batch threads; 2 worker processes of one batch thread each), and
reports the aggregate env steps per wall-clock second (what a learner gets), the CPU
seconds per env step (``time.process_time`` of the main process, all its threads: with
workers, only the main process's assembling), and the speed-up over the first
configuration. Resets at episode ends are the vector env's own (autoreset), so they are
timed too. Targets (perf issue): KR5 at least 4,000 env steps/s, LWR4 (oracle distance) at
least 2,000, on 2 cores: checked on the 2-core configuration that uses both cores for the
per-env Python (2 workers).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

import phri_envs  # noqa: F401  (registers the ids)


@dataclass(frozen=True)
class VectorCase:
    """One vector env to time.

    Attributes:
        name: row label.
        env_id: registered id.
        kwargs: ``make_vec`` keyword arguments (the env's, and the vector env's ``shield``).
        target_steps_s: target aggregate env steps/s (0: none).
    """

    name: str
    env_id: str
    kwargs: dict[str, Any] = field(default_factory=dict)
    target_steps_s: float = 0.0


CASES: tuple[VectorCase, ...] = (
    VectorCase("kr5_random_vector", "phri_envs/KR5Collab-v1", {"scenario": "random"},
               target_steps_s=4000.0),
    VectorCase("lwr4_oracle_vector", "phri_envs/LWR4Energy-v1",
               {"scenario": "random", "distance_sensing": "oracle"}, target_steps_s=2000.0),
)
"""The perf issue's vector targets (bare envs, random actions)."""


#: (worker processes, batch threads per worker) timed per case; the last one carries the
#: target.
CONFIGS: tuple[tuple[int, int], ...] = ((1, 1), (1, 2), (2, 1))


def measure(case: VectorCase, threads: int, num_envs: int = 8, steps: int = 200,
            warmup: int = 20, seed: int = 0, workers: int = 1) -> dict[str, Any]:
    """Time one case at ``threads`` batch threads per worker and ``workers`` processes;
    one row dict."""
    envs = gym.make_vec(case.env_id, num_envs=num_envs, vectorization_mode="vector_entry_point",
                        num_threads=threads, num_workers=workers, **case.kwargs)
    rng = np.random.default_rng(seed)
    space = envs.action_space
    actions = rng.uniform(space.low, space.high, size=(64, *space.shape)).astype(space.dtype)
    envs.reset(seed=seed)
    for k in range(warmup):
        envs.step(actions[k % len(actions)])
    w0, c0 = time.perf_counter(), time.process_time()
    for k in range(steps):
        envs.step(actions[k % len(actions)])
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    envs.close()
    env_steps = steps * num_envs
    return {"case": case.name, "env_id": case.env_id, "num_envs": num_envs,
            "threads": threads, "workers": workers, "env_steps": env_steps,
            "steps_per_s_wall": env_steps / wall, "cpu_us_per_env_step": 1e6 * cpu / env_steps,
            "target_steps_per_s": case.target_steps_s}


def rows(steps: int = 200, num_envs: int = 8,
         configs: tuple[tuple[int, int], ...] = CONFIGS,
         cases: tuple[str, ...] | None = None) -> list[dict[str, Any]]:
    """One row per case and configuration (workers, threads), with the speed-up over the
    first configuration; the target only on the last one."""
    chosen = [c for c in CASES if cases is None or c.name in cases]
    out = []
    for case in chosen:
        base = None
        for k, (workers, threads) in enumerate(configs):
            row = measure(case, threads, num_envs=num_envs, steps=steps, workers=workers)
            base = base or row["steps_per_s_wall"]
            row["speedup"] = row["steps_per_s_wall"] / base
            if k != len(configs) - 1:
                row["target_steps_per_s"] = 0.0
            out.append(row)
    return out


def format_table(table: list[dict[str, Any]]) -> str:
    """Markdown table of the rows."""
    lines = ["| case | envs | workers | threads each | env steps/s (wall) | target | "
             "main-process CPU us / env step | speed-up |", "|---|---|---|---|---|---|---|---|"]
    for r in table:
        target = "-"
        if r["target_steps_per_s"]:
            met = "met" if r["steps_per_s_wall"] >= r["target_steps_per_s"] else "MISSED"
            target = f">= {r['target_steps_per_s']:.0f}: {met}"
        lines.append(f"| {r['case']} | {r['num_envs']} | {r['workers']} | {r['threads']} | "
                     f"{r['steps_per_s_wall']:.0f} | {target} | {r['cpu_us_per_env_step']:.0f} |"
                     f" {r['speedup']:.2f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200, help="timed vector steps per case")
    parser.add_argument("--num-envs", type=int, default=8)
    args = parser.parse_args(argv)
    if args.steps < 1 or args.num_envs < 1:
        parser.error("--steps and --num-envs must be >= 1")
    print(format_table(rows(args.steps, args.num_envs)))


if __name__ == "__main__":
    main()
