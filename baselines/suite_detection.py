"""phri-bench suite "detection": the KR5 supervisor over random scenarios and seeds.

Each seed is one episode of ``DetectorShield(KR5Collab-v0, scenario="random")`` driven by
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

Both detectors, on the same scenarios and seeds: ``supervisor``, the paper's
(``DetectorShield`` as it comes), and ``learned``, ``DetectorShield(env,
detector=LearnedDetector.pretrained())`` (the learned body-collision detector OR-ed with the
supervisor's currents' test, ``phri_envs.shields.learned_detector``; it needs torch, the
``rl`` extra: without it only the supervisor runs). The random scenarios are a behaviour the
learned detector never saw in training (several people and events, clamps).

Rows: one per (detector, seed, class). Quick and full differ only by the seeds
``phri-bench`` passes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from phri_envs.bench.parallel import parallel_map
from phri_envs.bench.suite import SuiteOptions, SuiteResult

CLASSES = ("ee_collision", "body_collision", "intentional_contact",
           "collision_during_collaboration")


#: The detectors compared (module docstring).
DETECTORS = ("supervisor", "learned")


def _detectors() -> tuple[str, ...]:
    """The detectors this installation can run (the learned one needs torch)."""
    try:
        import torch  # noqa: F401
    except ImportError:
        return DETECTORS[:1]
    return DETECTORS


def episode(job: int | tuple[str, int]) -> dict[str, Any]:
    """One random-scenario episode (``seed`` or ``(detector, seed)``) under the paper's
    full system, or with the learned detector; its detection scores."""
    import gymnasium as gym

    import phri_envs  # noqa: F401
    from phri_envs.control import paper_policy
    from phri_envs.shields import DetectorShield, LearnedDetector

    detector, seed = ("supervisor", job) if isinstance(job, int) else job
    learned = None
    if detector == "learned":
        import torch

        torch.set_num_threads(1)  # one window per cycle: more threads only spin
        learned = LearnedDetector.pretrained()
    env = DetectorShield(gym.make("phri_envs/KR5Collab-v0", scenario="random"),
                         detector=learned)
    policy = paper_policy(env)
    obs, info = env.reset(seed=seed)
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        if terminated or truncated:
            break
    metrics = info["episode_metrics"]
    scenario = env.unwrapped.scenario
    env.close()
    return {
        "detector": detector, "seed": seed, "duration_s": float(metrics["duration_s"]),
        "n_scenario_events": len(scenario.events),
        "sim_unstable": bool(info.get("sim_unstable", False)),
        "window_s": float(metrics.get("detection_window_s", float("nan"))),
        "detection": {c: metrics["detection"][c] for c in CLASSES},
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


def plot(totals: dict[str, dict[str, Any]], out_dir: Path, detector: str = "supervisor"
         ) -> Path:
    """Histogram of the detection delays per class."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3.5))
    # Two RSI cycles per bin, from the scoring's lead (a detection up to 50 ms before the
    # simulator's onset counts) to past its 0.5 s window.
    bins = np.arange(-0.048, 0.55 + 1e-9, 0.012 * 2)
    for c in CLASSES:
        delays = np.array(totals[c]["delays_s"])
        if delays.size:
            ax.hist(delays, bins=bins, alpha=0.6, label=f"{c} ({delays.size})")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("detection delay (s): detection time minus contact onset")
    ax.set_ylabel("detections")
    ax.set_title("KR5 supervisor (Mariotti et al.) on random scenarios" if detector ==
                 "supervisor" else f"KR5 supervisor with the {detector} detector, random "
                 "scenarios")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    path = out_dir / ("detection_delays.png" if detector == "supervisor"
                      else f"detection_delays_{detector}.png")
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _fmt(x: float, scale: float = 1.0, digits: int = 2) -> str:
    return "-" if not np.isfinite(x) else f"{x * scale:.{digits}f}"


