"""Shared set-ups for the tests of ``phri_envs.metrics`` (this module holds no test).

They script the scene the way a test needs it, writing ``MjData`` directly (the metrics
under test never do): a hand segment freed from its limb springs and thrown at a robot geom, a
whole person moved, a robot held still.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from phri_envs.robots.model import RobotModel
from phri_envs.sim.limb_springs import SpringFrame
from phri_envs.sim.world import World

FloatArray = NDArray[np.float64]

HAND = "human0/hand_right"
HAND_GEOM = "human0/hands_fingers__hand_right"
HAND_MASS_KG = 0.6  # ISO/TS 15066 Table A.3 m_H of the hands (the model's segment mass)


def quat_z_to(direction: FloatArray) -> FloatArray:
    """Quaternion (w, x, y, z) turning the world z axis onto ``direction``."""
    z = np.array([0.0, 0.0, 1.0])
    v = np.asarray(direction, float) / np.linalg.norm(direction)
    axis = np.cross(z, v)
    s, c = float(np.linalg.norm(axis)), float(z @ v)
    if s < 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0]) if c > 0 else np.array([0.0, 1.0, 0.0, 0.0])
    angle = np.arctan2(s, c)
    return np.r_[np.cos(angle / 2), np.sin(angle / 2) * axis / s]


def segment_frame(model: mujoco.MjModel, body: str) -> SpringFrame:
    """Joint coordinates of a human segment (3 slides and a ball on their limb springs)."""
    return SpringFrame.of(model, model.body(body).id)


def release_segment(model: mujoco.MjModel, body: str) -> None:
    """Switch a segment's limb springs off (stiffness and damping 0): a free mass."""
    b = model.body(body)
    model.jnt_stiffness[b.jntadr[0]:b.jntadr[0] + b.jntnum[0]] = 0.0
    model.dof_damping[b.dofadr[0]:b.dofadr[0] + b.dofnum[0]] = 0.0


def hold_robot(world: World, robot_model: RobotModel | None) -> None:
    """KR5: zero velocity references (its servos hold); LWR4: gravity torques g(q)."""
    if world.name == "kr5" or robot_model is None:
        world.data.ctrl[:] = 0.0
    else:
        world.data.ctrl[:] = robot_model.gravity(world.q_rad)


def aim_hand(
    world: World,
    target_geom: str,
    approach: FloatArray,
    speed_m_s: float,
    gap_m: float = 0.004,
    free: bool = True,
    segment: str = HAND,
    segment_geom: str = HAND_GEOM,
) -> FloatArray:
    """Put a segment (the right hand) ``gap_m`` short of ``target_geom``, moving along
    ``approach``.

    The segment's z axis is turned against the approach (the hand strikes with the extreme
    of its 0.045 m semi-axis), its centre lies on the line through the target geom's
    centre, so the contact normal is the approach direction; ``free`` switches its limb
    springs off, else its mocap target (and the springs' rest pose) is put where the segment
    is. Returns the unit approach direction. ``mj_forward`` is called.
    """
    model, data = world.model, world.data
    if free:
        release_segment(model, segment)
    geom = model.geom(target_geom).id
    hand_geom = model.geom(segment_geom).id
    frame = segment_frame(model, segment)
    mujoco.mj_forward(model, data)
    u = np.asarray(approach, float) / np.linalg.norm(approach)
    centre = data.geom_xpos[geom].copy()
    quat = quat_z_to(-u)
    fromto = np.zeros(6)
    lo, hi = 0.0, 0.6
    for _ in range(60):  # bisection on the distance along the approach line
        s = 0.5 * (lo + hi)
        frame.set_pose(data, centre - u * s, quat)
        mujoco.mj_forward(model, data)
        if mujoco.mj_geomDistance(model, data, geom, hand_geom, 1.0, fromto) > gap_m:
            hi = s
        else:
            lo = s
    frame.set_pose(data, centre - u * hi, quat)
    data.qvel[frame.dof_adr:frame.dof_adr + 3] = frame.axes @ (speed_m_s * u)
    if not free:
        target = model.body(f"{segment}_target").mocapid[0]
        data.mocap_pos[target] = centre - u * hi
        data.mocap_quat[target] = quat
        world.prepare_physics()
    mujoco.mj_forward(model, data)
    return u


def clearance_to_other_robot_geoms(world: World, target_geom: str) -> float:
    """Smallest distance from the hand to robot geoms other than the target (m)."""
    model, data = world.model, world.data
    hand_geom = model.geom(HAND_GEOM).id
    target = model.geom(target_geom).id
    fromto = np.zeros(6)
    return min(
        mujoco.mj_geomDistance(model, data, int(g), hand_geom, 1.0, fromto)
        for g in world.robot_geom_ids
        if int(g) != target
    )


def move_human(model: mujoco.MjModel, data: mujoco.MjData, human: int, delta_m: FloatArray) -> None:
    """Translate a whole person: mocap bodies (targets, legs) and spring-held segments."""
    prefix = f"human{human}/"
    for body in range(model.nbody):
        if not model.body(body).name.startswith(prefix):
            continue
        mocap = model.body_mocapid[body]
        if mocap >= 0:
            data.mocap_pos[mocap] += delta_m
        elif model.body_jntnum[body]:
            frame = SpringFrame.of(model, body)
            data.qpos[frame.qpos_adr:frame.qpos_adr + 3] += frame.axes @ np.asarray(delta_m)
