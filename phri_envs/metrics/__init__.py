"""Ground-truth safety metrics: read the simulated world, never steer it.

Modules:

- :mod:`~phri_envs.metrics.contacts`: robot-human contacts at every physics step, per
  control step, and contact events (:class:`ContactMonitor`).
- :mod:`~phri_envs.metrics.energy`: the LWR4 energy paper's kinetic energy toward the
  human (eq. 7), potential energy in contact (eq. 8) and the energy dissipated at impacts.
- :mod:`~phri_envs.metrics.distance`: ground-truth nearest robot-human distance.
- :mod:`~phri_envs.metrics.safety_info`: the info keys of every step, ``cost`` and
  ``episode_metrics`` (:class:`SafetyMetrics`).
- :mod:`~phri_envs.metrics.detection_scoring`: detections against ground truth.
- :mod:`~phri_envs.metrics.adversary_scoring`: the human adversary's per-event scores.

``iso_ts15066`` (the standard's tables, :mod:`phri_envs.core.iso_ts15066`) is re-exported
here: ``from phri_envs.metrics import iso_ts15066`` stays a pure-Python import for code
(``control/``) that must not need MuJoCo. The sensed distance a controller gets is not a
metric: :mod:`phri_envs.sensors.depth`. The MuJoCo-based names are imported lazily.
"""

from __future__ import annotations

import importlib
from typing import Any

from phri_envs.core import iso_ts15066 as iso_ts15066

_LAZY = {
    "ContactMonitor": "contacts",
    "ContactMonitorConfig": "contacts",
    "NearestDistance": "distance",
    "EnergyConfig": "energy",
    "SafetyMetrics": "safety_info",
    "SafetyMetricsConfig": "safety_info",
    "CostWeights": "safety_info",
}

__all__ = ["iso_ts15066", *sorted(_LAZY)]


def __getattr__(name: str) -> Any:
    """Import ``name`` from its module on first use (PEP 562)."""
    if name in _LAZY:
        module = importlib.import_module(f"{__name__}.{_LAZY[name]}")
        return getattr(module, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
