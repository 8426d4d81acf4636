"""Tests of the human model phri_envs/assets/human/human.xml.

Names, collision bits, ISO/TS 15066 masses and contact parameters, the person's own limb
impedance (joint springs toward the mocap targets), and the contact physics: a segment striking a
fixed rigid wall reaches the ISO two-body peak force v sqrt(m K).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from pathlib import Path

import mujoco
import numpy as np
import pytest

from phri_envs.core.iso_ts15066 import BODY_REGIONS, region_of_geom
from phri_envs.sim.contact_model import CONTACT_SOLIMP, contact_solref
from phri_envs.sim.limb_springs import LimbSprings, SpringFrame

HUMAN_XML = Path(__file__).resolve().parents[1] / "phri_envs" / "assets" / "human" / "human.xml"
TIMESTEP_S = 0.001  # the project's physics rate (1 kHz, every robot file's timestep)

# Free segment -> ISO/TS 15066 region whose Table A.3 effective mass it carries.
SEGMENT_REGIONS = {
    "hand_left": "hands_fingers",
    "hand_right": "hands_fingers",
    "forearm_left": "lower_arms_wrists",
    "forearm_right": "lower_arms_wrists",
    "upper_arm_left": "upper_arms_elbows",
    "upper_arm_right": "upper_arms_elbows",
    "torso": "chest",
    "neck": "neck",
    "head": "skull_forehead",
}
# Person's own endpoint stiffness per segment, N/m (README.md: estimates).
LIMB_STIFFNESS_N_PER_M = {
    "hand_left": 300.0,
    "hand_right": 300.0,
    "forearm_left": 300.0,
    "forearm_right": 300.0,
    "upper_arm_left": 300.0,
    "upper_arm_right": 300.0,
    "torso": 15000.0,
    "neck": 15000.0,
    "head": 15000.0,
}
LIMB_DAMPING_PER_STIFFNESS_S = 0.05  # B = 0.05 s * K (README.md)


@pytest.fixture
def mujoco_warnings() -> Iterator[list[str]]:
    """Collect every MuJoCo warning (compiler and runtime) raised during a test."""
    messages: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(messages.append)
    try:
        yield messages
    finally:
        mujoco.set_mju_user_warning(previous)


def _load_spec() -> mujoco.MjSpec:
    spec = mujoco.MjSpec.from_file(str(HUMAN_XML))
    spec.option.timestep = TIMESTEP_S
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC  # as the robot files set it
    return spec


def _two_human_scene_xml(
    human1_pos: str = "2 0 0", human1_euler: str = "0 0 90", robot_pos: str = "0 -3 1"
) -> str:
    """A scene as the robot scenes build it: a floor, a robot geom, two attached humans."""
    return f"""
    <mujoco model="two_humans">
      <option timestep="{TIMESTEP_S}" cone="elliptic"/>
      <asset><model name="human" file="{HUMAN_XML}"/></asset>
      <worldbody>
        <geom name="floor" type="plane" size="5 5 0.1" contype="4" conaffinity="0"/>
        <body name="link1" pos="{robot_pos}">
          <geom name="link1_box" type="box" size="0.02 0.02 0.02" contype="1" conaffinity="2"/>
        </body>
        <frame name="human0_frame"><attach model="human" prefix="human0/"/></frame>
        <frame name="human1_frame" pos="{human1_pos}" euler="{human1_euler}">
          <attach model="human" prefix="human1/"/>
        </frame>
      </worldbody>
    </mujoco>
    """


def _release(model: mujoco.MjModel, segment: str) -> None:
    """Switch a segment's limb springs off (stiffness and damping 0): a free mass."""
    body = model.body(segment)
    joints = range(body.jntadr[0], body.jntadr[0] + body.jntnum[0])
    model.jnt_stiffness[list(joints)] = 0.0
    model.dof_damping[body.dofadr[0]:body.dofadr[0] + body.dofnum[0]] = 0.0


