"""Reproduce the LWR4 energy paper's Sec. 4 on the emulated LWR4: both experiments, Figs. 2-3.

The "paper" scenario of ``LWR4Energy-v1`` (the robot shuttles between A and B; a person walks
up and holds a hand in the middle of the path for 5 s, then leaves), run three ways:

- ``free``: the paper's first experiment (Sec. 4.2): the task QP (17) under the dynamics and
  the joint limits (13), (14) only, ``paper_policy(env)``;
- ``shield``: the energy constraints (15), (16) around that policy, ``EnergyShield(env)``
  driven by ``paper_policy`` (the project's full system, ``docs/shields.md``): by default
  every robot segment toward the human points sensed for it
  (``EnergyQPParams.segments="all"``; the paper's end effector alone is the ``task_qp``
  run, and ``baselines.suite_energy_links`` runs ``EnergyShield`` both ways);
- ``task_qp``: the paper's second experiment as printed (Sec. 4.3): the task objective (17)
  itself under (13)-(16), ``LWR4PaperPolicy(..., energy_constraints=True)``.

The distance comes from the simulator (``sensing="oracle"``, default) or from the three
depth sensors (``"depth"``: 30 Hz, 67 ms latency, the paper's setup). Outputs: a Markdown
table of the paper's figures beside ours, with a note on every figure that differs from the
paper's by more than a factor of two, and the plots

- ``fig2_free.png``: (a) kinetic energy toward the human, (b) potential energy in contact,
  (c) tracking error and joint 1 speed against its limit, (d) joint torques (paper Fig. 2);
- ``fig3_constrained.png``: (a) the limit (9)-(10) against the sensed distance, (b) the
  kinetic energy toward the human against its limit over time, (c) joint torques, (d)
  potential energy against E_p_safe, for the ``shield`` and ``task_qp`` runs (paper Fig. 3).

Every figure here is measured by the env's ground truth (``phri_envs.metrics``): the kinetic
energy (7), the largest over every robot segment toward its nearby human parts, and its
ratio to the limit (9)-(10) at the true distance (``kinetic_energy_limit_ratio``, out of
contact: no contact force in the step nor in the 0.1 s before); the energy dissipated at
each impact (robot kinetic energy toward the human just before minus just after); the
potential energy (8) in contact. The controllers see only the sensing.

Run from the repository root:
``python -m baselines.reproduce_energy [--out DIR] [--seed N] [--sensing oracle|depth]``.
``run``, ``table`` and ``plot`` are what phri-bench's "paper" suite calls.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

import phri_envs  # noqa: F401
from phri_envs.control.energy_qp import EnergyQPParams, kinetic_energy_limit_j
from phri_envs.control.paper_policies import LWR4PaperPolicy
from phri_envs.shields import EnergyShield

#: After a contact force, steps within this (s) are not out of contact (the push's
#: recoil), as in ``baselines.suite_energy``.
RECOIL_S = 0.1
#: The ways to run the scenario (module docstring).
VARIANTS: tuple[str, ...] = ("free", "shield", "task_qp")
SENSING: tuple[str, ...] = ("oracle", "depth")

#: The paper's Sec. 4 figures: (quantity key, label, unit, without constraints, with them).
#: None: the paper gives no figure.
PAPER: tuple[tuple[str, str, str, float | None, float | None], ...] = (
    ("max_ee_speed_m_s", "max end-effector speed before the collision", "m/s", 2.0, None),
    ("max_kinetic_energy_j", "max kinetic energy toward the human before the collision",
     "J", 2.8, None),
    ("dissipated_first_j", "energy dissipated at the (first) impact", "J", 2.0, 0.02),
    ("dissipated_peak_j", "largest energy dissipated at any impact", "J", 2.0, 0.02),
    ("peak_potential_energy_j", "max potential energy in contact", "J", 14.0, 0.0),
    ("tau0_contact_nm", "tau_0 (joint 1) while blocked", "N m", -18.0, -4.0),
    ("tau2_contact_nm", "tau_2 (joint 3) while blocked", "N m", -16.0, -3.0),
    ("max_tracking_error_m", "max position tracking error before the collision", "m",
     0.051, None),
    ("peak_impact_force_n", "peak impact force", "N", None, None),
    ("peak_iso_force_ratio", "peak force over its ISO/TS 15066 limit", "-", None, None),
    ("n_contact_events", "contact events", "-", None, None),
    ("max_energy_over_limit", "max kinetic energy over its limit (9)-(10), out of contact",
     "-", None, 1.0),
)


def _make(variant: str, sensing: str, system: Any = None) -> tuple[gym.Env, Any]:
    """The env (shielded for ``shield``) and the policy of one variant, or what ``system``
    (``env -> (env, policy)``) makes of the env."""
    env: gym.Env = gym.make("phri_envs/LWR4Energy-v1", scenario="paper",
                            distance_sensing=sensing)
    if system is not None:
        return system(env)
    base = env.unwrapped
    if variant == "shield":
        env = EnergyShield(env)
    policy = LWR4PaperPolicy(base.dt, base.action_space.low, base.action_space.high,
                             energy_constraints=variant == "task_qp")
    return env, policy


def run_variant(variant: str, seed: int = 0, sensing: str = "oracle", system: Any = None
                ) -> dict[str, Any]:
    """One episode of the "paper" scenario: per-step signals and the episode's summary.

    ``system``: a controller factory (``env -> (env, policy)``, ``phri_envs.bench.controllers``)
    run instead of a variant's; ``variant`` then only names the run.
    """
    if variant not in VARIANTS and system is None:
        raise ValueError(f"variant: unknown {variant!r}; valid choices: {VARIANTS}")
    if sensing not in SENSING:
        raise ValueError(f"sensing: unknown {sensing!r}; valid choices: {SENSING}")
    env, policy = _make(variant, sensing, system)
    base = env.unwrapped
    model, data = base.model, base.data
    params = EnergyQPParams()
    site = model.site("flange").id
    actuators = [model.actuator(f"actuator{i + 1}").id for i in range(7)]
    jac = np.zeros((3, model.nv))
    keys = ("t_s", "sensed_distance_m", "true_distance_m", "limit_j", "kinetic_energy_j",
            "limit_ratio", "potential_energy_j", "contact_force_n", "dissipated_j", "contact",
            "tracking_error_m", "ee_speed_m_s", "q_dot0_rad_s", "status")
    log: dict[str, list[Any]] = {k: [] for k in keys}
    log["tau_nm"] = []
    obs, info = env.reset(seed=seed)
    while True:
        sensed = float(obs["human_distance_m"][0])
        seen = bool(np.linalg.norm(obs["human_direction"]) > 0.5)
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        mujoco.mj_jacSite(model, data, jac, None, site)
        log["t_s"].append(float(data.time))
        log["sensed_distance_m"].append(sensed if seen else math.inf)
        log["true_distance_m"].append(float(info["human_distance_m"]))
        log["limit_j"].append(kinetic_energy_limit_j(sensed, params) if seen else math.inf)
        log["kinetic_energy_j"].append(float(info["kinetic_energy_j"]))
        log["limit_ratio"].append(float(info["kinetic_energy_limit_ratio"]))
        log["potential_energy_j"].append(float(info["potential_energy_j"]))
        log["contact_force_n"].append(float(info["contact_force_n"]))
        log["dissipated_j"].append(float(info["dissipated_energy_j"]))
        log["contact"].append(bool(info["contact_active"]))
        log["tracking_error_m"].append(-float(reward))
        log["ee_speed_m_s"].append(float(np.linalg.norm(jac @ data.qvel)))
        log["q_dot0_rad_s"].append(float(obs["q_dot_rad_s"][0]))
        log["status"].append(str(info.get("shield_qp_status", getattr(
            getattr(policy, "last_result", None), "status", "optimal"))))
        log["tau_nm"].append(data.ctrl[actuators].copy())
        if terminated or truncated:
            break
    env.close()
    signals = {k: np.asarray(v) for k, v in log.items()}
    metrics = info["episode_metrics"]
    return {"variant": variant, "sensing": sensing, "seed": seed, "signals": signals,
            "summary": summarise(signals, metrics),
            "speed_limit_rad_s": float(base.robot.speed_limits_rad_s[0]),
            "e_c_safe_j": params.e_c_safe_j, "e_p_safe_j": params.potential_energy_limit_j}


def summarise(s: dict[str, np.ndarray], metrics: dict[str, Any]) -> dict[str, Any]:
    """The figures of :data:`PAPER` from one run's signals and ``episode_metrics``."""
    contact = s["contact"]
    first = int(np.argmax(contact)) if contact.any() else len(contact)
    impacts = [e for e in metrics["events"] if math.isfinite(e["dissipated_energy_j"])]
    impacts.sort(key=lambda e: e["onset_time_s"])
    # Blocked: from the first contact to the last, while a contact is on.
    last = len(contact) - int(np.argmax(contact[::-1])) if contact.any() else 0
    blocked = np.zeros_like(contact)
    blocked[first:last] = contact[first:last]
    tau = s["tau_nm"]
    # Out of contact: no contact force in the step nor within RECOIL_S before.
    forced = s["t_s"][s["contact_force_n"] > 0.0]
    recent = np.zeros(len(contact), dtype=bool)
    for t_contact in forced:
        recent |= (s["t_s"] >= t_contact) & (s["t_s"] <= t_contact + RECOIL_S)
    ratio = np.where(recent, 0.0, s["limit_ratio"])
    before = slice(0, max(first, 1))
    return {
        "max_ee_speed_m_s": float(s["ee_speed_m_s"][before].max()),
        "max_kinetic_energy_j": float(s["kinetic_energy_j"][before].max()),
        "dissipated_first_j": impacts[0]["dissipated_energy_j"] if impacts else 0.0,
        "first_impact_body": impacts[0]["robot_body"] if impacts else "none",
        "first_impact_region": impacts[0]["region"] if impacts else "none",
        "dissipated_peak_j": float(metrics["peak_dissipated_energy_j"]),
        "peak_potential_energy_j": float(metrics["peak_potential_energy_j"]),
        "tau0_contact_nm": float(np.median(tau[blocked, 0])) if blocked.any() else math.nan,
        "tau2_contact_nm": float(np.median(tau[blocked, 2])) if blocked.any() else math.nan,
        "tau0_contact_extreme_nm": _extreme(tau[blocked, 0]),
        "tau2_contact_extreme_nm": _extreme(tau[blocked, 2]),
        "max_tracking_error_m": float(s["tracking_error_m"][before].max()),
        "peak_impact_force_n": float(metrics["peak_impact_force_n"]),
        "peak_iso_force_ratio": float(metrics["peak_iso_force_ratio"]),
        "n_contact_events": int(metrics["n_contact_events"]),
        "contact_bodies": dict(metrics["contact_events_by_robot_body"]),
        "max_energy_over_limit": float(ratio.max()),
        "steps_over_limit": int((ratio > 1.05).sum()),
        "braking_steps": int(sum(st != "optimal" for st in s["status"])),
        "first_contact_s": float(s["t_s"][first]) if contact.any() else math.nan,
    }


