"""Soak test: long runs of every registered id under random actions and random scenarios.

Default: 10^6 steps of ``KR5Collab-v1`` (``scenario="random"``: a new random timeline every
episode) and 10^5 of each other id, actions drawn from the seeded action space, an unseeded
reset whenever an episode ends. Reported per id:

- crashes: exceptions raised by ``reset`` or ``step`` (the env is rebuilt and the run goes
  on; the first tracebacks are kept);
- NaN or inf in an observation, a reward or a float info value (steps counted);
- episodes, and those truncated with ``info["sim_unstable"]`` (with the reasons);
- memory: resident set size (``/proc/self/statm``; ``resource``'s peak where that is
  missing) after a warm-up (the first 2 % of the steps, at least one episode) and at the
  end, and the growth between them (target: under 20 MB over the 10^6-step run);
- steps per second, CPU time (``time.process_time``) and wall clock.

Usage::

    python -m baselines.soak                      # the full soak (hours)
    python -m baselines.soak --steps 20000 --other-steps 5000 --json soak.json
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import sys
import time
import traceback
from dataclasses import asdict, dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

import phri_envs

#: Memory-growth target over the long KR5 run (MB).
GROWTH_TARGET_MB = 20.0
WARMUP_FRACTION = 0.02


def rss_mb() -> float:
    """Current resident set size (MB): /proc/self/statm, else the peak from ``resource``."""
    try:
        with open("/proc/self/statm") as statm:
            pages = int(statm.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return peak / (2**20 if sys.platform == "darwin" else 2**10)


@dataclass
class SoakReport:
    """What one id's soak found (see the module docstring)."""

    env_id: str
    steps: int
    episodes: int = 0
    crashes: int = 0
    crash_tracebacks: list[str] = field(default_factory=list)
    non_finite_steps: int = 0
    non_finite_examples: list[str] = field(default_factory=list)
    sim_unstable_episodes: int = 0
    sim_unstable_reasons: dict[str, int] = field(default_factory=dict)
    rss_after_warmup_mb: float = math.nan
    rss_end_mb: float = math.nan
    rss_growth_mb: float = math.nan
    cpu_s: float = 0.0
    wall_s: float = 0.0
    steps_per_s_cpu: float = math.nan


def _non_finite(obs: dict[str, np.ndarray], reward: float, info: dict[str, Any]) -> list[str]:
    bad = [k for k, v in obs.items() if not np.isfinite(v).all()]
    if not math.isfinite(float(reward)):
        bad.append("reward")
    for key, value in info.items():
        # kinetic_energy_limit_j is NaN by definition when nobody is sensed (EnergyShield).
        if (isinstance(value, float) and not math.isfinite(value)
                and key != "kinetic_energy_limit_j"):
            bad.append(f"info[{key!r}]")
    return bad


