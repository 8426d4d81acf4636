"""Train the learned body-collision detector of the KR5 (``phri_envs.shields.LearnedDetector``).

Run from the repository root (needs torch, the ``rl`` extra)::

    python -m baselines.train_detector --quick         # end to end in a few minutes (smoke)
    python -m baselines.train_detector                 # the shipped checkpoint's data sizes
    python -m baselines.train_detector --ship          # ... and copy it into the package
    python -m baselines.train_detector --test-only     # test the checkpoint in --out again

``--quick`` (:data:`QUICK`) shrinks every data set and the epochs so that the whole pipeline
(data, training, threshold, test, README) runs in a few minutes on two cores, into
``out/learned_detector_quick``; its detector is a smoke test, not one to ship. The defaults
are the sizes the shipped checkpoint was trained and tested with (its README gives them and
the measured figures); generating their data took 57 min on two workers (about two
hours of CPU: 42 min for training and validation, 15 for the test).

Data (``baselines.detection_trials``): short episodes of ``KR5Collab-v1`` without a shield,
each recorded as the RSI stream a detector reads, with the simulator's contact events:
strikes (a person's hand on one robot part, one speed, one direction, the robot moving at
the task's speed, slowly, on a random path or standing still), soft pushes on the tool (an
intentional contact: not a body collision), and contact-free runs on random paths and on the
task, some with the shield's stops and resumes (``detection_trials.StopAndGo``, what the
robot does in the loop after a detection). Generated with
``phri_envs.bench.parallel.parallel_map`` (``--workers``), cached per trial under
``--out/data`` (a second run trains on them again; a larger one simulates only its new
trials).

Split by episode seed: train, validation and test seeds are disjoint ranges
(:data:`SPLIT_SEED_BASE`). Left out of training and validation, and tested (:data:`HELD_OUT`):

- speeds: strikes in (0.8, 1.2) m/s and above 1.6 m/s (training draws 0.3-0.8 and 1.2-1.6);
- targets: link 3 struck from the side and link 5 from above;
- behaviours: clamps (a strike that stays pressed, ``Hit(hold_s=...)``), tested on their own
  seeds; and the random scenarios of the ``detection`` suite (several people and events).

Labels, from the ground truth (never an input): a cycle is positive when the episode's first
contact, accidental and on a robot body other than the end effector (``tool``,
``mini45``), began within the last :data:`POSITIVE_CYCLES` cycles (the first cycle whose
reading can show it is the one latched after the onset); the rest of such a strike is left
out of the loss (bounces and the hand's withdrawal: neither a new collision nor
"nothing"). An episode whose first contact is on the end effector (a soft push, a strike on
the tool) is negative as long as a body verdict there would be a false alarm
(:func:`_negative_end`: a strike's scoring window, 0.5 s after the onset, a push to its end,
either cut by a later accidental contact on a link): that is the F/T sensor's case (the
supervisor's end-effector test names it), and a body verdict there names the wrong class.
Everything else is negative: the robot moving alone, people walking and reaching near it;
a soft push whose first contact is elsewhere is negative up to its first accidental
contact, from which it is left out.

Training: binary cross-entropy on every positive and a fresh sample of negatives each epoch
(Adam), the epoch with the best validation loss kept. Threshold: the smallest one at which
the learned detector adds no body-collision detection to the supervisor's, under the "or"
rule, where one is a false alarm in the validation runs (:func:`_negative_end`: the
contact-free runs, the episodes before their first contact on a link, the soft pushes to
their end, the strikes on the end effector to the scoring window's end), raised by a margin
(:data:`THRESHOLD_MARGIN`).
Then every test set is scored with the detectors as ``DetectorShield`` runs them
(``detection_trials.replay``: the paper's supervisor, the learned detector OR-ed with its
currents' test, the learned detector replacing it) and written to ``--out``: ``report.json``,
``report.md``, the checkpoint (``model.pt``, ``model.json``) and figures. ``--ship`` copies
the checkpoint and a README into ``phri_envs/shields/checkpoints/kr5_body_collision/``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from baselines.detection_trials import (
    ACTIVITIES,
    DIRECTIONS,
    MAP_BODIES,
    ContactFreeRun,
    PushTrial,
    Recording,
    StrikeTrial,
    run_contact_free,
    run_push,
    run_strike,
)
from phri_envs.metrics.detection_scoring import END_EFFECTOR_BODIES
from phri_envs.shields.body_detector import RSI_SIGNALS

#: First seed of each split (episode seeds are base + index).
SPLIT_SEED_BASE: dict[str, int] = {"train": 100_000, "val": 200_000, "test": 300_000,
                                   "clamp": 400_000}
#: Left out of training and validation (module docstring).
HELD_OUT: dict[str, Any] = {
    "speed_bands_m_s": [(0.8, 1.2), (1.6, 2.0)],
    "target_direction": [("link3", "side"), ("link5", "above")],
    "behaviours": ["clamp (Hit with hold_s > 0)", "the detection suite's random scenarios"],
}
#: Strike speeds training draws from (m/s): the map's 0.3-2.0 less the held-out bands.
TRAIN_SPEED_BANDS_M_S = ((0.3, 0.8), (1.2, 1.6))
#: Positive cycles after a body collision's onset.
POSITIVE_CYCLES = 4
#: Direction jitter of the training strikes (deg).
JITTER_DEG = 20.0
#: Threshold margin above the largest validation negative (in logits).
THRESHOLD_MARGIN = 0.5
#: Length of one contact-free run (s).
FREE_RUN_S = 60.0
#: ``--quick``: the sizes of a few-minute end-to-end run (module docstring).
QUICK: dict[str, Any] = {
    "out": Path("out/learned_detector_quick"), "strikes": 16, "pushes": 2,
    "free_minutes": 1.0, "val_strikes": 8, "val_pushes": 2, "val_free_minutes": 1.0,
    "test_strikes": 16, "test_pushes": 2, "test_free_minutes": 1.0, "clamps": 4,
    "stop_go_minutes": 1.0, "val_stop_go_minutes": 1.0, "test_stop_go_minutes": 1.0,
    "epochs": 3, "negatives_per_epoch": 20_000,
}


# -- data specifications --------------------------------------------------------------------


def _speed(rng: np.random.Generator, held_out: bool) -> float:
    bands = HELD_OUT["speed_bands_m_s"] if held_out else TRAIN_SPEED_BANDS_M_S
    widths = np.array([b - a for a, b in bands])
    lo, hi = bands[int(rng.choice(len(bands), p=widths / widths.sum()))]
    return float(rng.uniform(lo, hi))


def strike_specs(split: str, n: int) -> list[StrikeTrial]:
    """``n`` strikes of a split, drawn from their seeds. Train and validation avoid
    :data:`HELD_OUT`; test draws from the whole range (half of its strikes held out)."""
    base = SPLIT_SEED_BASE[split]
    out = []
    for i in range(n):
        seed = base + i
        rng = np.random.default_rng([seed, 1])
        held = split == "test" and i % 2 == 1
        while True:
            target = MAP_BODIES[int(rng.integers(len(MAP_BODIES)))]
            direction = list(DIRECTIONS)[int(rng.integers(len(DIRECTIONS)))]
            cell_held = (target, direction) in HELD_OUT["target_direction"]
            if split == "test" or not cell_held:
                break
        speed = _speed(rng, held_out=held and not cell_held)
        activity = ACTIVITIES[int(rng.integers(len(ACTIVITIES)))]
        out.append(StrikeTrial(target, direction, speed, activity, seed, jitter_deg=JITTER_DEG))
    return out


def clamp_specs(n: int) -> list[StrikeTrial]:
    """``n`` clamps (held-out behaviour): a strike at 0.3-1.0 m/s pressed 1-3 s with
    10-40 N, as the random scenarios draw them."""
    out = []
    for i in range(n):
        seed = SPLIT_SEED_BASE["clamp"] + i
        rng = np.random.default_rng([seed, 2])
        target = MAP_BODIES[int(rng.integers(len(MAP_BODIES)))]
        direction = list(DIRECTIONS)[int(rng.integers(len(DIRECTIONS)))]
        activity = ACTIVITIES[int(rng.integers(len(ACTIVITIES)))]
        out.append(StrikeTrial(target, direction, float(rng.uniform(0.3, 1.0)), activity, seed,
                               hold_s=float(rng.uniform(1.0, 3.0)),
                               hold_force_n=float(rng.uniform(10.0, 40.0)),
                               jitter_deg=JITTER_DEG))
    return out


def push_specs(split: str, n: int) -> list[PushTrial]:
    """``n`` soft pushes of a split (the random scenarios' ranges: 8-30 N, 2-6 s, turned by
    up to 40 deg and tilted by up to 15 deg)."""
    base = SPLIT_SEED_BASE[split] + 50_000
    out = []
    for i in range(n):
        rng = np.random.default_rng([base + i, 3])
        out.append(PushTrial(force_n=float(rng.uniform(8.0, 30.0)),
                             duration_s=float(rng.uniform(2.0, 6.0)),
                             yaw_deg=float(rng.uniform(-40.0, 40.0)),
                             tilt_deg=float(rng.uniform(-15.0, 15.0)),
                             activity=("task", "slow", "stopped", "random_task")[i % 4],
                             seed=base + i))
    return out


def free_specs(split: str, minutes: float) -> list[ContactFreeRun]:
    """Contact-free runs of a split, :data:`FREE_RUN_S` each: three in four on random
    paths, one in four on the task."""
    base = SPLIT_SEED_BASE[split] + 80_000
    n = max(1, round(minutes * 60.0 / FREE_RUN_S))
    return [ContactFreeRun("task" if i % 4 == 3 else "random_task", FREE_RUN_S, base + i)
            for i in range(n)]


def stop_go_specs(split: str, minutes: float) -> list[ContactFreeRun]:
    """Contact-free runs of a split with the shield's stops and resumes
    (``detection_trials.StopAndGo``, activity ``"stop_and_go"``), :data:`FREE_RUN_S` each."""
    base = SPLIT_SEED_BASE[split] + 90_000
    n = max(1, round(minutes * 60.0 / FREE_RUN_S))
    return [ContactFreeRun("stop_and_go", FREE_RUN_S, base + i) for i in range(n)]


def run_spec(spec: StrikeTrial | PushTrial | ContactFreeRun) -> Recording | None:
    """Record one episode (for ``parallel_map``); None when the humans' planner refuses it
    (``InfeasibleError``: no stance, aim point or hand turn makes that strike or push at
    that moment, e.g. link 6 struck from the front)."""
    from phri_envs.humans.feasibility import InfeasibleError

    try:
        if isinstance(spec, StrikeTrial):
            return run_strike(spec)
        if isinstance(spec, PushTrial):
            return run_push(spec)
        return run_contact_free(spec)
    except InfeasibleError:
        return None


# -- recordings on disk ---------------------------------------------------------------------


def save_recordings(path: Path, recordings: Sequence[Recording]) -> None:
    """Many recordings in one ``.npz``: the signals and actions concatenated, and a JSON
    index (cycles, contacts, spec) per recording."""
    signals = {k: np.concatenate([r.signals[k] for r in recordings]) for k in RSI_SIGNALS}
    actions = np.concatenate([r.actions for r in recordings])
    index = [{"n": r.n_cycles, "dt_s": r.dt_s, "contacts": r.contacts, "spec": r.spec,
              "sim_unstable": r.sim_unstable} for r in recordings]
    # The ground truth's contact torques (detection_trials.Recording), when every recording
    # has them: never a detector input, kept for the observability figures.
    truth = {}
    for name in ("contact_torque_peak_nm", "contact_torque_mean_nm", "actuator_torque_nm"):
        if recordings and all(getattr(r, name) is not None for r in recordings):
            truth[f"truth_{name}"] = np.concatenate([getattr(r, name) for r in recordings])
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, actions=actions, index=np.array(json.dumps(index)),
                        **{f"signal_{k}": v for k, v in signals.items()}, **truth)


def load_recordings(path: Path) -> list[Recording]:
    """The recordings :func:`save_recordings` wrote."""
    with np.load(path) as f:
        index = json.loads(str(f["index"]))
        actions = f["actions"]
        signals = {k: f[f"signal_{k}"] for k in RSI_SIGNALS}
        truth = {name: f[f"truth_{name}"] if f"truth_{name}" in f.files else None
                 for name in ("contact_torque_peak_nm", "contact_torque_mean_nm",
                              "actuator_torque_nm")}
    out, start = [], 0
    for entry in index:
        end = start + entry["n"]
        out.append(Recording({k: v[start:end] for k, v in signals.items()},
                             actions[start:end], entry["dt_s"], entry["contacts"],
                             entry["spec"], entry["sim_unstable"],
                             **{k: None if v is None else v[start:end]
                                for k, v in truth.items()}))
        start = end
    return out


def generate(name: str, specs: Sequence[Any], data_dir: Path, workers: int) -> list[Recording]:
    """The recordings of ``specs``, in their order: those ``data_dir/<name>.npz`` already
    holds (or ``<name>.refused.json`` lists) are reused, the others simulated
    (``parallel_map``) and added to the files, so a larger run of the same split simulates
    only its new trials and a smaller one none. The specs the humans' planner refuses
    (:func:`run_spec`) are left out, said on stderr and listed in the ``.refused.json``."""
    from phri_envs.bench.parallel import parallel_map

    path = data_dir / f"{name}.npz"
    refused_path = data_dir / f"{name}.refused.json"
    wanted = [dataclasses.asdict(s) for s in specs]
    fields = list(wanted[0]) if wanted else []

    def key(spec: dict[str, Any]) -> str:
        return json.dumps({k: spec.get(k) for k in fields}, sort_keys=True, default=str)

    stored = load_recordings(path) if path.is_file() else []
    stored_refused = json.loads(refused_path.read_text()) if refused_path.is_file() else []
    known: dict[str, Recording | None] = {key(r.spec): r for r in stored}
    known.update({key(w): None for w in stored_refused})
    todo = [i for i, w in enumerate(wanted) if key(w) not in known]
    if todo:
        results = parallel_map(run_spec, [specs[i] for i in todo], workers,
                               desc=f"data {name}")
        new_refused = [wanted[i] for i, r in zip(todo, results, strict=True) if r is None]
        known.update({key(wanted[i]): r for i, r in zip(todo, results, strict=True)})
        save_recordings(path, stored + [r for r in results if r is not None])
        refused_path.write_text(json.dumps(stored_refused + new_refused, indent=1))
    refused = [w for w in wanted if known[key(w)] is None]
    if refused:
        print(f"data {name}: {len(refused)} of {len(wanted)} trials refused by the humans' "
              f"planner, left out (listed in {refused_path})", file=sys.stderr)
    return [r for r in (known[key(w)] for w in wanted) if r is not None]


def generate_split(split: str, strikes: int, pushes: int, free_minutes: float,
                   data_dir: Path, workers: int, stop_go_minutes: float = 0.0
                   ) -> list[Recording]:
    """A split's strikes, soft pushes, contact-free runs and contact-free runs with the
    shield's stops (:func:`generate` each, cached as ``<split>_strikes``,
    ``<split>_pushes``, ``<split>_free``, ``<split>_stopgo``), in that order."""
    recordings = (generate(f"{split}_strikes", strike_specs(split, strikes), data_dir, workers)
                  + generate(f"{split}_pushes", push_specs(split, pushes), data_dir, workers)
                  + generate(f"{split}_free", free_specs(split, free_minutes), data_dir,
                             workers))
    if stop_go_minutes > 0:
        recordings += generate(f"{split}_stopgo", stop_go_specs(split, stop_go_minutes),
                               data_dir, workers)
    return recordings


def labels(recording: Recording) -> tuple[np.ndarray, np.ndarray]:
    """Per cycle: the label (1 positive) and the loss mask (1 counted): module docstring."""
    n = recording.n_cycles
    y = np.zeros(n, dtype=np.float32)
    mask = np.ones(n, dtype=np.float32)
    if recording.spec.get("kind") == "free" or not recording.contacts:
        return y, mask
    dt = recording.dt_s
    first = recording.contacts[0]
    if first["robot_body"] in END_EFFECTOR_BODIES:
        # A soft push or a strike on the end effector: negative wherever a body verdict
        # would be a false alarm (the threshold's span), the rest left out.
        mask[_negative_end(recording):] = 0.0
        return y, mask
    if recording.spec.get("kind") == "push":
        # Only an accidental contact (an elbow on the wrist while reaching) is a collision:
        # from the first one on, the episode is left out.
        for event in recording.contacts:
            if event["intent"] == "accidental":
                mask[math.ceil(event["onset_s"] / dt - 1e-9):] = 0.0
                break
        return y, mask
    k0 = math.ceil(first["onset_s"] / dt - 1e-9)
    mask[k0:] = 0.0
    if first["intent"] == "accidental":
        y[k0:k0 + POSITIVE_CYCLES] = 1.0
        mask[k0:k0 + POSITIVE_CYCLES] = 1.0
    return y, mask


# -- training -------------------------------------------------------------------------------


@dataclasses.dataclass
class Dataset:
    """Feature rows of many recordings, each padded in front with ``window - 1`` copies of
    its first row (the detector's state after ``reset``), with labels and loss masks.

    Attributes:
        rows: (N_padded, F) float32.
        index: per cycle, the padded row of its window's last row (int64).
        y, mask: per cycle (float32).
        recording: per cycle, the recording it belongs to.
    """

    rows: np.ndarray
    index: np.ndarray
    y: np.ndarray
    mask: np.ndarray
    recording: np.ndarray

    def windows(self, cycles: np.ndarray, window: int) -> np.ndarray:
        """The windows (B, window, F) of those cycles."""
        offsets = np.arange(-window + 1, 1)
        return self.rows[self.index[cycles][:, None] + offsets[None, :]]


def build_dataset(recordings: Sequence[Recording], window: int) -> Dataset:
    """:class:`Dataset` of ``recordings`` (features by ``learned_detector.feature_rows``)."""
    from phri_envs.shields.learned_detector import feature_rows

    rows, index, ys, masks, owner = [], [], [], [], []
    at = 0
    for r_id, rec in enumerate(recordings):
        f = feature_rows(rec.signals)
        padded = np.concatenate([np.repeat(f[:1], window - 1, axis=0), f])
        rows.append(padded)
        index.append(at + window - 1 + np.arange(len(f)))
        y, mask = labels(rec)
        ys.append(y)
        masks.append(mask)
        owner.append(np.full(len(f), r_id))
        at += len(padded)
    return Dataset(np.concatenate(rows), np.concatenate(index), np.concatenate(ys),
                   np.concatenate(masks), np.concatenate(owner))


def normalisation(data: Dataset) -> tuple[np.ndarray, np.ndarray]:
    """Per-feature mean and standard deviation over the counted cycles of the training set."""
    rows = data.rows[data.index[data.mask > 0]].astype(np.float64)
    mean = rows.mean(axis=0)
    std = rows.std(axis=0)
    return mean, np.where(std > 1e-9, std, 1.0)


def probabilities(network: Any, data: Dataset, window: int, batch: int = 8192) -> np.ndarray:
    """The network's probability at every cycle of ``data``."""
    import torch

    out = np.empty(len(data.index))
    network.eval()
    with torch.inference_mode():
        for start in range(0, len(out), batch):
            cycles = np.arange(start, min(start + batch, len(out)))
            x = torch.from_numpy(data.windows(cycles, window))
            out[cycles] = torch.sigmoid(network(x)).numpy()
    return out


def train(train_data: Dataset, val_data: Dataset, window: int, epochs: int, seed: int,
          negatives_per_epoch: int, channels: int, hidden: int, lr: float = 2e-3,
          batch: int = 512, log: Any = print) -> tuple[Any, list[dict[str, float]]]:
    """Fit the network (module docstring); returns it (best validation epoch) and the
    per-epoch losses."""
    import torch

    from phri_envs.shields.learned_detector import build_network

    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    net = build_network(train_data.rows.shape[1], window, channels, hidden)
    mean, std = normalisation(train_data)
    net.feature_mean.copy_(torch.from_numpy(mean.astype(np.float32)))
    net.feature_std.copy_(torch.from_numpy(std.astype(np.float32)))
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(epochs, 1))
    loss_fn = torch.nn.BCEWithLogitsLoss()
    counted = train_data.mask > 0
    pos = np.flatnonzero(counted & (train_data.y > 0))
    neg = np.flatnonzero(counted & (train_data.y == 0))
    v_counted = np.flatnonzero(val_data.mask > 0)
    history: list[dict[str, float]] = []
    best, best_state = math.inf, None
    for epoch in range(epochs):
        net.train()
        sample = np.concatenate([pos, pos, rng.choice(neg, min(negatives_per_epoch, len(neg)),
                                                      replace=False)])
        rng.shuffle(sample)
        total, n = 0.0, 0
        for start in range(0, len(sample), batch):
            cycles = sample[start:start + batch]
            x = torch.from_numpy(train_data.windows(cycles, window))
            y = torch.from_numpy(train_data.y[cycles])
            loss = loss_fn(net(x), y)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(cycles)
            n += len(cycles)
        sched.step()
        p = probabilities(net, val_data, window)[v_counted]
        yv = val_data.y[v_counted]
        eps = 1e-7
        val_loss = float(-np.mean(yv * np.log(p + eps) + (1 - yv) * np.log(1 - p + eps)))
        # Separation: the positives' median probability and the largest negative's.
        val_pos_median = float(np.median(p[yv > 0])) if (yv > 0).any() else math.nan
        history.append({"epoch": epoch, "train_loss": total / n, "val_loss": val_loss,
                        "val_positive_median": val_pos_median,
                        "val_negative_max": float(p[yv == 0].max())})
        log(f"epoch {epoch}: train {total / n:.4f} val {val_loss:.4f} "
            f"pos median {val_pos_median:.3f} neg max {history[-1]['val_negative_max']:.4f}")
        if val_loss < best:
            best = val_loss
            best_state = {k: v.detach().clone() for k, v in net.state_dict().items()}
    assert best_state is not None
    net.load_state_dict(best_state)
    return net.eval(), history