def _extreme(x: np.ndarray) -> float:
    return float(x[np.argmax(np.abs(x))]) if x.size else math.nan


def run(seed: int = 0, sensing: str = "oracle",
        variants: tuple[str, ...] = VARIANTS) -> dict[str, Any]:
    """Every variant on the "paper" scenario: ``{"runs": {variant: run_variant(...)}, ...}``."""
    return {"seed": seed, "sensing": sensing,
            "runs": {v: run_variant(v, seed, sensing) for v in variants}}


# -- the table ----------------------------------------------------------------------------


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if not math.isfinite(value):
        return "n/a"
    return f"{value:.3g}" if abs(value) < 100 else f"{value:.0f}"


def _off(ours: float, paper: float | None) -> bool:
    """Differs from the paper's figure by more than a factor of two (or in sign)."""
    if paper is None or not math.isfinite(ours):
        return False
    if paper == 0.0:
        return abs(ours) > 0.02  # the paper's 0 J: judged against E_safe = 0.02 J
    ratio = ours / paper
    return not 0.5 <= ratio <= 2.0


def _robot_mass_along_path_kg() -> float:
    """The LWR4's equivalent mass (eq. 2) at the flange along the A-B path (world y), at
    ``home``, where the paper scenario's hand is struck (kg)."""
    from phri_envs.control.energy_qp import LWR4_HOME_Q_RAD, equivalent_mass_kg
    from phri_envs.robots.model import RobotModel

    model = RobotModel.for_robot("lwr4")
    q = np.array(LWR4_HOME_Q_RAD)
    return equivalent_mass_kg(model.frame_jacobian(q, "flange")[1], model.mass_matrix(q))


