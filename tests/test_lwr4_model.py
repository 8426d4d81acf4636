"""The KUKA LWR4 model (assets/kuka_lwr4) against docs/sources/lwr4.md, its README and Pinocchio."""

from __future__ import annotations

import shutil
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

ASSET_DIR = Path(__file__).resolve().parents[1] / "phri_envs" / "assets" / "kuka_lwr4"
ROBOT_FILE = ASSET_DIR / "lwr4.xml"
SCENE_FILE = ASSET_DIR / "scene.xml"
HUMAN_FILE = ASSET_DIR.parent / "human" / "human.xml"

N_JOINTS = 7
JOINTS = tuple(f"joint{i}" for i in range(1, N_JOINTS + 1))
LINKS = tuple(f"link{i}" for i in range(1, N_JOINTS + 1))

# docs/sources/lwr4.md: public kuka_lwr URDF/xacro description.
BASE_TO_A2_M, A2_TO_A4_M, A4_TO_A6_M, A6_TO_FLANGE_M = 0.3105, 0.40, 0.39, 0.078
RANGE_DEG = (170, 120, 170, 120, 170, 120, 170)
MAX_SPEED_DEG_S = (110, 110, 128, 128, 204, 184, 184)
MAX_TORQUE_NM = (176, 176, 100, 100, 100, 38, 38)
# Joint axes at q = 0 in the public kuka_lwr description (README.md, "Axes").
AXES_AT_ZERO = ((0, 0, 1), (0, -1, 0), (0, 0, 1), (0, 1, 0), (0, 0, 1), (0, -1, 0), (0, 0, 1))

# docs/sources/lwr4.md: C. Gaz et al. 2016, masses (kg) and COMs (m) in their standard-DH link
# frames.
LINK_MASSES_KG = (4.1948, 4.2997, 3.6585, 2.3847, 1.7036, 0.4001, 0.6501)
LINK_COMS_DH_M = (
    (-0.0216, 0.01, -0.0377),
    (0.0003, -0.0041, 0.0824),
    (0.0003, 0.1137, -0.0001),
    (-0.0015, 0.0, 0.1486),
    (-0.0004, -0.0554, -0.0101),
    (0.0021, 0.0586, -0.0448),
    (-0.0005, 0.0015, 0.0716),
)
# Standard DH (alpha_i, d_i) of those frames, a_i = 0, theta_i = q_i (README.md, "Mass
# properties"): frames 1, 2 at the shoulder, 3, 4 at the elbow, 5, 6, 7 at the wrist centre.
GAZ_DH = (
    (np.pi / 2, BASE_TO_A2_M),
    (-np.pi / 2, 0.0),
    (-np.pi / 2, A2_TO_A4_M),
    (np.pi / 2, 0.0),
    (np.pi / 2, A4_TO_A6_M),
    (-np.pi / 2, 0.0),
    (0.0, 0.0),
)
# README.md, "Mass properties": the uniform solids whose inertia each link gets (estimates).
EQUIVALENT_SOLIDS = {
    "link1": ("cylinder", 0.07, 0.2005),
    "link2": ("cylinder", 0.07, 0.2),
    "link3": ("cylinder", 0.065, 0.2),
    "link4": ("cylinder", 0.065, 0.2),
    "link5": ("cylinder", 0.06, 0.19),
    "link6": ("sphere", 0.065, 0.0),
    "link7": ("cylinder", 0.04, 0.025),
    "tool": ("cylinder", 0.025, 0.1),
}
TOOL_MASS_KG = 0.2
TOOL_LENGTH_M = 0.1

N_STATES = 50


# -- Pinocchio against MuJoCo: the one place that calls Pinocchio (later robots/model.py) --


@dataclass(frozen=True)
class RigidBodyQuantities:
    """What Pinocchio and MuJoCo must agree on at one state (q, v)."""

    p_world_flange: FloatArray
    R_world_flange: FloatArray
    mass_matrix: FloatArray
    bias_nm: FloatArray
    damping_nm: FloatArray


@lru_cache(maxsize=1)
def pinocchio_model() -> tuple[pin.Model, pin.Data]:
    """Pinocchio's model of lwr4.xml, parsed from the same file MuJoCo simulates."""
    model = pin.buildModelFromMJCF(str(ROBOT_FILE))
    return model, model.createData()