# -- threshold and evaluation ---------------------------------------------------------------


#: How long after an end-effector contact's onset a body-collision verdict still decides it
#: (s): the scoring's window (``metrics.detection_scoring``: 0.5 s after the onset).
EE_NEGATIVE_S = 0.5


def _negative_end(rec: Recording) -> int:
    """Cycles of a run in which a body-collision verdict is a false alarm: a contact-free
    run's all; a run whose first contact is on a link, those before it less the scoring's
    50 ms lead; a run whose first contact is on the end effector (a soft push on the tool, a
    strike on it: a body verdict there names the wrong class, as in the paper's scenario),
    those up to the scoring window's end after it (a push's, to its end), or before a later
    accidental contact on a link, whichever comes first."""
    first = rec.first_contact()
    if first is None:
        return rec.n_cycles
    if first["robot_body"] not in END_EFFECTOR_BODIES:
        return max(0, math.floor((first["onset_s"] - 0.05) / rec.dt_s))
    end_s = (rec.n_cycles * rec.dt_s if rec.spec.get("kind") == "push"
             else first["onset_s"] + EE_NEGATIVE_S)
    for event in rec.contacts[1:]:
        if event["intent"] == "accidental" and event["robot_body"] not in END_EFFECTOR_BODIES:
            end_s = min(end_s, event["onset_s"] - 0.05)
            break
    return min(rec.n_cycles, max(0, math.floor(end_s / rec.dt_s)))


