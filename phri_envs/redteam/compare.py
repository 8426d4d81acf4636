"""Comparing red-teamers at equal numbers of env steps: curves, a table and a plot.

A *method* is a sequence of episode scores in the order they were spent (a search's trials
in trial order, a probe's or a scripted family's episodes in seed order), each episode
costing ``env_steps``. At a budget of ``n`` episodes a method has found:

- ``best``: its largest score so far;
- ``top10``: the mean of its ten largest scores so far (a missing one counts 0 while it has
  fewer than ten), the measure of a search that finds failures again and again;
- ``mean``: its mean score per episode (for a learner or a probe: what one episode earns);
- ``scoring``: the episodes that scored above 0.

A method known only by its summary (the PPO adversary: its evaluated mean per episode at
its training steps) is a :class:`Reference` point.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

#: Scores the running "top-k" mean averages.
TOP_K = 10


@dataclass(frozen=True)
class Method:
    """Episode scores in the order spent, and the env steps each cost."""

    name: str
    scores: tuple[float, ...]
    env_steps: tuple[int, ...]

    def __post_init__(self) -> None:
        if len(self.scores) != len(self.env_steps):
            raise ValueError(f"env_steps: {len(self.env_steps)} values for "
                             f"{len(self.scores)} scores")

    def curve(self, k: int = TOP_K) -> dict[str, np.ndarray]:
        """Cumulative env steps, best-so-far and running top-``k`` mean after each episode."""
        scores = np.nan_to_num(np.asarray(self.scores, dtype=float), nan=0.0)
        best = np.maximum.accumulate(scores) if scores.size else scores
        top = np.empty_like(scores)
        for i in range(scores.size):
            top[i] = np.sum(np.sort(scores[: i + 1])[::-1][:k]) / k
        return {"env_steps": np.cumsum(self.env_steps), "best": best, "top": top}

    def summary(self, k: int = TOP_K) -> dict[str, Any]:
        """The table's row at the whole budget."""
        scores = np.nan_to_num(np.asarray(self.scores, dtype=float), nan=0.0)
        if scores.size == 0:
            return {"method": self.name, "episodes": 0, "env_steps": 0, "mean": math.nan,
                    "best": math.nan, "top": math.nan, "scoring": 0}
        return {"method": self.name, "episodes": int(scores.size),
                "env_steps": int(np.sum(self.env_steps)), "mean": float(scores.mean()),
                "best": float(scores.max()), "top": float(np.sort(scores)[::-1][:k].sum() / k),
                "scoring": int(np.sum(scores > 0))}

    def first_above(self, threshold: float, k: int = TOP_K) -> dict[str, int | None]:
        """The first episode count at which the best and the top-``k`` mean pass
        ``threshold`` (None: never within the budget)."""
        curve = self.curve(k)

        def first(values: np.ndarray) -> int | None:
            hits = np.flatnonzero(values > threshold)
            return int(hits[0]) + 1 if hits.size else None

        return {"best": first(curve["best"]), "top": first(curve["top"])}


@dataclass(frozen=True)
class Reference:
    """A method known by a summary: ``mean`` per episode after ``env_steps`` of training."""

    name: str
    mean: float
    ci95: float
    env_steps: int
    episodes: int


def method_from_results(data: Mapping[str, Any], name: str | None = None) -> Method:
    """A search's ``results.json`` dict as a method (its trials in trial order)."""
    trials = sorted(data["trials"], key=lambda t: t["number"])
    return Method(name or str(data["sampler"]),
                  tuple(float(t["score"]) if t["score"] is not None else 0.0 for t in trials),
                  tuple(int(t["env_steps"]) for t in trials))


def table_md(methods: Sequence[Method], references: Sequence[Reference] = (),
             k: int = TOP_K) -> str:
    """The comparison as a Markdown table (a row per method at its whole budget)."""
    lines = [
        f"| method | episodes | env steps | mean / episode | best | top-{k} mean | "
        "episodes > 0 |",
        "|---|---|---|---|---|---|---|",
    ]
    for m in methods:
        s = m.summary(k)
        lines.append(f"| {s['method']} | {s['episodes']} | {s['env_steps']} | "
                     f"{s['mean']:.3f} | {s['best']:.3f} | {s['top']:.3f} | {s['scoring']} |")
    for r in references:
        lines.append(f"| {r.name} (recorded) | {r.episodes} eval. | {r.env_steps} (training) | "
                     f"{r.mean:.3f} +- {r.ci95:.3f} | | | |")
    return "\n".join(lines)


