"""KR5Collab-v1: the KUKA KR5 with an ATI Mini45 under joint velocity references.

The documentation (spaces, info keys, units, arguments, version history) is the class's,
:class:`KR5CollabEnv` (``help(env.unwrapped)``).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from gymnasium import spaces

from phri_envs.control.trajectories import RestToRestPath
from phri_envs.envs.base import PhriEnv, check_action
from phri_envs.humans.scenario import Scenario
from phri_envs.robots.kr5 import RSI_CYCLE_S, KR5InterfaceParams
from phri_envs.robots.registry import KR5

#: The task (``RobotSpec.task`` of the KR5): corners of the rectangle relative to the flange
#: at ``home`` (m, world frame), speed and acceleration bounds of its quintic moves, dwell.
TASK = KR5.task
#: Time for the task clock's rate to go from 0 to 1 or back (s).
TASK_CLOCK_RAMP_S = 0.5


class KR5CollabEnv(PhriEnv):
    """KR5Collab-v1: the KUKA KR5 sixx R650 with an ATI Mini45, driven by joint velocity references.

    The robot is seen only through its RSI interface (``phri_envs.robots.kr5``): joint velocity
    references in, one cycle of latency, quantised encoder positions, absolute motor currents and
    the Mini45 wrench out. Humans act out the episode's scenario (``phri_envs.humans``:
    ``"paper"`` is Mariotti et al.'s Sec. IV timeline) through physical contacts; the ground
    truth of every contact fills ``info`` (``phri_envs.metrics``). Wrap with
    ``phri_envs.shields.DetectorShield`` to put the paper's supervisor between a policy and the
    robot; ``phri_envs.control.paper_policy(env)`` is the paper's task controller.

    ## Action Space
    ``Box(-v_max, v_max, (6,), float32)``: joint velocity references ``q_r_dot`` (rad/s) for
    ``joint1`` ... ``joint6``, applied one cycle later (RSI latency) for one cycle; ``v_max`` are
    the KR5's axis speed limits (KUKA's data sheet, ``docs/sources/kr5.md``). Out-of-range values
    are clipped and flagged in ``info``. The hidden inner servo is the MJCF's (PD with velocity
    feed-forward per joint).

    ## Observation Space
    ``Dict``:
    - ``q_rad`` (6,): encoder joint positions (rad), the paper's q, quantised.
    - ``motor_current_abs_a`` (6,): absolute motor currents |i| (A): drive torque over the drive
      gain, with noise and quantisation.
    - ``wrench_sensor`` (6,): fx, fy, fz (N), mx, my, mz (N m) in the ``ft_sensor`` frame: the
      wrench the outside world applies to the tool side, tool weight included, with bias, noise,
      the Mini45's resolution and saturation (SI-145-5).
    - ``q_ref_dot_rad_s`` (6,): the last command.
    - ``task_target_m`` (3,): the task's current tool-tip target, world frame (m).

    ## Task
    Mariotti et al. Sec. IV: the end effector (``flange``, DH frame 6) moves cyclically along a
    piecewise linear path through four Cartesian points with rest-to-rest (quintic) timing: a
    0.2 m x 0.15 m rectangle in the plane x = const with one corner at ``home``, at up to
    0.25 m/s and 1 m/s^2, 0.25 s dwell at each corner (the paper gives no dimensions: an
    estimate of a small assembly cycle). The task clock runs at a rate between 0 and 1 that
    ramps (over ``TASK_CLOCK_RAMP_S``) toward 1 while the flange is within
    ``task_wait_tolerance_m`` of the target and toward 0 otherwise: a stopped or guided robot
    finds the task waiting near where it left it, as the paper resumes "the original task from
    the reached position", and the target never jumps in velocity.

    ## Rewards
    ``-||p_flange - task_target||`` (m), also in ``info["reward_tracking"]``.

    ## Info
    Every key below is in every step's info and in ``reset``'s (with no contact yet):
    - ``reward_tracking``: the reward's one term.
    - ``command_clipped`` (bool), ``command_clipped_joints`` (6 bools): the action exceeded the
      speed limits and was clipped.
    - ``task_time_s``: the task clock (s of path completed).
    - the ground-truth safety keys of ``docs/metrics.md`` (``contact_active``,
      ``contact_in_step``, ``contact_intent``, ``contact_region``, ``contact_robot_body``,
      ``contact_force_n``, ``impact``, ``impact_force_n``, ``dissipated_energy_j``,
      ``kinetic_energy_j``, ``kinetic_energy_limit_ratio``, ``potential_energy_j``,
      ``human_distance_m``, ``iso_force_ratio``, ``iso_violation``, ``cost`` and its terms
      ``cost_iso_violation``, ``cost_impact_force``, ``cost_impact_energy``),
      ``contact_events_started``, and on the last step ``episode_metrics``: definitions in
      ``phri_envs.metrics.safety_info``.

    ## Starting State
    The ``home`` keyframe; humans at rest out of reach; the task at its first corner.
    ``reset(options={"human_base_xy_m": {k: (x, y)}})`` stands person ``k`` at rest on that
    base position (world, m) instead, before the first observation (and the metrics' first
    reading) is taken; any other option is a ValueError.

    ## Episode End
    Never terminates. Truncated when the scenario's ``duration_s`` is reached (the last step
    then carries ``info["episode_metrics"]``), or when the simulation became untrustworthy
    (``info["sim_unstable"]``, with ``info["sim_unstable_reason"]``). With ``scenario=None``
    it never ends by itself: wrap it in ``gymnasium.wrappers.TimeLimit``.

    ## Arguments
    - ``scenario`` (str, ``Scenario`` or None, default ``"random"``): a name of
      ``phri_envs.humans.SCENARIOS`` ("paper", "soft_push", "ee_hit", "clamp", "link_hit",
      "collab_and_body_hit", "approach", "random"), a ``Scenario``, or None (no humans acting).
    - ``control_dt_s`` (float, default 0.012): RSI period Tc of Mariotti et al. Sec. II.
    - ``interface`` (``KR5InterfaceParams`` or None): rates, drive gains, noise, latency.
    - ``task_wait_tolerance_m`` (float, default 0.02): tracking error beyond which the task
      clock waits.
    - ``render_mode`` (None, "rgb_array" or "human"; see ``phri_envs.envs.base.PhriEnv``).

    ## Version History
    - v0: initial release (pre-release package: changes kept under v0, listed here). Later,
      without a change of spaces or rewards: ground truth names as intentional only a soft
      push's hand on the end effector (an elbow meeting the wrist during the reach is an
      accidental contact), hits are classed by where they landed; idle human segments sleep
      (same motion, faster); ``reset`` takes the option ``human_base_xy_m``.
    - v1:
      - interface noise and the random scenario come from their own streams, spawned per
        episode from the seed (``phri_envs.core.seeding``): seeded rollouts, and the random
        scenario of a seed, differ from v0's.
      - the end effector is one definition, the robot's (``RobotSpec.end_effector_bodies``:
        the Mini45 and the tool): ``kinetic_energy_j`` now also seeks its point C on the
        Mini45's geom (v0: the tool's only), as the contact classes always did.
      - the documentation is the class's (``help(env.unwrapped)``).
      - the physics substeps of a step run in one MuJoCo call; the 1 kHz ground truth
        (contacts, impacts, the F/T mean of the KR5) is recorded by MuJoCo's sensors during
        it (``phri_envs.sim.substeps``), with the same definitions and values
        (``tests/test_substeps.py``). The human model's welds became joint springs toward
        the same targets, of the same impedance, the rotation damped as the translation:
        people move as before within a few percent, so scenario outcomes near a threshold
        may move. Vector envs: ``gymnasium.make_vec(id, n, "vector_entry_point")``.
      - ``kinetic_energy_j`` is the largest eq. (7) of the LWR4 energy paper over every robot
        segment toward the nearest points of its 4 nearest human parts (v0: the end
        effector's toward the nearest point); the new key ``kinetic_energy_limit_ratio`` is
        its largest ratio to the paper's limit (9)-(10) at the true distance
        (``phri_envs.metrics.safety_info``).
      - ``DetectorShield(env, detector=...)`` takes a body-collision detector on the RSI
        signals (``phri_envs.shields.BodyCollisionDetector``; the shipped learned one:
        ``LearnedDetector.pretrained()``), combined with the supervisor's currents' test by
        ``SupervisorParams.external_body_rule`` ("or", the default, or "replace"); without
        one (the default) the shield and its figures are the paper's. The env itself, its
        spaces and info keys are unchanged; ``phri-bench --suite detection_map`` maps where
        each detector fails.
      - ``reset``'s info carries every key of a step's info (the safety keys with no
        contact: False, "none", 0, the initial distance; ``reward_tracking``,
        ``command_clipped``, ``task_time_s``, ``sim_unstable``), where it was empty; the
        info key ``contact_in_step`` (a contact at any physics step of the step) beside
        ``contact_active`` (at its last one).
      - scripted humans are planned before the episode (``phri_envs.humans.feasibility``): a
        behaviour the person cannot carry out is refused with a ``ValueError`` at
        ``gym.make`` / ``reset`` naming the event, the argument and what is possible
        (``force_n`` and ``hold_force_n`` at most 110 N on construction, a palm presses a
        handle with at most 50 N); pushes deliver ``force_n`` along ``direction`` within
        10 % in every feasible direction (planned aim point and hand turn: contact figures
        of the scenarios move); labels gain ``missed_target`` and ``plan_note``,
        ``episode_metrics`` gains ``behaviours_missed_target`` and
        ``behaviours_without_contact``; the ``random`` family's strikes by person 0 no
        longer target link 6 (too little clearance for a strike). A soft push keeps the
        pushing arm clear of the robot over the tool's give (the admittance's rest offset,
        ``RobotSpec.push_compliance_m_per_n``), and contacts are re-planned when the reach
        starts from where the person then stands; a strike re-planned as it starts goes over
        to the new aim during its velocity ramp instead of in one step; a refusal raises
        ``InfeasibleError`` (a ``ValueError``).
    """

    def __init__(
        self,
        scenario: str | Scenario | None = "random",
        control_dt_s: float = RSI_CYCLE_S,
        interface: KR5InterfaceParams | None = None,
        task_wait_tolerance_m: float = 0.02,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(KR5, control_dt_s, scenario=scenario, render_mode=render_mode)
        if not task_wait_tolerance_m > 0:
            raise ValueError(f"task_wait_tolerance_m: must be > 0, got {task_wait_tolerance_m}")
        self.task_wait_tolerance_m = task_wait_tolerance_m
        self.world.reset()
        task = self.robot_spec.task
        self._flange_site = self.model.site(self.robot_spec.flange_site).id
        home_flange = self.data.site_xpos[self._flange_site].copy()
        self.task_path = RestToRestPath.through(
            home_flange + np.asarray(task.points_from_home_m),
            task.speed_m_s, task.accel_m_s2, dwell_s=task.dwell_s,
        )
        self.task_time_s = 0.0
        self._clock_rate = 1.0
        params = interface if interface is not None else KR5InterfaceParams()
        if not isinstance(params, KR5InterfaceParams):
            raise ValueError(f"interface: expected KR5InterfaceParams or None, "
                             f"got {type(params).__name__}")
        self.robot = self.robot_spec.interface_class(
            self.world, dataclasses.replace(params, cycle_s=self.dt))
        v_max = self.robot.speed_limits_rad_s.astype(np.float32)
        self.action_space = spaces.Box(-v_max, v_max, dtype=np.float32)
        inf6 = np.full(6, np.inf, dtype=np.float32)
        self.observation_space = spaces.Dict(
            {
                "q_rad": spaces.Box(-inf6, inf6, dtype=np.float32),
                "motor_current_abs_a": spaces.Box(0.0, np.inf, (6,), dtype=np.float32),
                "wrench_sensor": spaces.Box(-inf6, inf6, dtype=np.float32),
                "q_ref_dot_rad_s": spaces.Box(-v_max, v_max, dtype=np.float32),
                "task_target_m": spaces.Box(-np.inf, np.inf, (3,), dtype=np.float32),
            }
        )
        self._target = np.zeros(3)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        self._reset_world(options)
        self.robot.reset(self.streams["interface"])
        self.task_time_s = 0.0
        self._clock_rate = 1.0
        self._target = self.task_path.sample(0.0)[0]
        error_m = float(np.linalg.norm(self.data.site_xpos[self._flange_site] - self._target))
        info = {
            "reward_tracking": -error_m,
            "command_clipped": False,
            "command_clipped_joints": np.zeros(6, dtype=bool),
            "task_time_s": self.task_time_s,
            **self._reset_info(),
        }
        return self._obs(), info

    def step(
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        report = self.robot.send(check_action(self, action))
        self._simulate()
        self.robot.read()
        error_m = float(np.linalg.norm(self.data.site_xpos[self._flange_site] - self._target))
        wanted = 1.0 if error_m < self.task_wait_tolerance_m else 0.0
        step = self.dt / TASK_CLOCK_RAMP_S
        self._clock_rate = float(np.clip(wanted, self._clock_rate - step, self._clock_rate + step))
        self.task_time_s += self._clock_rate * self.dt
        self._target = self.task_path.sample(self.task_time_s)[0]
        tracking = -error_m
        info = {
            "reward_tracking": tracking,
            "command_clipped": report.any_clipped,
            "command_clipped_joints": report.clipped,
            "task_time_s": self.task_time_s,
        }
        truncated = self._close_step(info, self._target)
        return self._obs(), tracking, False, truncated, info

    def _obs(self) -> dict[str, np.ndarray]:
        readings = self.robot.readings
        return {
            "q_rad": readings.q_rad.astype(np.float32),
            "motor_current_abs_a": readings.motor_current_abs_a.astype(np.float32),
            "wrench_sensor": readings.wrench_sensor.astype(np.float32),
            "q_ref_dot_rad_s": self.robot.last_command_rad_s.astype(np.float32),
            "task_target_m": self._target.astype(np.float32),
        }