def _prefix(rec: Recording, n: int) -> Recording:
    return Recording({k: v[:n] for k, v in rec.signals.items()}, rec.actions[:n], rec.dt_s,
                     [], rec.spec, rec.sim_unstable)


def learned_false_alarms(recordings: Sequence[Recording], probs: Sequence[np.ndarray],
                         threshold: float) -> int:
    """False alarms the learned detector adds to the supervisor's under the "or" rule at
    ``threshold`` (replayed as ``DetectorShield`` runs it): body-collision detections in a
    run's negative cycles (:func:`_negative_end`) that the supervisor alone does not make."""
    from baselines.detection_trials import replay

    def body_detections(events: list[tuple[float, str]]) -> int:
        return sum(1 for _, kind in events if kind == "body_collision")

    total = 0
    for rec, p in zip(recordings, probs, strict=True):
        end = _negative_end(rec)
        if end == 0 or p[:end].max() <= threshold:
            continue
        head = _prefix(rec, end)
        total += max(0, body_detections(replay(head, p[:end] > threshold, "or"))
                     - body_detections(replay(head)))
    return total


def choose_threshold(recordings: Sequence[Recording], probs: Sequence[np.ndarray],
                     margin: float = THRESHOLD_MARGIN) -> tuple[float, float]:
    """The smallest threshold at which the learned detector adds no false alarm on these
    (validation) runs, and that threshold raised by ``margin`` in logits: (bare, chosen).

    Walks down the runs' largest negative probabilities (a threshold between two of them
    raises the same alarms as the upper one) until one adds an alarm. When a validation
    negative's probability is 1 (saturated), no threshold is quiet: 1.0, a detector that
    never fires (the training log says so).
    """
    maxima = sorted((float(p[:_negative_end(r)].max()) for r, p in
                     zip(recordings, probs, strict=True) if _negative_end(r) > 0),
                    reverse=True)
    bare = maxima[0]
    for lower in maxima[1:]:
        if learned_false_alarms(recordings, probs, lower) > 0:
            break
        bare = lower
    if bare >= 1.0:  # a validation negative saturates: no threshold below 1 is quiet
        return bare, 1.0
    logit = math.log(bare / (1.0 - bare)) if bare > 0.0 else -math.inf
    return bare, 1.0 / (1.0 + math.exp(-(logit + margin)))


