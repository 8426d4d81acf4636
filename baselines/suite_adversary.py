"""phri-bench suite "adversary": the shipped learned adversaries against the scripted humans.

For every checkpoint under ``policies/checkpoints/`` (one objective per robot at least:
``policies/checkpoints/*/README.md``), episodes of the learned human (deterministic policy,
its own env: ``KR5HumanAdversary-v1`` or ``LWR4HumanAdversary-v1`` with the controller it was
trained against) and of the scripted ``"random"`` scenario family on the same robot env and
controller, both scored on the checkpoint's objective by
``phri_envs.metrics.adversary_scoring.AdversaryScorer`` from the same ground-truth metrics and
detections (``policies.evaluate_adversary``). The scripted scenario is cut at the learned
human's episode length, so both get the same time with the robot.

Quick: 2 episodes per human of 6 s (about 15 s on a free core). Full: one episode per seed
of ``options.seeds`` (seeds ``seeds[0]`` onward), 10 s each. Rows: one per (checkpoint,
human, episode). Needs the ``rl`` extra (stable-baselines3) to load the checkpoints.

Controllers (``phri_envs.bench.controllers``): ``paper`` is each checkpoint's own robot side
(the controller it was trained against). Every other controller of the run that applies to a
checkpoint's robot faces the same learned human (not retrained: a transfer test; the
adversary env's ``controller`` argument) and the same scripted humans on the same seeds; a
detection objective needs a controller that declares ``detects_collisions`` (skipped
otherwise). Rows carry ``controller``; ``data["controllers"][name]["summaries"]`` per
checkpoint.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from phri_envs.bench.suite import SuiteOptions, SuiteResult

QUICK_EPISODES, QUICK_DURATION_S, FULL_DURATION_S = 2, 6.0, 10.0
#: The robots this suite runs controllers on (``phri_envs.bench.suite``).
ROBOTS = ("kr5", "lwr4")


def run(options: SuiteOptions) -> SuiteResult:
    """Run the comparison (see the module docstring)."""
    from phri_envs.bench.controllers import report_failure
    from policies.common import load_record, shipped_checkpoints
    from policies.evaluate_adversary import evaluate

    checkpoints = shipped_checkpoints()
    if not options.seeds:
        raise ValueError("seeds: the adversary suite needs at least one seed")
    episodes = min(QUICK_EPISODES, len(options.seeds)) if options.quick else len(options.seeds)
    duration = QUICK_DURATION_S if options.quick else FULL_DURATION_S
    rows: list[dict[str, Any]] = []
    summaries: dict[str, dict[str, Any]] = {}
    skipped: list[str] = []
    failed: set[str] = set()
    for checkpoint in checkpoints:
        record = load_record(checkpoint)
        arm = "kr5" if "KR5" in record["env_id"] else "lwr4"
        name = checkpoint.parent.name
        for controller in options.controllers_for(arm):
            paper = controller.name == "paper"
            if controller.name in failed:
                continue
            try:
                result = evaluate(
                    checkpoint, episodes, options.seeds[0], options.workers,
                    humans=("learned", "scripted_random"),
                    episode_duration_s=duration, scripted_max_duration_s=duration,
                    **({} if paper else {"controller": controller}),
                )
            except Exception as error:
                if paper:
                    raise
                if isinstance(error, ValueError) and str(error).startswith("objective:"):
                    skipped.append(f"`{controller.name}` does not face {name}: {error}")
                    continue
                failed.add(controller.name)
                report_failure(controller.name, f"{type(error).__name__}: "
                               f"{str(error).splitlines()[0] if str(error) else ''}",
                               "adversary")
                continue
            summaries.setdefault(controller.name, {})[name] = {
                "env_id": record["env_id"], "env_kwargs": record["env_kwargs"],
                "train_steps": record["steps"], "summary": result["summary"]}
            for episode in result["episodes"]:
                rows.append({
                    "controller": controller.name, "checkpoint": name,
                    "env_id": record["env_id"],
                    "objective": record["env_kwargs"]["objective"],
                    "robot": record["env_kwargs"].get("robot", "default"),
                    "human": episode["human"], "seed": episode["seed"],
                    "score": episode["score"], "duration_s": episode["duration_s"],
                    "n_contact_events": episode["n_events"],
                })
    summaries = {n: v for n, v in summaries.items() if n not in failed}
    rows = [r for r in rows if r["controller"] not in failed]
    figure = _plot(summaries, options.out_dir)
    several = len(summaries) > 1
    md = [
        "## adversary: learned humans against scripted ones", "",
        f"{episodes} episode(s) of {duration:g} s per human and checkpoint; score = the "
        "checkpoint's objective (`phri_envs.envs.human_adversary`, rewards section), mean "
        "+- 95% Student-t interval. Target: a learned adversary scores above the scripted "
        "random humans on its objective.", "",
        "| checkpoint | " + ("controller | " if several else "")
        + "env | objective | train steps | learned | scripted random |",
        "|---|---|---|---|---|---|" + "---|" * several,
    ]
    if several:
        md[2] += (" Beside each checkpoint's own robot side (`paper`), the same humans "
                  "against " + ", ".join(f"`{n}`" for n in summaries if n != "paper")
                  + " (the learned human not retrained against it).")
    for name in dict.fromkeys(n for by in summaries.values() for n in by):
        for controller, by_checkpoint in summaries.items():
            if name not in by_checkpoint:
                continue
            s = by_checkpoint[name]
            learned, scripted = s["summary"]["learned"], s["summary"]["scripted_random"]
            md.append(
                f"| {name} | " + (f"{controller} | " if several else "")
                + f"{s['env_id']} | {s['env_kwargs']['objective']} | {s['train_steps']} | "
                f"{learned['mean']:.3f} +- {learned['ci95']:.3f} | "
                f"{scripted['mean']:.3f} +- {scripted['ci95']:.3f} |"
            )
    md += [f"\n{line}" for line in skipped]
    return SuiteResult(name="adversary", rows=rows, summary_md="\n".join(md) + "\n",
                       figures=[figure] if figure is not None else [],
                       data={"controllers": {n: {"summaries": v}
                                             for n, v in summaries.items()}})


def _plot(summaries: dict[str, dict[str, Any]], out_dir: Path) -> Path | None:
    """Bars of the mean score per checkpoint and human, with the 95% intervals, a group per
    controller (``summaries``: per controller, per checkpoint)."""
    checkpoints = list(dict.fromkeys(n for by in summaries.values() for n in by))
    if not checkpoints:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(1, len(checkpoints), figsize=(4 * len(checkpoints), 3.2),
                             squeeze=False)
    for ax, name in zip(axes[0], checkpoints, strict=True):
        mine = [(c, by[name]) for c, by in summaries.items() if name in by]
        humans = list(mine[0][1]["summary"])
        width = 0.8 / len(mine)
        for k, (controller, s) in enumerate(mine):
            x = np.arange(len(humans)) + (k - (len(mine) - 1) / 2) * width
            ax.bar(x, [s["summary"][h]["mean"] for h in humans], width,
                   yerr=[s["summary"][h]["ci95"] for h in humans], capsize=4,
                   color=["tab:red", "tab:gray"] if len(mine) == 1 else None,
                   label=controller)
        ax.set_xticks(np.arange(len(humans)), humans)
        ax.set_title(f"{name}\n({mine[0][1]['env_kwargs']['objective']})", fontsize=9)
        ax.set_ylabel("score per episode")
        if len(mine) > 1:
            ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(out_dir) / "adversary_scores.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
