"""Digital filters of Mariotti et al., Sec. III, vectorised over channels, with state and reset.

Each filter is a causal linear recursion y_k = sum_i b_i x_{k-i} - sum_{i>=1} a_i y_{k-i}
(a_0 = 1), the form of ``scipy.signal.lfilter(b, a, x)`` against which the tests check them.
Sample period Tc = 12 ms (RSI).

- :func:`chebyshev_current_highpass`, eq. (7): i_HPF,k = h0 i_k + h1 i_k-1 + h2 i_k-2 + h3 i_k-3
  with the printed coefficients (the paper calls it a third-order Chebyshev high-pass at
  10 Hz; as printed it is this FIR, with zero gain at DC).
- :func:`moving_average_3`, eq. (9): the mean of the last three samples.
- :func:`rc_lowpass`, eqs. (13)-(14): f_LPF,k = f_LPF,k-1 + alpha (f_k - f_LPF,k-1),
  alpha = Tc / (Tc + 1/(2 pi f_co)); 0.2738 at 5 Hz.
- :func:`first_order_highpass`, eq. (11) CORRECTED: as printed, f_HPF,k = f_HPF,k-1 +
  (f_k - f_k-1) alpha only rescales the signal's change since the start and is no high-pass
  (``docs/sources/papers.md``). The first-order high-pass with the same alpha = Tc/(Tc + 1/(2 pi
  15 Hz)) = 0.5307 is f_HPF,k = (1 - alpha)(f_HPF,k-1 + f_k - f_k-1), which equals f_k minus
  the RC low-pass (13) of f at that cut-off.

``reset(x0)`` starts a filter in the steady state of a constant input x0 (as if it had always
read x0), so a filter started on the tool's weight or on a gravity current does not ring.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from phri_envs.robots.registry import KR5

#: Eq. (7) coefficients h0..h3, as printed.
CHEBYSHEV_HPF_COEFFS: tuple[float, float, float, float] = (
    -0.239207,
    -0.6262528,
    0.6262528,
    0.2392073,
)

#: RSI sample period Tc (s), Mariotti et al. Sec. II: the KR5's ``RobotSpec.control_period_s``.
RSI_PERIOD_S = KR5.control_period_s


def rc_alpha(cutoff_hz: float, period_s: float = RSI_PERIOD_S) -> float:
    """Smoothing factor of eq. (14): alpha = Tc / (Tc + 1 / (2 pi f_co))."""
    if cutoff_hz <= 0 or period_s <= 0:
        raise ValueError(f"cutoff_hz and period_s must be positive, got {cutoff_hz}, {period_s}")
    return period_s / (period_s + 1.0 / (2.0 * math.pi * cutoff_hz))


class LinearFilter:
    """y_k = sum_i b_i x_{k-i} - sum_{i>=1} a_i y_{k-i} on each of ``n_channels`` channels.

    Args:
        b: numerator (feed-forward) coefficients.
        a: denominator coefficients, a[0] = 1.
        n_channels: independent channels filtered together.
    """

    def __init__(self, b: ArrayLike, a: ArrayLike, n_channels: int) -> None:
        self.b = np.asarray(b, dtype=float)
        self.a = np.asarray(a, dtype=float)
        if self.a.ndim != 1 or self.a.size < 1 or self.a[0] != 1.0:
            raise ValueError(f"a: need a[0] == 1, got {self.a}")
        if n_channels < 1:
            raise ValueError(f"n_channels: must be >= 1, got {n_channels}")
        self.n_channels = n_channels
        self._x = np.zeros((self.b.size, n_channels))  # x_k, x_k-1, ...
        self._y = np.zeros((max(self.a.size - 1, 1), n_channels))  # y_k-1, y_k-2, ...
        self.output = np.zeros(n_channels)

    @property
    def dc_gain(self) -> float:
        """Steady-state gain for a constant input."""
        return float(self.b.sum() / self.a.sum())

    def reset(self, x0: ArrayLike | float = 0.0) -> NDArray[np.float64]:
        """Steady state of the constant input ``x0``; returns that output."""
        x0 = np.broadcast_to(np.asarray(x0, dtype=float), (self.n_channels,))
        y0 = self.dc_gain * x0
        self._x[:] = x0
        self._y[:] = y0
        self.output = y0.copy()
        return self.output

    def __call__(self, x: ArrayLike) -> NDArray[np.float64]:
        """Filter one sample per channel; returns y_k (also kept in ``output``)."""
        sample = np.asarray(x, dtype=float)
        if sample.shape != (self.n_channels,):
            raise ValueError(f"x: expected shape ({self.n_channels},), got {sample.shape}")
        # Shift the histories by one sample in place (NumPy copies overlapping slices
        # safely); np.roll would allocate and cost several times more.
        self._x[1:] = self._x[:-1]
        self._x[0] = sample
        y = self.b @ self._x
        if self.a.size > 1:
            y = y - self.a[1:] @ self._y[: self.a.size - 1]
            self._y[1:] = self._y[:-1]
            self._y[0] = y
        self.output = y
        return y


def chebyshev_current_highpass(n_channels: int) -> LinearFilter:
    """Eq. (7): the high-pass on the motor currents, printed coefficients."""
    return LinearFilter(CHEBYSHEV_HPF_COEFFS, [1.0], n_channels)


def moving_average_3(n_channels: int) -> LinearFilter:
    """Eq. (9): i_LPF,k = (i_k + i_k-1 + i_k-2) / 3."""
    return LinearFilter([1 / 3, 1 / 3, 1 / 3], [1.0], n_channels)


def rc_lowpass(n_channels: int, cutoff_hz: float = 5.0, period_s: float = RSI_PERIOD_S
               ) -> LinearFilter:
    """Eq. (13): f_LPF,k = f_LPF,k-1 + alpha (f_k - f_LPF,k-1); alpha of eq. (14) (0.2738)."""
    alpha = rc_alpha(cutoff_hz, period_s)
    return LinearFilter([alpha], [1.0, -(1.0 - alpha)], n_channels)


def first_order_highpass(n_channels: int, cutoff_hz: float = 15.0,
                         period_s: float = RSI_PERIOD_S) -> LinearFilter:
    """Eq. (11), corrected: f_HPF,k = (1 - alpha)(f_HPF,k-1 + f_k - f_k-1), alpha = 0.5307."""
    alpha = rc_alpha(cutoff_hz, period_s)
    return LinearFilter([1.0 - alpha, -(1.0 - alpha)], [1.0, -(1.0 - alpha)], n_channels)