def pinocchio_quantities(q: FloatArray, v: FloatArray) -> RigidBodyQuantities:
    """Flange pose, M(q) (armature included, symmetrised), b(q, v) and -D v from Pinocchio."""
    model, data = pinocchio_model()
    pin.framesForwardKinematics(model, data, q)
    oMf = data.oMf[model.getFrameId("flange")]
    M = pin.crba(model, data, q)
    return RigidBodyQuantities(
        p_world_flange=np.array(oMf.translation),
        R_world_flange=np.array(oMf.rotation),
        mass_matrix=np.triu(M) + np.triu(M, 1).T,
        bias_nm=np.array(pin.rnea(model, data, q, v, np.zeros(model.nv))),
        damping_nm=-np.asarray(model.damping) * v,
    )


def mujoco_quantities(
    model: mujoco.MjModel, data: mujoco.MjData, q: FloatArray, v: FloatArray
) -> RigidBodyQuantities:
    """The same quantities from MuJoCo."""
    data.qpos[:] = q
    data.qvel[:] = v
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)  # MuJoCo 4: (model, data, dst); MjData.qM is gone
    return RigidBodyQuantities(
        p_world_flange=data.site("flange").xpos.copy(),
        R_world_flange=data.site("flange").xmat.reshape(3, 3).copy(),
        mass_matrix=M,
        bias_nm=data.qfrc_bias.copy(),
        damping_nm=data.qfrc_passive.copy(),
    )


# -- helpers --------------------------------------------------------------------------------


def load(path: Path = ROBOT_FILE) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_path(str(path))
    return model, mujoco.MjData(model)


def random_states(model: mujoco.MjModel, seed: int) -> Iterator[tuple[FloatArray, FloatArray]]:
    """Joint positions within the ranges and velocities within the speed limits."""
    rng = np.random.default_rng(seed)
    v_max = np.deg2rad(MAX_SPEED_DEG_S)
    for _ in range(N_STATES):
        yield rng.uniform(model.jnt_range[:, 0], model.jnt_range[:, 1]), rng.uniform(-v_max, v_max)


def dh_transform(alpha: float, d: float, theta: float) -> FloatArray:
    """Standard DH with a = 0: Rz(theta) Tz(d) Rx(alpha)."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [[ct, -st * ca, st * sa, 0.0], [st, ct * ca, -ct * sa, 0.0], [0.0, sa, ca, d], [0, 0, 0, 1]]
    )


def gaz_link_frames(q: FloatArray) -> list[FloatArray]:
    """Poses in the world of Gaz et al.'s DH link frames 1 ... 7 at q."""
    T, frames = np.eye(4), []
    for (alpha, d), qi in zip(GAZ_DH, q, strict=True):
        T = T @ dh_transform(alpha, d, qi)
        frames.append(T)
    return frames


def equivalent_inertia(shape: str, mass_kg: float, radius_m: float, length_m: float) -> FloatArray:
    """Principal moments (x, y, z) of a uniform solid cylinder (axis z) or sphere."""
    if shape == "sphere":
        return np.full(3, 0.4 * mass_kg * radius_m**2)
    i_xx = mass_kg * (3 * radius_m**2 + length_m**2) / 12
    return np.array([i_xx, i_xx, mass_kg * radius_m**2 / 2])


def joint_torques_measured_nm(data: mujoco.MjData) -> FloatArray:
    """Component of each joint torque sensor along its joint axis (the site z axis)."""
    return np.array([data.sensor(f"{j}_torque").data[2] for j in JOINTS])


@contextmanager
def mujoco_warnings() -> Iterator[list[str]]:
    """Collect MuJoCo's warnings: the user-warning callback and Python warnings."""
    messages: list[str] = []
    previous: Callable[[str], None] | None = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(messages.append)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            yield messages
        messages.extend(str(w.message) for w in caught)
    finally:
        mujoco.set_mju_user_warning(previous)


def raised_warnings(data: mujoco.MjData) -> dict[str, int]:
    return {
        mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(data.warning) if w.number > 0
    }


# -- kinematics -----------------------------------------------------------------------------