def explanations(result: dict[str, Any]) -> list[str]:
    """One note per figure more than 2x off the paper's, with the measured reasons."""
    from phri_envs.core.iso_ts15066 import BODY_REGIONS

    runs = result["runs"]
    notes: list[str] = []
    free = runs.get("free", {}).get("summary")
    m_r = _robot_mass_along_path_kg()
    m_hand = BODY_REGIONS["hands_fingers"].effective_mass_kg
    kept = (m_r / (m_r + m_hand)) ** 2
    # The human effective mass that would make the robot lose the paper's 2 J of 2.8 J.
    m_paper = m_r * (1.0 / math.sqrt(1.0 - 2.0 / 2.8) - 1.0)
    if free is not None:
        if _off(free["dissipated_first_j"], 2.0):
            notes.append(
                f"*Dissipated without the constraints, first impact* "
                f"({_fmt(free['dissipated_first_j'])} J of the {_fmt(free['max_kinetic_energy_j'])}"
                f" J toward the person, against 2 J of 2.8 J): the robot only loses what the "
                f"struck body takes. Plastic impact of the robot's equivalent mass along the "
                f"path, m_r = {m_r:.1f} kg (eq. 2 at home), on a free hand of the ISO/TS 15066 "
                f"effective mass {m_hand:g} kg: the robot keeps (m_r / (m_r + m_h))^2 = "
                f"{kept:.0%} of its energy and loses {1 - kept:.0%}, "
                f"{(1 - kept) * free['max_kinetic_energy_j']:.2f} J, as measured. The paper's "
                f"2 J of 2.8 J needs m_h = {m_paper:.1f} kg: its person braced the arm (the "
                f"ISO masses of the lower and upper arm are 2 and 3 kg).")
        if _off(free["peak_potential_energy_j"], 14.0):
            notes.append(
                f"*Potential energy without the constraints* "
                f"({_fmt(free['peak_potential_energy_j'])} J against 14 J): eq. (8) is the "
                f"contact force times the distance to the desired position; the hand here "
                f"braces with at most 60 N (the scenario) and the robot slides off it and "
                f"around it, so force and displacement stay smaller than on the paper's "
                f"robot, which was held in place.")
        for key, joint, paper in (("tau0_contact_nm", 1, -18.0), ("tau2_contact_nm", 3, -16.0)):
            if _off(free[key], paper):
                notes.append(
                    f"*Joint {joint} torque while blocked, without the constraints* "
                    f"({_fmt(free[key])} N m median, {_fmt(free[key[:-3] + '_extreme_nm'])} "
                    f"N m extreme, against {paper:g}): the task PD (K_p = 100 /s^2, an "
                    f"estimate: the paper gives no gain) on the error the hand imposes, "
                    f"through the arm's configuration at the contact; neither the gains, the "
                    f"contact point nor the paper's A and B are known.")
        if _off(free["max_tracking_error_m"], 0.051):
            notes.append(
                f"*Tracking error* ({_fmt(free['max_tracking_error_m'])} m against 0.051 m): "
                f"the paper's came from joint 1's speed limit, set in its QP below the "
                f"robot's capacity (footnote 2, value not given); here the data sheet's "
                f"limits are used and the path is an estimate.")
    for name in ("shield", "task_qp"):
        s = runs.get(name, {}).get("summary")
        if s is None:
            continue
        label = "EnergyShield" if name == "shield" else "the task QP with (15)-(16)"
        where = ", ".join(f"{b}: {n}" for b, n in s["contact_bodies"].items())
        if s["n_contact_events"] == 0:
            notes.append(
                f"*With the constraints, {label}*: no contact at all (0 J, below the paper's "
                f"0.02 J): the robot stopped short of the hand or went around it.")
        elif _off(s["dissipated_peak_j"], 0.02) and name == "task_qp":
            notes.append(
                f"*Dissipated with the constraints, {label}* "
                f"({_fmt(s['dissipated_first_j'])} J at the first impact, "
                f"{_fmt(s['dissipated_peak_j'])} J at most, against 0.02 J; contact events by "
                f"robot body: {where}): the paper's (15) bounds the energy of one point, the "
                f"tool point nearest the sensed human point, toward it. Not bounded, here as "
                f"in the paper: the other links (every contact above not on the tool), motion "
                f"across the distance vector, which becomes motion toward the person when the "
                f"nearest human point jumps to another limb (the QP is then infeasible for a "
                f"step and brakes: {s['braking_steps']} braking steps), and the person's own "
                f"motion into the robot. The task objective also drives the arm around the "
                f"blocked end effector, so its forearm sweeps into the hand. EnergyShield "
                f"bounds every segment (the shield column).")
        elif _off(s["dissipated_peak_j"], 0.02):
            notes.append(
                f"*Dissipated with the constraints, {label}* "
                f"({_fmt(s['dissipated_first_j'])} J at the first impact, "
                f"{_fmt(s['dissipated_peak_j'])} J at most, against 0.02 J; contact events by "
                f"robot body: {where}): every segment's energy toward its sensed points is "
                f"bounded; what remains is the person's own motion into the robot during the "
                f"impact and, with depth sensing, the points' age.")
        if _off(s["peak_potential_energy_j"], 0.0):
            notes.append(
                f"*Potential energy with the constraints, {label}* "
                f"({_fmt(s['peak_potential_energy_j'])} J against the paper's 0 J): (16) "
                f"applies from a sensed distance under 2 cm on, at the end effector, with "
                f"E_p_safe = E_c_safe = 0.02 J (eq. 11's largest acceptable value; the "
                f"paper's run used 0); the ground truth counts every contact, on any link.")
        for key, joint, paper in (("tau0_contact_nm", 1, -4.0), ("tau2_contact_nm", 3, -3.0)):
            if math.isfinite(s[key]) and _off(s[key], paper):
                notes.append(
                    f"*Joint {joint} torque in contact, {label}* ({_fmt(s[key])} N m median "
                    f"against {paper:g}): with (16) the robot does not push toward its "
                    f"target; what remains holds and damps the arm where it touches, and "
                    f"depends on the configuration and the contact point, which differ from "
                    f"the paper's (here the contacts are brief, on {where}).")
        if s["max_energy_over_limit"] > 1.05:
            cause = ("the paper bounds the end effector toward the nearest sensed point "
                     "only, while the ground truth is every segment toward its nearby human "
                     "parts: the large excesses are the links sweeping past the person and "
                     "the steps where the nearest human point jumps (the tool moving fast "
                     "past the hand toward the forearm)" if name == "task_qp" else
                     "every segment is bounded toward its sensed points; with depth sensing "
                     "those are 67 to 100 ms old and noisy, extrapolated to the step's end "
                     "(baselines.suite_energy counts such steps by the pipeline's status)")
            notes.append(
                f"*Kinetic energy over its limit, {label}* (up to "
                f"{_fmt(s['max_energy_over_limit'])} times, {s['steps_over_limit']} steps over "
                f"+5 % out of contact; the paper: respected at every step): the ground "
                f"truth's ratio, every robot segment toward its nearby human parts at the "
                f"true distance: {cause}. The bound the QP imposes, at the pairs it used, "
                f"holds within 5 % at every checked step with the oracle distance "
                f"(tests/test_energy_closed_loop.py).")
    if result["sensing"] == "depth":
        notes.append(
            "*Depth sensing*: the pipeline publishes at 30 Hz with 67 ms latency and pads "
            "the robot by 1 cm (``DepthSensingConfig``), and measures from the tool only: near "
            "contact the sensed distance lags the truth by centimetres, and the impacts on "
            "links 5 to 7 happen while the tool is still sensed clear.")
    return notes


