"""A search's outputs: ``results.json`` and the Markdown table of its top findings.

``results.json`` (strict JSON)::

    {"backend": "ray" | "local", "address": ..., "objective": ..., "robot": ..., "controller":
     ..., "controller_factory": None or "module:factory" (a plug-in), "env_id": ...,
     "episode_duration_s": ..., "sampler": ..., "seed": ..., "budget": ...,
     "workers": ..., "batch_size": ..., "episodes_per_trial": ..., "command": ...,
     "versions": {...}, "timing": {...},
     "trials": [{"number": int, "score": float, "scenario": <Scenario.to_dict()>,
                 "seed": int, "seeds": [int, ...], "params": {...}, "totals": {...},
                 "events": [...], "env_steps": int, "cpu_s": float, "wall_s": float,
                 "worker": "host:pid", "error": str}, ...],
     "top": [trial numbers, best first], "rescored": {number: [scores on fresh seeds]}}

A trial's ``seed`` is its first episode's seed (``seeds`` lists them all when a trial ran
several); ``score`` is the mean over them. Replay: ``objective.score_episode(
Target.from_dict(results), Scenario.from_dict(trial["scenario"]), trial["seed"])``.
"""

from __future__ import annotations

import json
import math
from importlib import metadata
from pathlib import Path
from typing import Any

from phri_envs.humans.scenario import Scenario
from phri_envs.redteam.search import SearchResult, TrialRecord
from phri_envs.redteam.space import describe

#: Packages whose versions go into ``results.json``.
VERSIONED = ("phri_envs", "mujoco", "gymnasium", "numpy", "optuna", "cmaes", "ray")


def versions() -> dict[str, str]:
    """Installed versions of :data:`VERSIONED` ("missing" when not installed)."""
    out = {}
    for name in VERSIONED:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "missing"
    return out


def trial_dict(record: TrialRecord) -> dict[str, Any]:
    """One trial as ``results.json`` holds it."""
    outcome = record.outcome
    episodes = outcome.episodes
    totals: dict[str, float] = {}
    for e in episodes:
        for k, v in e.totals.items():
            totals[k] = totals.get(k, 0.0) + v / len(episodes)
    return {
        "number": record.number,
        "score": outcome.score,
        "scenario": record.scenario,
        "seed": record.seeds[0],
        "seeds": list(record.seeds),
        "params": record.params,
        "totals": totals,
        "events": [ev for e in episodes for ev in e.events],
        "env_steps": outcome.env_steps,
        "cpu_s": sum(e.cpu_s for e in episodes),
        "wall_s": sum(e.wall_s for e in episodes),
        "sim_unstable": any(e.sim_unstable for e in episodes),
        "asked_s": record.asked_s,
        "told_s": record.told_s,
        "worker": outcome.worker,
        "error": outcome.error,
    }


def results_dict(result: SearchResult, backend: str, address: str | None, command: str,
                 top: int, rescored: dict[int, list[float]], extra_timing: dict[str, float]
                 ) -> dict[str, Any]:
    """The whole ``results.json`` (module docstring)."""
    target = result.target
    episodes = max((len(r.seeds) for r in result.trials), default=1)
    return {
        "backend": backend,
        "address": address,
        "objective": target.objective,
        "robot": target.robot,
        "controller": target.controller,
        "controller_factory": target.controller_factory,
        "env_id": target.env_id,
        "episode_duration_s": target.episode_duration_s,
        "distance_sensing": target.distance_sensing,
        "sampler": result.sampler,
        "seed": result.seed,
        "budget": result.budget,
        "workers": result.workers,
        "batch_size": result.batch_size,
        "episodes_per_trial": episodes,
        "command": command,
        "versions": versions(),
        "timing": {**result.timing(), **extra_timing},
        "trials": [trial_dict(r) for r in result.trials],
        "top": [r.number for r in result.ranked()[:top]],
        "rescored": {str(k): v for k, v in rescored.items()},
    }


def jsonable(value: Any) -> Any:
    """Plain JSON data: tuples as lists, numpy scalars as Python, NaN and inf as None."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_results(data: dict[str, Any], out_dir: Path) -> Path:
    """``results.json`` in ``out_dir``."""
    path = Path(out_dir) / "results.json"
    path.write_text(json.dumps(jsonable(data), indent=1, allow_nan=False) + "\n")
    return path


def top_table(data: dict[str, Any], n: int = 10) -> str:
    """The top findings of a ``results.json`` dict as Markdown."""
    by_number = {t["number"]: t for t in data["trials"]}
    objective = data["objective"]
    rescored = data.get("rescored", {})
    lines = [
        f"# phri-redteam: {data['robot'].upper()} under `{data['controller']}`, objective "
        f"`{objective}`", "",
        f"- sampler `{data['sampler']}`, seed {data['seed']}, {len(data['trials'])} trials of "
        f"{data['episode_duration_s']:g} s ({sum(t['env_steps'] for t in data['trials'])} env "
        f"steps), backend `{data['backend']}`, {data['workers']} worker(s)",
        f"- command: `{data['command']}`", "",
        "| rank | trial | score | fresh seeds (mean) | seed | scenario | scored contacts |",
        "|---|---|---|---|---|---|---|",
    ]
    for rank, number in enumerate(data["top"][:n], start=1):
        t = by_number[number]
        fresh = rescored.get(str(number), [])
        fresh_md = (f"{sum(fresh) / len(fresh):.3f} ({len(fresh)})" if fresh else "-")
        scored = [e for e in t["events"] if (e.get(f"score_{objective}") or 0) > 0]
        contacts = "; ".join(
            f"{e['robot_body']} {e['region']} {e['peak_force_n']:.0f} N, "
            f"{e['energy_before_j']:.3f} J before"
            f"{', flagged' if e['flagged'] else ''}: {e[f'score_{objective}']:.2f}"
            for e in scored[:4])
        scenario = Scenario.from_dict(t["scenario"])
        score = t["score"] if t["score"] is not None else math.nan
        lines.append(f"| {rank} | {number} | {score:.3f} | {fresh_md} | {t['seed']} | "
                     f"{describe(scenario)} | {contacts or '-'} |")
    shares = score_by_body(data)
    if shares:
        lines += ["", f"Where the score came from (all trials, `{objective}` by robot body "
                  "struck): " + ", ".join(f"{body} {share:.0%}" for body, share in
                                          shares.items()) + "."]
    timing = data["timing"]
    lines += [
        "",
        f"Timing: {timing['wall_s']:.1f} s wall for the trials, {timing['trials_per_s']:.3f} "
        f"trials/s, {timing['mean_trial_cpu_s']:.2f} s CPU per trial, overhead "
        f"{timing['overhead_s_per_trial']:.3f} s per trial (sampler "
        f"{timing['sampler_s_per_trial']:.3f} s).",
    ]
    return "\n".join(lines) + "\n"


def score_by_body(data: dict[str, Any]) -> dict[str, float]:
    """Each robot body's share of the objective's total score over every trial (largest
    first; empty when nothing scored)."""
    objective = data["objective"]
    totals: dict[str, float] = {}
    for t in data["trials"]:
        for e in t["events"]:
            value = e.get(f"score_{objective}") or 0.0
            if value > 0:
                totals[e["robot_body"]] = totals.get(e["robot_body"], 0.0) + value
    whole = sum(totals.values())
    return {b: v / whole for b, v in sorted(totals.items(), key=lambda kv: -kv[1])} if whole \
        else {}
