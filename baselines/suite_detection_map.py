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
touched nothing is counted apart (``no_contact``), as is one the person cannot make from
any stance at that moment (``infeasible``: the humans' planner refuses it, e.g. link 2
from above, where the hand would meet link 3 first).

Observability (``detection_trials.observability``, from the ground truth, never a detector
input): per strike the joint torques its contacts caused (J_c^T f, substep by substep)
over the drive gains, against the current noise of the interface. A strike whose implied
current change stays below ``detection_trials.OBSERVABLE_SNR`` noise standard deviations on
every joint even at its peak is *not observable* in the currents: no detector of the
currents can catch it without false alarms. Recall is reported over all strikes and over
the observable ones (tables, targets, the heatmaps' second row).

False alarms: contact-free runs of the robot on random paths at the task's speed bounds
(``phri_envs.control.task_pace``), every detection a false positive, per hour (replayed on
the recording: after a false stop the real robot would stand for a second and resume).

Quick: one seed of every part from the front and the side at 1 m/s while the robot does its
task, and 2 min of contact-free motion. Full: every part x 0.3, 0.5, 0.8, 1.1, 1.5, 2.0 m/s
x the three directions x the three activities x up to 3 seeds (``--seeds``, first three),
and 60 one-minute contact-free runs (1 h). The learned variants need torch (the ``rl``
extra); without it the suite maps the supervisor alone and says so.

The paper's scenario (80 s, seven events) in the loop: ``DetectorShield`` + ``paper_policy``
with each detector (the learned ones must keep its 7 of 7 without a false positive). The
learned detector's CPU time per RSI cycle (``LearnedDetector.step``, ``time.process_time``
over a recorded strike, best of 3 passes) is measured in the same run.

The summary sets the figures against the issue's targets for the learned detector (recall
>= 0.95 on strikes at 0.5 m/s or faster on every link and direction, median delay <= 24 ms,
<= 1 false alarm per hour, the paper scenario 7 of 7 with no false positive): met or MISSED,
as measured (the quick grid is too small to settle them: run ``--full``).