def test_joint_origins_at_zero_give_the_reference_link_lengths() -> None:
    model, data = load()
    mujoco.mj_forward(model, data)  # qpos0 = 0: the arm stands straight up
    base = data.body("base").xpos
    anchor = {j: data.joint(j).xanchor for j in JOINTS}
    flange = data.site("flange").xpos
    assert np.linalg.norm(anchor["joint2"] - base) == pytest.approx(BASE_TO_A2_M, abs=1e-9)
    assert np.linalg.norm(anchor["joint4"] - anchor["joint2"]) == pytest.approx(
        A2_TO_A4_M, abs=1e-9
    )
    assert np.linalg.norm(anchor["joint6"] - anchor["joint4"]) == pytest.approx(
        A4_TO_A6_M, abs=1e-9
    )
    assert np.linalg.norm(flange - anchor["joint6"]) == pytest.approx(A6_TO_FLANGE_M, abs=1e-9)
    height = BASE_TO_A2_M + A2_TO_A4_M + A4_TO_A6_M + A6_TO_FLANGE_M
    np.testing.assert_allclose(flange - base, [0.0, 0.0, height], atol=1e-9)
    assert height == pytest.approx(1.1785, abs=1e-12)
    for j in JOINTS:  # a = 0: every joint origin on the vertical through the base
        np.testing.assert_allclose(anchor[j][:2], base[:2], atol=1e-12)


def test_joint_axes_at_zero_follow_the_public_description() -> None:
    model, data = load()
    mujoco.mj_forward(model, data)
    for j, axis in zip(JOINTS, AXES_AT_ZERO, strict=True):
        np.testing.assert_allclose(data.joint(j).xaxis, axis, atol=1e-12, err_msg=j)


def test_flange_frame_is_along_the_last_axis_and_the_tool_tip_beyond_it() -> None:
    model, data = load()
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.site("flange").xmat.reshape(3, 3), np.eye(3), atol=1e-12)
    for q, _ in random_states(model, seed=1):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        R_world_flange = data.site("flange").xmat.reshape(3, 3)
        np.testing.assert_allclose(R_world_flange[:, 2], data.joint("joint7").xaxis, atol=1e-12)
        np.testing.assert_allclose(
            data.site("tool_tip").xpos,
            data.site("flange").xpos + TOOL_LENGTH_M * R_world_flange[:, 2],
            atol=1e-12,
        )


def test_home_is_a_reachable_well_conditioned_pose() -> None:
    model, data = load()
    home = model.key("home")
    assert home.qpos.shape == (N_JOINTS,)
    assert np.all(home.qpos > model.jnt_range[:, 0]) and np.all(home.qpos < model.jnt_range[:, 1])
    mujoco.mj_resetDataKeyframe(model, data, home.id)
    mujoco.mj_forward(model, data)
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jacp, jacr, model.site("flange").id)
    assert np.linalg.svd(np.vstack([jacp, jacr]), compute_uv=False).min() > 0.1
    assert np.all(np.abs(data.qfrc_bias) < 0.5 * np.array(MAX_TORQUE_NM))
    assert data.site("flange").xpos[0] > 0.3  # working in front of the robot, toward +x


# -- mass properties ------------------------------------------------------------------------


def test_link_masses_equal_the_reference() -> None:
    model, _ = load()
    masses = [float(model.body(link).mass[0]) for link in LINKS]
    np.testing.assert_allclose(masses, LINK_MASSES_KG, rtol=0, atol=1e-12)
    assert float(model.body("tool").mass[0]) == pytest.approx(TOOL_MASS_KG)


def test_link_coms_equal_the_reference_in_gaz_dh_frames() -> None:
    """Each COM moves with its link exactly as Gaz et al.'s DH frame does, at every q."""
    model, data = load()
    configurations = [np.zeros(N_JOINTS)] + [q for q, _ in random_states(model, seed=5)]
    for q in configurations:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        for link, T_world_dh, com_dh in zip(LINKS, gaz_link_frames(q), LINK_COMS_DH_M, strict=True):
            expected = T_world_dh[:3, :3] @ np.array(com_dh) + T_world_dh[:3, 3]
            np.testing.assert_allclose(data.body(link).xipos, expected, atol=1e-9, err_msg=link)