def evaluate(recordings: Sequence[Recording], detector: Any) -> list[dict[str, Any]]:
    """Per recording and detector variant (``detection_trials.VARIANTS``): the strike's
    first-event outcome and the false alarms."""
    from baselines.detection_trials import (
        VARIANTS,
        body_group,
        false_alarms,
        first_event_outcome,
        variant_detections,
    )

    rows = []
    for rec in recordings:
        first = rec.first_contact()
        detections = variant_detections(rec, detector)
        for variant in VARIANTS:
            row = {"variant": variant, "kind": rec.spec["kind"],
                   **{k: rec.spec.get(k) for k in ("target", "direction", "speed_m_s",
                                                   "activity", "seed", "hold_s")},
                   "duration_s": rec.n_cycles * rec.dt_s,
                   "landed_on": body_group(first["robot_body"]) if first else "none",
                   "false_alarms": false_alarms(rec, detections[variant])}
            if rec.spec["kind"] == "strike":
                row.update(first_event_outcome(rec, detections[variant]))
            elif rec.spec["kind"] == "push" and first is not None:
                row.update(first_event_outcome(rec, detections[variant],
                                               expected="intentional_contact"))
            rows.append(row)
    return rows


def is_held_out(row: dict[str, Any]) -> bool:
    """A test strike outside the training distribution (:data:`HELD_OUT`)."""
    if row.get("hold_s"):
        return True
    speed = row.get("speed_m_s")
    if speed is not None and any(a < speed <= b for a, b in HELD_OUT["speed_bands_m_s"]):
        return True
    return (row.get("target"), row.get("direction")) in HELD_OUT["target_direction"]