def _names(model: mujoco.MjModel, count: int, accessor: Callable[[int], object]) -> list[str]:
    return [accessor(i).name for i in range(count)]


def _wall_contacts(
    model: mujoco.MjModel, data: mujoco.MjData, wall_id: int
) -> tuple[float, set[str]]:
    """Summed normal force (mj_contactForce) of the wall's contacts and the geoms touching it."""
    force6 = np.zeros(6)
    total_n = 0.0
    touching: set[str] = set()
    for i in range(data.ncon):
        contact = data.contact[i]
        if wall_id not in (contact.geom1, contact.geom2):
            continue
        mujoco.mj_contactForce(model, data, i, force6)
        total_n += force6[0]
        other = contact.geom2 if contact.geom1 == wall_id else contact.geom1
        touching.add(model.geom(other).name)
    return total_n, touching


def _add_wall(spec: mujoco.MjSpec, pos: list[float], size: list[float]) -> None:
    """A fixed rigid box on the world with the robot's collision bits."""
    spec.worldbody.add_geom(
        name="wall",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=pos,
        size=size,
        contype=1,
        conaffinity=2,
    )


# ----------------------------------------------------------------------------- names


def test_every_geom_name_maps_to_an_iso_region(mujoco_warnings: list[str]) -> None:
    model = mujoco.MjModel.from_xml_path(str(HUMAN_XML))
    names = _names(model, model.ngeom, model.geom)
    assert len(names) == len(set(names))
    regions = {region_of_geom(name) for name in names}
    assert regions <= set(BODY_REGIONS)
    assert regions == set(BODY_REGIONS)  # every ISO region is present on the model
    assert mujoco_warnings == []


def test_every_geom_of_two_attached_humans_maps_to_a_region(
    mujoco_warnings: list[str],
) -> None:
    single = mujoco.MjModel.from_xml_path(str(HUMAN_XML))
    model = mujoco.MjModel.from_xml_string(_two_human_scene_xml())
    names = _names(model, model.ngeom, model.geom)
    for prefix in ("human0/", "human1/"):
        human_names = [name for name in names if name.startswith(prefix)]
        assert len(human_names) == single.ngeom
        for name in human_names:
            assert region_of_geom(name) == region_of_geom(name.removeprefix(prefix))
    for scene_geom in ("floor", "link1_box"):
        with pytest.raises(ValueError):
            region_of_geom(scene_geom)
    assert model.neq == 2 * single.neq
    assert model.nmocap == 2 * single.nmocap
    assert mujoco_warnings == []


def test_every_element_is_named() -> None:
    model = mujoco.MjModel.from_xml_path(str(HUMAN_XML))
    groups = {
        "body": _names(model, model.nbody, model.body)[1:],  # skip the world body
        "joint": _names(model, model.njnt, model.joint),
        "geom": _names(model, model.ngeom, model.geom),
        "site": _names(model, model.nsite, model.site),
        "equality": _names(model, model.neq, model.eq),
    }
    for kind, names in groups.items():
        assert all(names), f"unnamed {kind}"
        assert len(names) == len(set(names)), f"duplicate {kind} names"
    for site in ("hand_left_palm", "hand_right_palm"):
        assert site in groups["site"]


# ---------------------------------------------------------------------- bits and params


def test_collision_and_visual_geom_classes() -> None:
    model = mujoco.MjModel.from_xml_path(str(HUMAN_XML))
    n_collision = 0
    single_point = (mujoco.mjtGeom.mjGEOM_ELLIPSOID, mujoco.mjtGeom.mjGEOM_SPHERE)
    for i in range(model.ngeom):
        geom = model.geom(i)
        if geom.name.endswith("_visual"):
            assert (geom.group[0], geom.contype[0], geom.conaffinity[0]) == (2, 0, 0)
            continue
        n_collision += 1
        # One smooth convex geom per region and segment: one contact point per pair.
        assert int(geom.type[0]) in {int(t) for t in single_point}, geom.name
        assert (geom.group[0], geom.contype[0], geom.conaffinity[0]) == (3, 2, 1)
        assert geom.priority[0] == 1
        region = BODY_REGIONS[region_of_geom(geom.name)]
        expected = contact_solref(region, region.effective_mass_kg)
        np.testing.assert_allclose(geom.solref, expected, rtol=1e-9)
        np.testing.assert_allclose(geom.solimp, CONTACT_SOLIMP, rtol=1e-12)
    assert n_collision >= 20


