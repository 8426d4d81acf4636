"""phri-bench suite "detection": the KR5 supervisor over random scenarios and seeds.

Each seed is one episode of ``DetectorShield(KR5Collab-v1, scenario="random")`` driven by
``phri_envs.control.paper_policy`` (Mariotti et al.'s full system): the seed draws the random
scenario (2 to 4 events per person: pushes, hits, clamps, approaches; ``humans.scenarios``) and
the sensor noise. The scores come from the shield's ``info["episode_metrics"]["detection"]``
(``phri_envs.metrics.detection_scoring``: a detection is a true positive when a ground-truth
contact of the class it names began within [t - window, t + lead] and was not matched before,
a false positive otherwise; a contact no detection of its class matched is a false negative).

Per contact class, over all episodes:

- recall ``TP / (TP + FN)`` (the true-positive rate over ground-truth contacts) and its
  complement, the false-negative rate ``FN / (TP + FN)``;
- precision ``TP / (TP + FP)`` and false positives per minute of operation;
- the detection delay (detection time minus contact onset) distribution: median, 90th
  percentile, max, and a histogram (``detection_delays.png``).

Controllers (``phri_envs.bench.controllers``): every controller of the run that applies to
the KR5 plays the same episodes (same random scenarios, same seeds), ``paper`` (the paper's
full system above) first; each is scored from its own ``info["detection"]`` by the same rule
(``metrics.detection_scoring.EpisodeDetections``), a controller that reports none as
detecting nothing. The table gets one row per class and controller, the histogram one panel
per controller.

Rows: one per (controller, seed, class). Quick and full differ only by the seeds
``phri-bench`` passes. ``data["controllers"][name]``: ``totals`` and ``episodes``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from phri_envs.bench.controllers import Controller, run_episode, run_jobs
from phri_envs.bench.suite import SuiteOptions, SuiteResult
from phri_envs.metrics.detection_scoring import DETECTION_WINDOW_S

CLASSES = ("ee_collision", "body_collision", "intentional_contact",
           "collision_during_collaboration")
#: The robots this suite runs controllers on (``phri_envs.bench.suite``).
ROBOTS = ("kr5",)


def _random_scenario_env() -> Any:
    import gymnasium as gym

    import phri_envs  # noqa: F401

    return gym.make("phri_envs/KR5Collab-v1", scenario="random")


def episode(job: tuple[Controller, int]) -> dict[str, Any]:
    """One random-scenario episode of ``(controller, seed)``; its detection scores."""
    controller, seed = job
    run = run_episode(controller, _random_scenario_env, seed, score_detections=True)
    metrics = run.info["episode_metrics"]
    return {
        "seed": seed, "duration_s": float(metrics["duration_s"]),
        "n_scenario_events": len(run.base.scenario.events),
        "sim_unstable": run.sim_unstable,
        "window_s": DETECTION_WINDOW_S,
        "detection": {c: run.detection[c] for c in CLASSES},
    }


def aggregate(episodes: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per class: totals, rates and delay statistics over the episodes."""
    minutes = sum(e["duration_s"] for e in episodes) / 60.0
    out = {}
    for c in CLASSES:
        tp = sum(e["detection"][c]["true_positives"] for e in episodes)
        fp = sum(e["detection"][c]["false_positives"] for e in episodes)
        fn = sum(e["detection"][c]["false_negatives"] for e in episodes)
        delays = [d for e in episodes for d in e["detection"][c]["delays_s"]]
        out[c] = {
            "true_positives": tp, "false_positives": fp, "false_negatives": fn,
            "recall": tp / (tp + fn) if tp + fn else float("nan"),
            "false_negative_rate": fn / (tp + fn) if tp + fn else float("nan"),
            "precision": tp / (tp + fp) if tp + fp else float("nan"),
            "false_positives_per_min": fp / minutes if minutes else float("nan"),
            "delay_median_s": float(np.median(delays)) if delays else float("nan"),
            "delay_p90_s": float(np.percentile(delays, 90)) if delays else float("nan"),
            "delay_max_s": float(np.max(delays)) if delays else float("nan"),
            "delays_s": delays,
        }
    return out