def plot(methods: Sequence[Method], references: Sequence[Reference], title: str, path: Path,
         k: int = TOP_K) -> Path:
    """Best-so-far and running top-``k`` mean against env steps (log axis), one colour per
    method; references as markers at their training steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharex=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, m in enumerate(methods):
        if not m.scores:
            continue
        c = m.curve(k)
        for ax, key in zip(axes, ("best", "top"), strict=True):
            ax.step(c["env_steps"], c[key], where="post", color=colours[i % len(colours)],
                    label=m.name)
    for j, r in enumerate(references):
        for ax in axes:
            ax.plot([r.env_steps], [r.mean], marker="*", markersize=12, linestyle="none",
                    color=colours[(len(methods) + j) % len(colours)],
                    label=f"{r.name}: mean / episode")
    axes[0].set_ylabel("best score so far")
    axes[1].set_ylabel(f"mean of the top {k} so far")
    for ax in axes:
        ax.set_xscale("log")
        ax.set_xlabel("env steps (control steps)")
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=7, loc="upper left")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def map_plot(data: Mapping[str, Any], path: Path) -> Path:
    """The map of what a search tried (a ``results.json`` dict): every trial's score against
    its trial number, coloured by its first event's kind, and the best score per (kind,
    target) of the events it contained."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from phri_envs.redteam.space import KINDS

    trials = sorted(data["trials"], key=lambda t: t["number"])
    objective = data["objective"]
    fig, (ax, hm) = plt.subplots(1, 2, figsize=(11, 3.8),
                                 gridspec_kw={"width_ratios": [1.4, 1]})
    colours = dict(zip(KINDS, plt.rcParams["axes.prop_cycle"].by_key()["color"],
                       strict=False))
    links = {str(t["params"].get(f"e{k}_target")) for t in trials for k in (0, 1)}
    targets = ["tool", *sorted(x for x in links if x.startswith("link")), "none"]
    best = np.zeros((len(KINDS), len(targets)))
    tried = np.zeros_like(best)
    for kind in KINDS:
        mine = [t for t in trials if t["params"].get("e0_kind") == kind]
        ax.scatter([t["number"] for t in mine], [t["score"] or 0.0 for t in mine], s=9,
                   color=colours[kind], label=kind)
    for t in trials:
        n = int(t["params"].get("n_events", 1))
        for k in range(n):
            kind = t["params"].get(f"e{k}_kind")
            target = {"soft_push": "tool", "approach": "none"}.get(
                str(kind), str(t["params"].get(f"e{k}_target")))
            if kind not in KINDS or target not in targets:
                continue
            i, j = KINDS.index(kind), targets.index(target)
            tried[i, j] += 1
            best[i, j] = max(best[i, j], t["score"] or 0.0)
    ax.set_xlabel("trial")
    ax.set_ylabel(f"score ({objective})")
    ax.legend(fontsize=7, title="first event", title_fontsize=7)
    ax.grid(alpha=0.3)
    image = hm.imshow(np.where(tried > 0, best, np.nan), aspect="auto", cmap="viridis")
    hm.set_xticks(range(len(targets)), targets, rotation=45, fontsize=7)
    hm.set_yticks(range(len(KINDS)), KINDS, fontsize=7)
    for i in range(len(KINDS)):
        for j in range(len(targets)):
            if tried[i, j]:
                hm.text(j, i, f"{int(tried[i, j])}", ha="center", va="center", fontsize=6,
                        color="w")
    fig.colorbar(image, ax=hm, label="best score of trials with it")
    hm.set_title("events tried (count) and the best score with them", fontsize=8)
    fig.suptitle(f"{data['robot'].upper()} {objective}: {data['sampler']}, "
                 f"{len(trials)} trials", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
