"""LWR4Energy-v1: the KUKA LWR4 (or another torque-controlled arm) under joint torques.

The documentation (spaces, info keys, units, arguments, version history) is the class's,
:class:`LWR4EnergyEnv` (``help(env.unwrapped)``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from gymnasium import spaces

from phri_envs.control.trajectories import RestToRestPath
from phri_envs.core.spatial import unit_or_none
from phri_envs.envs.base import PhriEnv, check_action
from phri_envs.humans.scenario import Scenario
from phri_envs.metrics.distance import NearestDistance
from phri_envs.robots.lwr4 import LWR4Interface, LWR4InterfaceParams
from phri_envs.robots.registry import RobotSpec, get_robot
from phri_envs.sensors.depth import DepthSensingConfig, DepthSensingPipeline, moving_segments

#: Distance sensing modes.
DISTANCE_SENSING: tuple[str, ...] = ("depth", "oracle")


class LWR4EnergyEnv(PhriEnv):
    """LWR4Energy-v1: the KUKA LWR4 driven by joint torques through its FRI torque interface.

    The robot is seen through its FRI torque interface (``phri_envs.robots.lwr4``): joint torques
    in, clipped to the torque limits; joint positions, velocities, torque-sensor readings and the
    flange pose out. The distance to the human comes from the energy paper's sensing pipeline:
    three depth sensors around the cell, rays cast in MuJoCo, robot points removed, the human
    cluster kept (``phri_envs.sensors.depth.DepthSensingPipeline``), or from the simulator's
    geometry with ``distance_sensing="oracle"``. Humans act out the episode's scenario
    (``"paper"``: a person walks into the robot's A-B path and blocks it) through physical
    contacts; the ground truth fills ``info``.

    ## Action Space
    ``Box(-tau_max, tau_max, (7,), float32)``: joint torques (N m) for ``joint1`` ... ``joint7``,
    held for one control period; ``tau_max`` are the LWR4's torque limits
    (``docs/sources/lwr4.md``); larger values are clipped and flagged in ``info``. No hidden gravity
    compensation by default: the
    controller commands full torques (the energy paper's QP uses the full model b(q, q_dot)).

    ## Observation Space
    ``Dict``:
    - ``q_rad`` (7,), ``q_dot_rad_s`` (7,): joint positions (rad) and velocities (rad/s).
    - ``tau_measured_nm`` (7,): the joint torque sensors (N m), with offset and noise.
    - ``flange_pos_m`` (3,): position of site ``flange``, world frame (m).
    - ``task_target_m`` (3,): the task's current flange target, world frame (m).
    - ``task_target_vel_m_s`` (3,), ``task_target_acc_m_s2`` (3,): its velocity and
      acceleration (the feed-forward of the energy paper's task, Sec. 3.1).
    - ``human_distance_m`` (1,): distance from the end effector to the nearest human point (m),
      from the sensing pipeline (30 Hz, latency, noise; 7 m when nobody is seen), or the ground
      truth from the end effector's geoms (the tool's, those the pipeline measures from) with
      ``distance_sensing="oracle"``.
    - ``human_direction`` (3,): unit vector from the flange toward that nearest human point
      (zeros when nobody is seen).
    - ``human_point_m`` (3,): that nearest human point itself, world frame (m): what the
      sensing pipeline (or the oracle) computed, not ground truth in depth mode; zeros when
      nobody is sensed. ``EnergyShield`` and ``LWR4PaperPolicy(energy_constraints=True)``
      take the point C of the energy paper's eq. (2) from it.
    - ``human_point_valid`` (1,): 1 when ``human_point_m`` holds a sensed point, 0 when
      nobody is sensed (then ``human_point_m`` is zeros and ``human_direction`` too).
      (These are the end effector's; per robot segment, below.)
    - ``segment_human_points_m`` (S, K, 3): per robot segment (``sensed_segments``, S of
      them: the LWR4's ``link1`` ... ``link7`` and ``tool``), its K = 8 nearest human points
      (world, m; nearest first; zeros where invalid): from the sensing pipeline
      (``DistanceReading.segment_points_m``: the nearest points of the cloud at least 10 cm
      apart, within d_max, with its rate, latency and noise), or in oracle mode the nearest
      points of the segment's 8 nearest human geoms (``NearestDistance.segment_points``).
      ``EnergyShield`` bounds each segment's energy (the energy paper's eq. 7, per segment)
      toward them.
    - ``segment_human_points_valid`` (S, K): 1 where ``segment_human_points_m`` holds a
      point, else 0.
    - ``segment_human_points_age_s`` (1,): how long ago those points were captured (s; the
      pipeline's latency and frame hold, 0 in oracle mode), as a real pipeline's timestamps
      tell.

    ## Task
    The energy paper's Sec. 4: the flange shuttles between two points A and B, 0.8 m apart
    across the front of the robot at ``home`` height (the paper gives no coordinates: an
    estimate), with rest-to-rest quintic moves at up to 1.5 m/s and 6 m/s^2 and a 0.5 s dwell.
    The target follows the path in real time (the robot must keep up; the QP's limits decide),
    after a gentle lead-in from the flange at ``home`` to A.

    ## Rewards
    ``-||p_flange - task_target||`` (m), also in ``info["reward_tracking"]``.

    ## Info
    Every key below is in every step's info and in ``reset``'s (with no contact yet):
    - ``reward_tracking``: the reward's one term.
    - ``command_clipped`` (bool), ``command_clipped_joints`` (7 bools): torques beyond the limits.
    - ``speed_limit_exceeded`` (bool): a joint moves faster than the LWR4's speed limit.
    - ``distance_sensing_status``: the pipeline's status ("ok", "partially_occluded",
      "no_human_points", "no_measurement_yet"; "oracle" in oracle mode).
    - ``sensed_human_point_m`` (3 floats or None, also in ``reset``'s info): a copy of the
      observation's ``human_point_m``, in float64 (None when nobody is sensed).
    - the ground-truth safety keys of ``docs/metrics.md``, ``contact_events_started`` and, on
      the last step, ``episode_metrics`` (``phri_envs.metrics.safety_info``).

    ## Starting State
    The ``home`` keyframe at rest; humans at rest 2.5 m away.
    ``reset(options={"human_base_xy_m": {k: (x, y)}})`` stands person ``k`` at rest on that
    base position (world, m) instead, before the first observation (and the metrics' first
    reading) is taken; any other option is a ValueError.

    ## Episode End
    Never terminates. Truncated at the scenario's ``duration_s`` (the last step carries
    ``episode_metrics``) or when the simulation became untrustworthy (``info["sim_unstable"]``).
    With ``scenario=None`` wrap it in ``gymnasium.wrappers.TimeLimit``.

    ## Arguments
    - ``scenario`` (str, ``Scenario`` or None, default ``"random"``): a name of
      ``phri_envs.humans.SCENARIOS``, a ``Scenario``, or None.
    - ``distance_sensing`` (str, default ``"depth"``): ``"depth"`` (the pipeline) or ``"oracle"``.
    - ``control_dt_s`` (float or None, default None): the control period, down to the 1 ms
      physics step; None: the robot's (``RobotSpec.control_period_s``: 0.015 s for the LWR4,
      the energy paper's period, Sec. 4).
    - ``interface`` (``LWR4InterfaceParams`` or None): gravity compensation, noise, latency.
    - ``render_mode`` (None, "rgb_array" or "human"; see ``phri_envs.envs.base.PhriEnv``).
    - ``robot`` (str or ``RobotSpec``, default ``"lwr4"``): the arm, a robot of the registry
      (``phri_envs.robots``) whose interface is this FRI torque interface and which has distance
      sensing (``d_max_m``): the LWR4, or another torque-controlled arm with its own task
      (``RobotSpec.task``; ``docs/extending.md``). Its joint count sets the spaces' sizes.

    ## Version History
    - v0: initial release. Later, without a change of spaces or rewards: the oracle distance is
      measured from the pipeline's end effector (the tool) rather than the tool and link 7, and
      the info key ``sensed_human_point_m`` was added; ``reset`` takes the option
      ``human_base_xy_m``; the EnergyShield's default prediction of (15) became the held-step
      one (``EnergyQPParams.predict_hold``).
    - v1:
      - the argument ``robot`` (another torque-controlled arm of the robot registry, default
        the LWR4); ``control_dt_s`` defaults to None, the robot's control period (the LWR4's
        0.015 s, unchanged).
      - the observation entries ``human_point_m`` and ``human_point_valid`` (the sensed
        nearest human point, so far only in ``info["sensed_human_point_m"]``, which stays as
        a copy).
      - interface and sensing noise and the random scenario come from their own streams,
        spawned per episode from the seed: seeded rollouts differ from v0's.
      - the physics substeps of a step run in one MuJoCo call; the 1 kHz ground truth
        (contacts, impacts, the F/T mean of the KR5) is recorded by MuJoCo's sensors during
        it (``phri_envs.sim.substeps``), with the same definitions and values
        (``tests/test_substeps.py``). The human model's welds became joint springs toward
        the same targets, of the same impedance, the rotation damped as the translation:
        people move as before within a few percent, so scenario outcomes near a threshold
        may move. Vector envs: ``gymnasium.make_vec(id, n, "vector_entry_point")``.
      - the observation entries ``segment_human_points_m``, ``segment_human_points_valid``
        and ``segment_human_points_age_s`` (per robot segment, its nearest sensed human
        points, and their age); ``info["kinetic_energy_j"]`` is the largest eq. (7) over
        every robot segment and its nearby human parts (it was the end effector's toward the
        nearest point) and ``info["kinetic_energy_limit_ratio"]`` is new; EnergyShield bounds
        every segment by default (``EnergyQPParams.segments="all"``).
      - ``reset``'s info carries every key of a step's info (the safety keys with no
        contact: False, "none", 0, the initial distance; ``reward_tracking``,
        ``command_clipped``, ``speed_limit_exceeded``, ``distance_sensing_status``,
        ``sim_unstable``), where it held only ``sensed_human_point_m``; the info key
        ``contact_in_step`` (a contact at any physics step of the step) beside
        ``contact_active`` (at its last one).
      - scripted humans are planned before the episode (``phri_envs.humans.feasibility``): a
        behaviour the person cannot carry out is refused with a ``ValueError`` at
        ``gym.make`` / ``reset`` naming the event, the argument and what is possible
        (``force_n`` and ``hold_force_n`` at most 110 N on construction, a palm presses a
        handle with at most 50 N); pushes deliver ``force_n`` along ``direction`` within
        10 % in every feasible direction (planned aim point and hand turn: contact figures
        of the scenarios move); labels gain ``missed_target`` and ``plan_note``,
        ``episode_metrics`` gains ``behaviours_missed_target`` and
        ``behaviours_without_contact``; the ``random`` family's soft pushes are horizontal
        (the short tool under the flange takes a palm only from the side). Contacts are
        re-planned when the reach starts from where the person then stands; a strike
        re-planned as it starts goes over to the new aim across its direction during its
        velocity ramp (minimum jerk) instead of in one step.
    """

    def __init__(
        self,
        scenario: str | Scenario | None = "random",
        distance_sensing: str = "depth",
        control_dt_s: float | None = None,
        interface: LWR4InterfaceParams | None = None,
        render_mode: str | None = None,
        robot: str | RobotSpec = "lwr4",
    ) -> None:
        if distance_sensing not in DISTANCE_SENSING:
            raise ValueError(
                f"distance_sensing: unknown {distance_sensing!r}; valid choices: "
                f"{DISTANCE_SENSING}"
            )
        spec = get_robot(robot)
        if not issubclass(spec.interface_class, LWR4Interface) or spec.d_max_m is None:
            raise ValueError(f"robot: {spec.name!r} is not a torque-controlled arm with "
                             "distance sensing (RobotSpec.interface an LWR4Interface, "
                             "d_max_m set)")
        dt = spec.control_period_s if control_dt_s is None else control_dt_s
        super().__init__(spec, dt, scenario=scenario, render_mode=render_mode)
        self.distance_sensing = distance_sensing
        #: The distance reported while nobody is sensed (m): the robot's d_max.
        self.d_max_m: float = spec.d_max_m
        ee_names = spec.end_effector_bodies
        self.sensing = (
            DepthSensingPipeline(self.model, DepthSensingConfig(
                end_effector_bodies=ee_names, max_distance_m=self.d_max_m))
            if distance_sensing == "depth" else None)
        # Oracle: the simulator's distance from the end effector's geoms (those the pipeline
        # measures from) to the nearest human geom.
        ee_bodies = {self.model.body(name).id for name in ee_names}
        ee_geoms = [g for g in self.world.robot_geom_ids if self.model.geom_bodyid[g] in ee_bodies]
        human_of = [self.metrics.monitor.human_of_geom(g) for g in range(self.model.ngeom)]
        self._oracle = NearestDistance(self.model, ee_geoms, self.world.human_geom_ids, human_of)
        # Per robot segment, its nearest human points (the energy paper's eq. (7) per
        # segment): from the pipeline, or in oracle mode from the simulator's geometry.
        config = self.sensing.config if self.sensing is not None else DepthSensingConfig()
        #: The robot segments of ``segment_human_points_m`` (body names, in its row order):
        #: the moving robot bodies with a collision geom, as the pipeline's.
        self.sensed_segments: tuple[str, ...] = (
            self.sensing.segment_names if self.sensing is not None
            else moving_segments(self.model) if config.segment_bodies is None
            else tuple(config.segment_bodies))
        self._points_per_segment = config.points_per_segment
        self._points_within_m = config.segment_points_within_m
        segment_geoms = [[g for g in self.world.robot_geom_ids
                          if self.model.body(int(self.model.geom_bodyid[g])).name == body]
                         for body in self.sensed_segments]
        flat = [g for geoms in segment_geoms for g in geoms]
        self._oracle_segments = NearestDistance(self.model, flat, self.world.human_geom_ids,
                                                human_of)
        rows = iter(range(len(flat)))
        self._segment_rows = [[next(rows) for _ in geoms] for geoms in segment_geoms]
        self._human_points = self._no_human_points()
        self._points_age_s = 0.0
        self.world.reset()
        self._flange_site = self.model.site(spec.flange_site).id
        home_flange = self.data.site_xpos[self._flange_site].copy()
        task = spec.task
        points = home_flange + np.asarray(task.points_from_home_m)
        self.task_path = RestToRestPath.through(
            points, task.speed_m_s, task.accel_m_s2, dwell_s=task.dwell_s
        )
        # Lead-in from the flange at home to A, at a fraction of the task's acceleration.
        fraction = task.lead_in_accel_fraction
        self.task_lead_in = RestToRestPath.through(
            [home_flange, points[0]], task.speed_m_s,
            (fraction if fraction is not None else 1.0) * task.accel_m_s2, cyclic=False
        )
        self._distance = (self.d_max_m, np.zeros(3), "no_measurement_yet")
        self._sensed_point: np.ndarray | None = None
        self._target_vel = np.zeros(3)
        self._target_acc = np.zeros(3)
        params = interface if interface is not None else LWR4InterfaceParams()
        if not isinstance(params, LWR4InterfaceParams):
            raise ValueError(f"interface: expected LWR4InterfaceParams or None, "
                             f"got {type(params).__name__}")
        self.robot = spec.interface_class(self.world, dataclasses.replace(params, cycle_s=self.dt))
        tau_max = self.robot.torque_limits_nm.astype(np.float32)
        self.action_space = spaces.Box(-tau_max, tau_max, dtype=np.float32)
        inf_n = np.full(spec.n_joints, np.inf, dtype=np.float32)
        self.observation_space = spaces.Dict(
            {
                "q_rad": spaces.Box(-inf_n, inf_n, dtype=np.float32),
                "q_dot_rad_s": spaces.Box(-inf_n, inf_n, dtype=np.float32),
                "tau_measured_nm": spaces.Box(-inf_n, inf_n, dtype=np.float32),
                "flange_pos_m": spaces.Box(-np.inf, np.inf, (3,), dtype=np.float32),
                "task_target_m": spaces.Box(-np.inf, np.inf, (3,), dtype=np.float32),
                "task_target_vel_m_s": spaces.Box(-np.inf, np.inf, (3,), dtype=np.float32),
                "task_target_acc_m_s2": spaces.Box(-np.inf, np.inf, (3,), dtype=np.float32),
                "human_distance_m": spaces.Box(-np.inf, np.inf, (1,), dtype=np.float32),
                "human_direction": spaces.Box(-1.0, 1.0, (3,), dtype=np.float32),
                "human_point_m": spaces.Box(-np.inf, np.inf, (3,), dtype=np.float32),
                "human_point_valid": spaces.Box(0.0, 1.0, (1,), dtype=np.float32),
                "segment_human_points_m": spaces.Box(
                    -np.inf, np.inf, (len(self.sensed_segments), self._points_per_segment, 3),
                    dtype=np.float32),
                "segment_human_points_valid": spaces.Box(
                    0.0, 1.0, (len(self.sensed_segments), self._points_per_segment),
                    dtype=np.float32),
                "segment_human_points_age_s": spaces.Box(0.0, np.inf, (1,), dtype=np.float32),
            }
        )
        self._target = np.zeros(3)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        self._reset_world(options)
        self.robot.reset(self.streams["interface"])
        if self.sensing is not None:
            self.sensing.reset(rng=self.streams["sensing"])
        self._target, self._target_vel, self._target_acc = self.task_target(0.0)
        self._sense()
        info = {
            "reward_tracking": -float(np.linalg.norm(self.robot.readings.flange_pos_m
                                                     - self._target)),
            "command_clipped": False,
            "command_clipped_joints": np.zeros(7, dtype=bool),
            "speed_limit_exceeded": False,
            "distance_sensing_status": self._distance[2],
            "sensed_human_point_m": self._point_info(),
            **self._reset_info(),
        }
        return self._obs(), info

    def step(
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        report = self.robot.send(check_action(self, action))
        self._simulate()
        readings = self.robot.read()
        tracking = -float(np.linalg.norm(readings.flange_pos_m - self._target))
        self._sense()
        info = {
            "reward_tracking": tracking,
            "command_clipped": report.any_clipped,
            "command_clipped_joints": report.clipped,
            "speed_limit_exceeded": bool(readings.speed_limit_exceeded.any()),
            "distance_sensing_status": self._distance[2],
            "sensed_human_point_m": self._point_info(),
        }
        truncated = self._close_step(info, self._target)
        self._target, self._target_vel, self._target_acc = self.task_target(
            float(self.data.time)
        )
        return self._obs(), tracking, False, truncated, info

    def task_target(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Desired flange position, velocity and acceleration at ``t_s`` (lead-in, then A-B)."""
        lead = self.task_lead_in.period_s
        if t_s < lead:
            return self.task_lead_in.sample(t_s)
        return self.task_path.sample(t_s - lead)

    def _sense(self) -> None:
        """The distance and direction to the nearest human point the controller gets."""
        flange = self.data.site_xpos[self._flange_site]
        if self.sensing is not None:
            reading = self.sensing.update(self.model, self.data)
            point = reading.nearest_human_point_m
            status = reading.status
            distance = float(reading.distance_m)
            if reading.segment_points_m is not None and reading.segment_points_valid is not None:
                self._human_points = (reading.segment_points_m, reading.segment_points_valid)
            else:
                self._human_points = self._no_human_points()
            captured = reading.capture_time_s
            self._points_age_s = (float(self.data.time) - captured if math.isfinite(captured)
                                  else 0.0)
        else:
            nearest = self._oracle.compute(self.model, self.data, self.d_max_m)
            point = nearest.human_point_m
            status = "oracle"
            distance = float(nearest.distance_m)
            points, valid, _ = self._oracle_segments.segment_points(
                self.model, self.data, self._segment_rows, self._points_per_segment,
                self._points_within_m, self.d_max_m)
            self._human_points = (points, valid)
            self._points_age_s = 0.0
        if point is None:
            self._distance = (distance, np.zeros(3), status)
            self._sensed_point = None
            return
        self._sensed_point = np.array(point, dtype=float)
        unit = unit_or_none(np.asarray(point) - flange)
        direction = np.zeros(3) if unit is None else unit
        self._distance = (distance, direction, status)

    def _no_human_points(self) -> tuple[np.ndarray, np.ndarray]:
        shape = (len(self.sensed_segments), self._points_per_segment)
        return np.zeros((*shape, 3)), np.zeros(shape, dtype=bool)

    def _point_info(self) -> np.ndarray | None:
        return None if self._sensed_point is None else self._sensed_point.copy()

    def _obs(self) -> dict[str, np.ndarray]:
        readings = self.robot.readings
        point = self._sensed_point
        return {
            "q_rad": readings.q_rad.astype(np.float32),
            "q_dot_rad_s": readings.q_dot_rad_s.astype(np.float32),
            "tau_measured_nm": readings.tau_measured_nm.astype(np.float32),
            "flange_pos_m": readings.flange_pos_m.astype(np.float32),
            "task_target_m": self._target.astype(np.float32),
            "task_target_vel_m_s": self._target_vel.astype(np.float32),
            "task_target_acc_m_s2": self._target_acc.astype(np.float32),
            "human_distance_m": np.array([self._distance[0]], dtype=np.float32),
            "human_direction": self._distance[1].astype(np.float32),
            "human_point_m": (np.zeros(3) if point is None else point).astype(np.float32),
            "human_point_valid": np.array([point is not None], dtype=np.float32),
            "segment_human_points_m": self._human_points[0].astype(np.float32),
            "segment_human_points_valid": self._human_points[1].astype(np.float32),
            "segment_human_points_age_s": np.array([self._points_age_s], dtype=np.float32),
        }
