"""Small spatial maths that numpy, Pinocchio and MuJoCo do not offer as one call.

Everything else is the libraries' (``np.cross``, ``pin.skew``, ``pin.log3``, ``pin.exp3``,
``pin.Quaternion``, ``mujoco.mju_*``); this module holds only what they lack, once.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["unit_or_none"]

FloatArray = NDArray[np.float64]


def unit_or_none(vector: ArrayLike, min_norm: float = 1e-9) -> FloatArray | None:
    """``vector / |vector|``, or None when ``|vector|`` is below ``min_norm`` (a direction
    that is not defined: two points that coincide)."""
    v = np.asarray(vector, dtype=np.float64)
    norm = math.sqrt(float(v @ v))
    return None if norm < min_norm else v / norm
