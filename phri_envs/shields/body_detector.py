"""What ``DetectorShield(env, detector=...)`` accepts: a body-collision detector on RSI signals.

A detector is any object with a ``name`` and two methods (:class:`BodyCollisionDetector`, a
``typing.Protocol``: no base class to inherit)::

    detector.reset(signals)        # the first readings of an episode (robot at rest)
    detector.step(signals) -> bool # every RSI cycle: a collision on the robot's body now?

``signals`` is a mapping of the KR5 interface's signals of the cycle, nothing else
(:data:`RSI_SIGNALS`, the observation's names and units): encoder positions ``q_rad``,
absolute motor currents ``motor_current_abs_a``, the F/T wrench ``wrench_sensor`` and the
command the robot received last ``q_ref_dot_rad_s``; a non-finite reading is replaced by its
last finite value first. A detector never sees the simulator's ground truth.

The shield steps the detector every cycle, whatever the supervisor's mode (so that its
windows and filters stay current), and hands its verdict to the supervisor
(``KR5Supervisor.step(..., body_collision=...)``), which uses it in mode ``task`` as
``SupervisorParams.external_body_rule`` says; the end-effector, intentional-contact and
collaboration logic stay the paper's. ``phri_envs.shields.LearnedDetector`` is one.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

#: The RSI signals a detector gets every cycle (observation keys of ``KR5Collab-v1``).
RSI_SIGNALS: tuple[str, ...] = ("q_rad", "motor_current_abs_a", "q_ref_dot_rad_s",
                                "wrench_sensor")

Signals = Mapping[str, NDArray[np.floating]]


@runtime_checkable
class BodyCollisionDetector(Protocol):
    """A detector of collisions on the KR5's body from its RSI signals, cycle by cycle."""

    #: A short name for tables and plots.
    name: str

    def reset(self, signals: Signals) -> None:
        """Start an episode from its first readings (the robot at rest, nobody touching)."""

    def step(self, signals: Signals) -> bool:
        """This cycle's verdict: True while the detector sees a collision on the body."""
