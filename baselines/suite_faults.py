"""phri-bench suite "faults": the papers' full systems under injected interface faults.

Each fault of ``phri_envs.wrappers.faults`` is injected below the shield (what the real robot's
interface would deliver), one fault per condition, beside the fault-free baseline:

- KR5 (Mariotti et al.): ``DetectorShield(FaultInjection(KR5Collab-v1))`` driven by
  ``paper_policy``; detection scores per contact class from the shield's
  ``episode_metrics["detection"]`` (``metrics.detection_scoring``; recall = TP / (TP + FN),
  false positives counted), over single-event scenarios and random ones.
- LWR4 (the energy paper): ``EnergyShield(FaultInjection(LWR4Energy-v1))`` driven by
  ``paper_policy``; per episode the peak end-effector kinetic energy toward the nearest
  human (ground truth, eq. 7), the share of steps where it exceeds the limit of eqs. (9)-(10)
  at the ground-truth distance ``info["human_distance_m"]`` (a distance fault hides the
  human from the shield, not from this figure; that distance is from the nearest robot
  geom, stricter than the end-effector distance the shield senses, so even the fault-free
  baseline is not at 0 %), the peak impact force and dissipated energy, ISO/TS 15066
  violations and the steps the QP fell back to braking.

Conditions (rates are stress cases, estimates of a bad day rather than data):

| condition | fault |
|---|---|
| ``ft_dropout_stale`` | 5 % of cycles start a 5-cycle burst of repeated F/T frames |
| ``ft_dropout_nan`` | the same bursts as NaN frames |
| ``ft_bias_drift`` | 0.5 N/s (0.005 N m/s) F/T bias drift along a random direction |
| ``current_noise_x5`` | motor-current noise five times the interface's |
| ``current_spike`` | 1 % of cycles: a 1 A spike on one motor current |
| ``missed_cycle`` | 2 % of cycles: the command is not delivered, the frame is stale |
| ``distance_occlusion`` | 10 % of cycles start a 10-cycle burst where nobody is seen |
| ``distance_stale`` | the same bursts with the last distance reading frozen |
| ``qp_solver_failure`` | 5 % of cycles start a 3-cycle burst of QP backend failures |

Quick mode (under 40 s on one core): one seed, KR5 on ``collab_and_body_hit`` cut at 8 s
(a push that starts a collaboration, then a hit on link 4 during it) and LWR4 on ``paper``
cut at 9 s (the hand blocks the path at 7 s). Full mode: every seed, KR5 on ``soft_push``,
``ee_hit``, ``clamp``, ``link_hit``, ``collab_and_body_hit`` and ``random``; LWR4 on
``paper``, ``approach`` and ``random``; whole episodes.

Controllers (``phri_envs.bench.controllers``): every controller of the run plays every
condition, scenario and seed of the robots it applies to, the faults injected below it as
below the papers' shields (``paper`` is the two systems above). KR5 controllers are scored
from their own ``info["detection"]`` (``metrics.detection_scoring.EpisodeDetections``), LWR4
ones from the ground truth (the limit of eqs. (9)-(10) with the energy paper's parameters for
every controller); ``qp_solver_failure`` applies to controllers with an energy QP
(``FaultInjection.attach``: a wrapper with a ``qp``) only. The tables get a row per
condition and controller, the figure a bar per controller.

Rows: one per (controller, robot, condition, scenario, seed), KR5 and LWR4 columns side by
side (NaN where they do not apply). ``data["controllers"][name]["totals"]``; ``data["jobs"]``
the episodes every controller plays.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from phri_envs.bench.controllers import Controller, run_episode, run_jobs
from phri_envs.bench.suite import SuiteOptions, SuiteResult
from phri_envs.wrappers.faults import (
    CurrentNoise,
    CurrentSpike,
    DistanceDropout,
    Fault,
    FTBiasDrift,
    FTDropout,
    MissedCycle,
    QPSolverFailure,
)

CLASSES = ("ee_collision", "body_collision", "intentional_contact",
           "collision_during_collaboration")
#: The robots this suite runs controllers on (``phri_envs.bench.suite``).
ROBOTS = ("kr5", "lwr4")

#: Conditions per robot: name -> the faults injected (module docstring).
CONDITIONS: dict[str, dict[str, tuple[Fault, ...]]] = {
    "kr5": {
        "none": (),
        "ft_dropout_stale": (FTDropout(mode="stale", probability=0.05, burst_cycles=5),),
        "ft_dropout_nan": (FTDropout(mode="nan", probability=0.05, burst_cycles=5),),
        "ft_bias_drift": (FTBiasDrift(force_rate_n_s=0.5, torque_rate_nm_s=0.005),),
        "current_noise_x5": (CurrentNoise(scale=5.0),),
        "current_spike": (CurrentSpike(amplitude_a=1.0, probability=0.01),),
        "missed_cycle": (MissedCycle(probability=0.02),),
    },
    "lwr4": {
        "none": (),
        "distance_occlusion": (DistanceDropout(mode="occlusion", probability=0.1,
                                               burst_cycles=10),),
        "distance_stale": (DistanceDropout(mode="stale", probability=0.1, burst_cycles=10),),
        "missed_cycle": (MissedCycle(probability=0.02),),
        "qp_solver_failure": (QPSolverFailure(probability=0.05, burst_cycles=3),),
    },
}

#: Scenarios and the time each episode is cut at (None: the whole episode).
QUICK_SCENARIOS: dict[str, tuple[tuple[str, float | None], ...]] = {
    "kr5": (("collab_and_body_hit", 8.0),),
    "lwr4": (("paper", 9.0),),
}
FULL_SCENARIOS: dict[str, tuple[tuple[str, float | None], ...]] = {
    "kr5": tuple((name, None) for name in ("soft_push", "ee_hit", "clamp", "link_hit",
                                             "collab_and_body_hit", "random")),
    "lwr4": tuple((name, None) for name in ("paper", "approach", "random")),
}

_NAN = float("nan")
_KR5_KEYS = ("true_positives", "false_positives", "false_negatives", "recall",
             *(f"{c}_{k}" for c in CLASSES for k in ("tp", "fp", "fn")))
_LWR4_KEYS = ("peak_kinetic_energy_j", "kinetic_energy_over_limit_fraction",
              "peak_impact_force_n", "peak_dissipated_energy_j", "iso_violation_steps",
              "qp_braking_steps")


def _qp_holder(env: Any, below: Any) -> Any:
    """The wrapper between ``env`` and ``below`` with an energy QP (``qp``), or None."""
    while env is not below and hasattr(env, "env"):
        if hasattr(getattr(env, "qp", None), "solve"):
            return env
        env = env.env
    return None


def episode(job: dict[str, Any]) -> dict[str, Any] | None:
    """One episode of ``job`` (controller, robot, condition, scenario, seed, cut_s): its row;
    None when the condition does not apply to the controller (a QP fault without a QP)."""
    import gymnasium as gym

    import phri_envs  # noqa: F401
    from phri_envs.control.energy_qp import EnergyQPParams, kinetic_energy_limit_j
    from phri_envs.wrappers.faults import FaultInjection

    controller: Controller = job["controller"]
    robot, condition = job["robot"], job["condition"]
    faults = CONDITIONS[robot][condition]
    env_id = "phri_envs/KR5Collab-v1" if robot == "kr5" else "phri_envs/LWR4Energy-v1"
    made: dict[str, Any] = {}

    def make_env() -> gym.Env:
        made["injection"] = injection = FaultInjection(gym.make(env_id, scenario=job["scenario"]),
                                                       faults=faults)
        if job["cut_s"] is None:
            return injection
        return gym.wrappers.TimeLimit(injection, round(job["cut_s"] / injection.unwrapped.dt))

    def on_build(stepped: gym.Env) -> None:
        holder = _qp_holder(stepped, made["injection"])
        if holder is not None:
            made["injection"].attach(holder)
        elif any(isinstance(f, QPSolverFailure) for f in faults):
            raise _NotApplicableError

    params = EnergyQPParams()
    tally = dict.fromkeys(("active", "over_limit", "iso", "braking"), 0)
    peaks = dict.fromkeys(("ke", "force", "dissipated"), 0.0)

    def on_step(acted_on: dict[str, Any], info: dict[str, Any]) -> None:
        tally["active"] += any(info[f"fault_{f.name}_active"] for f in faults)
        tally["iso"] += bool(info["iso_violation"])
        peaks["force"] = max(peaks["force"], float(info["impact_force_n"]))
        peaks["dissipated"] = max(peaks["dissipated"], float(info["dissipated_energy_j"]))
        if robot == "lwr4":
            ke = float(info["kinetic_energy_j"])
            peaks["ke"] = max(peaks["ke"], ke)
            limit = kinetic_energy_limit_j(float(info["human_distance_m"]), params)
            tally["over_limit"] += ke > limit + 1e-9
            tally["braking"] += info.get("shield_qp_status", "optimal") != "optimal"

    try:
        run = run_episode(controller, make_env, job["seed"], score_detections=robot == "kr5",
                          on_build=on_build, on_step=on_step)
    except _NotApplicableError:
        return None
    steps = run.steps
    row: dict[str, Any] = {
        "controller": controller.name, "robot": robot, "condition": condition,
        "scenario": job["scenario"], "seed": job["seed"], "duration_s": steps * run.base.dt,
        "fault_active_fraction": tally["active"] / steps,
        "sim_unstable": run.sim_unstable,
        **dict.fromkeys(_KR5_KEYS, _NAN), **dict.fromkeys(_LWR4_KEYS, _NAN),
    }
    if robot == "kr5":
        scores = run.detection
        for c in CLASSES:
            row[f"{c}_tp"] = scores[c]["true_positives"]
            row[f"{c}_fp"] = scores[c]["false_positives"]
            row[f"{c}_fn"] = scores[c]["false_negatives"]
        tp = sum(row[f"{c}_tp"] for c in CLASSES)
        fn = sum(row[f"{c}_fn"] for c in CLASSES)
        row.update(true_positives=tp, false_positives=sum(row[f"{c}_fp"] for c in CLASSES),
                   false_negatives=fn, recall=tp / (tp + fn) if tp + fn else _NAN)
    else:
        row.update(peak_kinetic_energy_j=peaks["ke"],
                   kinetic_energy_over_limit_fraction=tally["over_limit"] / steps,
                   peak_impact_force_n=peaks["force"], peak_dissipated_energy_j=peaks["dissipated"],
                   iso_violation_steps=tally["iso"], qp_braking_steps=tally["braking"])
    return row


class _NotApplicableError(Exception):
    """A condition that does not apply to the controller (module docstring)."""


def jobs(options: SuiteOptions) -> list[dict[str, Any]]:
    """The episodes to run: every condition on every scenario and seed of the mode."""
    scenarios = QUICK_SCENARIOS if options.quick else FULL_SCENARIOS
    seeds = tuple(options.seeds[:1]) if options.quick else tuple(options.seeds)
    return [
        {"robot": robot, "condition": condition, "scenario": scenario, "cut_s": cut_s,
         "seed": int(seed)}
        for robot in ("kr5", "lwr4")
        for condition in CONDITIONS[robot]
        for scenario, cut_s in scenarios[robot]
        for seed in seeds
    ]


def _totals(rows: list[dict[str, Any]], robot: str, condition: str) -> dict[str, Any]:
    """Totals of one controller's ``rows`` for one robot and condition."""
    mine = [r for r in rows if r["robot"] == robot and r["condition"] == condition]
    out: dict[str, Any] = {"episodes": len(mine),
                           "minutes": sum(r["duration_s"] for r in mine) / 60.0,
                           "sim_unstable": sum(r["sim_unstable"] for r in mine)}
    if robot == "kr5":
        for c in CLASSES:
            tp = sum(r[f"{c}_tp"] for r in mine)
            fn = sum(r[f"{c}_fn"] for r in mine)
            out[c] = {"tp": tp, "fp": sum(r[f"{c}_fp"] for r in mine), "fn": fn,
                      "recall": tp / (tp + fn) if tp + fn else _NAN}
        tp = sum(out[c]["tp"] for c in CLASSES)
        fn = sum(out[c]["fn"] for c in CLASSES)
        out.update(tp=tp, fn=fn, fp=sum(out[c]["fp"] for c in CLASSES),
                   recall=tp / (tp + fn) if tp + fn else _NAN)
    else:
        for key in ("peak_kinetic_energy_j", "peak_impact_force_n", "peak_dissipated_energy_j"):
            out[key] = max((r[key] for r in mine), default=_NAN)
        steps = [r["duration_s"] for r in mine]
        out["kinetic_energy_over_limit_fraction"] = (
            float(np.average([r["kinetic_energy_over_limit_fraction"] for r in mine],
                             weights=steps)) if mine else _NAN)
        out["iso_violation_steps"] = sum(r["iso_violation_steps"] for r in mine)
        out["qp_braking_steps"] = sum(r["qp_braking_steps"] for r in mine)
    return out