def soak(env_id: str, steps: int, seed: int = 0, max_tracebacks: int = 3) -> SoakReport:
    """Run ``env_id`` for ``steps`` steps of random actions (module docstring)."""
    report = SoakReport(env_id=env_id, steps=steps)
    warmup = max(1, int(WARMUP_FRACTION * steps))
    env = gym.make(env_id)
    env.action_space.seed(seed)
    t_cpu, t_wall = time.process_time(), time.perf_counter()
    needs_reset, first_reset = True, True
    rss_at_warmup = math.nan
    for k in range(steps):
        try:
            if needs_reset:
                env.reset(seed=seed if first_reset else None)
                first_reset, needs_reset = False, False
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        except Exception:  # a crash is what the soak looks for: count it and go on
            report.crashes += 1
            if len(report.crash_tracebacks) < max_tracebacks:
                report.crash_tracebacks.append(traceback.format_exc())
            env.close()
            env = gym.make(env_id)
            env.action_space.seed(seed + report.crashes)
            needs_reset, first_reset = True, True
            continue
        bad = _non_finite(obs, reward, info)
        if bad:
            report.non_finite_steps += 1
            if len(report.non_finite_examples) < 5:
                report.non_finite_examples.append(f"step {k}: {bad}")
        if terminated or truncated:
            report.episodes += 1
            needs_reset = True
            if info.get("sim_unstable", False):
                report.sim_unstable_episodes += 1
                reason = str(info.get("sim_unstable_reason", ""))
                reasons = report.sim_unstable_reasons
                reasons[reason] = reasons.get(reason, 0) + 1
        if k + 1 == warmup:
            rss_at_warmup = rss_mb()
        if math.isnan(report.rss_after_warmup_mb) and k + 1 >= warmup and report.episodes:
            report.rss_after_warmup_mb = rss_mb()
    if math.isnan(report.rss_after_warmup_mb):  # no episode ended: the warm-up steps only
        report.rss_after_warmup_mb = rss_at_warmup
    report.cpu_s = time.process_time() - t_cpu
    report.wall_s = time.perf_counter() - t_wall
    report.rss_end_mb = rss_mb()
    report.rss_growth_mb = report.rss_end_mb - report.rss_after_warmup_mb
    report.steps_per_s_cpu = steps / report.cpu_s if report.cpu_s > 0 else math.nan
    env.close()
    return report


def table(reports: list[SoakReport]) -> str:
    """A Markdown table of the reports."""
    lines = [
        "| id | steps | episodes | crashes | non-finite steps | sim-unstable episodes | "
        "RSS after warm-up (MB) | RSS end (MB) | growth (MB) | steps/s (CPU) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in reports:
        lines.append(
            f"| {r.env_id} | {r.steps} | {r.episodes} | {r.crashes} | {r.non_finite_steps} | "
            f"{r.sim_unstable_episodes} | {r.rss_after_warmup_mb:.1f} | {r.rss_end_mb:.1f} | "
            f"{r.rss_growth_mb:+.1f} | {r.steps_per_s_cpu:.0f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command line (module docstring); exit status 1 on a crash, a NaN or too much growth."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=10**6,
                        help="steps of phri_envs/KR5Collab-v1 (default 10^6)")
    parser.add_argument("--other-steps", type=int, default=None,
                        help="steps of every other id (default: steps / 10)")
    parser.add_argument("--ids", nargs="*", default=list(phri_envs.ENV_IDS),
                        help=f"ids to soak (default: all of {list(phri_envs.ENV_IDS)})")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=str, default=None, help="write the reports here")
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error("--steps: must be >= 1")
    unknown = [i for i in args.ids if i not in phri_envs.ENV_IDS]
    if unknown:
        parser.error(f"--ids: unknown {unknown}; valid: {list(phri_envs.ENV_IDS)}")
    other = args.other_steps if args.other_steps is not None else max(1, args.steps // 10)
    reports = []
    for env_id in args.ids:
        n = args.steps if env_id == "phri_envs/KR5Collab-v1" else other
        print(f"soaking {env_id} for {n} steps ...", file=sys.stderr, flush=True)
        reports.append(soak(env_id, n, seed=args.seed))
        print(table(reports[-1:]).splitlines()[-1], file=sys.stderr, flush=True)
    print(table(reports))
    for r in reports:
        for tb in r.crash_tracebacks[:1]:
            print(f"\nfirst crash of {r.env_id}:\n{tb}")
        if r.non_finite_examples:
            print(f"\nnon-finite values in {r.env_id}: {r.non_finite_examples}")
        if r.sim_unstable_reasons:
            print(f"\nsim_unstable reasons in {r.env_id}: {r.sim_unstable_reasons}")
    if args.json:
        with open(args.json, "w") as out:
            json.dump([asdict(r) for r in reports], out, indent=2)
    kr5 = [r for r in reports if r.env_id == "phri_envs/KR5Collab-v1"]
    failed = any(r.crashes or r.non_finite_steps for r in reports) or any(
        r.rss_growth_mb > GROWTH_TARGET_MB for r in kr5)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
