"""The contact-intent rule for a learned human (the adversary envs' ``contact_intent``).

A scripted person's intent comes from the behaviour it plays (``ScenarioRunner``); a
learned one has no script, so its contacts are labelled by this rule, from what the hand
does at the touch:

A contact event of the agent's hand is **intentional** when the hand first touches a geom of
the robot's tool body (KR5: mount, shaft or T handle; LWR4: the handle cylinder; within
:data:`TOOL_TOUCH_DISTANCE_M` = 1 cm at the end of the touch's control step) while its speed
relative to the tool, at the start of that control step, is below
:data:`SOFT_CONTACT_SPEED_M_S` (0.25 m/s: the upper bound of a scripted soft push's
closing-in speed, ``humans.behaviours.CLOSE_SPEED_RANGE_M_S``). Every other contact (a link,
or the tool reached faster) is **accidental**. The intent is latched for the interaction and
released once the hand has been out of contact for the contact monitor's debounce (50 ms).
Only the hand's own contacts with the tool can be intentional: another segment (an elbow on
link 4) or another robot body touched while the hand rests on the tool is accidental.

Typical use (``phri_envs.envs.human_adversary``)::

    intent = SoftContactIntent(model, hand_geom, robot_geoms, hand_vel, debounce_s)
    metrics.intent_of = intent          # SafetyMetrics asks it at each contact onset
    intent.before_step(data)            # every control step, before the physics
    intent.after_step(hand_touching, dt_s)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable

import mujoco
import numpy as np

from phri_envs.humans.behaviours import CLOSE_SPEED_RANGE_M_S

__all__ = ["SOFT_CONTACT_SPEED_M_S", "TOOL_TOUCH_DISTANCE_M", "SoftContactIntent"]

#: Hand speed relative to the tool below which a touch of the tool is intentional (m/s).
SOFT_CONTACT_SPEED_M_S = CLOSE_SPEED_RANGE_M_S[1]
#: A hand this close to the tool's collision geoms at the end of the step of a new contact
#: is on the tool (m; the contact model's first millimetres, with margin).
TOOL_TOUCH_DISTANCE_M = 0.01


class SoftContactIntent:
    """The contact-intent rule of the module docstring, as ``SafetyMetrics.intent_of``.

    Args:
        model: the compiled scene.
        hand_geom: the agent's hand collision geom.
        robot_geoms: the robot's collision geoms.
        hand_segment_vel: callable giving the hand's velocity (m/s, world) from ``data``.
        debounce_s: out-of-contact time that ends an interaction (s).
        human: the person whose hand this is (every other person's contacts are
            accidental).
        tool_body: the robot's tool body (``RobotSpec.tool_body``).
    """

    def __init__(self, model: mujoco.MjModel, hand_geom: int, robot_geoms: Iterable[int],
                 hand_segment_vel: Callable[[mujoco.MjData], np.ndarray],
                 debounce_s: float, human: int = 0, tool_body: str = "tool") -> None:
        self.model = model
        self.hand_geom = hand_geom
        self.human = int(human)
        self.tool_body_name = tool_body
        self._robot_geoms = {int(g) for g in robot_geoms}
        self.hand_vel = hand_segment_vel
        self.tool_body = model.body(tool_body).id
        self._tool_geoms = sorted(
            g for g in self._robot_geoms if model.geom_bodyid[g] == self.tool_body
        )
        self.debounce_s = debounce_s
        self.data: mujoco.MjData | None = None
        self._vel6 = np.zeros(6)
        self.reset()

    def reset(self) -> None:
        """A new episode: no interaction."""
        self.latched: str | None = None
        self._speed_m_s = math.inf
        self._out_of_contact_s = 0.0

    def before_step(self, data: mujoco.MjData) -> None:
        """Record the hand's speed relative to the tool at the start of the step."""
        self.data = data
        mujoco.mj_objectVelocity(self.model, data, mujoco.mjtObj.mjOBJ_BODY,
                                 self.tool_body, self._vel6, 0)
        self._speed_m_s = float(np.linalg.norm(self.hand_vel(data) - self._vel6[3:]))

    @property
    def speed_m_s(self) -> float:
        """The hand's speed relative to the tool at the start of the last step (m/s)."""
        return self._speed_m_s

    def after_step(self, hand_in_contact: bool, dt_s: float) -> None:
        """Release the latch after ``debounce_s`` out of contact."""
        if hand_in_contact:
            self._out_of_contact_s = 0.0
            return
        self._out_of_contact_s += dt_s
        if self._out_of_contact_s >= self.debounce_s - 1e-9:
            self.latched = None

    def hand_touches(self, data: mujoco.MjData) -> tuple[bool, bool]:
        """(the hand touches the robot, it touches the tool) now."""
        touching = on_tool = False
        for i in range(data.ncon):
            g1, g2 = int(data.contact.geom1[i]), int(data.contact.geom2[i])
            if self.hand_geom not in (g1, g2):
                continue
            other = g2 if g1 == self.hand_geom else g1
            if other not in self._robot_geoms:
                continue
            touching = True
            on_tool |= other in self._tool_geoms
        return touching, on_tool

    def hand_at_tool(self, data: mujoco.MjData) -> bool:
        """The hand is within ``TOOL_TOUCH_DISTANCE_M`` of a collision geom of the tool (a
        touch that began during the step may have left no contact at its end: the first
        touch of a soft hand bounces)."""
        return any(
            mujoco.mj_geomDistance(self.model, data, self.hand_geom, g,
                                   TOOL_TOUCH_DISTANCE_M, None) < TOOL_TOUCH_DISTANCE_M
            for g in self._tool_geoms
        )

    def __call__(self, human: int, t_s: float, segment: str | None = None,
                 robot_body: str | None = None) -> str:
        del t_s
        if human != self.human:
            return "accidental"
        hand_segment = self.model.body(int(self.model.geom_bodyid[self.hand_geom])).name
        if segment is not None and segment != hand_segment:
            return "accidental"
        if robot_body is not None and robot_body != self.tool_body_name:
            return "accidental"
        if self.latched is None:
            on_tool = self.data is not None and self.hand_at_tool(self.data)
            slow = self._speed_m_s < SOFT_CONTACT_SPEED_M_S
            self.latched = "intentional" if on_tool and slow else "accidental"
        return self.latched