def test_humans_touch_the_robot_but_not_themselves_each_other_or_the_floor() -> None:
    # human1 stands inside human0 (same place, turned around); the feet rest on the floor;
    # a robot box sits in human0's left hand.
    model = mujoco.MjModel.from_xml_string(
        _two_human_scene_xml("0 0 0", "0 0 180", robot_pos="0.35 0.195 1.10")
    )
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    pairs = {
        tuple(sorted((model.geom(c.geom1).name, model.geom(c.geom2).name)))
        for c in data.contact[: data.ncon]
    }
    assert pairs, "the robot box must touch the hand"
    for pair in pairs:
        assert "link1_box" in pair
        (human_geom,) = set(pair) - {"link1_box"}
        assert human_geom.startswith("human0/hands_fingers__")


# ----------------------------------------------------------------- masses and segments


@pytest.mark.parametrize("segment", list(SEGMENT_REGIONS))
def test_segment_mass_equals_table_a3_effective_mass(segment: str) -> None:
    model = mujoco.MjModel.from_xml_path(str(HUMAN_XML))
    body = model.body(segment)
    assert body.mass[0] == BODY_REGIONS[SEGMENT_REGIONS[segment]].effective_mass_kg
    # Every collision geom of the segment carries a region of that same effective mass.
    for i in range(model.ngeom):
        if model.geom_bodyid[i] == body.id:
            region = region_of_geom(model.geom(i).name)
            assert BODY_REGIONS[region].effective_mass_kg == body.mass[0]


@pytest.mark.parametrize("segment", list(SEGMENT_REGIONS))
def test_segment_is_gravity_compensated_on_limb_springs_toward_its_target(segment: str) -> None:
    """Three orthogonal slides at K_limb, B = 0.05 s K_limb, and a ball joint whose spring is
    (K_limb / m) times a quarter of the harmonic mean of the principal inertias (README.md:
    the rotational stiffness the former soft weld gave), damped as the translation."""
    model = mujoco.MjModel.from_xml_path(str(HUMAN_XML))
    body = model.body(segment)
    target = model.body(f"{segment}_target")
    assert body.jntnum[0] == 4
    joints = list(range(body.jntadr[0], body.jntadr[0] + 4))
    slide, ball = mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_BALL
    assert [model.jnt_type[j] for j in joints] == [slide, slide, slide, ball]
    np.testing.assert_allclose(model.jnt_axis[joints[:3]], np.eye(3), atol=1e-12)
    assert model.body_gravcomp[body.id] == 1.0
    assert target.mocapid[0] >= 0
    np.testing.assert_array_equal(target.pos, body.pos)
    stiffness = LIMB_STIFFNESS_N_PER_M[segment]
    damping = LIMB_DAMPING_PER_STIFFNESS_S * stiffness
    np.testing.assert_allclose(model.jnt_stiffness[joints[:3]], stiffness, rtol=1e-9)
    dofs = body.dofadr[0] + np.arange(6)
    np.testing.assert_allclose(model.dof_damping[dofs[:3]], damping, rtol=1e-9)
    inertia_kg_m2 = 0.25 / float(np.mean(1.0 / body.inertia))
    mass_kg = float(body.mass[0])
    np.testing.assert_allclose(model.jnt_stiffness[joints[3]],
                               stiffness / mass_kg * inertia_kg_m2, rtol=1e-5)
    # Damped as the translation (damping ratio B / 2 sqrt(K m)) about the axis of largest
    # inertia, more about the others.
    zeta = damping / (2.0 * math.sqrt(stiffness * mass_kg))
    k_rot = stiffness / mass_kg * inertia_kg_m2
    np.testing.assert_allclose(model.dof_damping[dofs[3:]],
                               2.0 * zeta * math.sqrt(k_rot * float(np.max(body.inertia))),
                               rtol=1e-5)


