"""phri-bench suite "perf": the speed benchmarks of ``phri_envs.bench`` side by side, one run.

- env speed: ``phri_envs.bench.env_perf`` (steps per second per env and the ratio to raw
  physics), when that module exists;
- interface overhead: ``phri_envs.bench.interface_perf`` (RSI / FRI emulation per control
  cycle against ``mj_step`` of the same simulated time; target <= 1);
- metrics cost: ``phri_envs.bench.metrics_perf`` (contact metrics and the whole safety info
  against the physics of the control step, target <= 20 %; the depth pipeline per capture,
  target <= 1 ms);
- controller cycle: ``phri_envs.bench.qp_perf`` (the LWR4 energy QP per qpsolvers backend:
  solve and whole cycle, target <= 60 us median for the cycle).

Everything runs in this one process, one benchmark after the other (``options.workers`` is
not used: parallel timings would compete for the cores), with fewer repetitions when quick.
Times are wall-clock (``time.perf_counter``) as each module measures them; compare the
ratios and shares, which are taken inside one run under the same load, rather than the raw
microseconds between machines. Rows are long-format: ``section``, ``subject``, ``case``,
``quantity``, ``value``, ``unit``, ``target``.
"""

from __future__ import annotations

import importlib
import inspect
import math
from typing import Any

from phri_envs.bench.suite import SuiteOptions, SuiteResult

#: Repetitions per benchmark: quick, full.
SIZES = {
    True: {"cycles": 400, "steps": 100, "block": 20, "repeats": 20, "states": 300},
    False: {"cycles": 2000, "steps": 400, "block": 20, "repeats": 100, "states": 1000},
}


def _row(section: str, subject: str, case: str, quantity: str, value: float, unit: str,
         target: str = "") -> dict[str, Any]:
    return {"section": section, "subject": subject, "case": case, "quantity": quantity,
            "value": float(value), "unit": unit, "target": target}


def _env_rows(quick: bool) -> tuple[list[dict[str, Any]], str]:
    try:
        env_perf = importlib.import_module("phri_envs.bench.env_perf")
    except ModuleNotFoundError as error:
        if error.name != "phri_envs.bench.env_perf":
            raise
        return [], "unavailable (no module phri_envs.bench.env_perf)"
    fn = getattr(env_perf, "measure", None)
    if fn is None:
        return [], "unavailable (phri_envs.bench.env_perf has no measure())"
    accepted = inspect.signature(fn).parameters
    raw = fn(**({"quick": quick} if "quick" in accepted else {}))
    rows = []
    for r in raw:
        r = dict(r)
        subject = str(r.pop("env", r.pop("env_id", r.pop("subject", ""))))
        case = str(r.pop("case", r.pop("wrapper", "")))
        for key, value in r.items():
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                unit = key.rsplit("_", 1)[-1] if "_" in key else ""
                rows.append(_row("env", subject, case, key, value, unit))
    return rows, ""


def _interface_rows(n: dict[str, int]) -> list[dict[str, Any]]:
    from phri_envs.bench.interface_perf import time_interface

    rows = []
    for robot in ("kr5", "lwr4"):
        t = time_interface(robot, n["cycles"])
        case = f"{t.cycle_s * 1e3:.0f} ms cycle"
        rows += [_row("interface", robot, case, "physics_us", t.physics_s * 1e6, "us"),
                 _row("interface", robot, case, "interface_us", t.interface_s * 1e6, "us"),
                 _row("interface", robot, case, "overhead_ratio", t.ratio, "", "<= 1")]
    return rows


def _metrics_rows(n: dict[str, int]) -> list[dict[str, Any]]:
    from phri_envs.bench.metrics_perf import measure

    rows = []
    for r in measure(n["steps"], n["block"], n["repeats"]):
        if r["table"] == "contact_metrics":
            case = f"{r['situation']}, {r['metrics']}"
            rows += [
                _row("metrics", r["robot"], case, "physics_us", r["physics_us"], "us"),
                _row("metrics", r["robot"], case, "metrics_us", r["metrics_us"], "us"),
                _row("metrics", r["robot"], case, "share_of_physics", r["share"], "",
                     "<= 0.2" if r["metrics"] == "monitor" else ""),
            ]
        else:
            case = f"{r['case']}, diagnostics {'on' if r['diagnostics'] else 'off'}"
            rows.append(_row("depth_pipeline", "lwr4", case, "capture_median_ms",
                             r["median_ms"], "ms", "<= 1"))
    return rows


