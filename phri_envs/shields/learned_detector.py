"""A learned body-collision detector for the KR5: a small 1D-CNN over a window of RSI signals.

``LearnedDetector`` is a :class:`~phri_envs.shields.body_detector.BodyCollisionDetector`:
every RSI cycle it reads the interface's signals only (encoders ``q_rad``, absolute motor
currents ``motor_current_abs_a``, the command received last ``q_ref_dot_rad_s``, the F/T
wrench ``wrench_sensor``), appends one feature row (each signal and its change since the
last cycle), and scores the last ``window`` rows with the network; the verdict is the
score's probability above the checkpoint's ``threshold``. It never reads ground truth.
Plugged into ``DetectorShield(env, detector=LearnedDetector.pretrained())`` it takes part in
the supervisor's body-collision decision (``SupervisorParams.external_body_rule``).

Network (:func:`build_network`): the features normalised by the training set's per-feature
mean and standard deviation (buffers of the network, saved with its weights), three causal
1D convolutions (kernel 3, dilations 1, 2, 4: a receptive field of 15 cycles) with ReLU, and
a two-layer head on the last positions: the logit that a collision on the robot's body
began within the last few cycles.

Checkpoint: ``model.pt`` (a ``state_dict``, loaded with ``torch.load(weights_only=True)``:
nothing is unpickled) and ``model.json`` beside it (:data:`SIDECAR_KEYS`): the signals and
their order, the window, the features, the RSI cycle, the architecture, the threshold,
versions, and the training data and split. A checkpoint whose signals, window or cycle do not
match what it is used with is refused with a ValueError naming what differs; a missing file
is a FileNotFoundError with its path. ``LearnedDetector.pretrained()`` loads the one shipped
in the package (``phri_envs/shields/checkpoints/kr5_body_collision/``, with a README on its
data, split and figures); ``baselines/train_detector.py`` trains one
(``python -m baselines.train_detector``).

torch is needed to load and run a detector (the ``rl`` extra: ``pip install
phri_envs[rl]``); the package imports without it, and ``load`` raises an ImportError naming
the extra when it is missing. One window per cycle is far too small a job for torch's
intra-op threads: run ``torch.set_num_threads(1)`` in a process that steps a detector (more
threads only spin, and on a loaded machine multiply the time per cycle by ten; the suites
do). The detector does not set it itself: it is the process's setting.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from phri_envs.robots.kr5 import RSI_CYCLE_S
from phri_envs.shields.body_detector import RSI_SIGNALS, Signals

#: Checkpoint format version (``model.json``'s ``format``).
FORMAT_VERSION = 1
#: Keys every sidecar has.
SIDECAR_KEYS: tuple[str, ...] = (
    "format", "kind", "signals", "signal_width", "window", "features", "cycle_s",
    "architecture", "threshold", "versions", "training",
)
#: The feature rows: each signal, then its change since the previous cycle.
FEATURES = "signal_and_difference"
#: Folder of the shipped checkpoint inside the package.
PRETRAINED = ("checkpoints", "kr5_body_collision")
#: Width of each RSI signal (6 joints; the wrench's 6 components).
SIGNAL_WIDTH = 6

FloatArray = NDArray[np.float32]


def _torch() -> Any:
    try:
        import torch
    except ImportError as error:  # pragma: no cover - the environments here have torch
        raise ImportError(
            "LearnedDetector needs torch, from the 'rl' extra: pip install 'phri_envs[rl]'"
        ) from error
    return torch


def feature_rows(signals: Mapping[str, NDArray[Any]],
                 order: tuple[str, ...] = RSI_SIGNALS) -> FloatArray:
    """The feature rows of a stream (T cycles): per signal of ``order`` its value and its
    change since the previous cycle (0 at the first), as float32 (T, 12 len(order)).

    The stream's first row is the episode's first reading (the robot at rest).
    """
    columns = []
    for key in order:
        x = np.asarray(signals[key], dtype=np.float64).reshape(-1, SIGNAL_WIDTH)
        dx = np.diff(x, axis=0, prepend=x[:1])
        columns += [x, dx]
    return np.concatenate(columns, axis=1).astype(np.float32)


def build_network(n_features: int, window: int, channels: int = 32, hidden: int = 32) -> Any:
    """The detector's network (module docstring), untrained; input (B, window, n_features)
    raw feature rows, output (B,) logits."""
    torch = _torch()
    nn = torch.nn
    receptive = 1 + 2 * (1 + 2 + 4)
    if window < receptive:
        raise ValueError(f"window: must be >= {receptive} cycles (the receptive field), "
                         f"got {window}")

    class WindowCNN(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.register_buffer("feature_mean", torch.zeros(n_features))
            self.register_buffer("feature_std", torch.ones(n_features))
            self.conv = nn.Sequential(
                nn.Conv1d(n_features, channels, 3, dilation=1), nn.ReLU(),
                nn.Conv1d(channels, channels, 3, dilation=2), nn.ReLU(),
                nn.Conv1d(channels, channels, 3, dilation=4), nn.ReLU(),
            )
            self.head = nn.Sequential(
                nn.Linear(channels * (window - receptive + 1), hidden), nn.ReLU(),
                nn.Linear(hidden, 1),
            )

        def forward(self, x: Any) -> Any:
            z = ((x - self.feature_mean) / self.feature_std).transpose(1, 2)
            return self.head(self.conv(z).flatten(1)).squeeze(-1)

    return WindowCNN()


def architecture(channels: int = 32, hidden: int = 32) -> dict[str, Any]:
    """The sidecar's description of :func:`build_network`."""
    return {"name": "WindowCNN", "channels": channels, "hidden": hidden,
            "kernel": 3, "dilations": [1, 2, 4]}


