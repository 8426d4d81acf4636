"""phri-bench suite "detection_map": where the KR5's collision detectors fail, cell by cell.

A grid of single strikes (``baselines.detection_trials``): struck part (link 1 ... link 6,
the tool) x strike speed x direction (from the front, the side, above) x what the robot is
doing (moving at the task's speed, slowly at 30 % of it, stopped), several seeds per cell
(each seed: another moment of the task, other sensor noise). Each strike is recorded once
as the RSI stream and every detector is run on the recording as ``DetectorShield`` runs it
(``detection_trials.replay``; up to its first event the shielded robot would have received
the same commands, so that event's time and class are the closed loop's):

- ``supervisor``: Mariotti et al.'s supervisor (the paper's full system, the shield's
  default);
- ``learned_or``: ``DetectorShield(env, detector=LearnedDetector.pretrained())``, the
  learned detector OR-ed with the supervisor's currents' test (the default rule);
- ``learned_replace``: the same with ``SupervisorParams(external_body_rule="replace")``,
  the learned detector alone deciding the body collisions.

A strike is scored by the detector's first event (``detection_trials.first_event_outcome``):
detected (the right class, ``body_collision`` for a link and ``ee_collision`` for the tool,
within the scoring window of ``metrics.detection_scoring``: 50 ms before to 0.5 s after the
contact's onset), wrong class, missed, or an alarm before the strike. Strikes are binned by
the robot body the person *actually* touched first (the ground truth's first contact event,
``mini45`` counted with the tool), not by the aim: a strike that lands elsewhere is counted
where it landed and reported as a miss of its target (``missed_target``); a strike that
touched nothing is counted apart (``no_contact``).

False alarms: contact-free runs of the robot on random paths at the task's speed bounds
(``phri_envs.control.task_pace``), every detection a false positive, per hour (replayed on
the recording: after a false stop the real robot would stand for a second and resume).

Quick: one seed of every part from the front and the side at 1 m/s while the robot does its
task, and 2 min of contact-free motion. Full: every part x 0.3, 0.5, 0.8, 1.1, 1.5, 2.0 m/s
x the three directions x the three activities x up to 3 seeds (``--seeds``, first three),
and 60 one-minute contact-free runs (1 h). The learned variants need torch (the ``rl``
extra); without it the suite maps the supervisor alone and says so.

Rows: one per (strike, detector). Figures: per detector, recall heatmaps by landed part
against speed, direction and activity (``recall_<detector>.png``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from baselines.detection_trials import (
    MAP_BODIES,
    VARIANTS,
    ContactFreeRun,
    StrikeTrial,
    body_group,
    false_alarms,
    first_event_outcome,
    run_contact_free,
    run_strike,
    variant_detections,
)
from phri_envs.bench.parallel import parallel_map
from phri_envs.bench.suite import SuiteOptions, SuiteResult

#: Strike speeds of the full grid (m/s): 0.3 to the ISO 13855 hand speed 2.0.
FULL_SPEEDS_M_S = (0.3, 0.5, 0.8, 1.1, 1.5, 2.0)
FULL_DIRECTIONS = ("front", "side", "above")
FULL_ACTIVITIES = ("task", "slow", "stopped")
QUICK_SPEEDS_M_S = (1.0,)
QUICK_DIRECTIONS = ("front", "side")
QUICK_ACTIVITIES = ("task",)
#: Contact-free minutes (quick, full) and the length of one run (s).
FREE_MINUTES = (2.0, 60.0)
FREE_RUN_S = 60.0
#: Seeds of the map's episodes start here (disjoint from the training data's, 100 000 to
#: 499 999, ``baselines.train_detector.SPLIT_SEED_BASE``).
SEED_BASE = 600_000
FREE_SEED_BASE = 700_000
#: The target of the issue's benchmark: strikes at this speed or faster.
TARGET_SPEED_M_S = 0.5


@lru_cache(maxsize=1)
def _learned() -> Any | None:
    """The shipped learned detector, or None without torch."""
    try:
        import torch  # noqa: F401
    except ImportError:
        return None
    from phri_envs.shields import LearnedDetector

    return LearnedDetector.pretrained()


def _variants() -> tuple[str, ...]:
    return VARIANTS if _learned() is not None else ("supervisor",)


def strike_rows(trial: StrikeTrial) -> list[dict[str, Any]]:
    """One strike, every detector: a row each (module docstring)."""
    rec = run_strike(trial)
    first = rec.first_contact()
    landed = body_group(first["robot_body"]) if first else "none"
    base = {**trial.as_dict(), "landed_on": landed,
            "missed_target": first is not None and landed != body_group(trial.target),
            "contact_segment": first["segment"] if first else "none",
            "onset_s": first["onset_s"] if first else math.nan,
            "sim_unstable": rec.sim_unstable}
    detections = variant_detections(rec, _learned(), _variants())
    return [{**base, "detector": v, **first_event_outcome(rec, detections[v]),
             "false_alarms": false_alarms(rec, detections[v])} for v in detections]


def free_rows(run: ContactFreeRun) -> list[dict[str, Any]]:
    """One contact-free run, every detector: its detections (all false positives)."""
    rec = run_contact_free(run)
    detections = variant_detections(rec, _learned(), _variants())
    return [{**run.as_dict(), "detector": v, "false_alarms": len(detections[v]),
             "duration_s": rec.n_cycles * rec.dt_s,
             "alarm_times_s": [t for t, _ in detections[v]]} for v in detections]


def grid(options: SuiteOptions) -> list[StrikeTrial]:
    """The strikes of the quick or full grid."""
    if options.quick:
        speeds, directions, activities, seeds = (QUICK_SPEEDS_M_S, QUICK_DIRECTIONS,
                                                 QUICK_ACTIVITIES, options.seeds[:1])
    else:
        speeds, directions, activities, seeds = (FULL_SPEEDS_M_S, FULL_DIRECTIONS,
                                                 FULL_ACTIVITIES, options.seeds[:3])
    trials = []
    cell = 0
    for body in MAP_BODIES:
        for direction in directions:
            for speed in speeds:
                for activity in activities:
                    for seed in seeds:
                        trials.append(StrikeTrial(body, direction, speed, activity,
                                                  SEED_BASE + 100 * cell + seed))
                    cell += 1
    return trials


def _cell_stats(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    hits = [r for r in rows if r["outcome"] == "detected"]
    delays = [r["delay_s"] for r in hits]
    return {"n": len(rows), "detected": len(hits),
            "recall": len(hits) / len(rows) if rows else math.nan,
            "wrong_class": sum(r["outcome"] == "wrong_class" for r in rows),
            "early_alarm": sum(r["outcome"] == "early_alarm" for r in rows),
            "delay_median_s": float(np.median(delays)) if delays else math.nan,
            "delay_p90_s": float(np.percentile(delays, 90)) if delays else math.nan}


def aggregate(rows: Sequence[dict[str, Any]], free: Sequence[dict[str, Any]]
              ) -> dict[str, Any]:
    """Per detector: overall figures, and per landed part x speed / direction / activity."""
    out: dict[str, Any] = {}
    for variant in dict.fromkeys(r["detector"] for r in rows):
        mine = [r for r in rows if r["detector"] == variant and r["outcome"] != "no_contact"]
        fast = [r for r in mine if r["speed_m_s"] >= TARGET_SPEED_M_S]
        body = [r for r in fast if r["landed_on"] != "tool"]
        hours = sum(r["duration_s"] for r in free if r["detector"] == variant) / 3600.0
        alarms = sum(r["false_alarms"] for r in free if r["detector"] == variant)
        entry = {
            "all": _cell_stats(mine), "fast": _cell_stats(fast), "fast_body": _cell_stats(body),
            "contact_free_hours": hours, "false_alarms": alarms,
            "false_alarms_per_hour": alarms / hours if hours else math.nan,
            "by": {},
        }
        for axis in ("speed_m_s", "direction", "activity"):
            cells: dict[str, dict[str, Any]] = {}
            for part in MAP_BODIES:
                for value in sorted({r[axis] for r in mine}, key=str):
                    sel = [r for r in mine if r["landed_on"] == part and r[axis] == value]
                    if sel:
                        cells[f"{part}|{value}"] = _cell_stats(sel)
            entry["by"][axis] = cells
        out[variant] = entry
    return out


def heatmap(totals: dict[str, Any], variant: str, out_dir: Path) -> Path:
    """Recall of one detector by landed part against speed, direction and activity."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes_names = ("speed_m_s", "direction", "activity")
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), width_ratios=[6, 3, 3])
    for ax, axis in zip(axes, axes_names, strict=True):
        cells = totals[variant]["by"][axis]
        values = sorted({k.split("|", 1)[1] for k in cells},
                        key=lambda v: float(v) if axis == "speed_m_s" else v)
        grid_ = np.full((len(MAP_BODIES), len(values)), np.nan)
        for i, part in enumerate(MAP_BODIES):
            for j, value in enumerate(values):
                c = cells.get(f"{part}|{value}")
                if c is None:
                    continue
                grid_[i, j] = c["recall"]
                ax.text(j, i, f"{c['detected']}/{c['n']}", ha="center", va="center",
                        fontsize=7, color="k")
        im = ax.imshow(grid_, vmin=0.0, vmax=1.0, cmap="RdYlGn", aspect="auto")
        ax.set_xticks(range(len(values)), values, fontsize=8)
        ax.set_yticks(range(len(MAP_BODIES)), MAP_BODIES, fontsize=8)
        ax.set_xlabel({"speed_m_s": "strike speed (m/s)", "direction": "direction",
                       "activity": "robot"}[axis])
    axes[0].set_ylabel("body struck first (ground truth)")
    fig.colorbar(im, ax=axes, fraction=0.02, label="recall (detected / strikes)")
    fig.suptitle(f"KR5 detection map: {variant} (right class within the scoring window)")
    path = out_dir / f"recall_{variant}.png"
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return path


