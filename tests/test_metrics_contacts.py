"""Contact ground truth: forces, regions, robot bodies, events and their timing.

Independent references: ``mj_contactForce`` for the forces; ``mj_geomDistance`` of the two
geoms for when a contact exists (MuJoCo's contacts, margin 0, exist exactly while the
geoms overlap at the positions the step computed them at, which ``data`` still holds
after ``mj_step``).
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np
import pytest

from phri_envs.core.iso_ts15066 import permissible_force_n
from phri_envs.metrics.contacts import ContactMonitor, ContactMonitorConfig
from phri_envs.robots.registry import make_world
from phri_envs.sim.world import World
from tests.test_metrics_support import (
    HAND,
    HAND_GEOM,
    aim_hand,
    clearance_to_other_robot_geoms,
    move_human,
    segment_frame,
)

LINK = "link4_forearm_collision"
STEPS_PER_CONTROL = 12  # the KR5's RSI period at the 1 ms physics step


def _press_and_release(world: World, monitor: ContactMonitor) -> dict[str, np.ndarray]:
    """The hand, on its weld, is pushed slowly onto KR5 link 4, held, and taken back.

    The target sinks 5 cm (from 3 cm above the surface to 2 cm into it) in 1 s, stays
    0.5 s, and rises in 1 s. Returns per physics step the time, the hand-link distance and
    the controls' StepContacts of every control step.
    """
    model, data = world.model, world.data
    aim_hand(world, LINK, np.array([0.0, 0.0, -1.0]), 0.0, gap_m=0.03, free=False)
    assert clearance_to_other_robot_geoms(world, LINK) > 0.03
    target = model.body(f"{HAND}_target").mocapid[0]
    start = data.mocap_pos[target].copy()
    link, hand = model.geom(LINK).id, model.geom(HAND_GEOM).id
    fromto = np.zeros(6)
    times, distances, steps = [], [], []
    for k in range(2600):
        t = data.time
        depth = 0.05 * min(t, 1.0) if t < 1.5 else 0.05 * max(0.0, 1.0 - (t - 1.5))
        data.mocap_pos[target] = start + np.array([0.0, 0.0, -depth])
        data.ctrl[:] = 0.0  # the KR5's servos hold the pose
        if k % STEPS_PER_CONTROL == 0:
            monitor.begin_step()
        world.prepare_physics()  # the hand's springs follow the moved target
        mujoco.mj_step(model, data)
        monitor.after_substep(model, data)
        if k % STEPS_PER_CONTROL == STEPS_PER_CONTROL - 1:
            steps.append(monitor.end_step())
        times.append(data.time)
        distances.append(mujoco.mj_geomDistance(model, data, link, hand, 1.0, fromto))
    return {"t": np.array(times), "distance": np.array(distances), "steps": steps}


def _intervals(t: np.ndarray, touching: np.ndarray, merge_s: float) -> list[tuple[float, float]]:
    """(first, last) times of the runs of ``touching``, runs closer than ``merge_s`` merged."""
    runs: list[list[float]] = []
    for k in np.flatnonzero(touching):
        if runs and t[k] - runs[-1][1] <= merge_s + 1e-9:
            runs[-1][1] = float(t[k])
        else:
            runs.append([float(t[k]), float(t[k])])
    return [(a, b) for a, b in runs]


@pytest.fixture(scope="module")
def pressed() -> tuple[World, ContactMonitor, dict[str, np.ndarray]]:
    world = make_world("kr5")
    world.reset()
    monitor = ContactMonitor(world.model)
    return world, monitor, _press_and_release(world, monitor)


def test_event_onsets_and_ends_match_the_geometry(
    pressed: tuple[World, ContactMonitor, dict[str, np.ndarray]],
) -> None:
    """Every event starts at the first overlapping step and ends at the last one; runs
    apart by up to the debounce are one event, longer gaps split."""
    world, monitor, run = pressed
    config = monitor.config
    expected = _intervals(
        run["t"], run["distance"] < 0.0, config.debounce_s + world.model.opt.timestep
    )
    events = [(e.onset_time_s, e.end_time_s) for e in monitor.history]
    assert len(events) == len(expected)
    assert np.allclose(events, expected, rtol=0.0, atol=1e-9)
    for event in monitor.history:
        assert (event.human, event.segment) == (0, HAND)
        assert (event.region, event.robot_body) == ("hands_fingers", "link4")
        assert event.regions == ("hands_fingers",)
        assert event.robot_bodies == ("link4",)
    # The long press: from its onset around 0.9 s until the retraction about 1.8 s.
    longest = max(monitor.history, key=lambda e: e.duration_s)
    assert longest.duration_s > 0.7


def test_each_event_starts_and_ends_in_exactly_one_control_step(
    pressed: tuple[World, ContactMonitor, dict[str, np.ndarray]],
) -> None:
    _, monitor, run = pressed
    steps = run["steps"]
    started = [e.event_id for s in steps for e in s.started]
    ended = [e.event_id for s in steps for e in s.ended]
    ids = [e.event_id for e in monitor.history]
    assert started == ids
    assert ended == ids
    for step in steps:
        assert step.impact == bool(step.started)
        if step.force_n > 0.0:
            assert (step.region, step.robot_body, step.human) == ("hands_fingers", "link4", 0)
        else:
            assert (step.region, step.robot_body, step.human) == ("none", "none", -1)
        # Peak over the step's physics steps is at least the last one's.
        assert step.force_n >= step.force_now_n
        for event in step.open:
            assert event.end_time_s is None
    # A held press of the weld (300 N/m) a couple of cm deep: a few newtons, far below ISO.
    peak = max(s.force_n for s in steps)
    assert 1.0 < peak < 30.0
    assert max(s.iso_force_ratio for s in steps) == pytest.approx(
        max(e.peak_iso_force_ratio for e in monitor.history)
    )


@pytest.mark.parametrize("cone", ["elliptic", "pyramidal"])
def test_pair_forces_equal_mj_contact_force(cone: str) -> None:
    """The efc_force gather (elliptic) and the mj_contactForce fall-back (pyramidal) give
    MuJoCo's contact normal force, summed over a pair's points."""
    world = make_world("kr5")
    world.reset()
    model, data = world.model, world.data
    if cone == "pyramidal":
        model.opt.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
    monitor = ContactMonitor(model)
    aim_hand(world, LINK, np.array([0.0, 0.0, -1.0]), 0.6, gap_m=0.003, free=False)
    target = model.body(f"{HAND}_target").mocapid[0]
    data.mocap_pos[target] += np.array([0.0, 0.0, -0.04])  # keep pressing after the hit
    wrench = np.zeros(6)
    checked = 0
    world.prepare_physics()  # the hand's springs follow the moved target
    for _ in range(400):
        data.ctrl[:] = 0.0
        mujoco.mj_step(model, data)
        monitor.after_substep(model, data)
        reference: dict[tuple[int, int], float] = {}
        for i in range(data.ncon):
            contact = data.contact[i]
            mujoco.mj_contactForce(model, data, i, wrench)
            if cone == "elliptic":
                assert data.efc_force[contact.efc_address] == pytest.approx(wrench[0], abs=1e-9)
            key = (int(contact.geom1), int(contact.geom2))
            reference[key] = reference.get(key, 0.0) + wrench[0]
        for pair in monitor.pairs:
            key = (
                (pair.robot_geom, pair.human_geom) if pair.robot_is_geom1
                else (pair.human_geom, pair.robot_geom)
            )
            assert pair.force_n == pytest.approx(reference[key], rel=1e-9, abs=1e-9)
            checked += 1
    assert checked > 100


def _scripted_monitor(
    config: ContactMonitorConfig | None = None,
) -> tuple[World, ContactMonitor, Callable[[bool], None]]:
    """Drive a monitor through set states (mj_forward), one call per 'physics step'."""
    world = make_world("kr5")
    world.reset()
    model, data = world.model, world.data
    monitor = ContactMonitor(model, config)
    aim_hand(world, LINK, np.array([0.0, 0.0, -1.0]), 0.0, gap_m=-0.002)
    qpos_adr = segment_frame(model, HAND).qpos_adr
    inside = data.qpos[qpos_adr:qpos_adr + 3].copy()
    outside = inside + segment_frame(model, HAND).axes @ np.array([0.0, 0.0, 0.02])

    def step(touch: bool) -> None:
        data.qpos[qpos_adr:qpos_adr + 3] = inside if touch else outside
        data.time += model.opt.timestep
        mujoco.mj_forward(model, data)
        monitor.after_substep(model, data)

    return world, monitor, step


def test_debounce_merges_gaps_up_to_five_ms_and_splits_longer_ones() -> None:
    _, monitor, step = _scripted_monitor(ContactMonitorConfig(debounce_s=0.005))
    schedule = [(True, 10), (False, 5), (True, 10), (False, 6), (True, 10), (False, 10)]
    for touch, n in schedule:
        for _ in range(n):
            step(touch)
    events = monitor.history
    assert len(events) == 2
    dt = 0.001
    assert events[0].onset_time_s == pytest.approx(1 * dt)
    assert events[0].end_time_s == pytest.approx(25 * dt)  # 10 in, 5 out, 10 in
    assert events[1].onset_time_s == pytest.approx(32 * dt)
    assert events[1].end_time_s == pytest.approx(41 * dt)


def test_transient_limit_for_half_a_second_then_quasi_static() -> None:
    """Same press, same force: ratio F/(2F_qs) during the first 0.5 s, F/F_qs after."""
    _, monitor, step = _scripted_monitor()
    ratios = []
    for _ in range(700):
        step(True)
        (pair,) = monitor.pairs
        ratios.append((pair.transient, pair.iso_force_ratio, pair.force_n))
    transient_limit = permissible_force_n("hands_fingers", transient=True)
    static_limit = permissible_force_n("hands_fingers", transient=False)
    assert transient_limit == 2.0 * static_limit
    for k, (transient, ratio, force) in enumerate(ratios):
        age_s = k * 0.001
        assert transient == (age_s < 0.5)
        limit = transient_limit if transient else static_limit
        assert ratio == pytest.approx(force / limit, rel=1e-12)


def test_immovable_segments_are_quasi_static_from_onset() -> None:
    """Pelvis and legs hang on the kinematic base: they cannot recoil, so no transient
    limit (MuJoCo makes no contact between two bodies without dofs, so they can only meet
    moving links: here link 1)."""
    world = make_world("kr5")
    world.reset()
    model, data = world.model, world.data
    mujoco.mj_forward(model, data)
    link1 = model.geom("link1_column_collision").id
    pelvis = model.geom("human0/pelvis__pelvis").id
    legs_body = model.body("human0/base").id
    offset = data.geom_xpos[link1] - data.geom_xpos[pelvis]
    offset[2] = 0.0
    move_human(model, data, 0, offset + np.array([0.3, 0.0, 0.0]))
    fromto = np.zeros(6)
    for _ in range(60):  # walk the person in until the pelvis touches link 1
        mujoco.mj_forward(model, data)
        if mujoco.mj_geomDistance(model, data, link1, pelvis, 1.0, fromto) < 0.0:
            break
        move_human(model, data, 0, np.array([-0.005, 0.0, 0.0]))
    data.time += model.opt.timestep
    mujoco.mj_forward(model, data)
    for config, transient in ((ContactMonitorConfig(), False),
                              (ContactMonitorConfig(immovable_quasi_static=False), True)):
        monitor = ContactMonitor(model, config)
        monitor.after_substep(model, data)
        leg_pairs = [p for p in monitor.pairs if p.segment_body == legs_body]
        assert leg_pairs, "the pelvis must touch link 1"
        assert all(p.transient == transient for p in leg_pairs)
        assert {monitor.region_of_geom(p.human_geom) for p in leg_pairs} == {"pelvis"}


def test_no_human_contact_no_pairs() -> None:
    world = make_world("lwr4")
    world.reset()
    monitor = ContactMonitor(world.model)
    monitor.begin_step()
    world.step(15, after_substep=monitor.after_substep)
    step = monitor.end_step()
    assert not step.active and step.force_n == 0.0 and step.region == "none"
    assert step.n_substeps == 15 and not step.started and monitor.history == []
    assert monitor.robot_body_names == (
        "base", "link1", "link2", "link3", "link4", "link5", "link6", "link7", "tool"
    )
    assert monitor.n_humans == 2