def test_inertias_are_the_documented_solids_and_physically_valid() -> None:
    model, _ = load()
    for body, (shape, radius_m, length_m) in EQUIVALENT_SOLIDS.items():
        inertia = model.body(body).inertia
        expected = equivalent_inertia(shape, float(model.body(body).mass[0]), radius_m, length_m)
        np.testing.assert_allclose(inertia, expected, rtol=1e-7, err_msg=body)
        np.testing.assert_allclose(model.body(body).iquat, [1, 0, 0, 0], atol=1e-12)
        assert np.all(inertia > 0), body
        a, b, c = inertia
        assert a + b >= c and b + c >= a and a + c >= b, body


# -- limits, drives, sensors ----------------------------------------------------------------


def test_joint_ranges_speeds_and_torque_limits_equal_the_reference() -> None:
    model, _ = load()
    range_rad = np.deg2rad(RANGE_DEG)
    np.testing.assert_allclose(model.jnt_range, np.c_[-range_rad, range_rad], atol=1e-12)
    assert np.all(model.jnt_limited)
    np.testing.assert_allclose(
        model.numeric("joint_max_speed_rad_s").data, np.deg2rad(MAX_SPEED_DEG_S), atol=1e-12
    )
    tau = np.array(MAX_TORQUE_NM, dtype=float)
    for k, joint in enumerate(JOINTS):
        actuator = model.actuator(f"actuator{k + 1}")
        assert model.joint(actuator.trnid[0]).name == joint
        assert actuator.trntype[0] == mujoco.mjtTrn.mjTRN_JOINT
        assert actuator.gear[0] == 1.0 and actuator.biastype[0] == mujoco.mjtBias.mjBIAS_NONE
        np.testing.assert_allclose(actuator.ctrlrange, [-tau[k], tau[k]])
        np.testing.assert_allclose(actuator.forcerange, [-tau[k], tau[k]])
        np.testing.assert_allclose(model.jnt_actfrcrange[model.joint(joint).id], [-tau[k], tau[k]])
    pin_model, _ = pinocchio_model()
    np.testing.assert_allclose(pin_model.effortLimit, tau)
    np.testing.assert_allclose(pin_model.upperPositionLimit, range_rad, atol=1e-12)


def test_torque_sensors_read_the_applied_torques_at_rest_in_home() -> None:
    model, data = load()
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    data.ctrl[:] = data.qfrc_bias  # gravity compensation (v = 0)
    home_q = data.qpos.copy()
    for _ in range(500):
        mujoco.mj_step(model, data)
        np.testing.assert_allclose(joint_torques_measured_nm(data), data.ctrl, atol=1e-6)
    np.testing.assert_allclose(data.qpos, home_q, atol=1e-9)  # and it is indeed at rest
    assert np.abs(data.ctrl[1]) > 10.0  # a real load on the shoulder, not a trivial zero


def test_torque_sensors_read_the_link_side_torque_in_motion_and_under_a_push() -> None:
    """tau_J = tau_motor - armature q_ddot + passive + joint-constraint torques
    = (M - armature) q_ddot + b(q, v) - J^T F_ext: the torque a strain gauge at the joint
    output measures, external pushes included."""
    model, data = load()
    rng = np.random.default_rng(6)
    tool = model.body("tool").id
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    M = np.zeros((model.nv, model.nv))
    for q, v in random_states(model, seed=7):
        data.qpos[:], data.qvel[:] = q, v
        data.ctrl[:] = rng.uniform(model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1])
        wrench = rng.normal(0.0, 20.0, 6)
        data.xfrc_applied[:] = 0.0
        data.xfrc_applied[tool] = wrench  # force and torque at the tool's COM
        mujoco.mj_forward(model, data)
        measured = joint_torques_measured_nm(data)
        transmitted = (
            data.qfrc_actuator
            + data.qfrc_passive
            + data.qfrc_constraint
            - model.dof_armature * data.qacc
        )
        np.testing.assert_allclose(measured, transmitted, atol=1e-8)
        mujoco.mj_fullM(model, data, M)
        mujoco.mj_jacBodyCom(model, data, jacp, jacr, tool)
        link_side = (
            (M - np.diag(model.dof_armature)) @ data.qacc
            + data.qfrc_bias
            - jacp.T @ wrench[:3]
            - jacr.T @ wrench[3:]
        )
        np.testing.assert_allclose(measured, link_side, atol=1e-8)


