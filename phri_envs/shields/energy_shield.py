"""EnergyShield: the LWR4 energy paper's constraints around any torque policy.

Each step the shield solves the energy paper's QP with the policy's torque as the target:
the admissible torque closest to the policy's, by default in the metric of the robot's
inertia, min (tau - tau_policy)^T M^-1 (tau - tau_policy) (Gauss's principle of least
constraint; ``EnergyQPParams.shield_metric="torque"`` gives the plain
min ||tau - tau_policy||^2, which corrects mostly the light wrist joints: see
``phri_envs.control.energy_qp``), plus eps ||tau||^2, under the dynamics (13), the joint
limits (14), the kinetic-energy limit toward the human (15) with the distance-dependent
bound (9)-(10) and, in contact, the potential-energy limit (16). The distance, direction
and nearest point of the human come from the observation (the env's sensing pipeline, or
the oracle if the env was made so: ``human_distance_m``, ``human_direction``,
``human_point_m`` with ``human_point_valid``): with a sensed point, the kinetic energy (7)
is that of the tool point nearest the person, along the distance vector (eq. 2); without
one, the flange's along ``human_direction``. Contact is what the sensing says: a distance below
``contact_distance_m``. The shield never sees the simulator's ground truth.
On an infeasible problem or a solver failure it brakes within the torque limits.

Info keys added every step: ``shield_active`` (the torque was changed by more than
``active_tolerance_nm``), ``shield_correction_nm`` (||tau - tau_policy||),
``shield_qp_status`` ("optimal", "infeasible_braking", "solver_error_braking"; "none" in
``reset``'s info, which carries every one of these keys),
``shield_active_constraints`` (names), ``kinetic_energy_limit_j`` (eqs. 9-10 at the sensed
distance, nan with nobody sensed), ``shield_kinetic_energy_j`` (eq. 7 as the
controller computes it from its model and the sensed direction) and ``sensing_held`` (the
distance reading was not finite, a dropped frame, and the last finite one was used: a NaN
must not read as "nobody sensed").
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gymnasium as gym
import numpy as np

from phri_envs.control.energy_qp import (
    CONTACT_DISTANCE_M,
    EnergyQP,
    EnergyQPParams,
    kinetic_energy_limit_j,
    sensed_human,
    sensed_point_m,
)

__all__ = ["CONTACT_DISTANCE_M", "EnergyShield"]


class EnergyShield(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Wrap an LWR4 env (``phri_envs/LWR4Energy-v0``) with the energy constraints.

    Args:
        env: the LWR4 env.
        params: QP parameters (the paper's defaults; ``delta_t_s`` follows the env).
        contact_distance_m: sensed distance counted as contact (constraint 16).
        active_tolerance_nm: correction above which ``shield_active`` is set.
    """

    def __init__(self, env: gym.Env, params: EnergyQPParams | None = None,
                 contact_distance_m: float = CONTACT_DISTANCE_M,
                 active_tolerance_nm: float = 1e-3) -> None:
        gym.utils.RecordConstructorArgs.__init__(
            self, params=params, contact_distance_m=contact_distance_m,
            active_tolerance_nm=active_tolerance_nm,
        )
        gym.Wrapper.__init__(self, env)
        spec = getattr(env.unwrapped, "robot_spec", None)
        if spec is None:
            raise ValueError("env: EnergyShield needs a phri_envs robot env "
                             "(phri_envs/LWR4Energy-v0)")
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

    def reset(self, **kwargs: Any) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        self._last_sensing = (0.0, np.zeros(3))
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
        result = self.qp.solve(
            np.asarray(obs["q_rad"], dtype=float), np.asarray(obs["q_dot_rad_s"], dtype=float),
            np.asarray(obs["task_target_m"], dtype=float),
            np.asarray(obs["task_target_vel_m_s"], dtype=float),
            np.asarray(obs["task_target_acc_m_s2"], dtype=float),
            human=human, contact=contact, tau_policy=tau_policy,
        )
        tau = np.clip(result.tau_nm, self.action_space.low, self.action_space.high)
        obs, reward, terminated, truncated, info = self.env.step(tau.astype(np.float32))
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
            sensing_held=held,
        )
        return obs, reward, terminated, truncated, info