def _fmt(x: float, scale: float = 1.0, digits: int = 2) -> str:
    return "-" if not np.isfinite(x) else f"{x * scale:.{digits}f}"


def summary(rows: Sequence[dict[str, Any]], free: Sequence[dict[str, Any]],
            totals: dict[str, Any], figures: Sequence[Path], options: SuiteOptions) -> str:
    """The suite's Markdown section."""
    variants = list(totals)
    strikes = [r for r in rows if r["detector"] == variants[0]]
    landed = [r for r in strikes if r["outcome"] != "no_contact"]
    md = [
        "## detection_map: where the KR5's collision detectors fail", "",
        f"{len(strikes)} single strikes ({'quick' if options.quick else 'full'} grid; "
        f"`baselines.suite_detection_map`), each recorded once and replayed through every "
        "detector as `DetectorShield` runs it; scored by the detector's first event (the "
        "right class within 50 ms before to 0.5 s after the contact). Binned by the body "
        f"touched first: {len(landed)} landed, "
        f"{sum(r['missed_target'] for r in landed)} of them elsewhere than aimed, "
        f"{len(strikes) - len(landed)} touched nothing. False alarms over "
        f"{totals[variants[0]]['contact_free_hours'] * 60:.0f} min of contact-free random "
        "tasks.", "",
        "| detector | strikes | recall | recall >= 0.5 m/s | body, >= 0.5 m/s | wrong class "
        "| alarm before | delay median (ms) | p90 (ms) | false alarms / h |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for v in variants:
        t = totals[v]
        md.append(
            f"| {v} | {t['all']['n']} | {_fmt(t['all']['recall'])} | "
            f"{_fmt(t['fast']['recall'])} | {_fmt(t['fast_body']['recall'])} "
            f"({t['fast_body']['detected']}/{t['fast_body']['n']}) | {t['all']['wrong_class']} "
            f"| {t['all']['early_alarm']} | {_fmt(t['all']['delay_median_s'], 1e3, 0)} | "
            f"{_fmt(t['all']['delay_p90_s'], 1e3, 0)} | {_fmt(t['false_alarms_per_hour'])} "
            f"({t['false_alarms']} in {t['contact_free_hours']:.2f} h) |")
    directions = sorted({r["direction"] for r in strikes})
    md += ["", "Recall by body struck first and direction, strikes >= "
           f"{TARGET_SPEED_M_S} m/s (detected / strikes; "
           + ", ".join(variants) + "):", "",
           "| body | " + " | ".join(directions) + " |",
           "|---|" + "---|" * len(directions)]
    for part in MAP_BODIES:
        cells = []
        for d in directions:
            parts = []
            for v in variants:
                sel = [r for r in rows if r["detector"] == v and r["landed_on"] == part
                       and r["direction"] == d and r["speed_m_s"] >= TARGET_SPEED_M_S]
                s = _cell_stats(sel)
                parts.append("-" if not sel else f"{s['detected']}/{s['n']}")
            cells.append(" / ".join(parts))
        md.append(f"| {part} | " + " | ".join(cells) + " |")
    md += ["", "Where the strikes landed (by target aimed at): "]
    for target in MAP_BODIES:
        mine = [r for r in strikes if r["target"] == target]
        where: dict[str, int] = {}
        for r in mine:
            where[r["landed_on"]] = where.get(r["landed_on"], 0) + 1
        md.append(f"- {target}: " + ", ".join(f"{k} {n}" for k, n in sorted(where.items())))
    if "supervisor" in variants and len(variants) == 1:
        md += ["", "The learned detector was not run: torch (the `rl` extra) is missing."]
    md += [""] + [f"![{p.stem}]({options.out_dir.name}/{p.name})" for p in figures]
    return "\n".join(md)


def run(options: SuiteOptions) -> SuiteResult:
    """Run the grid and the contact-free runs (module docstring)."""
    trials = grid(options)
    n_free = max(1, round(FREE_MINUTES[0 if options.quick else 1] * 60.0 / FREE_RUN_S))
    runs = [ContactFreeRun("random_task", FREE_RUN_S, FREE_SEED_BASE + i) for i in range(n_free)]
    nested = parallel_map(_job, [("strike", t) for t in trials] + [("free", r) for r in runs],
                          options.workers, desc="detection_map")
    rows = [row for job, rs in zip(trials + runs, nested, strict=True)
            if isinstance(job, StrikeTrial) for row in rs]
    free = [row for job, rs in zip(trials + runs, nested, strict=True)
            if isinstance(job, ContactFreeRun) for row in rs]
    totals = aggregate(rows, free)
    figures = [heatmap(totals, v, options.out_dir) for v in totals]
    md = summary(rows, free, totals, figures, options)
    return SuiteResult(name="detection_map", rows=rows, summary_md=md, figures=figures,
                       data={"totals": totals, "contact_free": free})


def _job(job: tuple[str, Any]) -> list[dict[str, Any]]:
    kind, spec = job
    return strike_rows(spec) if kind == "strike" else free_rows(spec)