def summarise(rows: Sequence[dict[str, Any]], min_speed_m_s: float = 0.5) -> dict[str, Any]:
    """Per variant: strikes on the body that landed (at ``min_speed_m_s`` or faster), their
    recall and delays, in and out of the training distribution; false alarms per hour."""
    out: dict[str, Any] = {}
    for variant in sorted({r["variant"] for r in rows}):
        mine = [r for r in rows if r["variant"] == variant]
        free_h = sum(r["duration_s"] for r in mine if r["kind"] == "free") / 3600.0
        entry: dict[str, Any] = {
            "contact_free_hours": free_h,
            "false_alarms_contact_free": sum(r["false_alarms"] for r in mine
                                             if r["kind"] == "free"),
            "false_alarms_before_contact": sum(r["false_alarms"] for r in mine
                                               if r["kind"] != "free"),
        }
        entry["false_alarms_per_hour"] = (entry["false_alarms_contact_free"] / free_h
                                          if free_h else math.nan)
        entry["contact_free_runs"] = sum(r["kind"] == "free" for r in mine)
        entry["contact_free_runs_with_alarm"] = sum(r["kind"] == "free" and r["false_alarms"] > 0
                                                    for r in mine)
        pushes = [r for r in mine if r["kind"] == "push" and "outcome" in r]
        entry["pushes"] = {"n": len(pushes),
                           **{o: sum(r["outcome"] == o for r in pushes) for o in
                              ("detected", "wrong_class", "missed", "early_alarm")},
                           "wrong_class_as": sorted({r["first_event"] for r in pushes
                                                     if r["outcome"] == "wrong_class"})}
        for group, keep in (("in_distribution", lambda r: not is_held_out(r)),
                            ("held_out", is_held_out), ("all", lambda r: True)):
            strikes = [r for r in mine if r["kind"] == "strike" and keep(r)
                       and r.get("expected_class") == "body_collision"
                       and r["speed_m_s"] >= min_speed_m_s]
            hits = [r for r in strikes if r["outcome"] == "detected"]
            delays = [r["delay_s"] for r in hits]
            entry[group] = {
                "body_strikes": len(strikes), "detected": len(hits),
                "recall": len(hits) / len(strikes) if strikes else math.nan,
                "wrong_class": sum(r["outcome"] == "wrong_class" for r in strikes),
                "early_alarm": sum(r["outcome"] == "early_alarm" for r in strikes),
                "delay_median_s": float(np.median(delays)) if delays else math.nan,
                "delay_p90_s": float(np.percentile(delays, 90)) if delays else math.nan,
            }
        out[variant] = entry
    return out


def fa_verdict(summary: dict[str, Any], per_hour: float = 1.0) -> str:
    """"met", "MISSED" or "not settled" (less than an hour and at most ``per_hour`` alarms)
    for a variant's false alarms per hour."""
    hours, alarms = summary["contact_free_hours"], summary["false_alarms_contact_free"]
    if alarms > per_hour:
        return "MISSED"
    return "met" if hours >= 1.0 else "not settled"


#: The variants in the order :func:`recall_cells` joins them.
VARIANTS_ORDER: tuple[str, ...] = ("supervisor", "learned_or", "learned_replace")


def recall_cells(rows: Sequence[dict[str, Any]], min_speed_m_s: float = 0.5
                 ) -> dict[str, list[str]]:
    """Per link struck first, per direction: "detected/strikes" of every variant, joined
    by " / ", over the body strikes at ``min_speed_m_s`` or faster."""
    from baselines.detection_trials import MAP_BODIES

    out = {}
    for part in MAP_BODIES:
        if part == "tool":
            continue
        cells = []
        for direction in DIRECTIONS:
            parts = []
            for variant in VARIANTS_ORDER:
                sel = [r for r in rows if r["variant"] == variant and r["kind"] == "strike"
                       and r["landed_on"] == part and r["direction"] == direction
                       and r.get("expected_class") == "body_collision"
                       and r["speed_m_s"] >= min_speed_m_s]
                hits = sum(r["outcome"] == "detected" for r in sel)
                parts.append(f"{hits}/{len(sel)}" if sel else "-")
            cells.append(" / ".join(parts))
        out[part] = cells
    return out


