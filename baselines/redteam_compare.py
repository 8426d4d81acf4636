"""The comparison of ``docs/redteam.md``: phri-redteam runs against the probe, the scripted
humans and the PPO adversary, at equal env steps; a Markdown table and a plot per case.

Inputs: the ``results.json`` of ``phri-redteam`` runs (one per sampler), and
``policies.evaluate_adversary --json`` files whose episodes give the other humans
(``hold_point``, ``scripted_random``, ``learned``; several files are joined, episodes in
seed order). The PPO adversary is a reference point at its training steps (the
checkpoint's sidecar). Run from the repository root::

    python -m baselines.redteam_compare --case kr5_missed_detection \\
        --runs out/redteam/kr5_missed_detection_{tpe,cmaes,random}/results.json \\
        --humans policies/checkpoints/kr5_missed_detection/evaluation.json \\
        --out docs/img/redteam_kr5_missed_detection.png
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from phri_envs.redteam.compare import Method, Reference, method_from_results, plot, table_md

#: Control period per robot (s): env steps of an episode of the other humans.
DT_S = {"kr5": 0.012, "lwr4": 0.015}
HUMANS = ("hold_point", "scripted_random")


def human_methods(files: list[Path], robot: str) -> list[Method]:
    """The probe's and the scripted humans' episodes from evaluation files."""
    episodes: dict[str, dict[int, tuple[float, float]]] = {h: {} for h in HUMANS}
    for path in files:
        for e in json.loads(Path(path).read_text())["episodes"]:
            if e["human"] in episodes:
                episodes[e["human"]][int(e["seed"])] = (float(e["score"]),
                                                        float(e["duration_s"]))
    out = []
    for human, by_seed in episodes.items():
        if by_seed:
            ordered = [by_seed[s] for s in sorted(by_seed)]
            out.append(Method(human, tuple(s for s, _ in ordered),
                              tuple(round(d / DT_S[robot]) for _, d in ordered)))
    return out


def ppo_reference(checkpoint_dir: Path) -> Reference | None:
    """The learned adversary's evaluated mean (deterministic policy) at its training steps."""
    evaluation, record = checkpoint_dir / "evaluation.json", checkpoint_dir / "model.json"
    if not (evaluation.exists() and record.exists()):
        return None
    learned = json.loads(evaluation.read_text())["summary"].get("learned")
    if learned is None:
        return None
    return Reference("ppo", float(learned["mean"]), float(learned["ci95"]),
                     int(json.loads(record.read_text())["steps"]), int(learned["episodes"]))


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", required=True, help="<robot>_<objective>")
    parser.add_argument("--runs", type=Path, nargs="+", default=[])
    parser.add_argument("--humans", type=Path, nargs="*", default=[])
    parser.add_argument("--budget", type=int, default=None,
                        help="the table at this many episodes of every method (default: each "
                             "its own; the plot always shows whole runs)")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    robot, objective = args.case.split("_", 1)
    methods = [method_from_results(json.loads(p.read_text())) for p in args.runs]
    methods += human_methods(args.humans, robot)
    cut = methods if args.budget is None else [
        Method(m.name, m.scores[: args.budget], m.env_steps[: args.budget]) for m in methods]
    checkpoint = Path(__file__).resolve().parents[1] / "policies" / "checkpoints" / args.case
    reference = ppo_reference(checkpoint)
    references = [reference] if reference is not None else []
    figure = plot(methods, references, f"{robot.upper()} {objective}", args.out)
    table = table_md(cut, references)
    print(table)
    firsts = {m.name: m.first_above(0.0) for m in methods}
    print("first episode scoring > 0 / top-10 mean > 0:", firsts)
    return {"table": table, "figure": str(figure), "first_above_0": firsts}


if __name__ == "__main__":
    main()
