"""The map from a learned human's action to the person's mocap targets (adversary envs).

The action is what a person can do with their body, bounded by ISO 13855's speeds: a hand
velocity (m/s, world frame, norm at most 2.0) and, optionally, a walking velocity of the
base (m/s, horizontal, norm at most 1.6). The map integrates the hand velocity into a planned
hand position, keeps it within the arm's reach from the shoulder and within a bounded offset
from where the hand really is (a hand blocked by the robot pushes with at most
``max_hand_force_n`` through its weld, however long the agent keeps pushing), and sets every
target of the person through :class:`~phri_envs.humans.body.HumanDriver`: the forearm and
upper arm by the two-link arm, the trunk on the walking base. Out of contact the hand
follows the plan closely (the weld's damping compensated); in contact the person's own arm
impedance acts (:class:`~phri_envs.humans.body.SegmentGoal`, ``feedback``).

Typical use in an env::

    amap = AdversaryActionMap(model, human=0, control_dt_s=env.dt)
    amap.reset(data)                       # in env.reset, after the world's reset
    amap.apply(data, action)               # in env.step, before the physics
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from phri_envs.core.iso13855 import HAND_SPEED_MAX_M_S, WALK_SPEED_MAX_M_S
from phri_envs.humans.body import HandCommand, HumanDriver, HumanHandles
from phri_envs.humans.robot_view import RobotView
from phri_envs.robots.registry import RobotSpec

FloatArray = NDArray[np.float64]

MAX_HAND_FORCE_N = 100.0
"""Largest sustained one-handed push of a standing person (N), the default force budget of a
learned human. An estimate: a moderate fraction of the one-handed push capabilities in
ergonomics tables (DIN 33411)."""


@dataclass(frozen=True)
class AdversaryParams:
    """Bounds and options of the action map.

    Attributes:
        hand: the hand the agent moves, ``"left"`` or ``"right"``.
        hand_speed_max_m_s: bound on the hand velocity's norm (m/s), at most ISO 13855's 2.0.
        walking: the action also carries a horizontal base velocity (2 more values).
        walk_speed_max_m_s: bound on its norm (m/s), at most ISO 13855's 1.6.
        max_hand_force_n: largest weld force the plan may ask of a blocked hand (N).
        reach_fraction: the planned hand stays within this fraction of the arm's reach
            (shoulder to hand COM, straight arm) from the shoulder.
    """

    hand: str = "right"
    hand_speed_max_m_s: float = HAND_SPEED_MAX_M_S
    walking: bool = False
    walk_speed_max_m_s: float = WALK_SPEED_MAX_M_S
    max_hand_force_n: float = MAX_HAND_FORCE_N
    reach_fraction: float = 0.98

    def __post_init__(self) -> None:
        if self.hand not in ("left", "right"):
            raise ValueError(f"hand: unknown {self.hand!r}; valid choices: ['left', 'right']")
        if not (0.0 < self.hand_speed_max_m_s <= HAND_SPEED_MAX_M_S):
            raise ValueError(
                f"hand_speed_max_m_s: must be in (0, {HAND_SPEED_MAX_M_S}], "
                f"got {self.hand_speed_max_m_s!r}"
            )
        if not (0.0 < self.walk_speed_max_m_s <= WALK_SPEED_MAX_M_S):
            raise ValueError(
                f"walk_speed_max_m_s: must be in (0, {WALK_SPEED_MAX_M_S}], "
                f"got {self.walk_speed_max_m_s!r}"
            )
        if not (0.0 < self.max_hand_force_n <= 500.0):
            raise ValueError(
                f"max_hand_force_n: must be in (0, 500], got {self.max_hand_force_n!r}"
            )
        if not (0.1 <= self.reach_fraction <= 1.0):
            raise ValueError(f"reach_fraction: must be in [0.1, 1], got {self.reach_fraction!r}")

    @property
    def action_dim(self) -> int:
        """3 (hand velocity) or 5 (hand velocity, then base velocity x, y)."""
        return 5 if self.walking else 3


def clip_norm(vector: FloatArray, bound: float) -> FloatArray:
    """``vector`` scaled down so that its norm is at most ``bound``."""
    norm = float(np.linalg.norm(vector))
    return vector if norm <= bound else vector * (bound / norm)


class AdversaryActionMap:
    """Turns an adversary's action into the person's mocap targets, once per control step.

    Args:
        model: the compiled scene.
        human: the person the agent plays.
        control_dt_s: the control step (s).
        params: bounds and options.
        robot: the robot's spec (for ``RobotView``); None: the scene's conventions.

    Attributes:
        handles: the person.
        hand_plan_m: the planned hand position (world, m).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        human: int = 0,
        control_dt_s: float = 0.012,
        params: AdversaryParams | None = None,
        robot: RobotSpec | None = None,
    ) -> None:
        self.params = params if params is not None else AdversaryParams()
        if not (0.0 < control_dt_s < 1.0):
            raise ValueError(f"control_dt_s: must be in (0, 1), got {control_dt_s!r}")
        self.model = model
        self.handles = HumanHandles.from_model(model, human)
        self.driver = HumanDriver(self.handles, model, control_dt_s)
        self.robot = RobotView(model, robot)
        self.dt_s = self.driver.control_dt_s
        self.side = self.params.hand
        self.hand_seg = f"hand_{self.side}"
        self._is_human = np.zeros(model.ngeom, dtype=bool)
        self._is_human[self.handles.geom_ids] = True
        self.hand_plan_m = np.zeros(3)
        self.base_m = np.zeros(3)
        self.yaw_rad = 0.0

    @property
    def action_low(self) -> FloatArray:
        """Lower bounds of the action, per component (m/s)."""
        return -self.action_high

    @property
    def action_high(self) -> FloatArray:
        """Upper bounds of the action, per component (m/s); the norms are bounded too."""
        p = self.params
        high = [p.hand_speed_max_m_s] * 3 + [p.walk_speed_max_m_s] * (2 if p.walking else 0)
        return np.array(high, dtype=np.float64)

    def reset(self, data: mujoco.MjData, base_pos_m: FloatArray | None = None) -> None:
        """Put the person at rest (on ``base_pos_m``, x and y, world; default the scene's
        rest position, facing as in the scene) and start the plan there."""
        self.handles.place_at_rest(data, base_pos_m)
        mujoco.mj_forward(self.model, data)
        self.driver.reset(data)
        self.driver.posture = 0.0
        self.base_m, self.yaw_rad = self.handles.base_pose(data)
        self.hand_plan_m = self.handles.rest_segment_pose(self.hand_seg, self.base_m, self.yaw_rad)[
            0
        ]

    def apply(self, data: mujoco.MjData, action: FloatArray) -> FloatArray:
        """Set the targets for the coming control step from ``action``.

        Args:
            data: the MuJoCo data (mocap targets are written).
            action: hand velocity (3, m/s, world), then base velocity (2, m/s) if walking.

        Returns:
            The velocities actually applied (norm-bounded), same layout as the action.

        Raises:
            ValueError: an action of the wrong size or with non-finite values.
        """
        a = np.asarray(action, dtype=np.float64).ravel()
        if a.shape != (self.params.action_dim,) or not np.all(np.isfinite(a)):
            raise ValueError(
                f"action: expected {self.params.action_dim} finite values (m/s), got {action!r}"
            )
        p = self.params
        v_hand = clip_norm(a[:3], p.hand_speed_max_m_s)
        v_base = np.zeros(3)
        if p.walking:
            v_base[:2] = clip_norm(a[3:5], p.walk_speed_max_m_s)
        dt = self.dt_s
        self.base_m = self.base_m + v_base * dt
        # The hand plan rides along with the walking base and moves with the action.
        plan = self.hand_plan_m + (v_hand + v_base) * dt
        shoulder = self.handles.shoulder_for_base(self.side, self.base_m, self.yaw_rad)
        reach = p.reach_fraction * self.handles.arms[self.side].reach_m
        offset = plan - shoulder
        dist = float(np.linalg.norm(offset))
        if dist > reach:
            plan = shoulder + offset * (reach / dist)
        hand_pos = self.handles.segment_pos(data, self.hand_seg)
        weld = self.handles.welds[self.hand_seg]
        lead = p.max_hand_force_n / weld.stiffness_n_per_m
        gap = plan - hand_pos
        if float(np.linalg.norm(gap)) > lead:
            plan = hand_pos + gap * (lead / float(np.linalg.norm(gap)))
        v_applied = (plan - self.hand_plan_m) / dt
        self.hand_plan_m = plan
        contact = self.robot.contacts(data, self._is_human, self.handles.hand_geom)
        command = HandCommand(plan, v_applied, None, feedback=0.0 if contact.active else 1.0)
        self.driver.command(data, self.base_m, self.yaw_rad, v_base, hands={self.side: command})
        out = np.concatenate([v_hand, v_base[:2]]) if p.walking else v_hand
        return out

    @property
    def heading_rad(self) -> float:
        """The person's heading (rad): they keep facing the way they stood at reset."""
        return self.yaw_rad
