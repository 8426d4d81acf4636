"""phri-bench suite "adversary": the shipped learned adversaries against the scripted humans.

For every checkpoint under ``policies/checkpoints/`` (one objective per robot at least:
``policies/checkpoints/*/README.md``), episodes of the learned human (deterministic policy,
its own env: ``KR5HumanAdversary-v0`` or ``LWR4HumanAdversary-v0`` with the controller it was
trained against) and of the scripted ``"random"`` scenario family on the same robot env and
controller, both scored on the checkpoint's objective by
``phri_envs.metrics.adversary_scoring.AdversaryScorer`` from the same ground-truth metrics and
detections (``policies.evaluate_adversary``). The scripted scenario is cut at the learned
human's episode length, so both get the same time with the robot.

Quick: 2 episodes per human of 6 s (about 15 s on a free core). Full: one episode per seed
of ``options.seeds`` (seeds ``seeds[0]`` onward), 10 s each. Rows: one per (checkpoint,
human, episode). Needs the ``rl`` extra (stable-baselines3) to load the checkpoints.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from phri_envs.bench.suite import SuiteOptions, SuiteResult

QUICK_EPISODES, QUICK_DURATION_S, FULL_DURATION_S = 2, 6.0, 10.0


def run(options: SuiteOptions) -> SuiteResult:
    """Run the comparison (see the module docstring)."""
    from policies.common import load_record, shipped_checkpoints
    from policies.evaluate_adversary import evaluate

    checkpoints = shipped_checkpoints()
    if not options.seeds:
        raise ValueError("seeds: the adversary suite needs at least one seed")
    episodes = min(QUICK_EPISODES, len(options.seeds)) if options.quick else len(options.seeds)
    duration = QUICK_DURATION_S if options.quick else FULL_DURATION_S
    rows: list[dict[str, Any]] = []
    summaries: dict[str, Any] = {}
    for checkpoint in checkpoints:
        record = load_record(checkpoint)
        result = evaluate(
            checkpoint, episodes, options.seeds[0], options.workers,
            humans=("learned", "scripted_random"),
            episode_duration_s=duration, scripted_max_duration_s=duration,
        )
        name = checkpoint.parent.name
        summaries[name] = {"env_id": record["env_id"], "env_kwargs": record["env_kwargs"],
                           "train_steps": record["steps"], "summary": result["summary"]}
        for episode in result["episodes"]:
            rows.append({
                "checkpoint": name, "env_id": record["env_id"],
                "objective": record["env_kwargs"]["objective"],
                "robot": record["env_kwargs"].get("robot", "default"),
                "human": episode["human"], "seed": episode["seed"],
                "score": episode["score"], "duration_s": episode["duration_s"],
                "n_contact_events": episode["n_events"],
            })
    figure = _plot(summaries, options.out_dir)
    md = [
        "## adversary: learned humans against scripted ones", "",
        f"{episodes} episode(s) of {duration:g} s per human and checkpoint; score = the "
        "checkpoint's objective (`phri_envs.envs.human_adversary`, rewards section), mean "
        "+- 95% Student-t interval. Target: a learned adversary scores above the scripted "
        "random humans on its objective.", "",
        "| checkpoint | env | objective | train steps | learned | scripted random |",
        "|---|---|---|---|---|---|",
    ]
    for name, s in summaries.items():
        learned, scripted = s["summary"]["learned"], s["summary"]["scripted_random"]
        md.append(
            f"| {name} | {s['env_id']} | {s['env_kwargs']['objective']} | {s['train_steps']} | "
            f"{learned['mean']:.3f} +- {learned['ci95']:.3f} | "
            f"{scripted['mean']:.3f} +- {scripted['ci95']:.3f} |"
        )
    return SuiteResult(name="adversary", rows=rows, summary_md="\n".join(md) + "\n",
                       figures=[figure] if figure is not None else [],
                       data={"summaries": summaries})


def _plot(summaries: dict[str, Any], out_dir: Path) -> Path | None:
    """Bars of the mean score per checkpoint and human, with the 95% intervals."""
    if not summaries:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(summaries), figsize=(4 * len(summaries), 3.2),
                             squeeze=False)
    for ax, (name, s) in zip(axes[0], summaries.items(), strict=True):
        humans = list(s["summary"])
        means = [s["summary"][h]["mean"] for h in humans]
        halves = [s["summary"][h]["ci95"] for h in humans]
        ax.bar(humans, means, yerr=halves, capsize=4, color=["tab:red", "tab:gray"])
        ax.set_title(f"{name}\n({s['env_kwargs']['objective']})", fontsize=9)
        ax.set_ylabel("score per episode")
    fig.tight_layout()
    path = Path(out_dir) / "adversary_scores.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
