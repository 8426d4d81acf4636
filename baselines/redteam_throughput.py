"""Throughput of Ray-backed red-team trials: 1 worker against N, and the overhead per trial.

The same trials (the random sampler asks for the same scenarios whatever the number of
workers) run in this process without Ray, then on a fresh local Ray instance of 1 and of N
CPUs, alternating (``--rounds``), so that a change of the machine's load hits every
configuration alike. Per configuration: wall time of the trials (Ray's start excluded and
reported apart), trials per second, the speed-up over one Ray worker, the overhead per
trial (``workers x wall - the trials' own wall time``, divided by the trials: what a worker
slot spends per trial besides the episode: scheduling, transfer, the sampler, idle waits at
the end), and the trials' CPU time (to tell a loaded machine from overhead: on a free
machine the trials' wall time equals their CPU time). With few trials the overhead includes
each Ray worker's start (its first trial imports the package and builds the scene); a long
search's ``results.json`` gives the steady-state overhead (``timing``).

Run from the repository root::

    MUJOCO_GL=egl python -m baselines.redteam_throughput [--trials 24] [--workers 2]
        [--rounds 2] [--episode-duration-s 4] [--json out/redteam/throughput.json]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from phri_envs.bench.parallel import InlineExecutor, executor, use_backend
from phri_envs.redteam.objective import Target
from phri_envs.redteam.search import search
from phri_envs.redteam.space import SearchSpace


def measure(target: Target, space: SearchSpace, trials: int, workers: int | None, seed: int
            ) -> dict[str, Any]:
    """One configuration: ``workers`` Ray workers, or this process alone (None)."""
    if workers is None:
        result = search(target, space, "random", trials, seed, InlineExecutor(), 1)
        start_s, label, slots = 0.0, "one process, no Ray", 1
    else:
        t0 = time.perf_counter()
        with use_backend("ray", workers=workers), executor(workers) as pool:
            start_s = time.perf_counter() - t0
            result = search(target, space, "random", trials, seed, pool, workers)
        label, slots = f"Ray, {workers} worker(s)", workers
    timing = result.timing()
    return {"config": label, "workers": slots, "ray_start_s": start_s,
            "scores": [t.score for t in result.trials], **timing}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=24)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--episode-duration-s", type=float, default=4.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.trials < 1 or args.workers < 2 or args.rounds < 1:
        parser.error("--trials >= 1, --workers >= 2 and --rounds >= 1 are required")
    target = Target("kr5", episode_duration_s=args.episode_duration_s)
    space = SearchSpace.for_target(target)
    runs: list[dict[str, Any]] = []
    for _ in range(args.rounds):
        for workers in (None, 1, args.workers):
            runs.append(measure(target, space, args.trials, workers, args.seed))
            r = runs[-1]
            print(f"{r['config']}: {r['trials_per_s']:.3f} trials/s, overhead "
                  f"{r['overhead_s_per_trial']:.3f} s/trial", flush=True)
    assert len({tuple(r["scores"]) for r in runs}) == 1, "the configurations ran other trials"
    configs = list(dict.fromkeys(r["config"] for r in runs))
    table = ["| configuration | trials/s | speed-up over 1 Ray worker | overhead s/trial | "
             "trial wall s | trial CPU s | Ray start s |", "|---|---|---|---|---|---|---|"]
    one = [r for r in runs if r["config"] == "Ray, 1 worker(s)"]
    base = sum(r["trials_per_s"] for r in one) / len(one)
    summary = []
    for config in configs:
        mine = [r for r in runs if r["config"] == config]
        mean = {k: sum(r[k] for r in mine) / len(mine)
                for k in ("trials_per_s", "overhead_s_per_trial", "mean_trial_wall_s",
                          "mean_trial_cpu_s", "ray_start_s")}
        summary.append({"config": config, **mean, "speedup": mean["trials_per_s"] / base})
        table.append(f"| {config} | {mean['trials_per_s']:.3f} | "
                     f"{mean['trials_per_s'] / base:.2f} | {mean['overhead_s_per_trial']:.3f} | "
                     f"{mean['mean_trial_wall_s']:.2f} | {mean['mean_trial_cpu_s']:.2f} | "
                     f"{mean['ray_start_s']:.1f} |")
    print("\n".join(table))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"args": vars(args) | {"json": str(args.json)},
                                         "runs": runs, "summary": summary}, indent=1) + "\n")


if __name__ == "__main__":
    main()
