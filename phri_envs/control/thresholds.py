"""Variable thresholds on filtered motor currents, Mariotti et al. eqs. (8) and (10), Table I.

tau(t) = tau_min + k_v |q_r_dot| / v_max + k_a |q_r_ddot| / a_max, per joint, with q_r_dot the
commanded joint velocity and q_r_ddot its backward difference. The same structure serves the
high-pass (eq. 8) and the low-pass (eq. 10) currents. The paper's Table I values are in the
KUKA drives' amperes; a simulated drive has other currents, so the numbers are re-derived for
the simulated robot by :func:`fit_threshold` (the paper: "tuned by trials in nominal
conditions for maximum dynamic sensitivity while avoiding false positives") and shipped in
``phri_envs/control/kr5_calibration.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linprog

#: Mariotti et al. Table I, read per joint 1, 2, 3 (``docs/sources/papers.md``): the paper's values
#: for the real KR5 (amperes; deg/s and deg/s^2 for v_max, a_max). Kept for reference and
#: for the structure; the simulated robot uses its own calibrated values.
PAPER_TABLE_I = {
    "hpf": {"tau_min_a": (0.1, 0.18, 0.16), "k_v_a": (0.1, 0.35, 0.25), "k_a_a": (0.2, 0.2, 0.2)},
    "lpf": {"tau_min_a": (0.1, 0.96, 0.99), "k_v_a": (1.6, 1.3, 1.3), "k_a_a": (0.0, 0.0, 0.0)},
    "v_max_deg_s": (200.0, 125.0, 100.0),
    "a_max_deg_s2": (1200.0, 1050.0, 900.0),
}


@dataclass(frozen=True)
class VariableThreshold:
    """Parameters of eq. (8) / (10) for a set of joints.

    Attributes:
        tau_min_a: constant part per joint (A).
        k_v_a: weight of |q_r_dot| / v_max (A).
        k_a_a: weight of |q_r_ddot| / a_max (A).
        v_max_rad_s: normalising joint speed per joint.
        a_max_rad_s2: normalising joint acceleration per joint.
    """

    tau_min_a: tuple[float, ...]
    k_v_a: tuple[float, ...]
    k_a_a: tuple[float, ...]
    v_max_rad_s: tuple[float, ...]
    a_max_rad_s2: tuple[float, ...]

    def __post_init__(self) -> None:
        n = len(self.tau_min_a)
        for name in ("k_v_a", "k_a_a", "v_max_rad_s", "a_max_rad_s2"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"{name}: expected {n} values like tau_min_a")
        if min(self.tau_min_a) <= 0:
            raise ValueError("tau_min_a: thresholds must be positive (eq. 8: tau > 0)")
        if min(self.k_v_a) < 0 or min(self.k_a_a) < 0:
            raise ValueError("k_v_a, k_a_a: must be >= 0")
        if min(self.v_max_rad_s) <= 0 or min(self.a_max_rad_s2) <= 0:
            raise ValueError("v_max_rad_s, a_max_rad_s2: must be positive")

    def __call__(self, q_r_dot: ArrayLike, q_r_ddot: ArrayLike) -> NDArray[np.float64]:
        """Threshold per joint (A) for the commanded velocity and acceleration."""
        return (
            np.asarray(self.tau_min_a)
            + np.asarray(self.k_v_a) * np.abs(q_r_dot) / np.asarray(self.v_max_rad_s)
            + np.asarray(self.k_a_a) * np.abs(q_r_ddot) / np.asarray(self.a_max_rad_s2)
        )


def fit_threshold(
    signal_abs: NDArray[np.float64],
    q_r_dot: NDArray[np.float64],
    q_r_ddot: NDArray[np.float64],
    v_max_rad_s: ArrayLike,
    a_max_rad_s2: ArrayLike,
    margin: float = 1.25,
    floor_a: float = 0.02,
) -> VariableThreshold:
    """The most sensitive threshold of eq. (8)/(10) that no nominal sample exceeds.

    For each joint, a linear programme: minimise the mean threshold over the nominal run,
    sum_t (tau_min + k_v |v_t|/v_max + k_a |a_t|/a_max), subject to the threshold lying at or
    above ``margin`` times |signal_t| at every sample, with tau_min >= ``floor_a``. That is
    the paper's procedure made explicit: maximum sensitivity on average, no false positive on
    the nominal motion, a safety margin for the motions the run did not contain.

    Args:
        signal_abs: |filtered current| per sample and joint, shape (T, n).
        q_r_dot, q_r_ddot: commanded joint velocity and acceleration, shape (T, n).
        v_max_rad_s, a_max_rad_s2: normalisers per joint.
        margin: factor above the largest nominal excursion.
        floor_a: smallest tau_min (A), above the current quantum and noise.
    """
    s = np.abs(np.asarray(signal_abs, dtype=float))
    if s.ndim != 2 or np.shape(q_r_dot) != s.shape or np.shape(q_r_ddot) != s.shape:
        raise ValueError("signal_abs, q_r_dot, q_r_ddot: need equal shapes (T, n)")
    if margin < 1.0:
        raise ValueError(f"margin: must be >= 1, got {margin}")
    v_max = np.asarray(v_max_rad_s, dtype=float)
    a_max = np.asarray(a_max_rad_s2, dtype=float)
    tau_min, k_v, k_a = [], [], []
    for j in range(s.shape[1]):
        features = np.column_stack(
            [np.ones(len(s)), np.abs(q_r_dot[:, j]) / v_max[j], np.abs(q_r_ddot[:, j]) / a_max[j]]
        )
        result = linprog(
            c=features.mean(axis=0),
            A_ub=-features,
            b_ub=-margin * s[:, j],
            bounds=[(floor_a, None), (0.0, None), (0.0, None)],
            method="highs",
        )
        if not result.success:
            raise RuntimeError(f"threshold fit failed for joint {j + 1}: {result.message}")
        tau_min.append(float(result.x[0]))
        k_v.append(float(result.x[1]))
        k_a.append(float(result.x[2]))
    return VariableThreshold(
        tau_min_a=tuple(tau_min),
        k_v_a=tuple(k_v),
        k_a_a=tuple(k_a),
        v_max_rad_s=tuple(float(v) for v in v_max),
        a_max_rad_s2=tuple(float(a) for a in a_max),
    )
