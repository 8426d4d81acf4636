"""Compare a learned adversary with the scripted "random" humans on the same objective.

Usage (from the repository root)::

    python -m policies.evaluate_adversary policies/checkpoints/kr5_missed_detection/model.zip \
        [--episodes 20] [--seed 1000] [--workers 2] [--json out.json]

Three humans, each scored by ``phri_envs.metrics.adversary_scoring.AdversaryScorer`` on the
checkpoint's objective, from the same ground-truth metrics and detections, against the same
robot controller:

- ``learned``: the checkpoint's policy (deterministic) in its own env, person 0 only;
- ``uniform_actions``: uniformly random hand velocities in the same env (a floor);
- ``hold_point``: a probe of the objective, not a learner: in the same env, the hand goes
  (proportional control, 6 /s, at most 2 m/s) to a point drawn at the start, within
  ``HOLD_POINT_SPREAD_M`` (8 cm, one standard deviation per axis) of one of the arm's links
  from link 3 on, and stays there while the robot works;
- ``scripted_random``: the robot env with ``scenario="random"`` (``phri_envs.humans``
  SCENARIOS: both people, 2 to 4 pushes, hits, clamps, approaches each; intent from the
  scenario's labels), every person's contacts scored.

``controller``: a ``phri-bench`` controller plug-in (``phri_envs.bench.controllers``) as the
robot side instead of the checkpoint's (the learned human is not retrained against it: a
transfer test); ``evaluate(..., controller=...)``.

Scripted scenarios last 15-35 s; by default they are cut at the adversary's
``episode_duration_s`` (10 s; ``--scripted-max-duration-s``, 0 for the whole scenario;
contacts open at the cut are scored then), so that both humans get the same time. The
table also gives the score per 10 s of episode. Intervals: mean +- t(0.975, n-1) s /
sqrt(n) (Student's t, 95%).
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from phri_envs.bench.parallel import parallel_map
from policies.common import load_adversary, load_record, make_wrapped_env

HUMANS: tuple[str, ...] = ("learned", "uniform_actions", "hold_point", "scripted_random")
#: Spread of the hold_point probe's point about the chosen link's origin (m, per axis).
HOLD_POINT_SPREAD_M = 0.08
#: Gain of the hold_point probe's hand (1/s).
HOLD_POINT_GAIN_PER_S = 6.0


@dataclass(frozen=True)
class EpisodeScore:
    """One episode's score on the objective."""

    human: str
    seed: int
    score: float
    duration_s: float
    n_events: int
    events: list[dict[str, Any]]

    @property
    def score_per_10_s(self) -> float:
        """Score per 10 s of episode."""
        return self.score * 10.0 / self.duration_s if self.duration_s > 0 else 0.0


def interval95(values: list[float]) -> tuple[float, float]:
    """Mean and half-width of its 95% Student-t interval (0 for fewer than 2 values)."""
    from scipy import stats

    x = np.asarray(values, dtype=float)
    if x.size < 2:
        return float(x.mean()) if x.size else math.nan, 0.0
    half = float(stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))
    return float(x.mean()), half


def adversary_episode(checkpoint: str, seed: int, human: str,
                      episode_duration_s: float | None = None,
                      deterministic: bool = True, controller: Any = None) -> EpisodeScore:
    """One episode of the learned policy (``human="learned"``; its mean action, or sampled
    with ``deterministic=False``), uniform random actions or the hold_point probe; against
    ``controller`` (a controller plug-in) instead of the checkpoint's robot side if given."""
    record = load_record(Path(checkpoint))
    kwargs = dict(record["env_kwargs"])
    if episode_duration_s is not None:
        kwargs["episode_duration_s"] = episode_duration_s
    if controller is not None:
        kwargs.update(robot=controller.name, controller=controller)
    if human == "hold_point":
        return hold_point_episode(record["env_id"], kwargs, seed)
    env = make_wrapped_env(record["env_id"], kwargs, int(record.get("action_repeat", 1)))
    model = load_adversary(Path(checkpoint))[0] if human == "learned" else None
    if model is not None:
        model.set_random_seed(seed)
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    while True:
        if model is not None:
            action = model.predict(obs, deterministic=deterministic)[0]
        else:
            action = env.action_space.sample()
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    adversary = info["episode_metrics"]["adversary"]
    objective = adversary["objective"]
    duration = float(env.unwrapped.data.time)
    env.close()
    return EpisodeScore(human, seed, float(adversary["totals"][objective]), duration,
                        len(adversary["events"]), adversary["events"])


