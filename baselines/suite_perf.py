"""phri-bench suite "perf": the speed benchmarks of ``phri_envs.bench`` side by side, one run.

- env speed: ``phri_envs.bench.env_perf`` (steps per second per env and the ratio to raw
  physics, CPU time, the KR5 supervisor's compute per cycle; the issues' targets beside),
  when that module exists;
- interface overhead: ``phri_envs.bench.interface_perf`` (RSI / FRI emulation per control
  cycle against ``mj_step`` of the same simulated time; target <= 1);
- metrics cost: ``phri_envs.bench.metrics_perf`` (contact metrics and the whole safety info
  against the physics of the control step, target <= 20 %; the depth pipeline per capture,
  target <= 1 ms);
- controller cycle: ``phri_envs.bench.qp_perf`` (the LWR4 energy QP per qpsolvers backend:
  solve and whole cycle, target <= 60 us median for the cycle);
- scene physics: ``phri_envs.bench.scene_perf`` (a control step's physics with both people
  awake and asleep; target: KR5 awake <= 300 us);
- where a step's time goes: ``phri_envs.bench.step_profile`` (CPU time per component of the
  perf issue's four cases against raw physics; no target, the breakdown behind the ratios);
- vector envs: ``phri_envs.bench.vector_perf`` (aggregate env steps/s of
  ``make_vec(id, 8, "vector_entry_point")`` in one process at 1 and 2 batch threads, and
  sharded over 2 worker processes; targets on the 2 workers: KR5 >= 4,000, LWR4 oracle
  >= 2,000);
- learning: stable-baselines3 PPO ``learn()`` on the KR5 adversary's vector env, 8 sub-envs
  over 2 workers (``policies.vector_env.ppo_throughput``; target >= 1,500 env steps/s on 2
  cores), when the ``rl`` extra is installed.

Every row with a target carries a ``verdict``: "met" or "MISSED" (``phri-bench`` lists the
misses at the top of ``summary.md``).

Everything runs in this one process, one benchmark after the other (``options.workers`` is
not used: parallel timings would compete for the cores), with fewer repetitions when quick.
Times are as each module measures them (env speeds in CPU time, the others wall-clock);
compare the ratios and shares, which are taken inside one run under the same load, rather
than the raw microseconds between machines. Rows are long-format: ``section``, ``subject``,
``case``, ``quantity``, ``value``, ``unit``, ``target``.
"""

from __future__ import annotations

import importlib
import importlib.util
import math
from typing import Any

from phri_envs.bench.suite import SuiteOptions, SuiteResult

#: Repetitions per benchmark: quick, full.
SIZES = {
    True: {"env_steps": 500, "cycles": 400, "steps": 100, "block": 20, "repeats": 20,
           "states": 300, "scene_steps": 100, "profile_steps": 300, "vector_steps": 40,
           "ppo_steps": 2048},
    False: {"env_steps": 3000, "cycles": 2000, "steps": 400, "block": 20, "repeats": 100,
            "states": 1000, "scene_steps": 400, "profile_steps": 2000, "vector_steps": 200,
            "ppo_steps": 16384},
}


def verdict(value: float, target: str) -> str:
    """"met" or "MISSED" for a target like "<= 2.0" or ">= 4000"; "" without one."""
    if not target:
        return ""
    sign, _, bound = target.partition(" ")
    if sign not in ("<=", ">=") or not math.isfinite(value):
        return "MISSED" if sign in ("<=", ">=") else ""
    ok = value <= float(bound) if sign == "<=" else value >= float(bound)
    return "met" if ok else "MISSED"


def _row(section: str, subject: str, case: str, quantity: str, value: float, unit: str,
         target: str = "") -> dict[str, Any]:
    return {"section": section, "subject": subject, "case": case, "quantity": quantity,
            "value": float(value), "unit": unit, "target": target,
            "verdict": verdict(float(value), target)}


def _env_rows(n: dict[str, int]) -> tuple[list[dict[str, Any]], str, str]:
    """Long rows of ``env_perf.rows``, its own Markdown table, and a note when unavailable."""
    try:
        env_perf = importlib.import_module("phri_envs.bench.env_perf")
    except ModuleNotFoundError as error:
        if error.name != "phri_envs.bench.env_perf":
            raise
        return [], "", "no module phri_envs.bench.env_perf"
    if not hasattr(env_perf, "rows"):
        return [], "", "phri_envs.bench.env_perf has no rows()"
    raw = env_perf.rows(steps=n["env_steps"])
    table = env_perf.format_table(raw) if hasattr(env_perf, "format_table") else ""
    rows = []
    for r in raw:
        targets = {"steps_per_s_cpu": r.get("target_steps_per_s"),
                   "env_over_physics_cpu": r.get("target_env_over_physics"),
                   "supervisor_median_us_cpu": r.get("target_supervisor_us")}
        for key, value in r.items():
            if key.startswith("target_") or key in ("case", "env_id", "issue"):
                continue
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                target = targets.get(key)
                sign = "<=" if key in ("env_over_physics_cpu", "supervisor_median_us_cpu") \
                    else ">="
                rows.append(_row("env", str(r.get("case", r.get("env_id", ""))),
                                 str(r.get("env_id", "")), key, value, "",
                                 f"{sign} {target:g}" if target else ""))
    return rows, table, ""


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