def test_base_is_mocap_and_person_stands_on_the_floor_facing_plus_x() -> None:
    model = mujoco.MjModel.from_xml_path(str(HUMAN_XML))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert model.body("base").mocapid[0] >= 0
    low, high = [], []
    for i in range(model.ngeom):
        half_world = np.abs(data.geom_xmat[i].reshape(3, 3)) @ model.geom_aabb[i][3:]
        center = data.geom_xpos[i] + data.geom_xmat[i].reshape(3, 3) @ model.geom_aabb[i][:3]
        low.append(center - half_world)
        high.append(center + half_world)
    assert min(p[2] for p in low) == pytest.approx(0.0, abs=1e-9)  # feet on z = 0
    assert 1.70 <= max(p[2] for p in high) <= 1.80  # about 1.75 m tall
    face_x = data.geom_xpos[model.geom("face__face").id][0]
    skull_x = data.geom_xpos[model.geom("skull_forehead__skull").id][0]
    assert face_x > skull_x  # the face looks along +x
    left = data.site_xpos[model.site("hand_left_palm").id]
    right = data.site_xpos[model.site("hand_right_palm").id]
    assert left[1] > 0.0 > right[1] and left[0] > 0.2 and right[0] > 0.2


# ------------------------------------------------------------------- rest and limb springs


@pytest.mark.parametrize("scene", ["standalone", "attached"])
def test_segments_stay_at_their_targets_with_gravity(
    scene: str, mujoco_warnings: list[str]
) -> None:
    if scene == "standalone":
        model = _load_spec().compile()
        prefixes = [""]
    else:
        model = mujoco.MjModel.from_xml_string(_two_human_scene_xml())
        prefixes = ["human0/", "human1/"]
    assert model.opt.gravity[2] == pytest.approx(-9.81)
    data = mujoco.MjData(model)
    for _ in range(round(2.0 / TIMESTEP_S)):
        mujoco.mj_step(model, data)
    for prefix in prefixes:
        for segment in SEGMENT_REGIONS:
            position = data.xpos[model.body(prefix + segment).id]
            target = data.xpos[model.body(f"{prefix}{segment}_target").id]
            assert np.linalg.norm(position - target) < 1e-3, prefix + segment
    assert all(warning.number == 0 for warning in data.warning)
    assert mujoco_warnings == []


@pytest.mark.parametrize("segment", list(SEGMENT_REGIONS))
def test_spring_returns_a_displaced_segment_like_its_limb_spring(segment: str) -> None:
    """Released 10 mm off its target, a segment follows m x'' = -K x - B x'."""
    model = _load_spec().compile()
    data = mujoco.MjData(model)
    frame = SpringFrame.of(model, model.body(segment).id)
    offset_m = 0.01
    data.qpos[frame.qpos_adr + 1] += offset_m  # along y
    mass_kg = model.body(segment).mass[0]
    k = LIMB_STIFFNESS_N_PER_M[segment] / mass_kg
    b = LIMB_DAMPING_PER_STIFFNESS_S * k
    # Semi-implicit Euler on the same ODE, the reference the 1 ms step must reproduce.
    x, v = offset_m, 0.0
    y0 = model.body(segment).pos[1]
    worst_m = 0.0
    for _ in range(round(0.5 / TIMESTEP_S)):
        mujoco.mj_step(model, data)
        v += (-k * x - b * v) * TIMESTEP_S
        x += v * TIMESTEP_S
        worst_m = max(worst_m, abs(frame.world_position(data.qpos)[1] - y0 - x))
    assert worst_m < 0.03 * offset_m