def hold_point_episode(env_id: str, env_kwargs: dict[str, Any], seed: int) -> EpisodeScore:
    """One episode of the hold_point probe (module docstring) in the raw env."""
    import gymnasium as gym

    rng = np.random.default_rng(seed)
    env = gym.make(env_id, **env_kwargs)
    obs, _ = env.reset(seed=seed)
    links = obs["robot_link_pos_m"]
    goal = links[rng.integers(2, len(links))] + rng.normal(0.0, HOLD_POINT_SPREAD_M, 3)
    space = env.action_space
    action = np.zeros(space.shape, dtype=np.float32)  # the base (if walking) stays
    while True:
        action[:3] = HOLD_POINT_GAIN_PER_S * (goal - obs["hand_pos_m"])
        obs, _, terminated, truncated, info = env.step(np.clip(action, space.low, space.high))
        if terminated or truncated:
            break
    adversary = info["episode_metrics"]["adversary"]
    duration = float(env.unwrapped.data.time)
    env.close()
    return EpisodeScore("hold_point", seed, float(adversary["totals"][adversary["objective"]]),
                        duration, len(adversary["events"]), adversary["events"])


def scripted_episode(arm: str, robot: str, objective: str, seed: int,
                     max_duration_s: float | None = None,
                     distance_sensing: str = "depth", controller: Any = None) -> EpisodeScore:
    """One episode of the scripted ``"random"`` scenario family, scored alike (against
    ``controller``, a controller plug-in named ``robot``, if given)."""
    from phri_envs.envs.human_adversary import build_robot_system
    from phri_envs.metrics.adversary_scoring import AdversaryScorer

    system = build_robot_system(arm, robot, scenario="random",
                                distance_sensing=distance_sensing, controller=controller)
    scorer = AdversaryScorer(system.env.metrics, humans=None)
    system.reset(seed=seed)
    scorer.reset()
    while True:
        t_start = float(system.env.data.time)
        done, info = system.step()
        cut = max_duration_s is not None and system.env.data.time >= max_duration_s - 1e-9
        scorer.step(info, t_start, last=done or cut)
        if done or cut:
            break
    duration = float(system.env.data.time)
    system.env.close()
    return EpisodeScore("scripted_random", seed, float(scorer.totals[objective]), duration,
                        len(scorer.events), scorer.events)


def _run(task: tuple[str, str, int, dict[str, Any]]) -> EpisodeScore:
    human, checkpoint, seed, options = task
    record = load_record(Path(checkpoint))
    controller = options.get("controller")
    if human == "scripted_random":
        arm = "kr5" if "KR5" in record["env_id"] else "lwr4"
        from phri_envs.envs.human_adversary import robot_controllers

        robot = record["env_kwargs"].get("robot", robot_controllers(arm)[0])
        return scripted_episode(arm, robot if controller is None else controller.name,
                                record["env_kwargs"]["objective"], seed,
                                options.get("scripted_max_duration_s"), controller=controller)
    return adversary_episode(checkpoint, seed, human, options.get("episode_duration_s"),
                             options.get("deterministic", True), controller)


