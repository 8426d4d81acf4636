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

Controllers (``phri_envs.bench.controllers``): ``paper`` is the papers' systems above; every
other controller of the run plays the same experiments (the KR5's "paper" scenario, the
LWR4's "paper" scenario with the oracle distance, same seed) on the robots it applies to:
on the KR5 its own ``info["detection"]`` against every scenario event and the per-class
scores (no Figs. 4-9: they plot the supervisor's own signals); on the LWR4 the energy paper's
quantities, as a ``shield`` run beside the paper's ``free``, ``shield`` and ``task_qp``.
Their rows carry the controller's name in ``controller``; ``data["controllers"][name]``
holds ``kr5`` and ``lwr4`` per controller, the summary a side-by-side table per robot.
"""

from __future__ import annotations

import importlib
import inspect
from pathlib import Path
from typing import Any

from phri_envs.bench.controllers import PAPER, Controller, run_episode, run_jobs
from phri_envs.bench.suite import SuiteOptions, SuiteResult

#: Columns of every row: KR5 rows (one per scenario event) fill the first group, LWR4 rows
#: (one per quantity of the energy paper and variant) the second; the rest is None.
KR5_COLUMNS = ("event", "person", "target", "ground_truth_class", "contact_onset_s",
               "detection", "detected_at_s", "delay_ms", "paper_time_s")
LWR4_COLUMNS = ("variant", "quantity", "unit", "paper_value", "value")
COLUMNS = ("controller", "reproduction", *KR5_COLUMNS, *LWR4_COLUMNS)
#: The robots this suite runs controllers on (``phri_envs.bench.suite``).
ROBOTS = ("kr5", "lwr4")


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


def _kr5_controller(controller: Controller, seed: int) -> dict[str, Any]:
    """The KR5 "paper" scenario under another controller: its detections against the
    events, its scores."""
    import gymnasium as gym

    import phri_envs  # noqa: F401
    from baselines import reproduce_mariotti as rm

    run = run_episode(controller, lambda: gym.make("phri_envs/KR5Collab-v1", scenario="paper"),
                      seed, score_detections=True)
    result = {"rows": [{"t": d.t_s, "detection": d.name} for d in run.detections],
              "labels": run.base.runner.labels()}
    return {"events": rm.event_rows(result), "scores": run.detection}


def _job(job: tuple[str, Controller, str, int, str]) -> Any:
    which, controller, variant, seed, out_dir = job
    if controller.name != PAPER.name:
        if which == "kr5":
            return _kr5_controller(controller, seed)
        return _energy_module().run_variant(controller.name, seed, system=controller.build)
    return _kr5(seed, out_dir) if which == "kr5" else _lwr4(variant, seed)


def _row(**values: Any) -> dict[str, Any]:
    return {k: values.get(k) for k in COLUMNS}


def _lwr4_rows(result: dict[str, Any], paper: Any, controller: str = PAPER.name
               ) -> list[dict[str, Any]]:
    rows = []
    for key, label, unit, without, with_ in paper:
        for variant, run_ in result["runs"].items():
            value = run_["summary"].get(key)
            rows.append(_row(controller=controller, reproduction="energy_lwr4",
                             variant=variant, quantity=label, unit=unit,
                             paper_value=without if variant == "free" else with_,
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
    jobs = [("kr5", PAPER, "", seed, out)]
    if energy is not None:
        jobs += [("lwr4", PAPER, v, seed, out) for v in variants]
    others = {robot: [c for c in options.controllers_for(robot) if c.name != PAPER.name]
              for robot in ROBOTS}
    jobs += [("kr5", c, "", seed, out) for c in others["kr5"]]
    if per_variant:
        jobs += [("lwr4", c, "shield", seed, out) for c in others["lwr4"]]
    done = run_jobs(_job, jobs, options.workers, desc="paper", suite="paper")
    results = done.results[:1 + (len(variants) if energy is not None else 0)]
    extra = {(job[0], job[1].name): r for job, r in zip(done.jobs, done.results, strict=True)
             if job[1].name != PAPER.name and r is not None}
    kr5 = results[0]
    rows = [_row(controller=PAPER.name, reproduction="mariotti_kr5",
                 **{k: e.get(k) for k in KR5_COLUMNS}) for e in kr5["events"]]
    lwr4: dict[str, Any]
    result: dict[str, Any] = {}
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
    per_controller: dict[str, dict[str, Any]] = {}
    for (robot, name), r in extra.items():
        entry = per_controller.setdefault(name, {})
        if robot == "kr5":
            rows += [_row(controller=name, reproduction="mariotti_kr5",
                          **{k: e.get(k) for k in KR5_COLUMNS}) for e in r["events"]]
            entry["kr5"] = {"scores": r["scores"], "events": r["events"]}
        else:
            entry["lwr4"] = {"summaries": {"shield": r["summary"]}}
            if hasattr(energy, "PAPER"):
                rows += _lwr4_rows({"runs": {"shield": r}}, energy.PAPER, name)
    kr5_rows = [r for r in rows if r["reproduction"] == "mariotti_kr5"
                and r["controller"] == PAPER.name]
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
        md.append(_event_line(r))
    md += ["", "| class | TP | FP | FN |", "|---|---|---|---|"]
    for name, s in kr5["scores"].items():
        md.append(f"| {name} | {s['true_positives']} | {s['false_positives']} | "
                  f"{s['false_negatives']} |")
    md += [""] + [f"![{Path(f).stem}]({Path(options.out_dir).name}/{Path(f).name})"
                  for f in kr5["figures"]]
    md += _kr5_controllers_md(kr5["scores"], per_controller, rows, seed)
    md += ["", "### LWR4, the energy paper Sec. 4 (`python -m baselines.reproduce_energy`)", ""]
    if "unavailable" in lwr4:
        md.append(f"Unavailable in this run: {lwr4['unavailable']}.")
    else:
        md.append(lwr4["table"].rstrip())
        md += [""] + [f"![{Path(f).stem}]({Path(options.out_dir).name}/{Path(f).name})"
                      for f in lwr4["figures"]]
        md += _lwr4_controllers_md(result, per_controller, energy)
    figures = [Path(f) for f in kr5["figures"] + lwr4.get("figures", [])]
    data = {"controllers": {
        PAPER.name: {"kr5": {"scores": kr5["scores"], "events": kr5["events"],
                             "paper_times_s": kr5["paper_times_s"]},
                     "lwr4": {k: v for k, v in lwr4.items() if k != "figures"}},
        **{name: per_controller[name] for name in [c.name for c in done.ran(options.controllers)]
           if name in per_controller}}}
    return SuiteResult(name="paper", rows=rows, summary_md="\n".join(md), figures=figures,
                       data=data)


def _event_line(r: dict[str, Any]) -> str:
    paper = "-" if r["paper_time_s"] is None else f"{r['paper_time_s']:g}"
    delay = "-" if r["delay_ms"] is None else f"{r['delay_ms']:.0f}"
    return (f"| {r['event']} | {r['person']} | {r['target']} | {r['ground_truth_class']} | "
            f"{r['contact_onset_s']:.2f} | {paper} | {r['detection']} | {delay} |")


def _kr5_controllers_md(paper_scores: dict[str, Any], per_controller: dict[str, Any],
                        rows: list[dict[str, Any]], seed: int) -> list[str]:
    """The other controllers on the KR5 experiment (nothing without any)."""
    names = [n for n, entry in per_controller.items() if "kr5" in entry]
    if not names:
        return []
    md = ["", f"The same scenario and seed under {', '.join(f'`{n}`' for n in names)} (each "
          "scored from its own `info[\"detection\"]`), TP / FP / FN per class beside the "
          "paper's system:", "",
          "| class | paper | " + " | ".join(names) + " |", "|---|---|" + "---|" * len(names)]
    for name, s in paper_scores.items():
        cells = [f"{s['true_positives']} / {s['false_positives']} / {s['false_negatives']}"]
        for n in names:
            t = per_controller[n]["kr5"]["scores"][name]
            cells.append(f"{t['true_positives']} / {t['false_positives']} / "
                         f"{t['false_negatives']}")
        md.append(f"| {name} | " + " | ".join(cells) + " |")
    for n in names:
        mine = [r for r in rows if r["reproduction"] == "mariotti_kr5" and r["controller"] == n]
        detected = sum(r["detection"] == r["ground_truth_class"] for r in mine)
        md += ["", f"`{n}`: {detected} of {len(mine)} contact events detected with their "
               "class.", "",
               "| event | person | target | class | onset (s) | paper (s) | detection | delay "
               "(ms) |", "|---|---|---|---|---|---|---|---|", *(_event_line(r) for r in mine)]
    return md


def _lwr4_controllers_md(result: dict[str, Any], per_controller: dict[str, Any],
                         energy: Any) -> list[str]:
    """The other controllers on the LWR4 experiment beside the paper's (nothing without
    any)."""
    names = [n for n, entry in per_controller.items() if "lwr4" in entry]
    if not names or not hasattr(energy, "PAPER"):
        return []
    runs = result.get("runs", {})
    paper = [v for v in ("free", "shield") if v in runs]
    md = ["", f"The same scenario and seed under {', '.join(f'`{n}`' for n in names)}, beside "
          "the paper's runs:", "",
          "| quantity | unit | paper, without | paper, with | "
          + " | ".join(f"ours, {v}" for v in paper) + " | " + " | ".join(names) + " |",
          "|---|---|---|---|" + "---|" * (len(paper) + len(names))]
    for key, label, unit, without, with_ in energy.PAPER:
        cells = [label, unit, _fmt(without), _fmt(with_)]
        cells += [_fmt(runs[v]["summary"].get(key)) for v in paper]
        cells += [_fmt(per_controller[n]["lwr4"]["summaries"]["shield"].get(key)) for n in names]
        md.append("| " + " | ".join(cells) + " |")
    return md


def _fmt(value: Any) -> str:
    if value is None or isinstance(value, bool) or not isinstance(value, (int, float)):
        return "-" if value is None else str(value)
    if isinstance(value, int):
        return str(value)
    if value != value or abs(value) == float("inf"):
        return "n/a"
    return f"{value:.3g}" if abs(value) < 100 else f"{value:.0f}"