def run(options: SuiteOptions) -> SuiteResult:
    """Run the episodes (see the module docstring)."""
    detectors = _detectors()
    jobs = [(d, seed) for d in detectors for seed in options.seeds]
    everything = parallel_map(episode, jobs, options.workers, desc="detection")
    by_detector = {d: [e for e in everything if e["detector"] == d] for d in detectors}
    episodes = by_detector["supervisor"]
    rows = []
    for e in everything:
        for c in CLASSES:
            s = e["detection"][c]
            rows.append({
                "detector": e["detector"], "seed": e["seed"], "contact_class": c,
                "duration_s": e["duration_s"],
                "n_scenario_events": e["n_scenario_events"],
                "true_positives": s["true_positives"], "false_positives": s["false_positives"],
                "false_negatives": s["false_negatives"],
                "mean_delay_s": float(np.mean(s["delays_s"])) if s["delays_s"] else
                float("nan"),
                "sim_unstable": e["sim_unstable"],
            })
    totals = aggregate(episodes)
    figure = plot(totals, options.out_dir)
    totals_by = {d: aggregate(eps) for d, eps in by_detector.items()}
    minutes = sum(e["duration_s"] for e in episodes) / 60.0
    window = episodes[0]["window_s"] if episodes else float("nan")
    md = [
        "## detection: the KR5 supervisor on random scenarios", "",
        f"{len(episodes)} episodes of `DetectorShield(KR5Collab-v0, scenario=\"random\")` + "
        f"`paper_policy` (seeds {', '.join(str(e['seed']) for e in episodes)}; "
        f"{minutes:.1f} min of operation; matching window {window:g} s). Recall = TP / "
        "(TP + FN), precision = TP / (TP + FP); delays of the true positives. Target (the "
        "paper's experiment): every collision detected and classified, none falsely.", "",
        "| class | TP | FP | FN | recall | FN rate | precision | FP / min | delay median (ms) "
        "| p90 (ms) | max (ms) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in CLASSES:
        t = totals[c]
        md.append(
            f"| {c} | {t['true_positives']} | {t['false_positives']} | "
            f"{t['false_negatives']} | {_fmt(t['recall'])} | {_fmt(t['false_negative_rate'])} "
            f"| {_fmt(t['precision'])} | {_fmt(t['false_positives_per_min'])} | "
            f"{_fmt(t['delay_median_s'], 1e3, 0)} | {_fmt(t['delay_p90_s'], 1e3, 0)} | "
            f"{_fmt(t['delay_max_s'], 1e3, 0)} |"
        )
    unstable = [e["seed"] for e in episodes if e["sim_unstable"]]
    if unstable:
        md += ["", f"Episodes truncated by an unstable simulation: seeds {unstable}."]
    md += ["", f"![detection_delays]({options.out_dir.name}/{figure.name})"]
    figures = [figure]
    for d in detectors[1:]:
        t_d = totals_by[d]
        md += ["", f"The same episodes with the {d} detector (`DetectorShield(env, "
               "detector=LearnedDetector.pretrained())`: its body-collision verdict OR-ed "
               "with the currents' test; the rest of the supervisor unchanged):", "",
               "| class | TP | FP | FN | recall | precision | FP / min | delay median (ms) "
               "| p90 (ms) | supervisor: TP / FP / FN |",
               "|---|---|---|---|---|---|---|---|---|---|"]
        for c in CLASSES:
            t, ref = t_d[c], totals[c]
            md.append(
                f"| {c} | {t['true_positives']} | {t['false_positives']} | "
                f"{t['false_negatives']} | {_fmt(t['recall'])} | {_fmt(t['precision'])} | "
                f"{_fmt(t['false_positives_per_min'])} | {_fmt(t['delay_median_s'], 1e3, 0)} "
                f"| {_fmt(t['delay_p90_s'], 1e3, 0)} | {ref['true_positives']} / "
                f"{ref['false_positives']} / {ref['false_negatives']} |")
        figures.append(plot(t_d, options.out_dir, d))
        md += ["", f"![{figures[-1].stem}]({options.out_dir.name}/{figures[-1].name})"]
    if len(detectors) == 1:
        md += ["", "The learned detector was not run: torch (the `rl` extra) is missing."]
    return SuiteResult(name="detection", rows=rows, summary_md="\n".join(md),
                       figures=figures, data={"totals": totals, "episodes": episodes,
                                              "totals_by_detector": totals_by,
                                              "episodes_by_detector": by_detector})
