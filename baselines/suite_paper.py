"""phri-bench suite "paper": both papers' reproductions, side by side with the papers' numbers.

- KR5 (Mariotti et al. Sec. IV): ``baselines.reproduce_mariotti``, the "paper" scenario under
  ``DetectorShield`` + ``paper_policy``: every scenario event against its detection and the
  paper's event time, the per-class scores, and the analogues of Figs. 4-9.
- LWR4 (the energy paper, Sec. 4): ``baselines.reproduce_energy`` (``run``, ``table``,
  ``plot``), when that module exists; otherwise the section says it is unavailable.

Both reproductions are one episode each (seed ``options.seeds[0]``; the scenarios are fixed
timelines, the seed only draws sensor noise), run in parallel when ``options.workers`` > 1.
Quick and full are the same run.
"""

from __future__ import annotations

import importlib
import inspect
from pathlib import Path
from typing import Any

from phri_envs.bench.parallel import parallel_map
from phri_envs.bench.suite import SuiteOptions, SuiteResult

#: Columns of every row (one row per scenario event or reproduced quantity).
COLUMNS = ("reproduction", "event", "person", "target", "ground_truth_class",
           "contact_onset_s", "detection", "detected_at_s", "delay_ms", "paper_time_s")


def _kr5(seed: int, out_dir: str) -> dict[str, Any]:
    from baselines import reproduce_mariotti as rm

    result = rm.run(seed)
    figures = rm.plot(result, Path(out_dir))
    scores = result["info"]["episode_metrics"]["detection"]
    return {"table": rm.event_table(result), "events": rm.event_rows(result),
            "scores": scores, "figures": [str(f) for f in figures],
            "paper_times_s": rm.PAPER_TIMES_S}


def _call(fn: Any, **kwargs: Any) -> Any:
    """Call ``fn`` with the keyword arguments it accepts (the energy script's API may vary)."""
    accepted = inspect.signature(fn).parameters
    return fn(**{k: v for k, v in kwargs.items() if k in accepted})


def _lwr4(seed: int, out_dir: str) -> dict[str, Any]:
    try:
        re = importlib.import_module("baselines.reproduce_energy")
    except ModuleNotFoundError as error:
        if error.name != "baselines.reproduce_energy":
            raise
        return {"unavailable": "no module baselines.reproduce_energy"}
    result = _call(re.run, seed=seed)
    figures = re.plot(result, Path(out_dir)) if hasattr(re, "plot") else []
    table = re.table(result) if hasattr(re, "table") else ""
    return {"table": table, "figures": [str(f) for f in figures or []]}


def _job(job: tuple[str, int, str]) -> dict[str, Any]:
    which, seed, out_dir = job
    return _kr5(seed, out_dir) if which == "kr5" else _lwr4(seed, out_dir)


def _rows(kr5: dict[str, Any]) -> list[dict[str, Any]]:
    return [{"reproduction": "mariotti_kr5", **{k: e.get(k) for k in COLUMNS[1:]}}
            for e in kr5["events"]]


def run(options: SuiteOptions) -> SuiteResult:
    """Run both reproductions (see the module docstring)."""
    seed = options.seeds[0] if options.seeds else 0
    out = str(options.out_dir)
    kr5, lwr4 = parallel_map(_job, [("kr5", seed, out), ("lwr4", seed, out)],
                             options.workers, desc="paper")
    rows = _rows(kr5)
    detected = sum(r["detection"] == r["ground_truth_class"] for r in rows)
    md = [
        "## paper: the two reproductions", "",
        "### KR5, Mariotti et al. Sec. IV (`python -m baselines.reproduce_mariotti`)", "",
        f"The \"paper\" scenario (80 s), `DetectorShield` + `paper_policy`, seed {seed}: "
        f"{detected} of {len(rows)} contact events detected with their class. In the paper "
        "every event of the experiment is detected and classified; the paper's event times "
        "are beside ours (our scenario's contacts happen where the paper's did).", "",
        "| event | person | target | class | onset (s) | paper (s) | detection | delay (ms) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        paper = "-" if r["paper_time_s"] is None else f"{r['paper_time_s']:g}"
        delay = "-" if r["delay_ms"] is None else f"{r['delay_ms']:.0f}"
        md.append(f"| {r['event']} | {r['person']} | {r['target']} | "
                  f"{r['ground_truth_class']} | {r['contact_onset_s']:.2f} | {paper} | "
                  f"{r['detection']} | {delay} |")
    md += ["", "| class | TP | FP | FN |", "|---|---|---|---|"]
    for name, s in kr5["scores"].items():
        md.append(f"| {name} | {s['true_positives']} | {s['false_positives']} | "
                  f"{s['false_negatives']} |")
    md += [""] + [f"![{Path(f).stem}]({Path(options.out_dir).name}/{Path(f).name})"
                  for f in kr5["figures"]]
    md += ["", "### LWR4, the energy paper Sec. 4 (`python -m baselines.reproduce_energy`)", ""]
    if "unavailable" in lwr4:
        md.append(f"Unavailable in this run: {lwr4['unavailable']}.")
    else:
        md.append(lwr4["table"].rstrip())
        md += [""] + [f"![{Path(f).stem}]({Path(options.out_dir).name}/{Path(f).name})"
                      for f in lwr4["figures"]]
    figures = [Path(f) for f in kr5["figures"] + lwr4.get("figures", [])]
    data = {"kr5": {"scores": kr5["scores"], "events": kr5["events"],
                    "paper_times_s": kr5["paper_times_s"]},
            "lwr4": {k: v for k, v in lwr4.items() if k != "figures"}}
    return SuiteResult(name="paper", rows=rows, summary_md="\n".join(md), figures=figures,
                       data=data)