def _scene_rows(n: dict[str, int]) -> tuple[list[dict[str, Any]], str]:
    from phri_envs.bench.scene_perf import format_table, rows

    raw = rows(n["scene_steps"], rounds=3)
    out = []
    for r in raw:
        target = f"<= {r['target_awake_us']:g}" if r["target_awake_us"] else ""
        out += [_row("scene", r["robot"], "both people awake", "physics_us_per_step",
                     r["awake_us_per_step"], "us", target),
                _row("scene", r["robot"], "both people asleep", "physics_us_per_step",
                     r["asleep_us_per_step"], "us")]
    return out, format_table(raw)


def _profile_rows(n: dict[str, int]) -> tuple[list[dict[str, Any]], str]:
    from phri_envs.bench.step_profile import CASES, format_table, measure

    raw = [measure(case, steps=n["profile_steps"], block=100) for case in CASES]
    out = []
    for r in raw:
        out.append(_row("profile", r["case"], "whole step", "env_over_physics",
                        r["env_over_physics"], ""))
        for name, us in r["components_us"].items():
            out.append(_row("profile", r["case"], name, "us_per_step", us, "us"))
    return out, format_table(raw)


def _vector_rows(n: dict[str, int]) -> tuple[list[dict[str, Any]], str]:
    from phri_envs.bench.vector_perf import format_table, rows

    raw = rows(steps=n["vector_steps"], num_envs=8)
    out = []
    for r in raw:
        target = f">= {r['target_steps_per_s']:g}" if r["target_steps_per_s"] else ""
        case = f"{r['num_envs']} envs, {r['workers']} worker(s) x {r['threads']} thread(s)"
        out += [_row("vector", r["case"], case, "env_steps_per_s", r["steps_per_s_wall"], "1/s",
                     target),
                _row("vector", r["case"], case, "cpu_us_per_env_step", r["cpu_us_per_env_step"],
                     "us"),
                _row("vector", r["case"], case, "speedup", r["speedup"], "")]
    return out, format_table(raw)


def _ppo_rows(n: dict[str, int]) -> tuple[list[dict[str, Any]], str]:
    if importlib.util.find_spec("stable_baselines3") is None:
        return [], "no stable_baselines3 (the rl extra)"
    from policies.vector_env import ppo_throughput

    r = ppo_throughput("phri_envs/KR5HumanAdversary-v1", n_envs=8, steps=n["ppo_steps"],
                       env_kwargs={"objective": "missed_detection"}, n_steps=128,
                       num_threads=1, num_workers=2)
    return [_row("learning", "ppo_kr5_adversary", "8 envs, 2 workers", "env_steps_per_s",
                 r["env_steps_per_s"], "1/s", ">= 1500")], ""


def _verdicts(rows: list[dict[str, Any]]) -> list[str]:
    """Markdown: every row with a target, its value and verdict (misses first)."""
    targeted = [r for r in rows if r["target"]]
    targeted.sort(key=lambda r: r["verdict"] != "MISSED")
    lines = ["| section | subject | case | quantity | value | target | verdict |",
             "|---|---|---|---|---|---|---|"]
    for r in targeted:
        lines.append(f"| {r['section']} | {r['subject']} | {r['case']} | {r['quantity']} | "
                     f"{r['value']:.3g} | {r['target']} | {r['verdict']} |")
    return lines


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
    env_rows, env_table, env_note = _env_rows(n)
    interface_rows = _interface_rows(n)
    metrics_rows = _metrics_rows(n)
    qp_rows = _qp_rows(n)
    scene_rows, scene_table = _scene_rows(n)
    profile_rows, profile_table = _profile_rows(n)
    vector_rows, vector_table = _vector_rows(n)
    ppo_rows, ppo_note = _ppo_rows(n)
    rows = (env_rows + interface_rows + metrics_rows + qp_rows + scene_rows + profile_rows
            + vector_rows + ppo_rows)
    md = ["## perf: speed, side by side in one run", "",
          "One process, one benchmark after the other, "
          f"{'quick' if options.quick else 'full'} sizes {n}. The env speeds are CPU time "
          "(`time.process_time`, as `env_perf` measures them); the interface, metrics and QP "
          "timings wall-clock (`time.perf_counter`, as their modules measure them); the "
          "vector and learning rates wall-clock (what a learner gets). The ratios and "
          "shares, taken inside one run under the same load, are the figures to compare "
          "between machines.", "",
          "### Targets", "", *_verdicts(rows), "",
          "### Env steps per second and the ratio to raw physics (`env_perf`)", ""]
    md += [env_table or f"Unavailable in this run: {env_note}.", ""]
    md += ["### Robot interface overhead per control cycle (`interface_perf`)", "",
           *_table(interface_rows), ""]
    contact = [r for r in metrics_rows if r["section"] == "metrics"]
    depth = [r for r in metrics_rows if r["section"] == "depth_pipeline"]
    md += ["### Ground-truth metrics against the physics of a control step (`metrics_perf`)",
           "", *_table(contact), "", "Depth pipeline, three sensors, per capture:", "",
           *_table(depth), ""]
    md += [f"### Energy QP per backend, {n['states']} random LWR4 states (`qp_perf`)", "",
           *_table(qp_rows), ""]
    md += ["### A control step's physics, people awake and asleep (`scene_perf`)", "",
           scene_table, "",
           "### Where a control step's time goes (`step_profile`, us per step, multiple of "
           "raw physics)", "", profile_table, "",
           "### Vector envs: aggregate env steps per second (`vector_perf`)", "",
           vector_table, "",
           "### PPO `learn()` on the KR5 adversary's vector env (8 envs)", "",
           *(_table(ppo_rows) if ppo_rows else [f"Not run: {ppo_note}."]), ""]
    return SuiteResult(name="perf", rows=rows, summary_md="\n".join(md),
                       data={"sizes": n, "env_perf": env_note or "ok"})