def _versions() -> dict[str, str]:
    import importlib.metadata as md
    import platform

    out = {"python": platform.python_version()}
    for name in ("phri_envs", "torch", "numpy", "mujoco"):
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            out[name] = "unknown"
    return out


class LearnedDetector:
    """A trained body-collision detector on the KR5's RSI signals (module docstring).

    Build it with :meth:`load` or :meth:`pretrained`. Attributes: ``name``, ``window``
    (cycles), ``threshold`` (probability), ``signals`` (observation keys), ``cycle_s``,
    ``sidecar`` (the checkpoint's JSON), ``last_probability`` (of the last step).
    """

    name = "learned"

    def __init__(self, network: Any, sidecar: dict[str, Any], path: Path | None = None
                 ) -> None:
        _torch()
        self.network = network.eval()
        self.sidecar = sidecar
        self.path = path
        self.window = int(sidecar["window"])
        self.threshold = float(sidecar["threshold"])
        self.signals = tuple(sidecar["signals"])
        self.cycle_s = float(sidecar["cycle_s"])
        self.n_features = 2 * SIGNAL_WIDTH * len(self.signals)
        self._rows = np.zeros((self.window, self.n_features), dtype=np.float32)
        self._previous: dict[str, NDArray[np.float64]] | None = None
        self.last_probability = 0.0

    # -- loading --------------------------------------------------------------------------

    @classmethod
    def load(cls, path: str | Path, signals: tuple[str, ...] = RSI_SIGNALS,
             cycle_s: float = RSI_CYCLE_S, window: int | None = None) -> LearnedDetector:
        """Load a checkpoint: ``path`` is its ``model.pt`` or the folder holding it with
        ``model.json``.

        Args:
            signals: the signals the caller will give (the KR5 env's RSI signals); the
                checkpoint must expect exactly these, in this order.
            cycle_s: the caller's RSI cycle (s); the checkpoint's must match.
            window: the window the caller expects (cycles), or None for the checkpoint's.

        Raises:
            FileNotFoundError: ``model.pt`` or ``model.json`` is missing (the path is named).
            ValueError: the sidecar is malformed, or its signals, window or cycle differ
                from the caller's (what differs is named).
            ImportError: torch is not installed (the ``rl`` extra).
        """
        torch = _torch()
        path = Path(path)
        weights = path / "model.pt" if path.is_dir() or path.suffix != ".pt" else path
        sidecar_path = weights.with_name("model.json")
        for p in (weights, sidecar_path):
            if not p.is_file():
                raise FileNotFoundError(f"LearnedDetector checkpoint: no file {p}")
        try:
            sidecar = json.loads(sidecar_path.read_text())
        except json.JSONDecodeError as error:
            raise ValueError(f"LearnedDetector checkpoint: {sidecar_path} is not JSON: "
                             f"{error}") from None
        missing = [k for k in SIDECAR_KEYS if k not in sidecar]
        if missing:
            raise ValueError(f"LearnedDetector checkpoint: {sidecar_path} lacks {missing}")
        check_compatible(sidecar, signals=signals, cycle_s=cycle_s, window=window)
        arch = sidecar["architecture"]
        network = build_network(2 * SIGNAL_WIDTH * len(sidecar["signals"]),
                                int(sidecar["window"]), int(arch["channels"]),
                                int(arch["hidden"]))
        state = torch.load(weights, map_location="cpu", weights_only=True)
        try:
            network.load_state_dict(state)
        except RuntimeError as error:
            raise ValueError(f"LearnedDetector checkpoint: {weights} does not fit the "
                             f"architecture of {sidecar_path}: {error}") from None
        return cls(network, sidecar, weights)

    @classmethod
    def pretrained(cls) -> LearnedDetector:
        """The checkpoint shipped in the package (trained by ``baselines/train_detector.py``;
        its README gives the data, split and figures)."""
        folder = resources.files("phri_envs.shields").joinpath(*PRETRAINED)
        with resources.as_file(folder) as path:
            return cls.load(Path(path))

    # -- running --------------------------------------------------------------------------

    def reset(self, signals: Signals) -> None:
        """Start an episode: the window filled with the first reading (no change)."""
        first = self._as_arrays(signals)
        row = feature_rows({k: v[None] for k, v in first.items()}, self.signals)[0]
        self._rows[:] = row
        self._previous = first
        self.last_probability = 0.0

    def step(self, signals: Signals) -> bool:
        """One RSI cycle: append the feature row, score the window; True when the
        probability of a body collision exceeds the threshold."""
        current = self._as_arrays(signals)
        if self._previous is None:
            self.reset(signals)
        assert self._previous is not None
        self._rows[:-1] = self._rows[1:]
        row = self._rows[-1]
        for j, key in enumerate(self.signals):  # feature_rows' layout, for one cycle
            x = current[key]
            row[12 * j:12 * j + 6] = x
            row[12 * j + 6:12 * j + 12] = x - self._previous[key]
        self._previous = current
        torch = _torch()
        with torch.inference_mode():
            logit = self.network(torch.from_numpy(self._rows[None]))
        self.last_probability = float(torch.sigmoid(logit)[0])
        return self.last_probability > self.threshold

    def probabilities(self, signals: Mapping[str, NDArray[Any]],
                      batch: int = 4096) -> NDArray[np.float64]:
        """The probability at every cycle of a recorded stream (T cycles, the first being
        the episode's first reading), equal to :meth:`reset` then :meth:`step` on each
        cycle, in batches."""
        rows = feature_rows(signals, self.signals)
        padded = np.concatenate([np.repeat(rows[:1], self.window - 1, axis=0), rows])
        windows = np.lib.stride_tricks.sliding_window_view(
            padded, (self.window, self.n_features))[:, 0]
        torch = _torch()
        out = np.empty(len(rows))
        with torch.inference_mode():
            for start in range(0, len(rows), batch):
                chunk = torch.from_numpy(np.ascontiguousarray(windows[start:start + batch]))
                out[start:start + batch] = torch.sigmoid(self.network(chunk)).numpy()
        return out

    def verdicts(self, signals: Mapping[str, NDArray[Any]]) -> NDArray[np.bool_]:
        """:meth:`step`'s verdict at every cycle of a recorded stream."""
        return self.probabilities(signals) > self.threshold

    def _as_arrays(self, signals: Signals) -> dict[str, NDArray[np.float64]]:
        missing = [k for k in self.signals if k not in signals]
        if missing:
            raise ValueError(f"signals: missing {missing}; the detector reads {list(self.signals)}")
        out = {}
        for key in self.signals:
            x = np.asarray(signals[key], dtype=np.float64).reshape(-1)
            if x.shape != (SIGNAL_WIDTH,):
                raise ValueError(f"signals[{key!r}]: expected {SIGNAL_WIDTH} values, "
                                 f"got shape {np.shape(signals[key])}")
            out[key] = x
        return out