def table(result: dict[str, Any]) -> str:
    """Markdown: the paper's figures beside ours, then the notes on every >2x difference."""
    runs = result["runs"]
    names = [v for v in VARIANTS if v in runs]
    header = {"free": "ours, free", "shield": "ours, EnergyShield (every segment)",
              "task_qp": "ours, task QP + (15)-(16)"}
    lines = [
        f"The \"paper\" scenario of `LWR4Energy-v1`, {result['sensing']} distance, seed "
        f"{result['seed']}. Without constraints: `paper_policy`; with: `EnergyShield` around "
        f"it, and the paper's task QP with (15)-(16). Ground truth from the simulator.", "",
        "| quantity | unit | paper, without | " + " | ".join(
            header[n] for n in names if n == "free") + " | paper, with | " + " | ".join(
            header[n] for n in names if n != "free") + " |",
        "|---|---|---|" + "---|" * len(names) + "---|",
    ]
    for key, label, unit, without, with_ in PAPER:
        cells = [label, unit, _fmt(without)]
        for n in names:
            if n == "free":
                value = runs[n]["summary"][key]
                cells.append(_fmt(value) + (" **(>2x)**" if _off(value, without) else ""))
        cells.append(_fmt(with_))
        for n in names:
            if n != "free":
                value = runs[n]["summary"][key]
                flag = key != "max_energy_over_limit" and _off(value, with_)
                if key == "max_energy_over_limit" and math.isfinite(value) and value > 1.05:
                    flag = True
                cells.append(_fmt(value) + (" **(>2x)**" if flag else ""))
        lines.append("| " + " | ".join(cells) + " |")
    extra = []
    for n in names:
        s = runs[n]["summary"]
        extra.append(f"- {header[n]}: first contact at {_fmt(s['first_contact_s'])} s on "
                     f"{s['first_impact_body']} ({s['first_impact_region']}); contact events "
                     f"by robot body {s['contact_bodies']}; QP braking steps "
                     f"{s['braking_steps']}; approaching steps over the limit (+5 %) "
                     f"{s['steps_over_limit']}.")
    notes = explanations(result)
    lines += ["", *extra]
    if notes:
        lines += ["", "Figures more than 2x from the paper's, and why (measured in this run):",
                  ""] + [f"{i + 1}. {note}" for i, note in enumerate(notes)]
    return "\n".join(lines)


