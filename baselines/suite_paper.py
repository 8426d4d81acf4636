"""phri-bench suite "paper": both papers' reproductions, side by side with the papers' numbers.

- KR5 (Mariotti et al. Sec. IV): ``baselines.reproduce_mariotti``, the "paper" scenario under
  ``DetectorShield`` + ``paper_policy``: every scenario event against its detection and the
  paper's event time, the per-class scores, and the analogues of Figs. 4-9.
- LWR4 (the energy paper, Sec. 4): ``baselines.reproduce_energy`` (``run``, ``table``,
  ``plot``), when that module exists; otherwise the section says it is unavailable.

The KR5 reproduction is one episode, the LWR4 one an episode per variant (``free``,
``shield``, ``task_qp``), all with seed ``options.seeds[0]`` (the scenarios are fixed
timelines; the seed only draws sensor noise), in parallel over ``options.workers``
processes. Quick and full are the same run. Rows: one per KR5 scenario event, one per LWR4
quantity and variant (columns ``COLUMNS``; those of the other reproduction are None).
"""

from __future__ import annotations

import importlib
import inspect
from pathlib import Path
from typing import Any

from phri_envs.bench.parallel import parallel_map
from phri_envs.bench.suite import SuiteOptions, SuiteResult

#: Columns of every row: KR5 rows (one per scenario event) fill the first group, LWR4 rows
#: (one per quantity of the energy paper and variant) the second; the rest is None.
KR5_COLUMNS = ("event", "person", "target", "ground_truth_class", "contact_onset_s",
               "detection", "detected_at_s", "delay_ms", "paper_time_s")
LWR4_COLUMNS = ("variant", "quantity", "unit", "paper_value", "value")
COLUMNS = ("reproduction", *KR5_COLUMNS, *LWR4_COLUMNS)


def _kr5(seed: int, out_dir: str) -> dict[str, Any]:
    from baselines import reproduce_mariotti as rm

    result = rm.run(seed)
    figures = rm.plot(result, Path(out_dir))
    scores = result["info"]["episode_metrics"]["detection"]
    return {"table": rm.event_table(result), "events": rm.event_rows(result),
            "scores": scores, "figures": [str(f) for f in figures],
            "paper_times_s": rm.PAPER_TIMES_S}


def _energy_module() -> Any:
    """``baselines.reproduce_energy``, or None while it does not exist."""
    try:
        return importlib.import_module("baselines.reproduce_energy")
    except ModuleNotFoundError as error:
        if error.name != "baselines.reproduce_energy":
            raise
        return None


def _lwr4(variant: str, seed: int) -> dict[str, Any]:
    """One variant of the energy reproduction (``run_variant``), or the whole ``run``."""
    re = _energy_module()
    if variant == "all":
        accepted = inspect.signature(re.run).parameters
        return re.run(**({"seed": seed} if "seed" in accepted else {}))
    return re.run_variant(variant, seed)


def _job(job: tuple[str, str, int, str]) -> Any:
    which, variant, seed, out_dir = job
    return _kr5(seed, out_dir) if which == "kr5" else _lwr4(variant, seed)


def _row(**values: Any) -> dict[str, Any]:
    return {k: values.get(k) for k in COLUMNS}


def _lwr4_rows(result: dict[str, Any], paper: Any) -> list[dict[str, Any]]:
    rows = []
    for key, label, unit, without, with_ in paper:
        for variant, run_ in result["runs"].items():
            value = run_["summary"].get(key)
            rows.append(_row(reproduction="energy_lwr4", variant=variant, quantity=label,
                             unit=unit, paper_value=without if variant == "free" else with_,
                             value=value if isinstance(value, (int, float)) else None))
    return rows


def run(options: SuiteOptions) -> SuiteResult:
    """Run both reproductions (see the module docstring)."""
    seed = options.seeds[0] if options.seeds else 0
    out = str(options.out_dir)
    energy = _energy_module()
    per_variant = energy is not None and hasattr(energy, "run_variant") and hasattr(
        energy, "VARIANTS")
    variants = list(energy.VARIANTS) if per_variant else ["all"]
    jobs = [("kr5", "", seed, out)]
    if energy is not None:
        jobs += [("lwr4", v, seed, out) for v in variants]
    results = parallel_map(_job, jobs, options.workers, desc="paper")
    kr5 = results[0]
    rows = [_row(reproduction="mariotti_kr5", **{k: e.get(k) for k in KR5_COLUMNS})
            for e in kr5["events"]]
    lwr4: dict[str, Any]
    if energy is None:
        lwr4 = {"unavailable": "no module baselines.reproduce_energy"}
    else:
        result = results[1] if not per_variant else {
            "seed": seed, "sensing": results[1]["sensing"],
            "runs": {v: r for v, r in zip(variants, results[1:], strict=True)}}
        figures = energy.plot(result, options.out_dir) if hasattr(energy, "plot") else []
        lwr4 = {"table": energy.table(result) if hasattr(energy, "table") else "",
                "figures": [str(f) for f in figures or []],
                "summaries": {v: r["summary"] for v, r in result.get("runs", {}).items()}}
        if hasattr(energy, "PAPER"):
            rows += _lwr4_rows(result, energy.PAPER)
    kr5_rows = [r for r in rows if r["reproduction"] == "mariotti_kr5"]
    detected = sum(r["detection"] == r["ground_truth_class"] for r in kr5_rows)
    md = [
        "## paper: the two reproductions", "",
        "### KR5, Mariotti et al. Sec. IV (`python -m baselines.reproduce_mariotti`)", "",
        f"The \"paper\" scenario (80 s), `DetectorShield` + `paper_policy`, seed {seed}: "
        f"{detected} of {len(kr5_rows)} contact events detected with their class. In the paper "
        "every event of the experiment is detected and classified; the paper's event times "
        "are beside ours (our scenario's contacts happen where the paper's did).", "",
        "| event | person | target | class | onset (s) | paper (s) | detection | delay (ms) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in kr5_rows:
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
