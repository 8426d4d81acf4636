"""EnergyShield: the LWR4 energy paper's constraints around any torque policy.

Each step the shield solves the energy paper's QP with the policy's torque as the target:
the admissible torque closest to the policy's, by default in the metric of the robot's
inertia, min (tau - tau_policy)^T M^-1 (tau - tau_policy) (Gauss's principle of least
constraint; ``EnergyQPParams.shield_metric="torque"`` gives the plain
min ||tau - tau_policy||^2, which corrects mostly the light wrist joints: see
``phri_envs.control.energy_qp``), plus eps ||tau||^2, under the dynamics (13), the joint
limits (14), the kinetic-energy limit toward the human (15) with the distance-dependent
bound (9)-(10) and, in contact, the potential-energy limit (16). What it knows of the
people comes from the observation (the env's sensing pipeline, or the oracle if the env
was made so). By default (``EnergyQPParams.segments="all"``) it bounds eq. (7) of every
robot segment toward each human point sensed for it (``segment_human_points_m`` where
``segment_human_points_valid``, the rows named by the env's ``sensed_segments``),
extrapolated to the end of the step (``control.human_points``, with
``segment_human_points_age_s``), at that pair's distance from the controller's own model
of the segment, with that pair's equivalent mass; a segment within
``EnergyQPParams.contact_distance_m`` of a point gets (16) there. With
``segments="end_effector"`` it is the paper's method: the distance, direction and nearest
point of the human (``human_distance_m``, ``human_direction``,
``human_point_m`` with ``human_point_valid``): with a sensed point, the kinetic energy (7)
is that of the tool point nearest the person, along the distance vector (eq. 2); without
one, the flange's along ``human_direction``; contact is a sensed distance below
``contact_distance_m``. The shield never sees the simulator's ground truth.
On an infeasible problem or a solver failure it brakes within the torque limits.

Info keys added every step: ``shield_active`` (the torque was changed by more than
``active_tolerance_nm``), ``shield_correction_nm`` (||tau - tau_policy||),
``shield_qp_status`` ("optimal", "infeasible_braking", "solver_error_braking"; "none" in
``reset``'s info, which carries every one of these keys: no QP solved yet, the robot at
rest, the limit at the sensed distance),
``shield_active_constraints`` (names), ``kinetic_energy_limit_j`` (eqs. 9-10 at the
distance of the pair with the largest ratio below, nan with nobody sensed),
``shield_kinetic_energy_j`` (eq. 7 of that pair, as the controller computes it from its
model and the sensed points), ``shield_kinetic_energy_limit_ratio`` (the largest ratio of
eq. 7 to its limit over the controller's pairs, nan with nobody sensed) and
``sensing_held`` (the distance reading was not finite, a dropped frame, and the last finite
one was used: a NaN must not read as "nobody sensed").

These ``shield_*`` values are the controller's view (its model, the sensed, delayed and
noisy points). The ground truth, whatever the controller, is the env's
``kinetic_energy_j`` and ``kinetic_energy_limit_ratio`` (``phri_envs.metrics``: the
simulator's state and geometry, every segment toward its nearby human parts).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gymnasium as gym
import numpy as np

from phri_envs.control.energy_qp import (
    CONTACT_DISTANCE_M,
    SEGMENTS_END_EFFECTOR,
    EnergyQP,
    EnergyQPParams,
    kinetic_energy_limit_j,
    sensed_human,
    sensed_point_m,
)
from phri_envs.control.human_points import HumanPointTracker, TrackerParams

__all__ = ["CONTACT_DISTANCE_M", "EnergyShield"]


class EnergyShield(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Wrap an LWR4 env (``phri_envs/LWR4Energy-v1``) with the energy constraints.

    Args:
        env: the LWR4 env.
        params: QP parameters (the paper's defaults; ``delta_t_s`` follows the env).
        contact_distance_m: sensed distance counted as contact (constraint 16).
        active_tolerance_nm: correction above which ``shield_active`` is set.
        tracker: how the sensed points are extrapolated to the end of the step
            (``control.human_points``); None: the defaults.
    """

    def __init__(self, env: gym.Env, params: EnergyQPParams | None = None,
                 contact_distance_m: float = CONTACT_DISTANCE_M,
                 active_tolerance_nm: float = 1e-3,
                 tracker: TrackerParams | None = None) -> None:
        gym.utils.RecordConstructorArgs.__init__(
            self, params=params, contact_distance_m=contact_distance_m,
            active_tolerance_nm=active_tolerance_nm, tracker=tracker,
        )
        gym.Wrapper.__init__(self, env)
        spec = getattr(env.unwrapped, "robot_spec", None)
        if spec is None:
            raise ValueError("env: EnergyShield needs a phri_envs robot env "
                             "(phri_envs/LWR4Energy-v1)")
        spec.check_shield(type(self))
        self.robot_spec = spec
        base = params if params is not None else EnergyQPParams()
        self.qp = EnergyQP(spec.robot_model(),
                           dataclasses.replace(base, energy_constraints=True,
                                               delta_t_s=env.unwrapped.dt))
        self.contact_distance_m = contact_distance_m
        self.active_tolerance_nm = active_tolerance_nm
        self._obs: dict[str, np.ndarray] | None = None
        self._last_sensing: tuple[float, np.ndarray] = (0.0, np.zeros(3))
        #: The robot segments of the rows of the observation's ``segment_human_points_m``.
        self.sensed_segments: tuple[str, ...] = tuple(
            getattr(env.unwrapped, "sensed_segments", ()))
        self._per_segment = self.qp.params.segments != SEGMENTS_END_EFFECTOR
        self.tracker = HumanPointTracker(tracker)
        self._time_s = 0.0

    def reset(self, **kwargs: Any) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        self._last_sensing = (0.0, np.zeros(3))
        self.tracker.reset()
        self._time_s = 0.0
        distance, direction, held = self._sensing(obs)
        human, _ = sensed_human(distance, direction, self.contact_distance_m,
                                point_m=None if held else sensed_point_m(obs))
        # No QP solved yet: the keys of a step, with the limit at the sensed distance and the
        # robot at rest (no kinetic energy toward a sensed person, NaN with nobody sensed).
        info.update(
            shield_active=False,
            shield_correction_nm=0.0,
            shield_qp_status="none",
            shield_active_constraints=(),
            kinetic_energy_limit_j=(kinetic_energy_limit_j(human.distance_m, self.qp.params)
                                    if human is not None else math.nan),
            shield_kinetic_energy_j=0.0 if human is not None else math.nan,
            shield_kinetic_energy_limit_ratio=0.0 if human is not None else math.nan,
            sensing_held=held,
        )
        return obs, info

    def _sensing(self, obs: dict[str, np.ndarray]) -> tuple[float, np.ndarray, bool]:
        """The distance reading, or the last finite one when this one is not finite (a
        dropped frame): (distance, direction, held)."""
        distance = float(obs["human_distance_m"][0])
        direction = np.asarray(obs["human_direction"], dtype=float)
        if math.isfinite(distance) and np.all(np.isfinite(direction)):
            self._last_sensing = (distance, direction.copy())
            return distance, direction, False
        return self._last_sensing[0], self._last_sensing[1], True

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool,
                                                 dict[str, Any]]:
        if self._obs is None:
            raise RuntimeError("EnergyShield: call reset() before step()")
        obs = self._obs
        tau_policy = np.asarray(action, dtype=float)
        if tau_policy.shape != self.action_space.shape or not np.all(np.isfinite(tau_policy)):
            raise ValueError(f"EnergyShield action: expected {self.action_space.shape} finite "
                             f"values, got {action!r}")
        distance, direction, held = self._sensing(obs)
        human, contact = sensed_human(distance, direction, self.contact_distance_m,
                                      point_m=None if held else sensed_point_m(obs))
        if self._per_segment and human is not None:
            # Every segment toward its sensed points; (16) at each segment in contact.
            points, segments = self._segment_points(obs)
            if points is not None:
                human = dataclasses.replace(human, points_m=points, point_segments=segments)
                contact = None
        result = self.qp.solve(
            np.asarray(obs["q_rad"], dtype=float), np.asarray(obs["q_dot_rad_s"], dtype=float),
            np.asarray(obs["task_target_m"], dtype=float),
            np.asarray(obs["task_target_vel_m_s"], dtype=float),
            np.asarray(obs["task_target_acc_m_s2"], dtype=float),
            human=human, contact=contact, tau_policy=tau_policy,
        )
        tau = np.clip(result.tau_nm, self.action_space.low, self.action_space.high)
        obs, reward, terminated, truncated, info = self.env.step(tau.astype(np.float32))
        self._time_s += self.qp.params.delta_t_s
        self._obs = obs
        correction = float(np.linalg.norm(tau - tau_policy))
        limit = result.kinetic_energy_limit_j
        info.update(
            shield_active=correction > self.active_tolerance_nm,
            shield_correction_nm=correction,
            shield_qp_status=result.status,
            shield_active_constraints=tuple(result.active_constraints),
            kinetic_energy_limit_j=float(limit) if limit is not None else math.nan,
            shield_kinetic_energy_j=float(result.kinetic_energy_j),
            shield_kinetic_energy_limit_ratio=float(result.kinetic_energy_limit_ratio),
            sensing_held=held,
        )
        return obs, reward, terminated, truncated, info

    def _segment_points(self, obs: dict[str, np.ndarray]
                        ) -> tuple[np.ndarray | None, tuple[str, ...]]:
        """The valid, finite rows of the observation's ``segment_human_points_m``,
        extrapolated to the end of the step, and the segment of each (None: none)."""
        points = obs.get("segment_human_points_m")
        valid = obs.get("segment_human_points_valid")
        if points is None or valid is None or not self.sensed_segments:
            return None, ()
        points = np.asarray(points, dtype=float)
        mask = (np.asarray(valid) > 0.5) & np.isfinite(points).all(axis=-1)
        rows, cols = np.nonzero(mask)
        if rows.size == 0:
            return None, ()
        segments = tuple(self.sensed_segments[r] for r in rows.tolist())
        age = obs.get("segment_human_points_age_s")
        age_s = float(age[0]) if age is not None and np.isfinite(age[0]) else 0.0
        # Where they will be at the end of the step (control.human_points).
        predicted = self.tracker.predict(points[rows, cols], segments, self._time_s, age_s,
                                         self.qp.params.delta_t_s)
        return predicted, segments