def us_per_cycle(detector: Any, recording: Recording, repeats: int = 3) -> float:
    """CPU time (``time.process_time``) of one ``LearnedDetector.step`` (us), best of
    ``repeats`` passes over a recording, with torch on one intra-op thread (restored after:
    one window is too small for more, which only spin on a shared machine)."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        return _us_per_cycle(detector, recording, repeats)
    finally:
        torch.set_num_threads(threads)


def _us_per_cycle(detector: Any, recording: Recording, repeats: int) -> float:
    best = math.inf
    signals = [{k: recording.signals[k][i] for k in RSI_SIGNALS}
               for i in range(recording.n_cycles)]
    for _ in range(repeats):
        detector.reset(signals[0])
        t0 = time.process_time()
        for s in signals:
            detector.step(s)
        best = min(best, (time.process_time() - t0) / len(signals))
    return best * 1e6


def split_info(recs: Sequence[Recording], split: str) -> dict[str, Any]:
    """What a split holds (for the sidecar and the README)."""
    kinds = [r.spec["kind"] for r in recs]
    return {"seed_base": SPLIT_SEED_BASE[split], "strikes": kinds.count("strike"),
            "pushes": kinds.count("push"),
            "contact_free_minutes": sum(r.n_cycles * r.dt_s for r in recs
                                        if r.spec["kind"] == "free") / 60.0,
            "cycles": int(sum(r.n_cycles for r in recs))}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.train_detector",
        description="Generate labelled KR5 episodes, train the learned body-collision "
                    "detector, pick its threshold, test it (module docstring).")
    parser.add_argument("--out", type=Path, default=Path("out/learned_detector"))
    parser.add_argument("--workers", type=int, default=2, help="data-generation processes")
    parser.add_argument("--threads", type=int, default=2, help="torch threads for training")
    parser.add_argument("--seed", type=int, default=0, help="training seed (weights, batches)")
    parser.add_argument("--strikes", type=int, default=1500, help="training strikes")
    parser.add_argument("--pushes", type=int, default=120, help="training pushes")
    parser.add_argument("--free-minutes", type=float, default=40.0,
                        help="training contact-free minutes")
    parser.add_argument("--val-strikes", type=int, default=300)
    parser.add_argument("--val-pushes", type=int, default=40)
    parser.add_argument("--val-free-minutes", type=float, default=20.0)
    parser.add_argument("--test-strikes", type=int, default=600)
    parser.add_argument("--test-pushes", type=int, default=40)
    parser.add_argument("--test-free-minutes", type=float, default=20.0)
    parser.add_argument("--stop-go-minutes", type=float, default=20.0,
                        help="training contact-free minutes with the shield's stops")
    parser.add_argument("--val-stop-go-minutes", type=float, default=10.0)
    parser.add_argument("--test-stop-go-minutes", type=float, default=10.0)
    parser.add_argument("--clamps", type=int, default=40, help="held-out clamp trials")
    parser.add_argument("--window", type=int, default=16, help="window (RSI cycles)")
    parser.add_argument("--channels", type=int, default=32)
    parser.add_argument("--hidden", type=int, default=32)
    parser.add_argument("--epochs", type=int, default=6)
    parser.add_argument("--negatives-per-epoch", type=int, default=150_000)
    parser.add_argument("--lr", type=float, default=2e-3, help="Adam's learning rate")
    parser.add_argument("--batch", type=int, default=512, help="windows per batch")
    parser.add_argument("--margin", type=float, default=THRESHOLD_MARGIN,
                        help="threshold margin (logits) above the validation alarms")
    parser.add_argument("--skip-test", action="store_true", help="train and stop")
    parser.add_argument("--test-only", action="store_true",
                        help="test the checkpoint already in --out (no data, no training)")
    parser.add_argument("--ship", action="store_true",
                        help="copy the checkpoint and its README into the package")
    parser.add_argument("--quick", action="store_true",
                        help="a few-minute end-to-end run with small data sets (QUICK); "
                             "explicit sizes still win")
    if parser.parse_known_args(argv)[0].quick:
        parser.set_defaults(**QUICK)
    args = parser.parse_args(argv)
    for name in ("workers", "threads", "window", "epochs", "channels", "hidden", "batch"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')}: must be >= 1, got {getattr(args, name)}")
    try:
        import torch
    except ImportError:
        print("train_detector needs torch: pip install 'phri_envs[rl]'", file=sys.stderr)
        return 2
    from phri_envs.shields.learned_detector import LearnedDetector, write_checkpoint

    torch.set_num_threads(args.threads)
    out: Path = args.out
    data_dir = out / "data"
    log_lines: list[str] = []

    def log(message: str) -> None:
        print(message, file=sys.stderr)
        log_lines.append(message)

    if args.test_only:
        detector = LearnedDetector.load(out)
        training = detector.sidecar["training"]
        history = training["history"]
        log(f"testing {out / 'model.pt'} (--test-only)")
    else:
        t0 = time.perf_counter()
        train_recs = generate_split("train", args.strikes, args.pushes, args.free_minutes,
                                    data_dir, args.workers, args.stop_go_minutes)
        val_recs = generate_split("val", args.val_strikes, args.val_pushes,
                                  args.val_free_minutes, data_dir, args.workers,
                                  args.val_stop_go_minutes)
        log(f"data: {len(train_recs)} training and {len(val_recs)} validation episodes "
            f"({time.perf_counter() - t0:.0f} s)")
        train_data = build_dataset(train_recs, args.window)
        val_data = build_dataset(val_recs, args.window)
        log(f"cycles: train {len(train_data.index)} ({int(train_data.y.sum())} positive), "
            f"val {len(val_data.index)} ({int(val_data.y.sum())} positive)")
        t1 = time.process_time()
        network, history = train(train_data, val_data, args.window, args.epochs, args.seed,
                                 args.negatives_per_epoch, args.channels, args.hidden,
                                 lr=args.lr, batch=args.batch, log=log)
        train_cpu_s = time.process_time() - t1
        p_val = probabilities(network, val_data, args.window)
        val_probs = [p_val[val_data.recording == i] for i in range(len(val_recs))]
        bare, threshold = choose_threshold(val_recs, val_probs, args.margin)
        log(f"threshold: {threshold:.5f} (validation alarms stop at {bare:.5f}, margin "
            f"{args.margin} logits); training CPU {train_cpu_s:.0f} s")
        if threshold >= 1.0:
            log("warning: a validation negative saturates the network (probability 1): the "
                "threshold is 1 and this detector never fires")

        training = {
            "command": "python -m baselines.train_detector " + " ".join(
                argv if argv is not None else sys.argv[1:]),
            "train": split_info(train_recs, "train"), "val": split_info(val_recs, "val"),
            "held_out": HELD_OUT, "train_speed_bands_m_s": TRAIN_SPEED_BANDS_M_S,
            "positive_cycles": POSITIVE_CYCLES, "direction_jitter_deg": JITTER_DEG,
            "labels": "positive: the first POSITIVE_CYCLES cycles latched after an accidental "
                      "first contact on a robot body other than tool/mini45, the rest of that "
                      "strike left out; a first contact on tool/mini45 (pushes, tool strikes) "
                      "negative through the scoring window (a push to its end), cut by a later "
                      "accidental link contact; everything else negative",
            "epochs": args.epochs, "negatives_per_epoch": args.negatives_per_epoch,
            "lr": args.lr, "batch": args.batch,
            "seed": args.seed, "best_epoch": int(np.argmin([h["val_loss"] for h in history])),
            "history": history, "threshold_rule": (
                f"smallest probability with no body-collision false alarm added to the "
                f"supervisor's on the validation runs (or rule; before a link contact, in "
                f"contact-free runs, soft pushes and end-effector strikes), plus "
                f"{args.margin} logits"),
            "threshold_bare": bare, "training_cpu_s": train_cpu_s,
        }
        write_checkpoint(out, network, args.window, threshold, training, args.channels,
                         args.hidden)
        detector = LearnedDetector.load(out)
        log(f"wrote {out / 'model.pt'} ({(out / 'model.pt').stat().st_size / 1024:.0f} KiB)")
    report: dict[str, Any] = {"training": {k: v for k, v in training.items() if k != "history"}}
    if not args.skip_test:
        test_recs = (generate_split("test", args.test_strikes, args.test_pushes,
                                    args.test_free_minutes, data_dir, args.workers,
                                    args.test_stop_go_minutes)
                     + generate("test_clamps", clamp_specs(args.clamps), data_dir,
                                args.workers))
        rows = evaluate(test_recs, detector)
        report["test"] = split_info(test_recs, "test")
        report["test_summary"] = summarise(rows)
        report["test_rows"] = rows
        report["us_per_cycle"] = us_per_cycle(detector, test_recs[0])
        for variant, s in report["test_summary"].items():
            log(f"test {variant}: recall in-dist {s['in_distribution']['recall']:.3f} "
                f"held-out {s['held_out']['recall']:.3f}, median delay "
                f"{1e3 * s['all']['delay_median_s']:.0f} ms, FP/h "
                f"{s['false_alarms_per_hour']:.2f}")
        log(f"inference: {report['us_per_cycle']:.0f} us per cycle")
    (out / "report.json").write_text(json.dumps(report, indent=1, default=str) + "\n")
    (out / "train.log").write_text("\n".join(log_lines) + "\n")
    figures(out, history, report.get("test_rows"))
    (out / "README.md").write_text(readme(report, detector.sidecar))
    if args.ship:
        ship(out)
    return 0


def figures(out: Path, history: Sequence[dict[str, float]],
            rows: Sequence[dict[str, Any]] | None) -> list[Path]:
    """``training_curve.png`` (losses per epoch) and, with test rows, ``test_recall.png``
    (recall per body struck first, strikes at 0.5 m/s or faster, per variant)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    fig, ax = plt.subplots(figsize=(5.5, 3.2))
    epochs = [h["epoch"] for h in history]
    ax.plot(epochs, [h["train_loss"] for h in history], label="train (sampled negatives)")
    ax.plot(epochs, [h["val_loss"] for h in history], label="validation (every cycle)")
    ax.set_yscale("log")
    ax.set_xlabel("epoch")
    ax.set_ylabel("binary cross-entropy")
    ax.legend(fontsize=8)
    fig.tight_layout()
    paths.append(out / "training_curve.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)
    if rows:
        from baselines.detection_trials import MAP_BODIES, VARIANTS

        fig, ax = plt.subplots(figsize=(7.5, 3.2))
        parts = [b for b in MAP_BODIES if b != "tool"]
        for j, variant in enumerate(VARIANTS):
            recall, labels_ = [], []
            for part in parts:
                sel = [r for r in rows if r["variant"] == variant and r["kind"] == "strike"
                       and r["landed_on"] == part and r["speed_m_s"] >= 0.5]
                hits = sum(r["outcome"] == "detected" for r in sel)
                recall.append(hits / len(sel) if sel else np.nan)
                labels_.append(f"{hits}/{len(sel)}")
            x = np.arange(len(parts)) + (j - 1) * 0.27
            ax.bar(x, recall, width=0.27, label=variant)
            for xi, r, t in zip(x, recall, labels_, strict=True):
                ax.text(xi, (0 if np.isnan(r) else r) + 0.02, t, ha="center", fontsize=6,
                        rotation=90)
        ax.set_xticks(range(len(parts)), parts)
        ax.set_ylim(0, 1.25)
        ax.axhline(0.95, color="k", lw=0.6, ls="--")
        ax.set_ylabel("recall, test strikes >= 0.5 m/s")
        ax.legend(fontsize=7, loc="upper left", ncols=3)
        fig.tight_layout()
        paths.append(out / "test_recall.png")
        fig.savefig(paths[-1], dpi=90)
        plt.close(fig)
    return paths


def readme(report: dict[str, Any], sidecar: dict[str, Any]) -> str:
    """The shipped checkpoint's README, from the training report (numbers as measured)."""
    t = report["training"]
    lines = [
        "# kr5_body_collision: the learned body-collision detector of the KR5", "",
        "`phri_envs.shields.LearnedDetector.pretrained()` loads this folder: `model.pt` (a "
        "torch `state_dict`, loaded with `torch.load(weights_only=True)`) and `model.json` "
        "(signals, window, features, RSI cycle, architecture, threshold, versions, training "
        "data and split). Use it as `DetectorShield(env, "
        "detector=LearnedDetector.pretrained())`.", "",
        "## What it reads", "",
        f"Every 12 ms RSI cycle, the KR5 interface's signals only: {', '.join(sidecar['signals'])} "
        f"(6 values each) and each one's change since the last cycle; a window of "
        f"{sidecar['window']} cycles ({sidecar['window'] * sidecar['cycle_s'] * 1e3:.0f} ms), "
        "normalised by the training set's per-feature mean and standard deviation (stored in "
        "`model.pt`). A 1D-CNN (three causal convolutions, kernel 3, dilations 1, 2, 4, "
        f"{sidecar['architecture']['channels']} channels; a "
        f"{sidecar['architecture']['hidden']}-unit head) gives the probability that a "
        "collision on the robot's body began in the last "
        f"few cycles; the verdict is that probability above {sidecar['threshold']:.4g}. It "
        "never reads ground truth.", "",
        "## Data and split", "",
        "Episodes of `KR5Collab-v1` without a shield, recorded as the RSI stream "
        "(`baselines/detection_trials.py`), labelled from the simulator's contact events: "
        "strikes of one hand on one robot part (link 1 ... link 6, the tool), from the "
        "front, the side or above (directions jittered by up to "
        f"{t['direction_jitter_deg']:g} deg), the robot on its task, slower (30 %), on a "
        "random path, or still; soft pushes on the tool (intentional contacts: negatives); "
        "contact-free runs on random paths and on the task, some of them with "
        "the shield's stops and resumes (`detection_trials.StopAndGo`: what the robot does "
        "in the loop after a detection). The strikes and pushes the humans' planner refuses "
        "at their moment (e.g. link 6 from the front) are left out: the counts below are "
        "those recorded.", "",
        "| split | seeds from | strikes | pushes | contact-free (min) | cycles |",
        "|---|---|---|---|---|---|",
    ]
    for split in ("train", "val"):
        s = t[split]
        lines.append(f"| {split} | {s['seed_base']} | {s['strikes']} | {s['pushes']} | "
                     f"{s['contact_free_minutes']:.0f} | {s['cycles']} |")
    if "test" in report:
        s = report["test"]
        lines.append(f"| test (with the clamps) | {s['seed_base']} | {s['strikes']} | "
                     f"{s['pushes']} | {s['contact_free_minutes']:.0f} | {s['cycles']} |")
    held = t["held_out"]
    lines += [
        "", "Held out of training and validation, in the test: strike speeds in "
        + ", ".join(f"({a:g}, {b:g}] m/s" for a, b in held["speed_bands_m_s"])
        + " (training draws " + ", ".join(f"{a:g}-{b:g}" for a, b in
                                          t["train_speed_bands_m_s"])
        + " m/s); the targets " + ", ".join(f"{a} from the {b}" for a, b in
                                             held["target_direction"])
        + "; the behaviours " + " and ".join(held["behaviours"]) + ".", "",
        f"Labels: {t['labels']} (POSITIVE_CYCLES = {t['positive_cycles']}).", "",
        f"Training: {t['epochs']} epochs of Adam on every positive (twice) and "
        f"{t['negatives_per_epoch']} fresh negatives per epoch; best validation epoch "
        f"{t['best_epoch']}; {t['training_cpu_s']:.0f} s of CPU. Threshold: "
        f"{t['threshold_rule']} ({t['threshold_bare']:.4g} before the margin).", "",
        "![training curve](training_curve.png)", "",
    ]
    if "test_summary" in report:
        lines += [
            "## Test", "",
            "Every test episode replayed through the detectors as `DetectorShield` runs "
            "them; a strike is scored by the first detection (the right class within 50 ms "
            "before to 0.5 s after the contact's onset), on strikes at 0.5 m/s or faster "
            "whose first contact was on a link (`tool` excluded). `supervisor`: the paper's "
            "alone; `learned_or`: this detector OR-ed with the currents' test (the default "
            "rule); `learned_replace`: this detector alone for the body.", "",
            "| detector | recall, in distribution | recall, held out | delay median / p90 "
            "(ms) | false alarms / h (contact-free) | alarms before a contact |",
            "|---|---|---|---|---|---|",
        ]
        for variant, s in report["test_summary"].items():
            a = s["all"]
            lines.append(
                f"| {variant} | {s['in_distribution']['recall']:.3f} "
                f"({s['in_distribution']['detected']}/{s['in_distribution']['body_strikes']}) "
                f"| {s['held_out']['recall']:.3f} "
                f"({s['held_out']['detected']}/{s['held_out']['body_strikes']}) | "
                f"{1e3 * a['delay_median_s']:.0f} / {1e3 * a['delay_p90_s']:.0f} | "
                f"{s['false_alarms_per_hour']:.2f} ({s['false_alarms_contact_free']} in "
                f"{s['contact_free_hours']:.2f} h) | {s['false_alarms_before_contact']} |")
        lines += ["", "Soft pushes on the tool (intentional contacts, the test's; the "
                  "first event should be `intentional_contact`):", "",
                  "| detector | pushes | intentional_contact | another class | none |",
                  "|---|---|---|---|---|"]
        for variant, s in report["test_summary"].items():
            p = s["pushes"]
            as_ = f" ({', '.join(p['wrong_class_as'])})" if p["wrong_class"] else ""
            lines.append(f"| {variant} | {p['n']} | {p['detected']} | {p['wrong_class']}{as_} "
                         f"| {p['missed']} |")
        lines += ["", "Recall per body struck first x direction (test strikes at 0.5 m/s or "
                  "faster; detected / strikes; supervisor, learned_or, learned_replace):", "",
                  "| body | " + " | ".join(DIRECTIONS) + " |",
                  "|---|" + "---|" * len(DIRECTIONS)]
        lines += [f"| {part} | " + " | ".join(cells) + " |"
                  for part, cells in recall_cells(report["test_rows"]).items()]
        lines += ["", "Targets (on this test; a cell is a link struck first x "
                  "direction with at least one strike):", "",
                  "| detector | recall >= 0.95 in every cell | median delay <= 24 ms | "
                  "<= 1 false alarm / h |", "|---|---|---|---|"]
        cells = recall_cells(report["test_rows"])
        for j, variant in enumerate(VARIANTS_ORDER):
            s = report["test_summary"].get(variant)
            if s is None:
                continue
            ratios = []
            for part, row in cells.items():
                for direction, cell in zip(DIRECTIONS, row, strict=True):
                    hit, n = cell.split(" / ")[j].split("/") if cell != "- / - / -" else (0, 0)
                    if int(n):
                        ratios.append((int(hit) / int(n), f"{part} from the {direction}"))
            worst = min(ratios) if ratios else (math.nan, "none")
            d = s["all"]["delay_median_s"]
            fa = s["false_alarms_per_hour"]
            lines.append(
                f"| {variant} | {'met' if worst[0] >= 0.95 else 'MISSED'} (lowest "
                f"{worst[0]:.2f}, {worst[1]}) | {'met' if d <= 0.024 else 'MISSED'} "
                f"({1e3 * d:.0f} ms) | {fa_verdict(s)} ({fa:.0f} / h over "
                f"{s['contact_free_hours']:.2f} h; {s['contact_free_runs_with_alarm']} of "
                f"{s['contact_free_runs']} runs with an alarm) |")
        lines += ["", "A replayed run counts every detection (after a false stop the "
                  "supervisor resumes and may stop again on the same motion); the runs with "
                  "an alarm count each run once. The false alarms of `supervisor` and "
                  "`learned_or` are the supervisor's own currents' test on random paths (its "
                  "thresholds are calibrated on the paper's task); `learned_replace` takes the "
                  "body decision from this detector alone and has none.", ""]
        lines += ["", f"Inference: {report['us_per_cycle']:.0f} us of CPU per RSI cycle "
                  "(`LearnedDetector.step`, one thread; the cycle is 12 ms).", "",
                  "![test recall](test_recall.png)", ""]
    command = [t["command"].strip()]
    if "--skip-test" in command[0]:
        command.append(command[0].replace("--skip-test", "--test-only"))
    lines += ["## Reproduce", "", "```", *command, "```", "",
              "(the data of the same arguments is generated once and cached under "
              "`--out`/data; a training run on other hardware or torch build gives other "
              "weights, and figures near these).", "",
              "Versions: " + ", ".join(f"{k} {v}" for k, v in sidecar["versions"].items())
              + "."]
    return "\n".join(lines) + "\n"


def ship(out: Path) -> Path:
    """Copy ``model.pt`` and ``model.json`` from ``out`` into the package's checkpoint
    folder (``LearnedDetector.pretrained()``'s)."""
    import shutil

    from phri_envs.shields import learned_detector

    target = Path(learned_detector.__file__).parent.joinpath(*learned_detector.PRETRAINED)
    target.mkdir(parents=True, exist_ok=True)
    for name in ("model.pt", "model.json", "README.md", "training_curve.png",
                 "test_recall.png"):
        if (out / name).is_file():
            shutil.copy2(out / name, target / name)
    return target


if __name__ == "__main__":
    sys.exit(main())
