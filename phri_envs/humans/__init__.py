"""Humans who push, guide, hit and clamp: body helpers, behaviours, scenarios, adversary map.

- ``body``: handles on an attached person and the helpers that move their mocap targets
  consistently (walking base, two-link arm, weld-aware target tracking).
- ``behaviours``: ``SoftPush``, ``Hit``, ``Approach``, ``Idle`` (the public ones), ``Retreat`` and
  ``Block``, frozen and validated, with their step-by-step runtimes.
- ``feasibility``: what a person can do (reach, force, a clear way in) and the plan of each
  contact; a request outside it is refused with a ``ValueError`` before the first step.
- ``scenario``: ``Scenario`` (a timeline), ``ScenarioRunner`` (plays it, labels it) and
  ``EventLabel`` (ground truth).
- ``scenarios``: ``SCENARIOS`` and ``make_scenario``.
- ``adversary``: ``AdversaryActionMap``, a learned human's action to mocap targets.
"""

from phri_envs.humans.adversary import AdversaryActionMap, AdversaryParams
from phri_envs.humans.behaviours import (
    HAND_SPEED_MAX_M_S,
    WALK_SPEED_MAX_M_S,
    Approach,
    Block,
    Hit,
    Idle,
    Retreat,
    SoftPush,
)
from phri_envs.humans.body import HumanDriver, HumanHandles
from phri_envs.humans.scenario import EventLabel, Scenario, ScenarioRunner
from phri_envs.humans.scenarios import SCENARIOS, make_scenario

__all__ = [
    "HAND_SPEED_MAX_M_S",
    "SCENARIOS",
    "WALK_SPEED_MAX_M_S",
    "AdversaryActionMap",
    "AdversaryParams",
    "Approach",
    "Block",
    "EventLabel",
    "Hit",
    "HumanDriver",
    "HumanHandles",
    "Idle",
    "Retreat",
    "Scenario",
    "ScenarioRunner",
    "SoftPush",
    "make_scenario",
]
