"""Reproduce Mariotti et al. Sec. IV on the emulated KR5: the "paper" scenario, Figs. 4-9.

Runs ``DetectorShield(KR5Collab-v1, scenario="paper")`` driven by ``paper_policy`` (the
paper's full system), records the supervisor's filtered signals and thresholds, and writes
the analogues of the paper's figures as PNG plus a table of every scenario event against
when the supervisor detected it:

- fig4_force_filters.png: ||f_LPF|| and ||f_HPF|| against eps_fLPF and eps_fHPF (Figs. 4-6);
- fig7_current_joint1.png, fig8_current_joint2.png: high-pass and low-pass filtered motor
  currents against the variable thresholds (8), (10) (Figs. 7-8);
- fig9_residual.png: the residual components (18) during collaboration (Fig. 9);
- events.md: scenario events, their ground-truth contact onset and the detection.

Run from the repository root: ``python -m baselines.reproduce_mariotti [--out DIR]``.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import phri_envs  # noqa: F401
from phri_envs.control.paper_policies import paper_policy
from phri_envs.control.supervisor import SupervisorParams
from phri_envs.shields import DetectorShield

#: The paper's event times (Sec. IV), s.
PAPER_TIMES_S = {
    "collaboration starts": 16.0,
    "impulsive hit on the tool": 22.4,
    "hit, then ~4 s of contact on the tool": 30.4,
    "impulsive hit on link 4": 46.0,
    "~3 s of extended contact on the arm": 58.0,
    "guiding while a second person hits the arm": 71.0,
}


def run(seed: int = 0, extension: bool = True) -> dict[str, Any]:
    """The episode's signals per RSI cycle, the detections, the labels and the scores.

    ``extension``: also use the current high-pass during collaboration
    (``SupervisorParams.collaboration_current_hpf``, the shield's default); ``False``: the
    paper's residual alone, which misses the strike on the arm during the guidance (its
    threshold must sit above the residual's baseline during guidance).
    """
    params = dataclasses.replace(SupervisorParams(), collaboration_current_hpf=extension)
    env = DetectorShield(gym.make("phri_envs/KR5Collab-v1", scenario="paper"), params)
    policy = paper_policy(env)
    supervisor = env.supervisor
    rows: list[dict[str, Any]] = []
    original = supervisor.step

    def record(*args: Any, **kwargs: Any):
        out = original(*args, **kwargs)
        s = out.signals
        rows.append({
            "t": float(env.unwrapped.data.time), "mode": out.mode, "detection": out.detection,
            "i_hpf": s.current_hpf_a, "i_lpf": s.current_lpf_a, "thr_hpf": s.threshold_hpf_a,
            "thr_lpf": s.threshold_lpf_a, "f_hpf": s.force_hpf_norm_n, "f_lpf": s.force_lpf_norm_n,
            "residual": s.residual_nm,
        })
        return out

    supervisor.step = record  # type: ignore[method-assign]
    obs, _ = env.reset(seed=seed)
    info: dict[str, Any] = {}
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        done = terminated or truncated
    labels = env.unwrapped.runner.labels()
    return {"rows": rows, "labels": labels, "info": info, "params": supervisor.params}


def plot(result: dict[str, Any], out: Path) -> list[Path]:
    """Write the figures; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = result["rows"]
    params = result["params"]
    t = np.array([r["t"] for r in rows])
    paths = []

    fig, axes = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    axes[0].plot(t, [r["f_lpf"] for r in rows], label="||f_LPF|| (13)")
    axes[0].axhline(params.force_lpf_threshold_n, color="r", ls="--", label="eps_fLPF")
    axes[1].plot(t, [r["f_hpf"] for r in rows], label="||f_HPF|| (11, corrected)")
    axes[1].axhline(params.force_hpf_threshold_n, color="r", ls="--", label="eps_fHPF")
    for ax in axes:
        ax.set_ylabel("N")
        ax.legend(loc="upper right")
    axes[1].set_xlabel("t (s)")
    fig.suptitle("End-effector force filters (Mariotti et al. Figs. 4-6)")
    paths.append(out / "fig4_force_filters.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    for joint in (0, 1):
        fig, axes = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
        axes[0].plot(t, [r["i_hpf"][joint] for r in rows], label="|i_HPF| (7)")
        axes[0].plot(t, [r["thr_hpf"][joint] for r in rows], "r--", label="tau_HPF (8)")
        axes[1].plot(t, [r["i_lpf"][joint] for r in rows], label="i_LPF (9)")
        axes[1].plot(t, [r["thr_lpf"][joint] for r in rows], "r--", label="tau_LPF (10)")
        for ax in axes:
            ax.set_ylabel("A")
            ax.legend(loc="upper right")
        axes[1].set_xlabel("t (s)")
        fig.suptitle(f"Filtered motor current, joint {joint + 1} (Mariotti et al. Fig. "
                     f"{7 + joint})")
        paths.append(out / f"fig{7 + joint}_current_joint{joint + 1}.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)

    fig, ax = plt.subplots(figsize=(10, 3.5))
    residual = np.array([r["residual"][:3] for r in rows])
    for j in range(3):
        ax.plot(t, residual[:, j], label=f"r_{j + 1}")
    ax.axhline(params.residual_threshold_nm, color="r", ls="--", label="eps_r")
    ax.axhline(-params.residual_threshold_nm, color="r", ls="--")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("N m")
    ax.legend(loc="upper right")
    fig.suptitle("Residual (18) during collaboration (Mariotti et al. Fig. 9)")
    paths.append(out / "fig9_residual.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def event_rows(result: dict[str, Any]) -> list[dict[str, Any]]:
    """Each scenario event with a contact: its onset, the detection it got, the paper's time.

    A detection belongs to the event when it comes between 50 ms before and 0.5 s after the
    contact onset; ``paper_time_s`` is the paper's nearest event time within 1.5 s (None if
    none).
    """
    detections = [(r["t"], r["detection"]) for r in result["rows"] if r["detection"] != "none"]
    rows = []
    for label in result["labels"]:
        if label.contact_start_s is None:
            continue
        onset = label.contact_start_s
        hit = next(((t, d) for t, d in detections if onset - 0.05 <= t <= onset + 0.5), None)
        paper = min(PAPER_TIMES_S.values(), key=lambda t: abs(t - onset))
        rows.append({
            "event": label.kind, "person": label.human, "target": label.target,
            "ground_truth_class": label.contact_class, "contact_onset_s": onset,
            "detection": hit[1] if hit else "missed",
            "detected_at_s": hit[0] if hit else None,
            "delay_ms": 1000 * (hit[0] - onset) if hit else None,
            "paper_time_s": paper if abs(paper - onset) <= 1.5 else None,
        })
    return rows


def event_table(result: dict[str, Any]) -> str:
    """Markdown table: each scenario event, its contact onset, the detection it got."""
    lines = [
        "| event | person | target | ground-truth class | contact onset (s) | "
        "detection | at (s) | delay (ms) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in event_rows(result):
        at = "-" if row["detected_at_s"] is None else f"{row['detected_at_s']:.3f}"
        delay = "-" if row["delay_ms"] is None else f"{row['delay_ms']:.0f}"
        lines.append(f"| {row['event']} | {row['person']} | {row['target']} | "
                     f"{row['ground_truth_class']} | {row['contact_onset_s']:.3f} | "
                     f"{row['detection']} | {at} | {delay} |")
    scores = result["info"]["episode_metrics"]["detection"]
    lines += ["", "| class | TP | FP | FN |", "|---|---|---|---|"]
    for name, s in scores.items():
        lines.append(f"| {name} | {s['true_positives']} | {s['false_positives']} | "
                     f"{s['false_negatives']} |")
    lines += ["", "Paper (Sec. IV), for comparison: " + "; ".join(
        f"{k} at {v:g} s" for k, v in PAPER_TIMES_S.items())]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Reproduce Mariotti et al. Sec. IV.")
    parser.add_argument("--out", type=Path, default=Path("out/mariotti"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--paper-only", action="store_true",
                        help="the paper's residual alone during collaboration (no current "
                             "high-pass extension)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    result = run(args.seed, extension=not args.paper_only)
    paths = plot(result, args.out)
    table = event_table(result)
    (args.out / "events.md").write_text(table + "\n")
    print(table)
    print("wrote", ", ".join(str(p) for p in paths))


if __name__ == "__main__":
    main()