# -- Pinocchio ------------------------------------------------------------------------------


def test_pinocchio_agrees_with_mujoco() -> None:
    model, data = load()
    pin_model, _ = pinocchio_model()
    np.testing.assert_allclose(pin_model.armature, model.dof_armature)
    np.testing.assert_allclose(pin_model.damping, model.dof_damping)
    np.testing.assert_allclose(pin_model.friction, model.dof_frictionloss)
    for q, v in random_states(model, seed=3):
        ours, theirs = pinocchio_quantities(q, v), mujoco_quantities(model, data, q, v)
        np.testing.assert_allclose(ours.p_world_flange, theirs.p_world_flange, atol=1e-9)
        np.testing.assert_allclose(ours.R_world_flange, theirs.R_world_flange, atol=1e-9)
        np.testing.assert_allclose(ours.mass_matrix, theirs.mass_matrix, atol=1e-9)
        np.testing.assert_allclose(ours.bias_nm, theirs.bias_nm, atol=1e-9)
        np.testing.assert_allclose(ours.damping_nm, theirs.damping_nm, atol=1e-9)
    assert np.all(model.dof_armature > 0) and np.all(model.dof_damping > 0)


# -- the file as a whole ----------------------------------------------------------------------


def test_robot_compiles_and_runs_two_seconds_of_random_torques_without_warnings() -> None:
    with mujoco_warnings() as messages:
        mujoco.MjSpec.from_file(str(ROBOT_FILE)).compile()
        model, data = load()
    assert messages == []
    assert model.opt.timestep == 0.001
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    rng = np.random.default_rng(8)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    for step in range(2000):
        if step % 15 == 0:  # a new random torque every FRI period
            data.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, data)
    assert raised_warnings(data) == {}
    assert data.time == pytest.approx(2.0)
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    assert np.ptp(data.qpos - model.key("home").qpos) > 0.1  # the torques did move it


def test_every_element_is_named() -> None:
    model, _ = load()
    groups: dict[str, tuple[int, Callable[[int], Any]]] = {
        "body": (model.nbody, model.body),
        "joint": (model.njnt, model.joint),
        "geom": (model.ngeom, model.geom),
        "site": (model.nsite, model.site),
        "actuator": (model.nu, model.actuator),
        "sensor": (model.nsensor, model.sensor),
    }
    for kind, (count, accessor) in groups.items():
        first = 1 if kind == "body" else 0  # body 0 is MuJoCo's world
        names = [accessor(i).name for i in range(first, count)]
        assert all(names), f"unnamed {kind}: {names}"
        assert len(set(names)) == len(names), kind
    assert {f"{j}_torque_site" for j in JOINTS} | {"flange", "tool_tip"} <= {
        model.site(i).name for i in range(model.nsite)
    }
    assert [model.sensor(i).name for i in range(model.nsensor)] == [f"{j}_torque" for j in JOINTS]


def test_collision_geometry_and_bits() -> None:
    model, _ = load()
    bodies_with_collision = set()
    for i in range(model.ngeom):
        geom = model.geom(i)
        if geom.name.endswith("_collision"):
            assert (geom.contype[0], geom.conaffinity[0], geom.group[0]) == (1, 2, 3), geom.name
            bodies_with_collision.add(model.body(geom.bodyid[0]).name)
        else:
            assert geom.name.endswith("_visual"), geom.name
            assert (geom.contype[0], geom.conaffinity[0], geom.group[0]) == (0, 0, 2), geom.name
    assert bodies_with_collision == {"base", *LINKS, "tool"}
    for link in LINKS[:5]:  # the arm's main segments: 0.12 m to 0.14 m across
        radius = model.geom(f"{link}_collision").size[0]
        assert 0.06 <= radius <= 0.07, link


# -- the scene ------------------------------------------------------------------------------