def check_compatible(sidecar: Mapping[str, Any], signals: tuple[str, ...] = RSI_SIGNALS,
                     cycle_s: float = RSI_CYCLE_S, window: int | None = None) -> None:
    """Raise ValueError naming every way a checkpoint's sidecar differs from its use."""
    problems = []
    if sidecar.get("format") != FORMAT_VERSION:
        problems.append(f"format {sidecar.get('format')!r} (this code reads {FORMAT_VERSION})")
    if tuple(sidecar.get("signals", ())) != tuple(signals):
        problems.append(f"signals {list(sidecar.get('signals', ()))} (the env gives "
                        f"{list(signals)})")
    if int(sidecar.get("signal_width", -1)) != SIGNAL_WIDTH:
        problems.append(f"signal_width {sidecar.get('signal_width')!r} (the env gives "
                        f"{SIGNAL_WIDTH})")
    if sidecar.get("features") != FEATURES:
        problems.append(f"features {sidecar.get('features')!r} (this code computes "
                        f"{FEATURES!r})")
    if window is not None and int(sidecar.get("window", -1)) != int(window):
        problems.append(f"window {sidecar.get('window')!r} cycles (expected {window})")
    if abs(float(sidecar.get("cycle_s", -1.0)) - float(cycle_s)) > 1e-9:
        problems.append(f"cycle_s {sidecar.get('cycle_s')!r} (the env's RSI cycle is "
                        f"{cycle_s})")
    if problems:
        raise ValueError("LearnedDetector checkpoint does not match: " + "; ".join(problems))


