"""Every shipped model and scene: compiles, runs under random actuation, names everything."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from phri_envs.robots.registry import make_world
from tests.conftest import load, robot_file, scene_file

NAMED_KINDS = {
    "body": ("nbody", mujoco.mjtObj.mjOBJ_BODY),
    "joint": ("njnt", mujoco.mjtObj.mjOBJ_JOINT),
    "geom": ("ngeom", mujoco.mjtObj.mjOBJ_GEOM),
    "site": ("nsite", mujoco.mjtObj.mjOBJ_SITE),
    "actuator": ("nu", mujoco.mjtObj.mjOBJ_ACTUATOR),
    "sensor": ("nsensor", mujoco.mjtObj.mjOBJ_SENSOR),
    "equality": ("neq", mujoco.mjtObj.mjOBJ_EQUALITY),
}


def unnamed(model: mujoco.MjModel) -> list[str]:
    missing = []
    for kind, (count, obj) in NAMED_KINDS.items():
        first = 1 if kind == "body" else 0  # the world body has no name to give
        for i in range(first, getattr(model, count)):
            if not mujoco.mj_id2name(model, obj, i):
                missing.append(f"{kind} {i}")
    return missing


@pytest.mark.parametrize("which", ["robot", "scene"])
def test_every_element_is_named(robot: str, which: str) -> None:
    path = robot_file(robot) if which == "robot" else scene_file(robot)
    model, _ = load(path)
    assert unnamed(model) == []


def test_robot_names_follow_design(robot: str) -> None:
    model, _ = load(robot_file(robot))
    n = model.njnt
    assert [model.joint(i).name for i in range(n)] == [f"joint{i + 1}" for i in range(n)]
    for i in range(n):
        assert model.body(f"link{i + 1}").id > 0
    for name in ("flange",):
        assert model.site(name).id >= 0
    assert model.body("tool").id > 0
    assert model.key("home").id == 0


def test_scene_runs_two_seconds_of_random_actuation_without_warnings(robot: str) -> None:
    model, data = load(scene_file(robot))
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    rng = np.random.default_rng(5)
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    for _ in range(2000 // 12):
        data.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, data, nstep=12)
    warnings = {mujoco.mjtWarning(i).name: w.number for i, w in enumerate(data.warning) if w.number}
    assert warnings == {}
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))


def test_scene_holds_two_humans_out_of_reach(robot: str) -> None:
    from phri_envs.metrics.safety_info import SafetyMetrics

    world = make_world(robot)
    world.reset()
    assert world.n_humans == 2
    world.step(500)
    nearest = SafetyMetrics(world.model).nearest.compute(world.model, world.data, 10.0)
    assert nearest.distance_m > 0.5
    assert world.warnings() == {}


def test_world_tunes_human_contacts_to_the_robot_effective_mass(robot: str) -> None:
    """solref stiffness k of a human geom times the reduced mass gives the region's K."""
    from phri_envs.core import iso_ts15066

    world = make_world(robot)
    m_r = world.masses.effective_mass_kg
    assert m_r == pytest.approx(world.masses.moving_mass_kg / 2 + world.masses.payload_kg)
    tuned = 0
    for g in world.human_geom_ids:
        name = world.model.geom(int(g)).name
        region = iso_ts15066.BODY_REGIONS[iso_ts15066.region_of_geom(name)]
        mu = 1.0 / (1.0 / region.effective_mass_kg + 1.0 / m_r)
        k = -world.model.geom_solref[g][0]
        assert k * mu == pytest.approx(region.spring_constant_n_per_m, rel=1e-9)
        tuned += 1
    assert tuned >= 10
