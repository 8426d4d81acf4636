"""Ground-truth distance and the LWR4 energy paper's three-depth-sensor pipeline."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from phri_envs.core.assets import asset_path
from phri_envs.metrics.distance import NearestDistance
from phri_envs.robots.registry import make_world
from phri_envs.sensors.depth import (
    DepthNoise,
    DepthSensingConfig,
    DepthSensingPipeline,
    _SceneGeoms,
    points_to_geoms_distance_m,
)
from phri_envs.sim.world import World
from tests.test_metrics_support import move_human

# Where human0 (2.5 m in front of the LWR4, facing it) is walked to: x offsets bring the
# hands from 0.6 m down to 0.07 m from the tool, y offsets put the person off-centre.
IN_FRONT = [(-0.9, -0.3), (-0.9, 0.0), (-1.1, 0.3), (-1.3, 0.0), (-1.3, -0.3), (-1.5, 0.0),
            (-1.5, 0.3)]


def _lwr4_with(human0_offset: tuple[float, float]) -> World:
    world = make_world("lwr4")
    world.reset()
    move_human(world.model, world.data, 0, np.array([*human0_offset, 0.0]))
    mujoco.mj_forward(world.model, world.data)
    return world


def _human_of_geom(model: mujoco.MjModel) -> np.ndarray:
    return np.array(
        [int(n[5]) if (n := model.geom(g).name).startswith("human") else -1
         for g in range(model.ngeom)]
    )


@pytest.mark.parametrize("robot", ["kr5", "lwr4"])
def _brute_force_distance_m(world: World, distmax_m: float = 10.0) -> float:
    """Every robot collision geom against every human one with mj_geomDistance, no pruning."""
    fromto = np.zeros(6)
    best = distmax_m
    for g_robot in world.robot_geom_ids:
        for g_human in world.human_geom_ids:
            dist = mujoco.mj_geomDistance(world.model, world.data, int(g_robot), int(g_human),
                                          best, fromto)
            best = min(best, dist)
    return float(best)


def test_nearest_distance_equals_brute_force(robot: str) -> None:
    """The pruned search returns World's all-pairs minimum, and its closest points lie on
    the two geoms at that distance."""
    world = make_world(robot)
    world.reset()
    model, data = world.model, world.data
    nearest = NearestDistance(model, world.robot_geom_ids, world.human_geom_ids,
                              _human_of_geom(model))
    rng = np.random.default_rng(2)
    reach = 1.3 if robot == "lwr4" else 0.9  # walk up to the robot, hands reaching it
    for _ in range(15):
        world.reset()
        move_human(model, data, 0,
                   np.array([-rng.uniform(0.2, reach), rng.uniform(-0.4, 0.4), 0.0]))
        mujoco.mj_forward(model, data)
        result = nearest.compute(model, data)
        assert result.distance_m == pytest.approx(_brute_force_distance_m(world), abs=1e-12)
        assert result.robot_point_m is not None and result.human_point_m is not None
        gap = float(np.linalg.norm(result.human_point_m - result.robot_point_m))
        assert gap == pytest.approx(abs(result.distance_m), abs=1e-9)
        assert result.human == 0
    # Subsets share the broad phase and give each subset's own minimum.
    tool_rows = [i for i, g in enumerate(world.robot_geom_ids)
                 if model.geom_bodyid[g] == model.body("tool").id]
    _, tool_only = nearest.compute_many(model, data, (None, tool_rows))
    assert model.geom_bodyid[tool_only.robot_geom] == model.body("tool").id


def test_point_to_geom_distances_are_exact() -> None:
    """Analytic sphere / capsule / cylinder / box distances against mj_geomDistance."""
    world = make_world("kr5")
    world.reset()
    model, data = world.model, world.data
    rng = np.random.default_rng(4)
    for name in ("tool_shaft_collision", "tool_mount_collision", "link3_head_collision",
                 "link1_column_collision"):
        g = model.geom(name).id
        points = data.geom_xpos[g] + rng.normal(0.0, 0.1, size=(200, 3))
        ours = points_to_geoms_distance_m(points, [int(model.geom_type[g])],
                                          model.geom_size[g][None], data.geom_xpos[g][None],
                                          data.geom_xmat[g][None])
        reference = []
        for p in points:
            local = data.geom_xmat[g].reshape(3, 3).T @ (p - data.geom_xpos[g])
            reference.append(_reference_distance(int(model.geom_type[g]), model.geom_size[g],
                                                 local))
        np.testing.assert_allclose(ours, reference, atol=1e-12)


def _reference_distance(geom_type: int, size: np.ndarray, p: np.ndarray) -> float:
    """Signed distance of a point (geom frame) to the geom, by its closest point."""
    if geom_type == mujoco.mjtGeom.mjGEOM_SPHERE:
        return float(np.linalg.norm(p) - size[0])
    if geom_type == mujoco.mjtGeom.mjGEOM_CAPSULE:
        axis_point = np.array([0.0, 0.0, min(max(p[2], -size[1]), size[1])])
        return float(np.linalg.norm(p - axis_point) - size[0])
    if geom_type == mujoco.mjtGeom.mjGEOM_CYLINDER:
        closest = p.copy()
        radial = math.hypot(p[0], p[1])
        if radial > size[0]:
            closest[:2] *= size[0] / radial
        closest[2] = min(max(p[2], -size[1]), size[1])
        if radial <= size[0] and abs(p[2]) <= size[1]:
            return -min(size[0] - radial, size[1] - abs(p[2]))
        return float(np.linalg.norm(p - closest))
    if geom_type == mujoco.mjtGeom.mjGEOM_BOX:
        closest = np.clip(p, -size[:3], size[:3])
        if np.all(np.abs(p) <= size[:3]):
            return -float(np.min(size[:3] - np.abs(p)))
        return float(np.linalg.norm(p - closest))
    raise AssertionError(geom_type)


@pytest.mark.parametrize("offset", IN_FRONT)
def test_sensed_distance_within_2_cm_of_the_truth(offset: tuple[float, float]) -> None:
    """Unoccluded person in front of the LWR4, Kinect noise on: |error| < 2 cm, status ok,
    every sensor sees the person, in five noisy captures."""
    world = _lwr4_with(offset)
    pipeline = DepthSensingPipeline(world.model, rng=np.random.default_rng(11))
    for _ in range(5):
        reading = pipeline.capture(world.model, world.data)
        assert reading.status == "ok"
        assert reading.nearest_point_visible
        assert abs(reading.error_m) < 0.02
        assert all(n > 20 for n in reading.n_human_points_per_sensor)
        assert reading.human == 0
        assert reading.true_distance_m == pytest.approx(
            NearestDistance(world.model, pipeline._ee_geoms, world.human_geom_ids,
                            _human_of_geom(world.model)).compute(world.model,
                                                                 world.data).distance_m
        )


def test_culling_and_refinement_do_not_bias_the_distance() -> None:
    """Noise off: casting only the rays that can meet a person gives the same points as
    casting the whole grid, and the refined distance is within 1 cm of the truth."""
    world = _lwr4_with((-1.1, 0.3))
    model, data = world.model, world.data
    pipeline = DepthSensingPipeline(model, DepthSensingConfig(noise=None, refine_stride_px=0))
    scene = _SceneGeoms(model, data, pipeline._human_geoms, pipeline._robot_geoms,
                        pipeline._ee_geoms, 0.01)
    candidates = pipeline._grid_candidates(scene)
    culled = pipeline._cast(model, data,
                            [pipeline._grid_rays[k][c] for k, c in enumerate(candidates)],
                            [pipeline._grid_depth_per_dist[k][c]
                             for k, c in enumerate(candidates)])
    full = pipeline._cast(model, data, pipeline._grid_rays, pipeline._grid_depth_per_dist)
    assert sum(c.size for c in candidates) < 0.5 * sum(r.shape[0] for r in pipeline._grid_rays)
    assert culled[0].shape == full[0].shape
    np.testing.assert_allclose(np.sort(culled[0], axis=0), np.sort(full[0], axis=0))
    refined = DepthSensingPipeline(model, DepthSensingConfig(noise=None)).capture(model, data)
    coarse = pipeline.capture(model, data)
    assert abs(refined.error_m) <= abs(coarse.error_m) + 1e-12
    assert abs(refined.error_m) < 0.01


def test_hand_hidden_in_a_box_degrades_and_says_so() -> None:
    """An opaque box around the hands (a static object, not simulated against anything):
    the sensors see the rest of the person, the distance reads too far, status says so."""
    spec = mujoco.MjSpec.from_file(str(asset_path("kuka_lwr4/scene.xml")))
    spec.worldbody.add_geom(name="occluder", type=mujoco.mjtGeom.mjGEOM_BOX,
                            pos=[0.85, 0.0, 0.35], size=[0.15, 0.35, 0.12],
                            contype=4, conaffinity=0, group=0)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    move_human(model, data, 0, np.array([-1.3, 0.0, 0.0]))
    mujoco.mj_forward(model, data)
    reading = DepthSensingPipeline(model, rng=np.random.default_rng(0)).capture(model, data)
    assert reading.status == "partially_occluded"
    assert not reading.nearest_point_visible
    assert reading.n_human_points > 0
    assert reading.error_m > 0.1  # the hands are 0.25 m away; the body seen is farther


def test_person_out_of_view_reports_no_human_points() -> None:
    world = _lwr4_with((1.5, 0.0))  # 4 m from the robot, beyond the Kinects' 4 m range
    model, data = world.model, world.data
    config = DepthSensingConfig()
    pipeline = DepthSensingPipeline(model, config, rng=np.random.default_rng(0))
    reading = pipeline.capture(model, data)
    assert reading.status == "no_human_points"
    assert reading.n_human_points == 0
    assert reading.distance_m == config.max_distance_m
    # With "hold", the last sensed distance stays.
    near = _lwr4_with((-1.3, 0.0))
    holder = DepthSensingPipeline(near.model, DepthSensingConfig(on_no_human="hold"))
    sensed = holder.capture(near.model, near.data).distance_m
    move_human(near.model, near.data, 0, np.array([2.8, 0.0, 0.0]))
    mujoco.mj_forward(near.model, near.data)
    held = holder.capture(near.model, near.data)
    assert held.status == "no_human_points" and held.distance_m == sensed


def test_rate_latency_and_hold() -> None:
    """15 ms control steps: a capture every 1/30 s (up to one control step late), each
    published latency_s after it, the latest one held in between."""
    world = _lwr4_with((-1.3, 0.0))
    model, data = world.model, world.data
    config = DepthSensingConfig()
    pipeline = DepthSensingPipeline(model, config, rng=np.random.default_rng(0))
    readings = []
    for _ in range(80):
        readings.append(pipeline.update(model, data))
        data.time += 0.015
    assert readings[0].status == "no_measurement_yet"
    captures = sorted({r.capture_time_s for r in readings if r.status != "no_measurement_yet"})
    # Frame k is due at k / rate_hz and taken at the first control step from then on.
    period = 1.0 / config.rate_hz
    frames = [math.floor(c / period + 1e-9) for c in captures]
    assert frames == list(range(frames[0], frames[0] + len(frames)))  # none skipped
    for c, k in zip(captures, frames, strict=True):
        assert 0.0 <= c - k * period < 0.015 + 1e-9
    assert len(captures) >= 30
    for k, reading in enumerate(readings):
        t = k * 0.015
        if reading.status == "no_measurement_yet":
            assert t < config.latency_s
            continue
        assert reading.publish_time_s == pytest.approx(reading.capture_time_s + config.latency_s)
        assert reading.publish_time_s <= t + 1e-9
        # Held: the newest capture already published.
        newer = [c for c in captures if c + config.latency_s <= t + 1e-9]
        assert reading.capture_time_s == pytest.approx(max(newer))


def test_noise_is_seeded_and_follows_the_model() -> None:
    world = _lwr4_with((-1.3, 0.0))
    model, data = world.model, world.data
    a = DepthSensingPipeline(model, rng=np.random.default_rng(5)).capture(model, data)
    b = DepthSensingPipeline(model, rng=np.random.default_rng(5)).capture(model, data)
    c = DepthSensingPipeline(model, rng=np.random.default_rng(6)).capture(model, data)
    assert a.distance_m == b.distance_m and a.distance_m != c.distance_m
    noise = DepthNoise()
    assert noise.sigma_m(np.array(1.5)) == pytest.approx(0.0012 + 0.0019 * 1.1**2)
    assert noise.point_sigma_m(np.array(2.5)) == pytest.approx(noise.sigma_m(2.5) / 2.0)


def test_bad_configuration_names_the_argument() -> None:
    with pytest.raises(ValueError, match="on_no_human"):
        DepthSensingConfig(on_no_human="guess")
    with pytest.raises(ValueError, match="rate_hz"):
        DepthSensingConfig(rate_hz=0.0)
    world = make_world("lwr4")
    with pytest.raises(ValueError, match="end_effector_bodies"):
        DepthSensingPipeline(world.model, DepthSensingConfig(end_effector_bodies=("gripper",)))