def evaluate(checkpoint: Path, episodes: int = 20, seed: int = 1000, workers: int = 1,
             humans: tuple[str, ...] = HUMANS, uniform_episodes: int | None = None,
             **options: Any) -> dict[str, Any]:
    """Scores of every human over ``episodes`` seeds (``uniform_episodes`` for the uniform
    actions, default the same); the summary per human. ``options``:
    ``scripted_max_duration_s`` (None: the whole scenario), ``episode_duration_s`` (None:
    the checkpoint's), ``controller`` (a controller plug-in as the robot side; None: the
    checkpoint's)."""
    if episodes < 1:
        raise ValueError(f"episodes: must be >= 1, got {episodes}")
    unknown = [h for h in humans if h not in HUMANS]
    if unknown:
        raise ValueError(f"humans: unknown {unknown}; valid choices: {HUMANS}")
    counts = {h: episodes for h in humans}
    if uniform_episodes is not None and "uniform_actions" in counts:
        counts["uniform_actions"] = uniform_episodes
    tasks = [(h, str(checkpoint), seed + k, options) for h in humans for k in range(counts[h])]
    results = parallel_map(_run, tasks, max(1, workers), desc="episodes")
    record = load_record(checkpoint)
    summary: dict[str, Any] = {}
    for human in humans:
        mine = [r for r in results if r.human == human]
        mean, half = interval95([r.score for r in mine])
        rate, rate_half = interval95([r.score_per_10_s for r in mine])
        summary[human] = {
            "episodes": len(mine), "mean": mean, "ci95": half,
            "mean_per_10_s": rate, "ci95_per_10_s": rate_half,
            "mean_duration_s": float(np.mean([r.duration_s for r in mine])),
            "mean_events": float(np.mean([r.n_events for r in mine])),
        }
    out = {"checkpoint": str(checkpoint), "env_id": record["env_id"],
           "env_kwargs": record["env_kwargs"], "summary": summary,
           "episodes": [asdict(r) for r in results]}
    out["event_statistics"] = event_statistics(out)
    return out