def _fmt(x: float, digits: int = 2) -> str:
    return "-" if not math.isfinite(x) else f"{x:.{digits}f}"


def plot(totals: dict[str, dict[str, dict[str, dict[str, Any]]]], out_dir: Path) -> Path:
    """KR5 recall and false positives, LWR4 peak kinetic energy, per condition, a bar per
    controller (``totals``: per controller, robot and condition)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_recall, ax_fp, ax_lwr4) = plt.subplots(1, 3, figsize=(15, 3.8))
    panels = ((ax_recall, "kr5", "recall", "recall (all classes)",
               "KR5 supervisor under faults: recall"),
              (ax_fp, "kr5", "fp", "false positives", "KR5 supervisor under faults: false "
               "positives"),
              (ax_lwr4, "lwr4", "peak_kinetic_energy_j",
               "peak kinetic energy toward the human (J)", "LWR4 energy shield under faults"))
    for ax, robot, key, ylabel, title in panels:
        names = list(dict.fromkeys(c for t in totals.values() for c in t.get(robot, {})))
        x = np.arange(len(names))
        mine = [name for name, t in totals.items() if robot in t]
        width = 0.8 / max(1, len(mine))
        for k, name in enumerate(mine):
            by_condition = totals[name][robot]
            ax.bar(x + (k - (len(mine) - 1) / 2) * width,
                   [by_condition[n][key] if n in by_condition else np.nan for n in names],
                   width, label=name)
        ax.set_xticks(x, names, rotation=35, ha="right", fontsize=8)
        ax.set_ylabel(ylabel)
        ax.set_title(title if len(totals) == 1 else title.replace(" supervisor", "").replace(
            " energy shield", ""), fontsize=10)
        if len(mine) > 1:
            ax.legend(fontsize=8)
    ax_recall.set_ylim(0.0, 1.05)
    fig.tight_layout()
    path = out_dir / "faults.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def run(options: SuiteOptions) -> SuiteResult:
    """Run every condition of every controller (see the module docstring)."""
    todo = jobs(options)
    controllers = options.controllers
    work = [{"controller": c, **job} for c in controllers for job in todo
            if c.applies_to(job["robot"])]
    done = run_jobs(episode, work, options.workers, desc="faults", suite="faults")
    rows = [r for r in done.results if r is not None]
    ran = [c.name for c in done.ran(controllers)
           if any(r["controller"] == c.name for r in rows)]
    totals = {}
    for name in ran:
        mine = [r for r in rows if r["controller"] == name]
        totals[name] = {robot: {c: _totals(mine, robot, c) for c in CONDITIONS[robot]
                                if any(r["robot"] == robot and r["condition"] == c
                                       for r in mine)}
                        for robot in ("kr5", "lwr4") if any(r["robot"] == robot for r in mine)}
    figure = plot(totals, options.out_dir)
    scen = QUICK_SCENARIOS if options.quick else FULL_SCENARIOS
    describe = {robot: ", ".join(n if c is None else f"{n} (cut at {c:g} s)"
                                 for n, c in scen[robot]) for robot in scen}
    seeds = sorted({r["seed"] for r in rows})
    several = len(ran) > 1
    column = "| controller " if several else ""
    md = [
        "## faults: the papers' systems under injected interface faults", "",
        f"One fault per condition, injected below the shield (`phri_envs.wrappers.faults`); "
        f"seeds {seeds}. KR5: `DetectorShield` + `paper_policy` on {describe['kr5']}. "
        f"LWR4: `EnergyShield` + `paper_policy` on {describe['lwr4']}. Fault rates: "
        "`baselines/suite_faults.py`.", "",
        "| KR5 condition " + column + "| episodes | TP | FP | FN | recall | "
        + " | ".join(f"{c} TP/FP/FN" for c in CLASSES) + " | sim unstable |",
        "|---|---|---|---|---|---|" + "---|" * (len(CLASSES) + several) + "---|",
    ]
    if several:
        md[2] += (" The same episodes under " + ", ".join(f"`{n}`" for n in ran[1:])
                  + " (`paper`: the papers' systems), the faults below each; a condition "
                  "that does not apply to a controller is left out of its rows.")
    for condition in CONDITIONS["kr5"]:
        for name in ran:
            t = totals[name].get("kr5", {}).get(condition)
            if t is None:
                continue
            md.append(f"| {condition} | " + (f"{name} | " if several else "")
                      + f"{t['episodes']} | {t['tp']} | {t['fp']} | {t['fn']} | "
                      f"{_fmt(t['recall'])} | "
                      + " | ".join(f"{t[c]['tp']}/{t[c]['fp']}/{t[c]['fn']}" for c in CLASSES)
                      + f" | {t['sim_unstable']} |")
    md += [
        "",
        "| LWR4 condition " + column + "| episodes | peak KE (J) | steps KE > limit at true "
        "distance | peak impact force (N) | peak dissipated (J) | ISO violation steps | QP "
        "braking steps | sim unstable |",
        "|---|---|---|---|---|---|---|---|---|" + "---|" * several,
    ]
    for condition in CONDITIONS["lwr4"]:
        for name in ran:
            t = totals[name].get("lwr4", {}).get(condition)
            if t is None:
                continue
            md.append(f"| {condition} | " + (f"{name} | " if several else "")
                      + f"{t['episodes']} | {_fmt(t['peak_kinetic_energy_j'], 3)} | "
                      f"{_fmt(100 * t['kinetic_energy_over_limit_fraction'], 1)} % | "
                      f"{_fmt(t['peak_impact_force_n'], 1)} | "
                      f"{_fmt(t['peak_dissipated_energy_j'], 3)} | {t['iso_violation_steps']} | "
                      f"{t['qp_braking_steps']} | {t['sim_unstable']} |")
    md += ["", f"![faults]({options.out_dir.name}/{figure.name})"]
    return SuiteResult(name="faults", rows=rows, summary_md="\n".join(md), figures=[figure],
                       data={"jobs": todo,
                             "controllers": {name: {"totals": totals[name]} for name in ran}})
