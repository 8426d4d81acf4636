"""Sleeping human segments in ``World(sleep=True)`` (``phri_envs.sim.world``): idle people
sleep (MuJoCo's own mechanism: their limb springs are passive forces, no constraint rows),
a moved target wakes its segment, which then moves as it would without sleep, and a pickled
world continues bit for bit."""

from __future__ import annotations

import pickle

import mujoco
import numpy as np

from phri_envs.robots.registry import make_world
from phri_envs.sim.limb_springs import SpringFrame
from phri_envs.sim.world import World

HAND = "human0/hand_right"


def _observe(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    del model, data


def _step_s(world: World, duration_s: float) -> None:
    world.step(round(duration_s / world.timestep_s), after_substep=_observe)


def test_idle_humans_sleep_and_the_robot_stays_awake() -> None:
    world = make_world("kr5", sleep=True)
    world.reset()
    model, data = world.model, world.data
    _step_s(world, 0.06)
    robot_tree = model.body_treeid[model.body("link1").id]
    assert data.tree_awake[robot_tree] == 1
    assert data.ntree_awake == 1  # 18 human segments asleep
    assert data.nv_awake == len(world.joint_names)
    assert data.nefc < 20  # the robot's own rows only (joint friction)


def test_a_moved_target_wakes_its_segment_which_follows_as_without_sleep() -> None:
    worlds = {sleep: make_world("kr5", sleep=sleep) for sleep in (True, False)}
    start = {}
    for world in worlds.values():
        world.reset()
        _step_s(world, 0.06)
        model, data = world.model, world.data
        target = model.body(f"{HAND}_target").mocapid[0]
        start[world.sleep] = data.xpos[model.body(HAND).id].copy()
        data.mocap_pos[target] += (0.05, 0.0, 0.02)
        _step_s(world, 0.012)
        assert data.tree_awake[model.body_treeid[model.body(HAND).id]] == 1
        _step_s(world, 0.5)
    hand = {s: w.data.xpos[w.model.body(HAND).id] for s, w in worlds.items()}
    moved = hand[False] - start[False]
    assert moved[0] > 0.04 and moved[2] > 0.015  # it followed its target
    # The same motion, with sleep or without (the sleeping hand rested on its target).
    np.testing.assert_allclose(hand[True], hand[False], atol=1e-5)
    # The other segments of that person stayed asleep.
    torso_tree = worlds[True].model.body_treeid[worlds[True].model.body("human0/torso").id]
    assert worlds[True].data.tree_awake[torso_tree] == 0


def test_a_written_qpos_wakes_a_sleeping_segment() -> None:
    world = make_world("kr5", sleep=True)
    world.reset()
    _step_s(world, 0.06)
    model, data = world.model, world.data
    frame = SpringFrame.of(model, model.body(HAND).id)
    assert data.tree_asleep[model.body_treeid[frame.body]] >= 0
    data.qpos[frame.qpos_adr] += 0.01  # 1 cm off its target: the spring must pull it back
    _step_s(world, 0.5)
    target = data.mocap_pos[model.body(f"{HAND}_target").mocapid[0]]
    assert np.linalg.norm(frame.world_position(data.qpos) - target) < 2e-3


def test_a_pickled_world_continues_bit_for_bit() -> None:
    world = make_world("kr5", sleep=True)
    world.reset()
    _step_s(world, 0.06)
    copy = pickle.loads(pickle.dumps(world))
    for w in (world, copy):
        target = w.model.body(f"{HAND}_target").mocapid[0]
        w.data.mocap_pos[target] += (0.03, 0.0, 0.0)
        _step_s(w, 0.2)
    assert copy.data.ntree_awake == world.data.ntree_awake
    assert copy.data.qpos.tobytes() == world.data.qpos.tobytes()
    assert copy.data.qvel.tobytes() == world.data.qvel.tobytes()
