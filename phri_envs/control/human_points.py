"""Where the sensed human points will be at the end of the control step.

The energy QP bounds eq. (15) of the LWR4 energy paper, the energy at k+1, toward the human
points it is given; the paper's obstacle stands still. A person does not: a hand reaching
in at 1 m/s closes 15 mm in one 15 ms step, and the nearest point of a limb slides over its
surface as the robot moves past it, so that the direction of eq. (2) at k+1 is not that of
k. A depth pipeline's points are also older than the step: captured 67 to 100 ms before
they are used (``metrics.distance.DepthSensingPipeline``). :class:`HumanPointTracker`
follows each segment's points from capture to capture and extrapolates them, at their
estimated velocity, to the end of the step:

    P(k+1) = P + v_P (age + delta_t),   v_P = (P - P_prev) / (t_capture - t_capture,prev)

where P_prev is the previous capture's point of the same robot segment nearest P (within
``match_distance_m``; else v_P = 0), age the time since P's capture, and |v_P| is capped
at ``max_speed_m_s`` (ISO 13855's 2.0 m/s hand speed, ``core.iso13855``: a faster
apparent motion is a mismatch or noise, not a hand). The velocity is that of "the nearest
point of a part", a point that slides; its change over the step remains, which the QP's
``EnergyQPParams.point_uncertainty_m`` covers.

Pure numpy: the tracker sees only what the sensing publishes (points, their segments and
the capture's age), as on a real robot.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from phri_envs.core.iso13855 import HAND_SPEED_MAX_M_S

FloatArray = NDArray[np.float64]



@dataclass(frozen=True)
class TrackerParams:
    """Parameters of :class:`HumanPointTracker`.

    Attributes:
        match_distance_m: a point of the previous capture of the same segment matches one
            of this capture when it is the nearest one and closer than this (m); 0.1 m,
            the depth pipeline's separation of a segment's points (an estimate of a
            part's size).
        max_speed_m_s: the estimated speed is capped at this (m/s).
        extrapolate: False: the points as sensed (no prediction).
    """

    match_distance_m: float = 0.1
    max_speed_m_s: float = HAND_SPEED_MAX_M_S
    extrapolate: bool = True

    def __post_init__(self) -> None:
        for name in ("match_distance_m", "max_speed_m_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name}: must be >= 0 and finite, got {value!r}")


class HumanPointTracker:
    """Velocity estimates and extrapolation of per-segment human points (module docstring).

    Call :meth:`reset` at an episode's start and :meth:`predict` every control step with
    what the sensing publishes.
    """

    def __init__(self, params: TrackerParams | None = None) -> None:
        self.params = params if params is not None else TrackerParams()
        self.reset()

    def reset(self) -> None:
        """Forget every capture."""
        self._capture_s = math.nan
        self._points = np.zeros((0, 3))
        self._segments: tuple[str, ...] = ()
        self._prev_capture_s = math.nan
        self._prev_points = np.zeros((0, 3))
        self._velocity = np.zeros((0, 3))
        # The segments as integer codes (one per name seen), this capture's and the last's.
        self._code_of: dict[str, int] = {}
        self._codes = self._prev_codes = np.zeros(0, dtype=np.intp)

    def predict(
        self, points_m: FloatArray, segments: Sequence[str], time_s: float, age_s: float,
        horizon_s: float,
    ) -> FloatArray:
        """The points extrapolated to ``horizon_s`` after ``time_s`` (world, m).

        Args:
            points_m: (k, 3) the published points (world, m).
            segments: the robot segment of each.
            time_s: now (s, the caller's clock).
            age_s: how long ago the points were captured (s).
            horizon_s: how far ahead to predict (s): the control step.

        A publication is a new capture when its capture time (``time_s - age_s``) differs
        from the last one's; the velocity is estimated against the capture before.
        """
        points = np.asarray(points_m, dtype=float).reshape(-1, 3)
        names = tuple(segments)
        capture = float(time_s) - float(age_s)
        if not (math.isfinite(self._capture_s) and abs(capture - self._capture_s) < 1e-9
                and names == self._segments and points.shape == self._points.shape
                and np.array_equal(points, self._points)):
            self._prev_capture_s, self._prev_points = self._capture_s, self._points
            self._prev_codes = self._codes
            if names != self._segments:
                self._codes = np.array([self._code_of.setdefault(x, len(self._code_of))
                                        for x in names], dtype=np.intp)
            self._capture_s, self._points, self._segments = capture, points.copy(), names
            self._velocity = self._estimate()
        if not self.params.extrapolate or points.shape[0] == 0:
            return points
        return points + self._velocity * (float(age_s) + float(horizon_s))

    def _estimate(self) -> FloatArray:
        """Per current point, its velocity against the previous capture (m/s)."""
        p = self.params
        velocity = np.zeros_like(self._points)
        dt = self._capture_s - self._prev_capture_s
        if not (dt > 1e-9) or self._prev_points.shape[0] == 0:
            return velocity
        # Every current point against every previous one of the same segment, at once.
        current, previous = np.nonzero(self._codes[:, None] == self._prev_codes[None, :])
        gap = self._points[current] - self._prev_points[previous]
        dist = np.full((self._points.shape[0], self._prev_points.shape[0]), math.inf)
        dist[current, previous] = np.sqrt(np.einsum("ij,ij->i", gap, gap))
        nearest = np.argmin(dist, axis=1)
        rows = np.arange(self._points.shape[0])
        matched = dist[rows, nearest] < p.match_distance_m
        v = (self._points - self._prev_points[nearest]) / dt
        speed = np.sqrt(np.einsum("ij,ij->i", v, v))
        scale = np.minimum(1.0, p.max_speed_m_s / np.maximum(speed, 1e-12))
        velocity[matched] = (v * scale[:, None])[matched]
        return velocity
