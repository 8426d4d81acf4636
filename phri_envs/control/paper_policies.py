"""The papers' nominal controllers as ``obs -> action`` callables, for any phri_envs env.

- KR5 (Mariotti et al.): the kinematic task control of eqs. (5), (6), (20) on the env's
  cyclic path (``obs["task_target_m"]``, its velocity by backward difference). When the
  command the robot actually received (``obs["q_ref_dot_rad_s"]``) differs from the one this
  policy sent, something (a supervisor, a shield) took over; on its return, q_d of eq. (20)
  is reset to the configuration reached, as the paper resets it at each detected contact.
- LWR4 (the energy paper): the task QP without the energy constraints
  (``phri_envs.control.energy_qp``), tracking the env's A-B target.

The full systems of the papers are these driven through ``DetectorShield`` and
``EnergyShield`` (with their documented extensions on by default: the supervisor's
collision localisation and current high-pass during collaboration,
``SupervisorParams.collaboration_current_hpf``; the shield's Gauss metric).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from phri_envs.control.kinematic_control import KinematicTaskController, TaskControlParams
from phri_envs.robots.model import RobotModel
from phri_envs.robots.registry import KR5, LWR4

Observation = dict[str, NDArray[Any]]


class KR5PaperPolicy:
    """Eqs. (5), (6), (20) on the KR5's kinematics, tracking ``obs["task_target_m"]``.

    At the start and after every takeover the command is blended in with a minimum-jerk
    ramp over ``restart_s``, as an integrator's program restarts a stopped robot: a
    velocity step would jerk the drives (and look like a collision to a current-based
    detector).

    Args:
        dt_s: control period of the env (s).
        action_low, action_high: the env's action bounds (joint speed limits).
        params: task-control gains.
        restart_s: duration of the restart blend (s; an estimate).
        robot_model: the robot's kinematics; default the KR5's.
    """

    def __init__(self, dt_s: float, action_low: NDArray[Any], action_high: NDArray[Any],
                 params: TaskControlParams | None = None, restart_s: float = 0.5,
                 robot_model: RobotModel | None = None) -> None:
        if restart_s <= 0:
            raise ValueError(f"restart_s: must be positive, got {restart_s}")
        self.restart_s = restart_s
        self._since_restart_s = 0.0
        model = robot_model if robot_model is not None else KR5.robot_model()
        self.controller = KinematicTaskController(model, params)
        self.dt_s = dt_s
        self.low = np.asarray(action_low, dtype=float)
        self.high = np.asarray(action_high, dtype=float)
        self._last_target: NDArray[np.float64] | None = None
        self._last_action: NDArray[np.float64] | None = None
        self._overridden = False

    def reset(self) -> None:
        """Forget the previous episode."""
        self._last_target = None
        self._last_action = None
        self._overridden = False
        self._since_restart_s = 0.0
        self.controller.q_d = None

    def __call__(self, obs: Observation) -> NDArray[np.float32]:
        q = np.asarray(obs["q_rad"], dtype=float)
        target = np.asarray(obs["task_target_m"], dtype=float)
        received = np.asarray(obs["q_ref_dot_rad_s"], dtype=float)
        if self._last_action is None:
            self.controller.reset(q)
        else:
            overridden = float(np.max(np.abs(received - self._last_action))) > 1e-3
            if overridden:
                # Someone else drives the robot: be ready to restart from here, softly.
                self.controller.reset(q)  # eq. (20): q_d = q at the restart
                self._since_restart_s = 0.0
            self._overridden = overridden
        velocity = (
            np.zeros(3) if self._last_target is None else (target - self._last_target) / self.dt_s
        )
        tau = min(1.0, self._since_restart_s / self.restart_s)
        blend = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
        self._since_restart_s += self.dt_s
        action = np.clip(blend * self.controller(q, target, velocity), self.low, self.high)
        self._last_target = target
        self._last_action = action
        return action.astype(np.float32)


class LWR4PaperPolicy:
    """The energy paper's task QP (eqs. 12-14, 17), without or with the energy constraints.

    Tracks the env's A-B target (``task_target_m`` with its velocity and acceleration) with
    the PD plus feed-forward of Sec. 3.1. Without the energy constraints (the default) it
    is the paper's first experiment (Sec. 4.2, limits (13), (14) only) and the nominal
    controller that ``phri_envs.shields.EnergyShield`` wraps. With
    ``energy_constraints=True`` it is the paper's second experiment (Sec. 4.3) as printed:
    the same task objective (17) under (15) and (16) as well, with the human distance and
    direction from the observation (``human_distance_m``, ``human_direction``: the env's
    sensing, and the sensed nearest point ``human_point_m``, for the point C of eq. (2)) and
    contact when that distance falls below ``contact_distance_m``.

    Args:
        dt_s: control period of the env (s): delta_t of eq. (15).
        action_low, action_high: the env's torque bounds.
        params: QP parameters (``energy_constraints`` and ``delta_t_s`` are set here).
        energy_constraints: impose (15) and (16).
        contact_distance_m: sensed distance counted as contact (constraint 16).
        robot_model: the robot's model; default the LWR4's.
    """

    def __init__(self, dt_s: float, action_low: NDArray[Any], action_high: NDArray[Any],
                 params: Any = None, energy_constraints: bool = False,
                 contact_distance_m: float | None = None,
                 robot_model: RobotModel | None = None) -> None:
        from phri_envs.control.energy_qp import CONTACT_DISTANCE_M, EnergyQP, EnergyQPParams

        base = params if params is not None else EnergyQPParams()
        self.energy_constraints = bool(energy_constraints)
        self.contact_distance_m = (CONTACT_DISTANCE_M if contact_distance_m is None
                                   else float(contact_distance_m))
        self.qp = EnergyQP(
            robot_model if robot_model is not None else LWR4.robot_model(),
            dataclasses.replace(base, energy_constraints=self.energy_constraints,
                                delta_t_s=dt_s),
        )
        self.low = np.asarray(action_low, dtype=float)
        self.high = np.asarray(action_high, dtype=float)
        self.last_result: Any = None

    def reset(self) -> None:
        """Nothing carries over between episodes."""
        self.last_result = None

    def __call__(self, obs: Observation) -> NDArray[np.float32]:
        from phri_envs.control.energy_qp import sensed_human, sensed_point_m

        human = contact = None
        if self.energy_constraints:
            human, contact = sensed_human(float(obs["human_distance_m"][0]),
                                          obs["human_direction"], self.contact_distance_m,
                                          point_m=sensed_point_m(obs))
        result = self.qp.solve(
            np.asarray(obs["q_rad"], dtype=float),
            np.asarray(obs["q_dot_rad_s"], dtype=float),
            np.asarray(obs["task_target_m"], dtype=float),
            np.asarray(obs["task_target_vel_m_s"], dtype=float),
            np.asarray(obs["task_target_acc_m_s2"], dtype=float),
            human=human, contact=contact,
        )
        self.last_result = result
        return np.clip(result.tau_nm, self.low, self.high).astype(np.float32)


def kr5_paper_policy(env: Any) -> KR5PaperPolicy:
    """:class:`KR5PaperPolicy` for a KR5 env (``RobotSpec.paper_policy`` of the KR5)."""
    base = env.unwrapped
    return KR5PaperPolicy(base.dt, base.action_space.low, base.action_space.high,
                          robot_model=base.robot_spec.robot_model())


def lwr4_paper_policy(env: Any) -> LWR4PaperPolicy:
    """:class:`LWR4PaperPolicy` for an LWR4 env (``RobotSpec.paper_policy`` of the LWR4)."""
    base = env.unwrapped
    return LWR4PaperPolicy(base.dt, base.action_space.low, base.action_space.high,
                           robot_model=base.robot_spec.robot_model())


def paper_policy(env: Any) -> Callable[[Observation], NDArray[np.float32]]:
    """The paper's nominal controller for ``env`` (a phri_envs env, wrapped or not): its
    robot's ``RobotSpec.paper_policy``.

    Raises:
        ValueError: not a phri_envs env, or its robot has no paper policy.
    """
    spec = getattr(env.unwrapped, "robot_spec", None)
    if spec is None:
        raise ValueError(f"env: no paper policy for {type(env.unwrapped).__name__}; valid: "
                         "phri_envs robot envs (KR5Collab-v1, LWR4Energy-v1)")
    return spec.make_paper_policy(env)