def _qp_rows(n: dict[str, int]) -> list[dict[str, Any]]:
    import qpsolvers

    from phri_envs.bench.qp_perf import CYCLE_TARGET_S, SOLVERS, random_states, time_backend

    states = list(random_states(n["states"]))
    rows = []
    for solver in SOLVERS:
        if solver not in qpsolvers.available_solvers:
            continue
        t = time_backend(solver, states)
        failures = sum(v for k, v in t.statuses.items() if k != "optimal")
        rows += [
            _row("energy_qp", solver, "", "solve_median_us", t.solve_median_s * 1e6, "us"),
            _row("energy_qp", solver, "", "solve_p99_us", t.solve_p99_s * 1e6, "us"),
            _row("energy_qp", solver, "", "cycle_median_us", t.cycle_median_s * 1e6, "us",
                 f"<= {CYCLE_TARGET_S * 1e6:.0f}"),
            _row("energy_qp", solver, "", "cycle_p99_us", t.cycle_p99_s * 1e6, "us"),
            _row("energy_qp", solver, "", "non_optimal_states", failures, ""),
        ]
    return rows


def _table(rows: list[dict[str, Any]]) -> list[str]:
    """Markdown: one line per (subject, case), one column per quantity."""
    quantities = list(dict.fromkeys(r["quantity"] for r in rows))
    targets = {r["quantity"]: r["target"] for r in rows if r["target"]}
    head = [f"{q} ({targets[q]})" if q in targets else q for q in quantities]
    lines = ["| subject | case | " + " | ".join(head) + " |",
             "|---|---|" + "---|" * len(quantities)]
    keys = list(dict.fromkeys((r["subject"], r["case"]) for r in rows))
    for subject, case in keys:
        values = {r["quantity"]: r["value"] for r in rows
                  if r["subject"] == subject and r["case"] == case}
        cells = ["-" if q not in values or not math.isfinite(values[q]) else
                 f"{values[q]:.3g}" for q in quantities]
        lines.append(f"| {subject} | {case} | " + " | ".join(cells) + " |")
    return lines


def run(options: SuiteOptions) -> SuiteResult:
    """Run the benchmarks (see the module docstring)."""
    n = SIZES[options.quick]
    env_rows, env_note = _env_rows(options.quick)
    sections = [
        ("env", "Env steps per second and the ratio to raw physics (`env_perf`)", env_rows),
        ("interface", "Robot interface overhead per control cycle (`interface_perf`)",
         _interface_rows(n)),
        ("metrics", "Ground-truth metrics against the physics of a control step "
         "(`metrics_perf`)", None),
        ("energy_qp", f"Energy QP per backend, {n['states']} random LWR4 states (`qp_perf`)",
         _qp_rows(n)),
    ]
    metrics_rows = _metrics_rows(n)
    md = ["## perf: speed, side by side in one run", "",
          f"Wall-clock timings (`time.perf_counter`) in one process, "
          f"{'quick' if options.quick else 'full'} sizes {n}; the ratios and shares are the "
          "figures to compare between machines.", ""]
    rows: list[dict[str, Any]] = []
    for key, title, section_rows in sections:
        md += [f"### {title}", ""]
        if key == "metrics":
            contact = [r for r in metrics_rows if r["section"] == "metrics"]
            depth = [r for r in metrics_rows if r["section"] == "depth_pipeline"]
            md += [*_table(contact), "", "Depth pipeline, three sensors, per capture:", ""]
            md += [*_table(depth), ""]
            rows += metrics_rows
            continue
        if not section_rows:
            md += [f"Unavailable in this run: {env_note or 'no rows'}.", ""]
            continue
        md += [*_table(section_rows), ""]
        rows += section_rows
    return SuiteResult(name="perf", rows=rows, summary_md="\n".join(md),
                       data={"sizes": n, "env_perf": env_note or "ok"})