Rows: one per (strike, detector). Figures: per detector, recall heatmaps by landed part
against speed, direction and activity (``recall_<detector>.png``). Not in the quick default
selection (``QUICK_DEFAULT``): it takes minutes even quick; name it with ``--suite``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from baselines.detection_trials import (
    MAP_BODIES,
    OBSERVABLE_SNR,
    VARIANTS,
    ContactFreeRun,
    CurrentObservability,
    StrikeTrial,
    body_group,
    false_alarms,
    first_event_outcome,
    observability,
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
#: The learned detector's targets: recall per cell (link x direction) on strikes at
#: TARGET_SPEED_M_S or faster, median delay (s), false alarms per hour.
TARGET_RECALL, TARGET_DELAY_MEDIAN_S, TARGET_FALSE_ALARMS_PER_H = 0.95, 0.024, 1.0
#: phri-bench: not in the default selection (minutes even quick).
QUICK_DEFAULT = False
#: Seed of the paper-scenario episode.
PAPER_SEED = 0


@lru_cache(maxsize=1)
def _learned() -> Any | None:
    """The shipped learned detector, or None without torch."""
    try:
        import torch
    except ImportError:
        return None
    from phri_envs.shields import LearnedDetector

    # One window per cycle is too small for intra-op threads: on a shared machine they
    # only spin (LearnedDetector's docstring); suite processes run one thread each.
    torch.set_num_threads(1)
    return LearnedDetector.pretrained()


def _variants() -> tuple[str, ...]:
    return VARIANTS if _learned() is not None else ("supervisor",)


#: Outcomes of strikes that did not touch the robot: left out of every recall.
NOT_STRUCK = ("no_contact", "infeasible")


def _struck(row: dict[str, Any]) -> bool:
    return row["outcome"] not in NOT_STRUCK


def strike_rows(trial: StrikeTrial) -> list[dict[str, Any]]:
    """One strike, every detector: a row each (module docstring). A strike the humans'
    planner refuses gives rows with outcome ``infeasible`` and its reason."""
    from phri_envs.humans.feasibility import InfeasibleError

    try:
        rec = run_strike(trial)
    except InfeasibleError as error:
        return [{**trial.as_dict(), "landed_on": "none", "missed_target": False,
                 "contact_segment": "none", "onset_s": math.nan, "sim_unstable": False,
                 "observable": None, "current_snr_peak": math.nan,
                 "current_snr_cycle": math.nan, "current_snr_measured": math.nan,
                 "observable_joint": 0,
                 "peak_torque_nm": [], "detector": v, "outcome": "infeasible",
                 "expected_class": None, "delay_s": math.nan, "first_event": "none",
                 "false_alarms": 0, "reason": str(error).split(";")[0]}
                for v in _variants()]
    first = rec.first_contact()
    landed = body_group(first["robot_body"]) if first else "none"
    seen = observability(rec)
    base = {**trial.as_dict(), "landed_on": landed,
            "missed_target": first is not None and landed != body_group(trial.target),
            "contact_segment": first["segment"] if first else "none",
            "onset_s": first["onset_s"] if first else math.nan,
            "sim_unstable": rec.sim_unstable,
            "observable": seen["observable"], "current_snr_peak": seen["snr_peak"],
            "current_snr_cycle": seen["snr_cycle"], "current_snr_measured": seen["snr_measured"],
            "observable_joint": seen["joint"],
            "peak_torque_nm": seen["peak_torque_nm"]}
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


def paper_rows(variant: str) -> list[dict[str, Any]]:
    """The paper's scenario in the loop (``DetectorShield`` + ``paper_policy``) with one
    detector variant: per contact class the true and false positives and the misses."""
    import dataclasses

    import gymnasium as gym

    import phri_envs  # noqa: F401
    from phri_envs.control import SupervisorParams, paper_policy
    from phri_envs.shields import DetectorShield

    rule = {"learned_or": "or", "learned_replace": "replace"}.get(variant)
    params = None if rule is None else dataclasses.replace(SupervisorParams(),
                                                           external_body_rule=rule)
    env = DetectorShield(gym.make("phri_envs/KR5Collab-v1", scenario="paper"), params,
                         detector=None if rule is None else _learned())
    policy = paper_policy(env)
    obs, info = env.reset(seed=PAPER_SEED)
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        if terminated or truncated:
            break
    env.close()
    scores = info["episode_metrics"]["detection"]
    return [{"detector": variant, "contact_class": c, "true_positives": v["true_positives"],
             "false_positives": v["false_positives"], "false_negatives": v["false_negatives"]}
            for c, v in scores.items() if isinstance(v, dict) and "true_positives" in v]


def inference_us_per_cycle() -> float:
    """CPU time of one ``LearnedDetector.step`` (us) over a recorded strike (module
    docstring); NaN without torch."""
    if _learned() is None:
        return math.nan
    from baselines.train_detector import us_per_cycle

    rec = run_strike(StrikeTrial("link4", "side", 1.0, "task", SEED_BASE - 1))
    return us_per_cycle(_learned(), rec)


def targets(totals: dict[str, Any], rows: Sequence[dict[str, Any]],
            paper: Sequence[dict[str, Any]], variant: str) -> list[tuple[str, str, str]]:
    """The learned detector's targets for one variant: (target, measured, verdict), the
    verdict "met", "MISSED" or "not settled" (a false-alarm rate from less than an hour
    with at most one alarm; a map without a cell or the paper run)."""
    t = totals[variant]

    def lowest(only_observable: bool) -> tuple[tuple[float, str], int]:
        cells = []
        for part in MAP_BODIES:
            if part == "tool":
                continue
            for d in sorted({r["direction"] for r in rows}):
                sel = [r for r in rows if r["detector"] == variant and r["landed_on"] == part
                       and r["direction"] == d and r["speed_m_s"] >= TARGET_SPEED_M_S
                       and _struck(r) and (not only_observable or r.get("observable"))]
                if sel:
                    cells.append((_cell_stats(sel)["recall"], f"{part} from the {d}"))
        return (min(cells) if cells else (math.nan, "none")), len(cells)

    worst, n_cells = lowest(False)
    worst_seen, n_seen = lowest(True)
    mine = [p for p in paper if p["detector"] == variant]
    tp = sum(p["true_positives"] for p in mine)
    fp = sum(p["false_positives"] for p in mine)
    fn = sum(p["false_negatives"] for p in mine)
    def verdict(settled: bool, met: bool) -> str:
        return "not settled" if not settled else "met" if met else "MISSED"

    hours, alarms = t["contact_free_hours"], t["false_alarms"]
    return [
        (f"recall >= {TARGET_RECALL} on every link x direction cell, >= {TARGET_SPEED_M_S} "
         "m/s", f"lowest {_fmt(worst[0])} ({worst[1]}; {n_cells} cells)",
         verdict(bool(n_cells), bool(worst[0] >= TARGET_RECALL))),
        (f"the same over the strikes observable in the currents (>= {OBSERVABLE_SNR:g} noise "
         "std)", f"lowest {_fmt(worst_seen[0])} ({worst_seen[1]}; {n_seen} cells)",
         verdict(bool(n_seen), bool(worst_seen[0] >= TARGET_RECALL))),
        (f"median delay <= {TARGET_DELAY_MEDIAN_S * 1e3:.0f} ms",
         f"{_fmt(t['all']['delay_median_s'], 1e3, 0)} ms",
         verdict(bool(np.isfinite(t["all"]["delay_median_s"])),
                 bool(t["all"]["delay_median_s"] <= TARGET_DELAY_MEDIAN_S))),
        (f"<= {TARGET_FALSE_ALARMS_PER_H:g} false alarm per hour",
         f"{alarms} in {hours:.2f} h",
         # More alarms than the target allows in one hour settle it before the hour is up.
         verdict(hours >= 1.0 or alarms > TARGET_FALSE_ALARMS_PER_H,
                 hours >= 1.0 and alarms / hours <= TARGET_FALSE_ALARMS_PER_H)),
        ("paper scenario 7 of 7, no false positive",
         f"{tp} TP, {fp} FP, {fn} FN" if mine else "not run",
         verdict(bool(mine), tp == 7 and fp == 0 and fn == 0)),
    ]


@dataclass(frozen=True)
class MapGrid:
    """The axes of a map (module docstring): every part of :data:`MAP_BODIES` x these.

    Attributes:
        speeds_m_s, directions, activities: the grid's values.
        seeds: seeds per cell (each cell's episode seeds are ``SEED_BASE + 100 cell + s``;
            a cell is one part, direction, speed and activity, numbered over the full
            grid's axes so that a smaller grid's cells keep their seeds).
        free_minutes: contact-free random-task minutes (runs of ``FREE_RUN_S``).
    """

    speeds_m_s: tuple[float, ...]
    directions: tuple[str, ...]
    activities: tuple[str, ...]
    seeds: tuple[int, ...]
    free_minutes: float

    def __post_init__(self) -> None:
        for name, values, valid in (("directions", self.directions, FULL_DIRECTIONS),
                                    ("activities", self.activities, FULL_ACTIVITIES)):
            bad = [v for v in values if v not in valid]
            if bad or not values:
                raise ValueError(f"{name}: {bad or 'empty'} not allowed; valid: {list(valid)}")
        if not self.speeds_m_s or any(not 0.1 <= v <= 3.0 for v in self.speeds_m_s):
            raise ValueError(f"speeds_m_s: each in [0.1, 3.0] m/s, got {self.speeds_m_s}")
        if not self.seeds or any(not 0 <= v < 100 for v in self.seeds):
            raise ValueError(f"seeds: each in 0-99, got {self.seeds}")
        if self.free_minutes < 0:
            raise ValueError(f"free_minutes: must be >= 0, got {self.free_minutes}")

    @classmethod
    def of(cls, options: SuiteOptions) -> MapGrid:
        """The quick or the full grid (module docstring)."""
        if options.quick:
            return cls(QUICK_SPEEDS_M_S, QUICK_DIRECTIONS, QUICK_ACTIVITIES,
                       tuple(options.seeds[:1]), FREE_MINUTES[0])
        return cls(FULL_SPEEDS_M_S, FULL_DIRECTIONS, FULL_ACTIVITIES,
                   tuple(options.seeds[:3]), FREE_MINUTES[1])

    def strikes(self) -> list[StrikeTrial]:
        """Every strike of the grid."""
        trials = []
        for body in MAP_BODIES:
            for direction in self.directions:
                for speed in self.speeds_m_s:
                    for activity in self.activities:
                        cell = _cell_number(body, direction, speed, activity)
                        trials.extend(StrikeTrial(body, direction, speed, activity,
                                                  SEED_BASE + 100 * cell + seed)
                                      for seed in self.seeds)
        return trials

    def free_runs(self) -> list[ContactFreeRun]:
        """The contact-free runs."""
        n = round(self.free_minutes * 60.0 / FREE_RUN_S)
        return [ContactFreeRun("random_task", FREE_RUN_S, FREE_SEED_BASE + i) for i in range(n)]


def _cell_number(body: str, direction: str, speed_m_s: float, activity: str) -> int:
    """A cell's number on the full grid's axes (other speeds after them, by value)."""
    speeds = list(FULL_SPEEDS_M_S)
    i_speed = (speeds.index(speed_m_s) if speed_m_s in speeds
               else len(speeds) + round(100 * speed_m_s))
    n_d, n_a = len(FULL_DIRECTIONS), len(FULL_ACTIVITIES)
    return (((MAP_BODIES.index(body) * n_d + FULL_DIRECTIONS.index(direction)) * 400
             + i_speed) * n_a + FULL_ACTIVITIES.index(activity))


def grid(options: SuiteOptions) -> list[StrikeTrial]:
    """The strikes of the quick or full grid."""
    return MapGrid.of(options).strikes()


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
        mine = [r for r in rows if r["detector"] == variant and _struck(r)]
        fast = [r for r in mine if r["speed_m_s"] >= TARGET_SPEED_M_S]
        body = [r for r in fast if r["landed_on"] != "tool"]
        seen = [r for r in body if r.get("observable")]
        hours = sum(r["duration_s"] for r in free if r["detector"] == variant) / 3600.0
        alarms = sum(r["false_alarms"] for r in free if r["detector"] == variant)
        entry = {
            "all": _cell_stats(mine), "fast": _cell_stats(fast), "fast_body": _cell_stats(body),
            "fast_body_observable": _cell_stats(seen),
            "observable_share": {"body_fast": len(seen) / len(body) if body else math.nan,
                                 "all": (sum(bool(r.get("observable")) for r in mine) / len(mine)
                                         if mine else math.nan)},
            "contact_free_hours": hours, "false_alarms": alarms,
            "false_alarms_per_hour": alarms / hours if hours else math.nan,
            "by": {}, "by_observable": {},
        }
        for axis in ("speed_m_s", "direction", "activity"):
            for key, pool in (("by", mine), ("by_observable",
                                             [r for r in mine if r.get("observable")])):
                cells: dict[str, dict[str, Any]] = {}
                for part in MAP_BODIES:
                    for value in sorted({r[axis] for r in mine}, key=str):
                        sel = [r for r in pool if r["landed_on"] == part and r[axis] == value]
                        if sel:
                            cells[f"{part}|{value}"] = _cell_stats(sel)
                entry[key][axis] = cells
        out[variant] = entry
    return out


def heatmap(totals: dict[str, Any], variant: str, out_dir: Path) -> Path:
    """Recall of one detector by landed part against speed, direction and activity."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes_names = ("speed_m_s", "direction", "activity")
    fig, axes = plt.subplots(2, 3, figsize=(13, 8.4), width_ratios=[6, 3, 3])
    for ax, (key, axis) in zip(axes.ravel(), [(k, a) for k in ("by", "by_observable")
                                               for a in axes_names], strict=True):
        cells = totals[variant][key][axis]
        values = sorted({k.split("|", 1)[1] for k in totals[variant]["by"][axis]},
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
    axes[0, 0].set_ylabel("body struck first (ground truth)\nall strikes")
    axes[1, 0].set_ylabel("body struck first (ground truth)\nobservable in the currents "
                          f"(>= {OBSERVABLE_SNR:g} noise std)")
    fig.colorbar(im, ax=axes, fraction=0.02, label="recall (detected / strikes)")
    fig.suptitle(f"KR5 detection map: {variant} (right class within the scoring window); "
                 "bottom: strikes observable in the currents only")
    path = out_dir / f"recall_{variant}.png"
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return path


def _fmt(x: float, scale: float = 1.0, digits: int = 2) -> str:
    return "-" if not np.isfinite(x) else f"{x * scale:.{digits}f}"


def summary(rows: Sequence[dict[str, Any]], free: Sequence[dict[str, Any]],
            totals: dict[str, Any], figures: Sequence[Path], options: SuiteOptions,
            paper: Sequence[dict[str, Any]] = (), us_per_cycle: float = math.nan,
            grid_: MapGrid | None = None) -> str:
    """The suite's Markdown section."""
    variants = list(totals)
    grid_name = "quick" if options.quick else "full"
    if grid_ is not None and grid_ != MapGrid.of(options):
        grid_name = (f"speeds {list(grid_.speeds_m_s)} m/s, {list(grid_.directions)}, "
                     f"{list(grid_.activities)}, {len(grid_.seeds)} seed(s) per cell")
    strikes = [r for r in rows if r["detector"] == variants[0]]
    landed = [r for r in strikes if _struck(r)]
    refused = sum(r["outcome"] == "infeasible" for r in strikes)
    md = [
        "## detection_map: where the KR5's collision detectors fail", "",
        f"{len(strikes)} single strikes ({grid_name} grid; "
        f"`baselines.suite_detection_map`), each recorded once and replayed through every "
        "detector as `DetectorShield` runs it; scored by the detector's first event (the "
        "right class within 50 ms before to 0.5 s after the contact). Binned by the body "
        f"touched first: {len(landed)} landed, "
        f"{sum(r['missed_target'] for r in landed)} of them elsewhere than aimed, "
        f"{len(strikes) - len(landed) - refused} touched nothing, {refused} refused by the "
        "humans' planner (infeasible). False alarms over "
        f"{totals[variants[0]]['contact_free_hours'] * 60:.0f} min of contact-free random "
        "tasks.", "",
        "| detector | strikes | recall | recall >= 0.5 m/s | body, >= 0.5 m/s | body, >= 0.5 "
        "m/s, observable | wrong class | alarm before | delay median (ms) | p90 (ms) | false "
        "alarms / h |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for v in variants:
        t = totals[v]
        o = t["fast_body_observable"]
        md.append(
            f"| {v} | {t['all']['n']} | {_fmt(t['all']['recall'])} | "
            f"{_fmt(t['fast']['recall'])} | {_fmt(t['fast_body']['recall'])} "
            f"({t['fast_body']['detected']}/{t['fast_body']['n']}) | {_fmt(o['recall'])} "
            f"({o['detected']}/{o['n']}) | {t['all']['wrong_class']} "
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
    md += _observability_section(rows, strikes, variants)
    md += ["", "Where the strikes landed (by target aimed at): "]
    for target in MAP_BODIES:
        mine = [r for r in strikes if r["target"] == target]
        where: dict[str, int] = {}
        for r in mine:
            where[r["landed_on"]] = where.get(r["landed_on"], 0) + 1
        md.append(f"- {target}: " + ", ".join(f"{k} {n}" for k, n in sorted(where.items())))
    if paper:
        md += ["", f"The paper's scenario in the loop (`DetectorShield` + `paper_policy`, seed "
               f"{PAPER_SEED}), all contact classes:", "",
               "| detector | TP | FP | FN |", "|---|---|---|---|"]
        for v in dict.fromkeys(p["detector"] for p in paper):
            mine = [p for p in paper if p["detector"] == v]
            md.append(f"| {v} | " + " | ".join(
                str(sum(p[k] for p in mine)) for k in ("true_positives", "false_positives",
                                                       "false_negatives")) + " |")
    for v in variants:
        if v == "supervisor":
            continue
        md += ["", f"Targets of the learned detector ({v}), as measured in this run "
               "(a false-alarm rate needs at least an hour of contact-free motion, `--full`, "
               "unless it already has more alarms than the target allows in one):", "",
               "| target | measured | verdict |", "|---|---|---|"]
        md += [f"| {a} | {b} | {ok} |" for a, b, ok in targets(totals, rows, paper, v)]
    if np.isfinite(us_per_cycle):
        md += ["", f"Learned detector inference: {us_per_cycle:.0f} us of CPU per RSI cycle "
               "(`LearnedDetector.step`, `time.process_time`, best of 3 passes over a "
               "recorded strike; the cycle is 12 000 us)."]
    if "supervisor" in variants and len(variants) == 1:
        md += ["", "The learned detector was not run: torch (the `rl` extra) is missing."]
    md += [""] + [f"![{p.stem}]({options.out_dir.name}/{p.name})" for p in figures]
    return "\n".join(md)


def _observability_section(rows: Sequence[dict[str, Any]], strikes: Sequence[dict[str, Any]],
                           variants: Sequence[str]) -> list[str]:
    """The summary's lines on the strikes the currents can show (module docstring)."""
    p = CurrentObservability.of_interface()
    floor = ", ".join(f"{k * n * p.snr_observable:.2f}" for k, n in
                      zip(p.drive_gain_nm_per_a, p.noise_a, strict=True))
    body = [r for r in strikes if _struck(r) and r["landed_on"] != "tool"
            and r["speed_m_s"] >= TARGET_SPEED_M_S]
    md = ["", "Observability in the currents (ground truth): a strike is observable when the "
          "joint torque its contacts caused (J_c^T f, at any physics substep within the "
          "scoring window), over the drive gain, reaches "
          f"{p.snr_observable:g} standard deviations of the current noise on some joint "
          f"(noise per joint {', '.join(f'{1e3 * n:.1f}' for n in p.noise_a)} mA: the "
          "interface's white noise and rounding; drive gains "
          f"{', '.join(f'{k:g}' for k in p.drive_gain_nm_per_a)} N m/A; so a contact torque "
          f"of at least {floor} N m on joints 1-6). Below it on every joint no detector of "
          f"the currents can see the strike. Body strikes >= {TARGET_SPEED_M_S} m/s: "
          f"{sum(bool(r['observable']) for r in body)} of {len(body)} observable; "
          f"{sum(r.get('current_snr_cycle', math.nan) >= p.snr_observable for r in body)} "
          "of them also with the torque averaged over an RSI cycle (the contact's impulse "
          "per cycle, a stricter reading). Both are bounds from above: the drives answer "
          "through the servo, and a 12 ms reading shows less.", ""]
    still = [r for r in body if np.isfinite(r.get("current_snr_measured", math.nan))]
    if still:
        shown = [r for r in still if r["current_snr_measured"] >= p.snr_observable]
        ratio = np.median([r["current_snr_measured"] / r["current_snr_peak"] for r in still
                           if r.get("current_snr_peak", 0) > 0] or [math.nan])
        caught = []
        for v in variants:
            hits = sum(1 for r in rows if r["detector"] == v and _struck(r)
                       and r["landed_on"] != "tool" and r["speed_m_s"] >= TARGET_SPEED_M_S
                       and r.get("current_snr_measured", 0.0) >= p.snr_observable
                       and r["outcome"] == "detected")
            caught.append(f"{v} {hits}/{len(shown)}")
        md += ["On a still robot the currents' answer is measured (the drives' noise-free "
               f"torque against its value before the strike): of {len(still)} body strikes "
               f">= {TARGET_SPEED_M_S} m/s on the still robot, {len(shown)} move a current "
               f"by {p.snr_observable:g} noise std or more (median measured / bound "
               f"{ratio:.2f}); recall over those: " + ", ".join(caught) + ".", ""]
    md += [
          "Observable body strikes >= 0.5 m/s by body struck first and direction (observable "
          "/ strikes), and recall over the observable ones (" + ", ".join(variants) + "):",
          "", "| body | " + " | ".join(sorted({r["direction"] for r in strikes})) + " |",
          "|---|" + "---|" * len({r["direction"] for r in strikes})]
    for part in MAP_BODIES:
        if part == "tool":
            continue
        cells = []
        for d in sorted({r["direction"] for r in strikes}):
            mine = [r for r in body if r["landed_on"] == part and r["direction"] == d]
            seen = [r for r in mine if r.get("observable")]
            if not mine:
                cells.append("-")
                continue
            recalls = []
            for v in variants:
                sel = [r for r in rows if r["detector"] == v and r["landed_on"] == part
                       and r["direction"] == d and r["speed_m_s"] >= TARGET_SPEED_M_S
                       and _struck(r) and r.get("observable")]
                recalls.append(f"{_cell_stats(sel)['detected']}" if sel else "-")
            cells.append(f"{len(seen)}/{len(mine)}: " + " / ".join(recalls))
        md.append(f"| {part} | " + " | ".join(cells) + " |")
    md += ["", "Misses (no right detection in the window) of body strikes >= "
           f"{TARGET_SPEED_M_S} m/s, and how many of them were not observable:", ""]
    for v in variants:
        missed = [r for r in rows if r["detector"] == v and _struck(r)
                  and r["landed_on"] != "tool" and r["speed_m_s"] >= TARGET_SPEED_M_S
                  and r["outcome"] != "detected"]
        hidden = sum(r.get("observable") is False for r in missed)
        weak = sum(r.get("current_snr_cycle", math.nan) < p.snr_observable for r in missed)
        md.append(f"- {v}: {len(missed)} missed, {hidden} of them not observable, {weak} "
                  "below the threshold with the cycle-averaged torque")
    infeasible = [r for r in strikes if r["outcome"] == "infeasible"]
    if infeasible:
        md += ["", f"{len(infeasible)} strikes were refused by the humans' planner "
               "(infeasible at that moment; not in any recall): "
               + ", ".join(f"{k} {n}" for k, n in sorted(_count(
                   f"{r['target']} from the {r['direction']}" for r in infeasible).items()))]
    return md


def _count(keys: Any) -> dict[str, int]:
    out: dict[str, int] = {}
    for k in keys:
        out[k] = out.get(k, 0) + 1
    return out


def run(options: SuiteOptions, grid_: MapGrid | None = None) -> SuiteResult:
    """Run the grid (``grid_``, or the quick or full one) and the contact-free runs (module
    docstring)."""
    g = grid_ if grid_ is not None else MapGrid.of(options)
    trials, runs = g.strikes(), g.free_runs()
    specs: list[Any] = [*trials, *runs]
    jobs = ([("paper", v) for v in _paper_variants()] + [("strike", t) for t in trials]
            + [("free", r) for r in runs])
    nested = parallel_map(_job, jobs, options.workers, desc="detection_map")
    n_paper = len(jobs) - len(specs)
    paper = [row for rs in nested[:n_paper] for row in rs]
    rows = [row for job, rs in zip(specs, nested[n_paper:], strict=True)
            if isinstance(job, StrikeTrial) for row in rs]
    free = [row for job, rs in zip(specs, nested[n_paper:], strict=True)
            if isinstance(job, ContactFreeRun) for row in rs]
    totals = aggregate(rows, free)
    figures = [heatmap(totals, v, options.out_dir) for v in totals]
    us = inference_us_per_cycle()
    md = summary(rows, free, totals, figures, options, paper, us, g)
    verdicts = {v: [{"target": a, "measured": b, "verdict": ok}
                    for a, b, ok in targets(totals, rows, paper, v)]
                for v in totals if v != "supervisor"}
    return SuiteResult(name="detection_map", rows=rows, summary_md=md, figures=figures,
                       data={"totals": totals, "contact_free": free, "paper_scenario": paper,
                             "learned_us_per_cycle": us, "targets": verdicts})


def _paper_variants() -> tuple[str, ...]:
    """The detectors run on the paper's scenario: all of them."""
    return _variants()


def _job(job: tuple[str, Any]) -> list[dict[str, Any]]:
    kind, spec = job
    if kind == "paper":
        return paper_rows(spec)
    return strike_rows(spec) if kind == "strike" else free_rows(spec)


def main(argv: list[str] | None = None) -> int:
    """Run a map on a grid of your choice (``phri-bench --suite detection_map`` runs the quick
    or full one): ``python -m baselines.suite_detection_map --speeds 0.5,1.1,2.0 --out DIR``.
    Writes ``DIR/summary.md``, ``DIR/detection_map.json``, ``DIR/detection_map.csv`` and the
    heatmaps."""
    from phri_envs.bench.cli import _jsonable, write_csv

    parser = argparse.ArgumentParser(prog="python -m baselines.suite_detection_map",
                                     description=main.__doc__)
    parser.add_argument("--speeds", default=",".join(map(str, FULL_SPEEDS_M_S)),
                        help="strike speeds (m/s), comma-separated")
    parser.add_argument("--directions", default=",".join(FULL_DIRECTIONS))
    parser.add_argument("--activities", default=",".join(FULL_ACTIVITIES))
    parser.add_argument("--seeds", type=int, default=1, help="seeds per cell (0 ... N-1)")
    parser.add_argument("--free-minutes", type=float, default=FREE_MINUTES[1])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("out/detection_map"))
    args = parser.parse_args(argv)
    try:
        g = MapGrid(tuple(float(v) for v in args.speeds.split(",")),
                    tuple(args.directions.split(",")), tuple(args.activities.split(",")),
                    tuple(range(args.seeds)), args.free_minutes)
    except ValueError as error:
        parser.error(str(error))
    if args.workers < 1:
        parser.error(f"--workers: must be >= 1, got {args.workers}")
    out_dir = args.out / "detection_map"
    out_dir.mkdir(parents=True, exist_ok=True)
    options = SuiteOptions(False, g.seeds, args.workers, out_dir)
    result = run(options, g)
    write_csv(args.out / "detection_map.csv", result.rows)
    (args.out / "detection_map.json").write_text(json.dumps(_jsonable(
        {"rows": result.rows, "data": result.data, "grid": g,
         "command": "python -m baselines.suite_detection_map " + " ".join(
             argv if argv is not None else sys.argv[1:])}), indent=1) + "\n")
    (args.out / "summary.md").write_text(result.summary_md + "\n")
    print(result.summary_md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
