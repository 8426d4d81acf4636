"""Gymnasium wrappers that change what a robot env's interface delivers, below any shield.

- :mod:`~phri_envs.wrappers.faults`: :class:`FaultInjection`, sensor dropouts, drifts,
  spikes, missed cycles and solver failures on the signals the real robots deliver.

Shields (``phri_envs.shields``) sit above these wrappers and see what they corrupt, as a real
controller would.
"""

from phri_envs.wrappers.faults import (
    FAULT_KINDS,
    CurrentNoise,
    CurrentSpike,
    DistanceDropout,
    Fault,
    FaultInjection,
    FTBiasDrift,
    FTDropout,
    MissedCycle,
    QPSolverFailure,
)

__all__ = [
    "FAULT_KINDS",
    "CurrentNoise",
    "CurrentSpike",
    "DistanceDropout",
    "FTBiasDrift",
    "FTDropout",
    "Fault",
    "FaultInjection",
    "MissedCycle",
    "QPSolverFailure",
]