def test_spring_holds_a_blocked_segment_with_its_limb_force() -> None:
    """Hand held against a wall, target 50 mm beyond it: the wall feels K_limb * 50 mm.

    The contact is steady under the sustained push (no chatter: sim/contact_model.py).
    """
    spec = _load_spec()
    # Back of the left hand is the plane y = 0.215 m; the wall face touches it.
    _add_wall(spec, pos=[0.35, 0.235, 1.10], size=[0.0375, 0.02, 0.04])
    model = spec.compile()
    data = mujoco.MjData(model)
    push_m = 0.05
    data.mocap_pos[model.body("hand_left_target").mocapid[0]][1] += push_m
    LimbSprings(model).sync(model, data)
    forces_n = []
    for _ in range(round(1.0 / TIMESTEP_S)):
        mujoco.mj_step(model, data)
        forces_n.append(_wall_contacts(model, data, model.geom("wall").id)[0])
    spring_n = LIMB_STIFFNESS_N_PER_M["hand_left"] * push_m
    assert np.mean(forces_n[-500:]) == pytest.approx(spring_n, rel=0.03)
    assert np.std(forces_n[-500:]) < 0.02 * spring_n
    assert min(forces_n[-500:]) > 0.9 * spring_n


# ------------------------------------------------------------------------------ impacts

IMPACT_CASES = {
    # segment: (geom that must strike, wall centre, wall half sizes, direction)
    # left palm faces -y (surface y = 0.175 m): wall face at y = 0.170 m, between the hands
    "hand_left": ("hands_fingers__hand_left", [0.35, 0.15, 1.10], [0.0375, 0.02, 0.04], -1),
    # left forearm surface at y = 0.23 m: wall face at y = 0.235 m, outside the arm
    "forearm_left": (
        "lower_arms_wrists__forearm_left", [0.125, 0.255, 1.10], [0.05, 0.02, 0.05], 1,
    ),
}


@pytest.mark.parametrize("speed_m_s", [1.0, 0.3])
@pytest.mark.parametrize("segment", list(IMPACT_CASES))
def test_strike_on_fixed_wall_reaches_iso_two_body_peak_force(
    segment: str, speed_m_s: float, mujoco_warnings: list[str]
) -> None:
    """A free segment hitting a fixed rigid wall peaks at F = v sqrt(m K) (ISO/TS 15066).

    The ISO two-body model treats the body region as a free mass m_H on a spring K. The
    segment's limb springs (the person's arm impedance) are switched off for the strike so
    that they add no force of their own; a 1 ms step, as in the project's scenes.
    """
    geom_name, wall_pos, wall_size, direction = IMPACT_CASES[segment]
    spec = _load_spec()
    _add_wall(spec, pos=wall_pos, size=wall_size)
    model = spec.compile()
    data = mujoco.MjData(model)
    _release(model, segment)
    dof_adr = model.jnt_dofadr[model.body(segment).jntadr[0]]
    data.qvel[dof_adr + 1] = direction * speed_m_s  # slide y: world y in the standalone model
    wall_id = model.geom("wall").id
    peak_n = 0.0
    touched: set[str] = set()
    for _ in range(round(0.15 / TIMESTEP_S)):
        mujoco.mj_step(model, data)
        force_n, geoms = _wall_contacts(model, data, wall_id)
        peak_n = max(peak_n, force_n)
        touched |= geoms
    assert touched == {geom_name}
    region = BODY_REGIONS[region_of_geom(geom_name)]
    mass_kg = model.body(segment).mass[0]
    iso_peak_n = speed_m_s * math.sqrt(mass_kg * region.spring_constant_n_per_m)
    assert peak_n == pytest.approx(iso_peak_n, rel=0.05)
    # It bounced off: the strike is over within the simulated time.
    assert direction * data.qvel[dof_adr + 1] < 0.0
    assert mujoco_warnings == []