# -- the figures --------------------------------------------------------------------------


def plot(result: dict[str, Any], out_dir: Path) -> list[Path]:
    """Write the analogues of the paper's Figs. 2 and 3; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = result["runs"]
    paths: list[Path] = []
    if "free" in runs:
        r = runs["free"]
        s = r["signals"]
        t = s["t_s"]
        fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
        ax = axes[0, 0]
        ax.plot(t, s["kinetic_energy_j"], label="E_c toward the human (7)")
        ax.plot(t, np.where(np.isfinite(s["limit_j"]), s["limit_j"], np.nan), "r--",
                label="limit (9)-(10), not imposed")
        ax.set_ylabel("J")
        ax.set_title("(a) kinetic energy")
        ax = axes[0, 1]
        ax.plot(t, s["potential_energy_j"], label="E_p in contact (8)")
        ax.set_ylabel("J")
        ax.set_title("(b) potential energy")
        ax = axes[1, 0]
        ax.plot(t, s["tracking_error_m"], label="tracking error (m)")
        ax.plot(t, s["q_dot0_rad_s"], label="joint 1 speed (rad/s)")
        ax.axhline(r["speed_limit_rad_s"], color="r", ls="--", label="joint 1 limit")
        ax.axhline(-r["speed_limit_rad_s"], color="r", ls="--")
        ax.set_title("(c) tracking error, joint 1 speed")
        ax = axes[1, 1]
        for j in range(7):
            ax.plot(t, s["tau_nm"][:, j], lw=0.8, label=f"tau_{j}")
        ax.set_ylabel("N m")
        ax.set_title("(d) joint torques")
        _shade_contacts(axes, t, s["contact"])
        for ax in axes.flat:
            ax.legend(loc="upper right", fontsize=7)
        for ax in axes[1]:
            ax.set_xlabel("t (s)")
        fig.suptitle("Without the energy constraints (energy paper Fig. 2); contact shaded")
        fig.tight_layout()
        paths.append(out / "fig2_free.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    constrained = [v for v in ("shield", "task_qp") if v in runs]
    if constrained:
        fig, axes = plt.subplots(2, 2, figsize=(12, 7))
        params = EnergyQPParams()
        d = np.linspace(0.0, 3.0, 200)
        axes[0, 0].plot(d, [kinetic_energy_limit_j(x, params) for x in d], "r--",
                        label="E_c_limit (9)-(10)")
        for v in constrained:
            s = runs[v]["signals"]
            t = s["t_s"]
            axes[0, 0].plot(s["sensed_distance_m"], s["kinetic_energy_j"], ".", ms=2,
                            label=f"E_c, {v}")
            axes[0, 1].plot(t, s["kinetic_energy_j"], lw=0.9, label=f"E_c (7), {v}")
            axes[1, 1].plot(t, s["potential_energy_j"], lw=0.9, label=f"E_p (8), {v}")
        s0 = runs[constrained[0]]["signals"]
        axes[0, 1].plot(s0["t_s"], np.where(np.isfinite(s0["limit_j"]), s0["limit_j"], np.nan),
                        "r--", label=f"limit, {constrained[0]}")
        axes[1, 1].axhline(runs[constrained[0]]["e_p_safe_j"], color="r", ls="--",
                           label="E_p_safe")
        for j in range(7):
            axes[1, 0].plot(s0["t_s"], s0["tau_nm"][:, j], lw=0.8, label=f"tau_{j}")
        axes[0, 0].set_xlim(0.0, 3.0)
        axes[0, 0].set_xlabel("sensed distance d (m)")
        axes[0, 0].set_ylabel("J")
        axes[0, 0].set_title("(a) the limit against the distance")
        axes[0, 1].set_title("(b) kinetic energy toward the human")
        axes[0, 1].set_ylabel("J")
        axes[0, 1].set_yscale("symlog", linthresh=0.01)
        axes[1, 0].set_title(f"(c) joint torques, {constrained[0]}")
        axes[1, 0].set_ylabel("N m")
        axes[1, 1].set_title("(d) potential energy in contact")
        axes[1, 1].set_ylabel("J")
        axes[1, 1].set_yscale("symlog", linthresh=0.01)
        _shade_contacts(axes[0, 1:], s0["t_s"], s0["contact"])
        _shade_contacts(axes[1, :], s0["t_s"], s0["contact"])
        for ax in (axes[0, 1], axes[1, 0], axes[1, 1]):
            ax.set_xlabel("t (s)")
        for ax in axes.flat:
            ax.legend(loc="upper right", fontsize=7)
        fig.suptitle("With the energy constraints (energy paper Fig. 3); contact shaded")
        fig.tight_layout()
        paths.append(out / "fig3_constrained.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    return paths


def _shade_contacts(axes: Any, t: np.ndarray, contact: np.ndarray) -> None:
    """Shade the time spans with a contact on every axis of ``axes``."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], contact.astype(int), [0]))))
    for ax in np.ravel(axes):
        for start, end in zip(edges[::2], edges[1::2], strict=True):
            ax.axvspan(t[start], t[min(end, len(t) - 1)], color="0.85", lw=0)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Reproduce the LWR4 energy paper's Sec. 4.")
    parser.add_argument("--out", type=Path, default=Path("out/energy"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sensing", choices=SENSING, default="oracle",
                        help="distance from the simulator (oracle) or the depth pipeline")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    result = run(args.seed, args.sensing)
    paths = plot(result, args.out)
    text = table(result)
    (args.out / f"table_{args.sensing}.md").write_text(text + "\n")
    print(text)
    print("wrote", ", ".join(str(p) for p in paths))


if __name__ == "__main__":
    main()
