"""Shared rig of the humans/ tests: a world, a scenario runner, a robot held or moved.

The rig drives the robot itself, at the robots' control periods (KR5 12 ms, LWR4 15 ms):
the KR5 through its joint velocity references (both inner servo actuators of a joint take
the reference, as the RSI emulation writes them; zeros hold the pose), the LWR4 through
joint torques (gravity compensation from the Pinocchio model plus a soft joint PD that holds
the pose). Contact forces are measured here, independently of ``phri_envs.humans``, with
``mujoco.mj_contactForce`` over the contacts between a person's collision geoms and the
robot's, at every physics step.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np
import pytest

from phri_envs.humans import Scenario, ScenarioRunner
from phri_envs.humans.behaviours import Behaviour
from phri_envs.robots.model import RobotModel
from phri_envs.robots.registry import make_world
from phri_envs.sim.limb_springs import SpringFrame

CONTROL_DT_S = {"kr5": 0.012, "lwr4": 0.015}
"""Control periods: KR5 RSI (Mariotti et al. Sec. II), LWR4 FRI (the energy paper Sec. 4)."""

LWR4_HOLD_KP_NM_PER_RAD = 100.0
LWR4_HOLD_KD_NMS_PER_RAD = 2.0
"""Joint PD of the LWR4 test hold (on top of gravity compensation); stable at 15 ms."""

RobotCommand = Callable[["Rig", float], np.ndarray]
"""``(rig, t_s) -> command``: KR5 joint velocities (rad/s) or LWR4 extra torques (N m)."""


@dataclass
class Sample:
    """One physics step of the measurement."""

    t_s: float
    force_on_robot_n: dict[int, np.ndarray]
    active: dict[int, bool]
    bodies: dict[int, set[str]]
    hand_vel_m_s: dict[int, np.ndarray]
    hand_pos_m: dict[int, np.ndarray] = field(default_factory=dict)


@dataclass
class Rig:
    """World + runner + robot driver + independent contact measurement."""

    robot: str
    events: Sequence[Behaviour]
    duration_s: float | None = None
    command: RobotCommand | None = None
    hand: str = "right"
    lwr4_kp_nm_per_rad: float = LWR4_HOLD_KP_NM_PER_RAD
    lwr4_kd_nms_per_rad: float = LWR4_HOLD_KD_NMS_PER_RAD
    lwr4_hold_hz: float | None = None
    measure_substeps: bool = True
    """Measure (and let the runner observe contacts) at every physics step; False: at the
    control step's last one only (cheaper, for the long force grids)."""
    """If set, the LWR4 is held by a computed-torque PD of this natural frequency (damping
    ratio 0.7, joint space: M(q) (w^2 e - 1.4 w q_dot) + g(q)) instead of the joint PD: a
    stiffer hold that stays stable at the 15 ms control period."""
    samples: list[Sample] = field(default_factory=list)
    base_log: list[tuple[float, dict[int, np.ndarray]]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.world = make_world(self.robot)
        self.world.reset()
        self.model, self.data = self.world.model, self.world.data
        end = max((e.nominal_end_s for e in self.events), default=0.0) + 1.0
        self.scenario = Scenario(
            events=list(self.events), duration_s=self.duration_s or end, name="test"
        )
        self.runner = ScenarioRunner(self.scenario, robot=self.robot)
        self.runner.reset(self.model, self.data, np.random.default_rng(0))
        self.dt_s = CONTROL_DT_S[self.robot]
        self.n_sub = round(self.dt_s / self.world.timestep_s)
        self.q0 = self.world.q_rad
        self.pin = RobotModel.for_robot(self.robot)
        m = self.model
        names = [m.geom(i).name for i in range(m.ngeom)]
        self.robot_geom = np.zeros(m.ngeom, dtype=bool)
        self.robot_geom[self.world.robot_geom_ids] = True
        self.human_of_geom = np.full(m.ngeom, -1)
        for i, name in enumerate(names):
            if name.startswith("human") and m.geom_contype[i] != 0:
                self.human_of_geom[i] = int(name[5 : name.index("/")])
        self.humans = sorted({int(k) for k in self.human_of_geom if k >= 0})
        self.hand_frame = {
            k: SpringFrame.of(m, m.body(f"human{k}/hand_{self.hand}").id) for k in self.humans
        }
        self.base_mocap = {k: int(m.body(f"human{k}/base").mocapid[0]) for k in self.humans}
        if self.robot == "kr5":
            self.servo_ids = [m.actuator(f"actuator{i + 1}").id for i in range(6)]
            self.damping_ids = [
                m.actuator(f"damping{i + 1}").id
                for i in range(6)
                if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"damping{i + 1}") >= 0
            ]
        self._wrench = np.zeros(6)

    # -- driving -------------------------------------------------------------------------------

    def _robot_control(self) -> None:
        t = float(self.data.time)
        extra = self.command(self, t) if self.command is not None else None
        if self.robot == "kr5":
            qdot = np.zeros(6) if extra is None else np.asarray(extra)
            self.data.ctrl[:] = 0.0
            self.data.ctrl[self.servo_ids] = qdot
            if self.damping_ids:
                self.data.ctrl[self.damping_ids] = qdot
            return
        q, v = self.world.q_rad, self.world.q_dot_rad_s
        if self.lwr4_hold_hz is not None:
            w = 2.0 * np.pi * self.lwr4_hold_hz
            tau = self.pin.gravity(q) + self.pin.mass_matrix(q) @ (
                w * w * (self.q0 - q) - 1.4 * w * v)
        else:
            tau = self.pin.gravity(q) + self.lwr4_kp_nm_per_rad * (self.q0 - q)
            tau -= self.lwr4_kd_nms_per_rad * v
        if extra is not None:
            tau = tau + np.asarray(extra)
        self.data.ctrl[:] = tau

    def _measure(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        force = {k: np.zeros(3) for k in self.humans}
        active = dict.fromkeys(self.humans, False)
        bodies: dict[int, set[str]] = {k: set() for k in self.humans}
        for i in range(data.ncon):
            contact = data.contact[i]
            g1, g2 = int(contact.geom1), int(contact.geom2)
            if self.robot_geom[g1] and self.human_of_geom[g2] >= 0:
                k, robot_geom, sign = int(self.human_of_geom[g2]), g1, -1.0
            elif self.robot_geom[g2] and self.human_of_geom[g1] >= 0:
                k, robot_geom, sign = int(self.human_of_geom[g1]), g2, 1.0
            else:
                continue
            mujoco.mj_contactForce(model, data, i, self._wrench)
            # The contact force acts on geom2 along frame^T f; the robot is geom2 when
            # sign = +1, else it gets the reaction.
            f_on_geom2 = contact.frame.reshape(3, 3).T @ self._wrench[:3]
            force[k] += sign * f_on_geom2
            active[k] = True
            bodies[k].add(model.body(int(model.geom_bodyid[robot_geom])).name)
        hand_vel = {k: f.world_velocity(data.qvel) for k, f in self.hand_frame.items()}
        hand_pos = {k: f.world_position(data.qpos) for k, f in self.hand_frame.items()}
        self.samples.append(Sample(float(data.time), force, active, bodies, hand_vel, hand_pos))
        self.runner.after_substep(model, data)

    def run(self, until_s: float | None = None) -> Rig:
        """Run control steps up to ``until_s`` (the scenario's end by default)."""
        end = self.scenario.duration_s if until_s is None else until_s
        while self.data.time < end - 1e-9:
            self.runner.before_step(self.model, self.data, float(self.data.time), self.dt_s)
            self._robot_control()
            if self.measure_substeps:
                self.world.step(self.n_sub, after_substep=self._measure)
            else:
                self.world.step(self.n_sub)
                self._measure(self.model, self.data)
            self.base_log.append(
                (
                    float(self.data.time),
                    {k: self.data.mocap_pos[i].copy() for k, i in self.base_mocap.items()},
                )
            )
        return self

    # -- measurements --------------------------------------------------------------------------

    def times(self) -> np.ndarray:
        return np.array([s.t_s for s in self.samples])

    def forces(self, human: int) -> np.ndarray:
        return np.array([s.force_on_robot_n[human] for s in self.samples])

    def active(self, human: int) -> np.ndarray:
        return np.array([s.active[human] for s in self.samples])

    def first_contact(self, human: int) -> int:
        """Index of the first sample with a contact of ``human`` (AssertionError if none)."""
        on = np.flatnonzero(self.active(human))
        assert on.size > 0, f"human {human} never touched the robot"
        return int(on[0])

    def distance_m(self, human: int) -> float:
        """Smallest robot-human geom distance of one person now (mj_geomDistance)."""
        fromto = np.zeros(6)
        best = 10.0
        for g_r in self.world.robot_geom_ids:
            for g_h in np.flatnonzero(self.human_of_geom == human):
                best = min(
                    best,
                    mujoco.mj_geomDistance(self.model, self.data, int(g_r), int(g_h), best, fromto),
                )
        return float(best)


def kr5_tool_velocity(rig: Rig, velocity_m_s: np.ndarray, frame: str = "tool_handle") -> np.ndarray:
    """KR5 joint velocities that move ``frame`` at ``velocity_m_s`` (pseudo-inverse)."""
    J = rig.pin.frame_jacobian(rig.world.q_rad, frame)[:3]
    return np.linalg.pinv(J) @ np.asarray(velocity_m_s)


def test_rig_measures_the_same_force_as_the_persons_own_view() -> None:
    """The rig's independent contact measurement and the person's view of it
    (``RobotView.contacts``) agree on a palm pressed against the KR5's tool handle."""
    from phri_envs.humans import HumanHandles
    from phri_envs.humans.robot_view import RobotView

    rig = Rig("kr5", [], duration_s=1.0)
    model, data = rig.model, rig.data
    h = HumanHandles.from_model(model, 0)
    handle = data.site("tool_handle").xpos.copy()
    normal = np.array([-1.0, 0.0, 0.0])
    quat = h.palm_facing_quat("right", normal, h.rest_base_yaw_rad)
    touch = handle - normal * (0.0175 + h.arms["right"].palm_depth_m)
    h.segment_frame["hand_right"].set_pose(data, touch - normal * 0.001, quat)
    data.mocap_pos[h.segment_mocap["hand_right"]] = touch + normal * 0.04  # 12 N of pull
    data.mocap_quat[h.segment_mocap["hand_right"]] = quat
    rig.world.prepare_physics()  # the hand's springs follow its target
    for _ in range(400):
        mujoco.mj_step(model, data)
    rig._measure(model, data)
    is_human = np.zeros(model.ngeom, dtype=bool)
    is_human[h.geom_ids] = True
    view = RobotView(model).contacts(data, is_human, h.hand_geom)
    measured = rig.samples[-1].force_on_robot_n[0]
    assert view.active and view.hand_active["right"] and view.bodies == {"tool"}
    np.testing.assert_allclose(view.force_on_robot_n, measured, atol=1e-9)
    # Pushed along -x by its limb spring (12 N nominal: 300 N/m, 4 cm), at rest: the push is
    # the spring's force, K_limb (target - COM), the robot's servo having yielded 2 mm.
    spring_n = h.welds["hand_right"].stiffness_n_per_m * (
        data.mocap_pos[h.segment_mocap["hand_right"]] - h.segment_pos(data, "hand_right"))
    assert measured[0] == pytest.approx(spring_n[0], rel=0.02)
    assert measured[0] == pytest.approx(-12.0, rel=0.1)