STAND_IN_HUMAN = """<mujoco model="stand_in_human">
  <worldbody>
    <body name="pelvis" pos="0 0 1.0">
      <freejoint name="root"/>
      <geom name="torso__chest" type="capsule" size="0.15 0.3" mass="40"
            contype="2" conaffinity="1"/>
      <body name="hand_right" pos="0.3 -0.2 0.2">
        <joint name="shoulder" type="ball"/>
        <geom name="hands_fingers__hand" type="sphere" size="0.05" mass="0.5"
              contype="2" conaffinity="1"/>
      </body>
    </body>
    <body name="hand_right_target" mocap="true" pos="0.3 -0.2 1.2"/>
  </worldbody>
  <equality>
    <weld name="hand_right_weld" body1="hand_right" body2="hand_right_target"/>
  </equality>
</mujoco>
"""


def scene_with_stand_in_human(root: Path) -> Path:
    """The shipped scene next to a minimal human model (the real one may not exist yet)."""
    (root / "kuka_lwr4").mkdir()
    (root / "human").mkdir()
    for name in ("lwr4.xml", "scene.xml"):
        shutil.copy(ASSET_DIR / name, root / "kuka_lwr4" / name)
    (root / "human" / "human.xml").write_text(STAND_IN_HUMAN)
    return root / "kuka_lwr4" / "scene.xml"


def min_robot_human_distance_m(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    robot_bodies = {model.body(n).id for n in ("base", *LINKS, "tool")}
    robot, human = [], []
    for i in range(model.ngeom):
        if model.geom_contype[i] == 0:
            continue
        if model.geom_bodyid[i] in robot_bodies:
            robot.append(i)
        elif model.geom(i).name.startswith("human"):
            human.append(i)
    assert robot and human
    fromto = np.zeros(6)
    return min(
        mujoco.mj_geomDistance(model, data, r, h, 10.0, fromto) for r in robot for h in human
    )


def check_scene(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Robot names unprefixed, humans prefixed and out of reach, home resets the robot."""
    assert [model.joint(j).name for j in JOINTS] == list(JOINTS)
    assert [model.actuator(f"actuator{k}").trnid[0] for k in range(1, N_JOINTS + 1)] == [
        model.joint(j).id for j in JOINTS
    ]
    assert model.opt.timestep == 0.001
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    q = [data.joint(j).qpos[0] for j in JOINTS]
    np.testing.assert_allclose(q, load()[0].key("home").qpos)
    for k in (0, 1):
        assert any(model.body(i).name.startswith(f"human{k}/") for i in range(model.nbody))
    assert min_robot_human_distance_m(model, data) > 1.0
    for name in ("floor", "table"):
        assert (model.geom(name).contype[0], model.geom(name).conaffinity[0]) == (4, 0)


def test_scene_attaches_humans_out_of_reach_and_resets_to_home(tmp_path: Path) -> None:
    path = scene_with_stand_in_human(tmp_path)
    with mujoco_warnings() as messages:
        model, data = load(path)
    assert messages == []
    check_scene(model, data)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    for k in (0, 1):  # standing 2.5 m from the base axis on the floor, facing the robot
        p_world_human = data.body(f"human{k}/pelvis").xpos
        assert np.linalg.norm(p_world_human[:2]) == pytest.approx(2.5, abs=1e-6)
        assert p_world_human[2] == pytest.approx(1.0 - 0.75, abs=1e-6)
        facing = data.body(f"human{k}/pelvis").xmat.reshape(3, 3)[:, 0]
        assert facing @ (-p_world_human / np.linalg.norm(p_world_human)) > 0.99


@pytest.mark.skipif(not HUMAN_FILE.is_file(), reason="the human model is not written yet")
def test_shipped_scene_with_the_real_human_model() -> None:
    with mujoco_warnings() as messages:
        model, data = load(SCENE_FILE)
    assert messages == []
    check_scene(model, data)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    q_home = np.array([data.joint(j).qpos[0] for j in JOINTS])
    dofs = [model.joint(j).dofadr[0] for j in JOINTS]
    actuators = [model.actuator(f"actuator{k}").id for k in range(1, N_JOINTS + 1)]
    for _ in range(500):  # gravity compensation holds the robot; the humans stay away
        data.ctrl[actuators] = data.qfrc_bias[dofs]
        mujoco.mj_step(model, data)
    np.testing.assert_allclose([data.joint(j).qpos[0] for j in JOINTS], q_home, atol=1e-6)
    assert raised_warnings(data) == {}
    assert min_robot_human_distance_m(model, data) > 1.0