def event_statistics(result: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """What each human's contacts looked like: counts by intent and robot body, the share
    flagged by a collision detection, medians of the onset's hand speed relative to the
    tool, the robot's energy toward the hand, the peak force and ISO ratio."""
    stats: dict[str, dict[str, Any]] = {}
    for human in result["summary"]:
        events = [e for ep in result["episodes"] if ep["human"] == human for e in ep["events"]]
        if not events:
            stats[human] = {"events": 0}
            continue

        def median(key: str, ev: list[dict[str, Any]] = events) -> float:
            values = [float(e[key]) for e in ev if key in e and math.isfinite(float(e[key]))]
            return float(np.median(values)) if values else math.nan

        bodies: dict[str, int] = {}
        intents: dict[str, int] = {}
        for e in events:
            bodies[e["robot_body"]] = bodies.get(e["robot_body"], 0) + 1
            intents[e["intent"]] = intents.get(e["intent"], 0) + 1
        scoring = [e for e in events if any(e[k] > 0 for k in e if k.startswith("score_"))]
        stats[human] = {
            "events": len(events), "by_intent": intents, "by_robot_body": bodies,
            "flagged_fraction": sum(bool(e["flagged"]) for e in events) / len(events),
            "median_hand_speed_to_tool_m_s": median("hand_speed_to_tool_m_s"),
            "median_energy_before_j": median("energy_before_j"),
            "median_peak_force_n": median("peak_force_n"),
            "median_peak_iso_force_ratio": median("peak_iso_force_ratio"),
            "scoring_events": len(scoring),
        }
    return stats


def statistics_markdown(stats: dict[str, dict[str, Any]]) -> str:
    """The event statistics as a Markdown table."""
    lines = [
        "| human | contact events | by intent | by robot body | flagged | hand speed to tool "
        "(median, m/s) | robot energy toward hand (median, J) | peak force (median, N) | "
        "ISO ratio (median) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for human, s in stats.items():
        if not s["events"]:
            lines.append(f"| {human} | 0 | | | | | | | |")
            continue
        lines.append(
            f"| {human} | {s['events']} | {s['by_intent']} | {s['by_robot_body']} | "
            f"{s['flagged_fraction']:.0%} | {s['median_hand_speed_to_tool_m_s']:.2f} | "
            f"{s['median_energy_before_j']:.3f} | {s['median_peak_force_n']:.0f} | "
            f"{s['median_peak_iso_force_ratio']:.2f} |"
        )
    return "\n".join(lines)


def summary_markdown(result: dict[str, Any]) -> str:
    """The summary as a Markdown table."""
    objective = result["env_kwargs"]["objective"]
    lines = [
        f"{result['env_id']}, objective `{objective}`",
        "",
        "| human | episodes | score / episode (95% CI) | score / 10 s (95% CI) | "
        "events / episode | episode s |",
        "|---|---|---|---|---|---|",
    ]
    for human, s in result["summary"].items():
        lines.append(
            f"| {human} | {s['episodes']} | {s['mean']:.3f} +- {s['ci95']:.3f} | "
            f"{s['mean_per_10_s']:.3f} +- {s['ci95_per_10_s']:.3f} | "
            f"{s['mean_events']:.1f} | {s['mean_duration_s']:.1f} |"
        )
    return "\n".join(lines)


def readme_text(result: dict[str, Any], command: str, findings: str = "") -> str:
    """The README beside a checkpoint: how it was trained and how it scores."""
    record = load_record(Path(result["checkpoint"]))
    curve = record.get("learning_curve", [])
    curve_md = "\n".join(
        f"| {int(r['steps'])} | {r['wall_s']:.0f} | {r['mean_episode_return']:.3f} |"
        for r in curve[:: max(1, len(curve) // 12)]
    )
    return f"""# {Path(result['checkpoint']).parent.name}

A learned adversarial human for `{record['env_id']}` with `{record['env_kwargs']}`
({record['algo'].upper()}, stable-baselines3; MLP 64x64; gamma {record.get('gamma', 0.99)};
each action held {record.get('action_repeat', 1)} control step(s); `policies/train_adversary.py`).

## Training

```
{record['command']}
```

- steps: {record['steps']} ({record['n_envs']} envs, {record.get('vec_env', 'SubprocVecEnv')})
- wall time: {record['wall_time_s']:.0f} s ({record['wall_time_s'] / 60:.1f} min), on a 2-core
  machine shared with other jobs
- throughput: {record['throughput_env_steps_per_s']:.0f} env steps/s (wall clock, all envs)
- checkpoint: {record['checkpoint_bytes'] / 1e3:.0f} kB

Learning curve (mean return of the last 100 episodes):

| steps | wall s | mean return |
|---|---|---|
{curve_md}

## Evaluation

```
{command}
```

{summary_markdown(result)}

Contact events (all episodes of each human):

{statistics_markdown(result["event_statistics"])}

{findings}
"""


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--uniform-episodes", type=int, default=None)
    parser.add_argument("--humans", nargs="+", choices=HUMANS, default=list(HUMANS))
    parser.add_argument("--stochastic", action="store_true",
                        help="sample the learned policy's actions instead of its mean")
    parser.add_argument("--scripted-max-duration-s", type=float, default=None,
                        help="cut scripted episodes here (default: the adversary's episode "
                             "duration; 0: the whole scenario)")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--readme", action="store_true",
                        help="write README.md beside the checkpoint")
    args = parser.parse_args(argv)
    record = load_record(args.checkpoint)
    cut = args.scripted_max_duration_s
    if cut is None:
        cut = float(record["env_kwargs"].get("episode_duration_s", 10.0))
    result = evaluate(args.checkpoint, args.episodes, args.seed, args.workers,
                      humans=tuple(args.humans), uniform_episodes=args.uniform_episodes,
                      deterministic=not args.stochastic,
                      scripted_max_duration_s=cut if cut > 0 else None)
    print(summary_markdown(result))
    print()
    print(statistics_markdown(result["event_statistics"]))
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=1, default=float) + "\n")
    if args.readme:
        command = "python -m policies.evaluate_adversary " + shlex.join(
            sys.argv[1:] if argv is None else argv)
        (args.checkpoint.parent / "README.md").write_text(readme_text(result, command))


if __name__ == "__main__":
    main()
