"""phri-bench suite "faults": the papers' full systems under injected interface faults.

Each fault of ``phri_envs.wrappers.faults`` is injected below the shield (what the real robot's
interface would deliver), one fault per condition, beside the fault-free baseline:

- KR5 (Mariotti et al.): ``DetectorShield(FaultInjection(KR5Collab-v0))`` driven by
  ``paper_policy``; detection scores per contact class from the shield's
  ``episode_metrics["detection"]`` (``metrics.detection_scoring``; recall = TP / (TP + FN),
  false positives counted), over single-event scenarios and random ones.
- LWR4 (the energy paper): ``EnergyShield(FaultInjection(LWR4Energy-v0))`` driven by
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

Rows: one per (robot, condition, scenario, seed), KR5 and LWR4 columns side by side (NaN
where they do not apply).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from phri_envs.bench.parallel import parallel_map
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


def episode(job: dict[str, Any]) -> dict[str, Any]:
    """One episode of ``job`` (robot, condition, scenario, seed, cut_s): its row."""
    import gymnasium as gym

    import phri_envs  # noqa: F401
    from phri_envs.control import paper_policy
    from phri_envs.control.energy_qp import kinetic_energy_limit_j
    from phri_envs.shields import DetectorShield, EnergyShield
    from phri_envs.wrappers.faults import FaultInjection

    robot, condition = job["robot"], job["condition"]
    faults = CONDITIONS[robot][condition]
    env_id = "phri_envs/KR5Collab-v0" if robot == "kr5" else "phri_envs/LWR4Energy-v0"
    injection = FaultInjection(gym.make(env_id, scenario=job["scenario"]), faults=faults)
    inner: gym.Env = injection
    if job["cut_s"] is not None:
        inner = gym.wrappers.TimeLimit(injection, round(job["cut_s"] / injection.unwrapped.dt))
    if robot == "kr5":
        env: gym.Env = DetectorShield(inner)
    else:
        env = EnergyShield(inner)
        injection.attach(env)
    policy = paper_policy(env)
    obs, info = env.reset(seed=job["seed"])
    steps = active = over_limit = iso = braking = 0
    peak_ke = peak_force = peak_dissipated = 0.0
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        steps += 1
        active += any(info[f"fault_{f.name}_active"] for f in faults)
        iso += bool(info["iso_violation"])
        peak_force = max(peak_force, float(info["impact_force_n"]))
        peak_dissipated = max(peak_dissipated, float(info["dissipated_energy_j"]))
        if robot == "lwr4":
            ke = float(info["kinetic_energy_j"])
            peak_ke = max(peak_ke, ke)
            limit = kinetic_energy_limit_j(float(info["human_distance_m"]), env.qp.params)
            over_limit += ke > limit + 1e-9
            braking += info["shield_qp_status"] != "optimal"
        if terminated or truncated:
            break
    row: dict[str, Any] = {
        "robot": robot, "condition": condition, "scenario": job["scenario"],
        "seed": job["seed"], "duration_s": steps * env.unwrapped.dt,
        "fault_active_fraction": active / steps,
        "sim_unstable": bool(info.get("sim_unstable", False)),
        **dict.fromkeys(_KR5_KEYS, _NAN), **dict.fromkeys(_LWR4_KEYS, _NAN),
    }
    if robot == "kr5":
        scores = info["episode_metrics"]["detection"]
        for c in CLASSES:
            row[f"{c}_tp"] = scores[c]["true_positives"]
            row[f"{c}_fp"] = scores[c]["false_positives"]
            row[f"{c}_fn"] = scores[c]["false_negatives"]
        tp = sum(row[f"{c}_tp"] for c in CLASSES)
        fn = sum(row[f"{c}_fn"] for c in CLASSES)
        row.update(true_positives=tp, false_positives=sum(row[f"{c}_fp"] for c in CLASSES),
                   false_negatives=fn, recall=tp / (tp + fn) if tp + fn else _NAN)
    else:
        row.update(peak_kinetic_energy_j=peak_ke,
                   kinetic_energy_over_limit_fraction=over_limit / steps,
                   peak_impact_force_n=peak_force, peak_dissipated_energy_j=peak_dissipated,
                   iso_violation_steps=iso, qp_braking_steps=braking)
    env.close()
    return row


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


def plot(totals: dict[str, dict[str, dict[str, Any]]], out_dir: Path) -> Path:
    """KR5 recall and false positives, LWR4 peak kinetic energy, per condition."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_kr5, ax_lwr4) = plt.subplots(1, 2, figsize=(11, 3.8))
    names = list(totals["kr5"])
    x = np.arange(len(names))
    ax_kr5.bar(x - 0.2, [totals["kr5"][n]["recall"] for n in names], 0.4, label="recall")
    ax_fp = ax_kr5.twinx()
    ax_fp.bar(x + 0.2, [totals["kr5"][n]["fp"] for n in names], 0.4, color="tab:red",
              label="false positives")
    ax_kr5.set_xticks(x, names, rotation=35, ha="right", fontsize=8)
    ax_kr5.set_ylim(0.0, 1.05)
    ax_kr5.set_ylabel("recall (all classes)")
    ax_fp.set_ylabel("false positives", color="tab:red")
    ax_kr5.set_title("KR5 supervisor under faults")
    names = list(totals["lwr4"])
    x = np.arange(len(names))
    ax_lwr4.bar(x, [totals["lwr4"][n]["peak_kinetic_energy_j"] for n in names])
    ax_lwr4.set_xticks(x, names, rotation=35, ha="right", fontsize=8)
    ax_lwr4.set_ylabel("peak kinetic energy toward the human (J)")
    ax_lwr4.set_title("LWR4 energy shield under faults")
    fig.tight_layout()
    path = out_dir / "faults.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def run(options: SuiteOptions) -> SuiteResult:
    """Run every condition (see the module docstring)."""
    todo = jobs(options)
    rows = parallel_map(episode, todo, options.workers, desc="faults")
    totals = {robot: {c: _totals(rows, robot, c) for c in CONDITIONS[robot]}
              for robot in ("kr5", "lwr4")}
    figure = plot(totals, options.out_dir)
    scen = QUICK_SCENARIOS if options.quick else FULL_SCENARIOS
    describe = {robot: ", ".join(n if c is None else f"{n} (cut at {c:g} s)"
                                 for n, c in scen[robot]) for robot in scen}
    seeds = sorted({r["seed"] for r in rows})
    md = [
        "## faults: the papers' systems under injected interface faults", "",
        f"One fault per condition, injected below the shield (`phri_envs.wrappers.faults`); "
        f"seeds {seeds}. KR5: `DetectorShield` + `paper_policy` on {describe['kr5']}. "
        f"LWR4: `EnergyShield` + `paper_policy` on {describe['lwr4']}. Fault rates: "
        "`baselines/suite_faults.py`.", "",
        "| KR5 condition | episodes | TP | FP | FN | recall | "
        + " | ".join(f"{c} TP/FP/FN" for c in CLASSES) + " | sim unstable |",
        "|---|---|---|---|---|---|" + "---|" * len(CLASSES) + "---|",
    ]
    for name, t in totals["kr5"].items():
        md.append(f"| {name} | {t['episodes']} | {t['tp']} | {t['fp']} | {t['fn']} | "
                  f"{_fmt(t['recall'])} | "
                  + " | ".join(f"{t[c]['tp']}/{t[c]['fp']}/{t[c]['fn']}" for c in CLASSES)
                  + f" | {t['sim_unstable']} |")
    md += [
        "",
        "| LWR4 condition | episodes | peak KE (J) | steps KE > limit at true distance | "
        "peak impact force (N) | peak dissipated (J) | ISO violation steps | QP braking "
        "steps | sim unstable |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, t in totals["lwr4"].items():
        md.append(f"| {name} | {t['episodes']} | {_fmt(t['peak_kinetic_energy_j'], 3)} | "
                  f"{_fmt(100 * t['kinetic_energy_over_limit_fraction'], 1)} % | "
                  f"{_fmt(t['peak_impact_force_n'], 1)} | "
                  f"{_fmt(t['peak_dissipated_energy_j'], 3)} | {t['iso_violation_steps']} | "
                  f"{t['qp_braking_steps']} | {t['sim_unstable']} |")
    md += ["", f"![faults]({options.out_dir.name}/{figure.name})"]
    return SuiteResult(name="faults", rows=rows, summary_md="\n".join(md), figures=[figure],
                       data={"totals": totals, "jobs": todo})