def plot(totals: dict[str, dict[str, dict[str, Any]]], out_dir: Path) -> Path:
    """Histogram of the detection delays per class, one panel per controller (``totals``:
    per controller, :func:`aggregate`'s)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(totals), 1, figsize=(8, 3.5 * len(totals)), squeeze=False,
                             sharex=True)
    # Two RSI cycles per bin, from the scoring's lead (a detection up to 50 ms before the
    # simulator's onset counts) to past its 0.5 s window.
    bins = np.arange(-0.048, 0.55 + 1e-9, 0.012 * 2)
    for ax, (name, by_class) in zip(axes[:, 0], totals.items(), strict=True):
        for c in CLASSES:
            delays = np.array(by_class[c]["delays_s"])
            if delays.size:
                ax.hist(delays, bins=bins, alpha=0.6, label=f"{c} ({delays.size})")
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_ylabel("detections")
        ax.set_title("KR5 supervisor (Mariotti et al.) on random scenarios" if len(totals) == 1
                     else f"{name} on random scenarios")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("detection delay (s): detection time minus contact onset")
    fig.tight_layout()
    path = out_dir / "detection_delays.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _fmt(x: float, scale: float = 1.0, digits: int = 2) -> str:
    return "-" if not np.isfinite(x) else f"{x * scale:.{digits}f}"


def run(options: SuiteOptions) -> SuiteResult:
    """Run the episodes (see the module docstring)."""
    controllers = options.controllers_for("kr5")
    jobs = [(c, seed) for c in controllers for seed in options.seeds]
    done = run_jobs(episode, jobs, options.workers, desc="detection", suite="detection")
    ran = [c.name for c in done.ran(controllers)]
    by_controller = {name: [e for (c, _), e in zip(done.jobs, done.results, strict=True)
                            if c.name == name and e is not None] for name in ran}
    rows = []
    for name, episodes in by_controller.items():
        for e in episodes:
            for c in CLASSES:
                s = e["detection"][c]
                rows.append({
                    "controller": name, "seed": e["seed"], "contact_class": c,
                    "duration_s": e["duration_s"], "n_scenario_events": e["n_scenario_events"],
                    "true_positives": s["true_positives"],
                    "false_positives": s["false_positives"],
                    "false_negatives": s["false_negatives"],
                    "mean_delay_s": float(np.mean(s["delays_s"])) if s["delays_s"] else
                    float("nan"),
                    "sim_unstable": e["sim_unstable"],
                })
    totals = {name: aggregate(episodes) for name, episodes in by_controller.items()}
    figure = plot(totals, options.out_dir)
    episodes = by_controller["paper"]
    minutes = sum(e["duration_s"] for e in episodes) / 60.0
    several = len(ran) > 1
    md = [
        "## detection: the KR5 supervisor on random scenarios", "",
        f"{len(episodes)} episodes of `DetectorShield(KR5Collab-v1, scenario=\"random\")` + "
        f"`paper_policy` (seeds {', '.join(str(e['seed']) for e in episodes)}; "
        f"{minutes:.1f} min of operation; matching window {DETECTION_WINDOW_S:g} s). Recall "
        "= TP / (TP + FN), precision = TP / (TP + FP); delays of the true positives. Target "
        "(the paper's experiment): every collision detected and classified, none falsely.", "",
    ]
    if several:
        md[2] = md[2].replace(" episodes of ", " episodes per controller: `paper`, ", 1) + (
            f" The same episodes under {', '.join(f'`{n}`' for n in ran[1:])}, each scored "
            "from its own `info[\"detection\"]`.")
        md[-1:] = ["", "| class | controller | TP | FP | FN | recall | FN rate | precision | "
                   "FP / min | delay median (ms) | p90 (ms) | max (ms) |",
                   "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    else:
        md += ["| class | TP | FP | FN | recall | FN rate | precision | FP / min | delay median "
               "(ms) | p90 (ms) | max (ms) |",
               "|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in CLASSES:
        for name in ran:
            t = totals[name][c]
            md.append(
                f"| {c} | " + (f"{name} | " if several else "")
                + f"{t['true_positives']} | {t['false_positives']} | "
                f"{t['false_negatives']} | {_fmt(t['recall'])} | "
                f"{_fmt(t['false_negative_rate'])} | {_fmt(t['precision'])} | "
                f"{_fmt(t['false_positives_per_min'])} | {_fmt(t['delay_median_s'], 1e3, 0)} | "
                f"{_fmt(t['delay_p90_s'], 1e3, 0)} | {_fmt(t['delay_max_s'], 1e3, 0)} |"
            )
    for name in ran:
        unstable = [e["seed"] for e in by_controller[name] if e["sim_unstable"]]
        if unstable:
            md += ["", "Episodes truncated by an unstable simulation"
                   + (f" ({name})" if several else "") + f": seeds {unstable}."]
    md += ["", f"![detection_delays]({options.out_dir.name}/{figure.name})"]
    data = {"controllers": {name: {"totals": totals[name], "episodes": by_controller[name]}
                            for name in ran}}
    return SuiteResult(name="detection", rows=rows, summary_md="\n".join(md),
                       figures=[figure], data=data)