def write_checkpoint(folder: str | Path, network: Any, window: int, threshold: float,
                     training: dict[str, Any], channels: int = 32, hidden: int = 32,
                     signals: tuple[str, ...] = RSI_SIGNALS,
                     cycle_s: float = RSI_CYCLE_S) -> Path:
    """Save ``network`` as ``model.pt`` and its sidecar ``model.json`` in ``folder``."""
    torch = _torch()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    torch.save({k: v.detach().cpu() for k, v in network.state_dict().items()},
               folder / "model.pt")
    sidecar = {
        "format": FORMAT_VERSION, "kind": "kr5_body_collision", "signals": list(signals),
        "signal_width": SIGNAL_WIDTH, "window": int(window), "features": FEATURES,
        "cycle_s": float(cycle_s), "architecture": architecture(channels, hidden),
        "threshold": float(threshold), "versions": _versions(), "training": training,
    }
    (folder / "model.json").write_text(json.dumps(sidecar, indent=1) + "\n")
    return folder / "model.pt"


def learned_controller(env: Any) -> tuple[Any, Any]:
    """``phri-bench``'s built-in controller ``learned`` (``--controller learned``): the paper's
    system with the shipped learned detector in its body-collision decision
    (``DetectorShield(env, detector=LearnedDetector.pretrained())``, the "or" rule) around
    ``paper_policy``. Sets torch to one intra-op thread in the process that runs it (module
    docstring: the suites' worker processes).

    Raises:
        WrongRobotError: not a KR5 env (``DetectorShield``'s check).
    """
    from phri_envs.control.paper_policies import paper_policy
    from phri_envs.shields.detector_shield import DetectorShield

    _torch().set_num_threads(1)
    shield = DetectorShield(env, detector=LearnedDetector.pretrained())
    return shield, paper_policy(shield)
