"""Force tracking in every feasible direction: a soft push delivers ``force_n`` along
``direction`` on its plateau, a hit's hold its ``hold_force_n``, a block braces up to
``max_force_n``; each read at the contact (``mj_contactForce``, independent of
``phi_envs.humans``) and at the robot's own sensors (the KR5's Mini45 F/T sensor; the
LWR4's joint torque sensors). A request the person cannot carry out is refused before the
first step (``ValueError`` naming the argument), never silently changed.

Both robots are held still by the test rig (``test_humans_support.Rig``): the KR5 by its
servos (zero velocity references), the LWR4 by a 4 Hz computed-torque hold (its soft joint
PD lets a 40 N push swing the arm away; that case is ``test_humans_behaviours``')."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from phri_envs.humans import Block, Hit, SoftPush
from phri_envs.humans.behaviours import HOLD_RAMP_S
from phri_envs.humans.feasibility import PUSH_NORMAL_ANGLE_MAX_RAD
from tests.test_humans_support import Rig, kr5_tool_velocity

FORCE_TOLERANCE = 0.10  # the requirement: within 10 % of the request on the plateau
# Across the direction: the contact normal is within PUSH_NORMAL_ANGLE_MAX_RAD of it
# (feasibility), and MuJoCo's soft friction creeps, so the palm's lateral hold ends up
# carrying the tangential share: at most tan(angle) of the force, plus the tolerance.
PERP_BOUND = np.tan(PUSH_NORMAL_ANGLE_MAX_RAD) + FORCE_TOLERANCE
LWR4_HOLD_HZ = 4.0

PUSH_GRID = {
    "kr5": {
        "toward the robot": (-1.0, 0.0, 0.0),
        "down 45 deg": (-1.0, 0.0, -1.0),
        "straight down": (0.0, 0.0, -1.0),
        "sideways +y": (0.0, 1.0, 0.0),
        "sideways -y": (0.0, -1.0, 0.0),
        "straight up": (0.0, 0.0, 1.0),
        "up 27 deg": (-1.0, 0.0, 0.5),
    },
    "lwr4": {
        "toward the robot": (-1.0, 0.0, 0.0),
        "sideways +y": (0.0, 1.0, 0.0),
        "sideways -y": (0.0, -1.0, 0.0),
        "oblique": (-1.0, 1.0, 0.0),
        "straight up": (0.0, 0.0, 1.0),
    },
}
FORCES_N = (10.0, 40.0)
REFUSED = {
    # On the KR5's T handle a downward push rests the palm on the bar's round end beside the
    # shaft: at 40 N it would press off the palm's centre by more than the wrist holds, or
    # meet the tool's shaft (feasibility.WRIST_PRESS_TORQUE_MAX_NM, the clearances).
    ("kr5", "down 45 deg", 40.0),
    ("kr5", "straight down", 40.0),
}


def _rig(robot: str, events: list, **kwargs) -> Rig:
    return Rig(robot, events, measure_substeps=False, lwr4_hold_hz=LWR4_HOLD_HZ, **kwargs)


def sensed_force_on_robot_n(rig: Rig) -> np.ndarray:
    """The force the outside applies to the robot's end (world, N), from the robot's own
    sensors, tool weight and gravity taken out: KR5, the Mini45 force sensor on site
    ``ft_sensor`` (MuJoCo's force sensor reads what the sensor body exerts on the tool:
    ``R f = m g z - F``); LWR4, the joint torque sensors (``tau - g(q) = -J^T w`` for a
    wrench ``w`` on the tool, least squares over the 7 joints)."""
    m, d = rig.model, rig.data
    tool = m.body("tool").id
    if rig.robot == "kr5":
        adr = m.sensor("ft_force").adr[0]
        R = d.site_xmat[m.site("ft_sensor").id].reshape(3, 3)
        weight = m.body_subtreemass[tool] * -m.opt.gravity
        return weight - R @ d.sensordata[adr:adr + 3]
    q = rig.world.q_rad
    tau = np.array([d.sensordata[m.sensor(f"joint{i + 1}_torque").adr[0] + 2]
                    for i in range(7)])
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jacBody(m, d, jp, jr, tool)
    J = np.vstack([jp, jr])[:, :7]
    wrench, *_ = np.linalg.lstsq(J.T, -(tau - rig.pin.gravity(q)), rcond=None)
    return wrench[:3]


class SensorLog:
    """Reads the robot's sensors once per control step (a ``Rig`` command hook)."""

    def __init__(self) -> None:
        self.t: list[float] = []
        self.f: list[np.ndarray] = []

    def __call__(self, rig: Rig, t: float) -> None:
        self.t.append(t)
        self.f.append(sensed_force_on_robot_n(rig))


def _plateau(rig: Rig, start_s: float, end_s: float) -> np.ndarray:
    t = rig.times()
    return (t > start_s) & (t < end_s)


def _check_plateau(rig: Rig, log: SensorLog, direction: np.ndarray, force_n: float,
                   t0: float, t1: float) -> tuple[float, float]:
    """Contact force and sensed force along ``direction`` within the tolerance on
    ``[t0, t1]``; returns the worst relative errors (contact, sensor)."""
    sel = _plateau(rig, t0, t1)
    assert sel.sum() > 20
    f = rig.forces(0)[sel]
    along = f @ direction
    perp = np.linalg.norm(f - np.outer(along, direction), axis=1)
    contact_error = float(np.max(np.abs(along - force_n)) / force_n)
    assert contact_error < FORCE_TOLERANCE, (along.min(), along.max())
    assert perp.max() < PERP_BOUND * force_n, perp.max()
    assert np.all(rig.active(0)[sel])
    # The sensors see the same force one control step later (the log reads before the
    # physics of a step, the contact is measured after it).
    ts = np.array(log.t)
    fs = np.array(log.f)
    ss = (ts > t0 + 0.05) & (ts < t1)
    sensed = fs[ss] @ direction
    sensor_error = float(np.max(np.abs(sensed - force_n)) / force_n)
    assert sensor_error < FORCE_TOLERANCE, (sensed.min(), sensed.max())
    return contact_error, sensor_error


def _push_case(robot: str, name: str, force_n: float) -> None:
    direction = PUSH_GRID[robot][name]
    push = SoftPush(t_start_s=0.0, duration_s=2.0, force_n=force_n, direction=direction,
                    ramp_s=0.4, walk_s=1.0, reach_s=0.8, return_to_rest=False)
    log = SensorLog()
    if (robot, name, force_n) in REFUSED:
        with pytest.raises(ValueError, match=r"^direction: events\[0\] \(SoftPush, human 0\): "
                           r"a push along .* is not possible from any stance: .*; feasible "
                           r"push directions here"):
            _rig(robot, [push], command=log)
        return
    rig = _rig(robot, [push], command=log).run()
    label = rig.runner.labels()[0]
    assert label.missed_target is False and label.robot_bodies == ("tool",)
    d = np.array(push.direction)
    t0 = label.contact_start_s + push.ramp_s + 0.1
    t1 = label.contact_start_s + push.duration_s - push.ramp_s - 0.1
    _check_plateau(rig, log, d, force_n, t0, t1)


@pytest.mark.parametrize("force_n", FORCES_N)
@pytest.mark.parametrize("name", sorted(PUSH_GRID["kr5"]))
def test_kr5_soft_push_delivers_its_force_along_its_direction(name: str, force_n: float):
    _push_case("kr5", name, force_n)


@pytest.mark.parametrize("force_n", FORCES_N)
@pytest.mark.parametrize("name", sorted(PUSH_GRID["lwr4"]))
def test_lwr4_soft_push_delivers_its_force_along_its_direction(name: str, force_n: float):
    _push_case("lwr4", name, force_n)


def test_the_grid_is_served_where_the_person_can_push() -> None:
    """The grid is not passed by refusing it: at 10 N every direction above is served on
    both robots (downward ones on the KR5's T handle: the palm on the bar's end, beside the
    shaft), and the refusals name what is possible instead."""
    for robot, grid in PUSH_GRID.items():
        for direction in grid.values():
            push = SoftPush(0.0, 2.0, 10.0, direction, ramp_s=0.4, walk_s=1.0, reach_s=0.8)
            _rig(robot, [push])  # no ValueError
    # Straight down on the LWR4's tool (a short cylinder hanging from the flange): no
    # surface of it faces up, and its flange disc is in the way; tilted up 27 deg the palm
    # could only press the rim of its bottom face.
    with pytest.raises(ValueError, match=r"^direction: events\[0\] \(SoftPush, human 0\): a "
                       r"push along \[0\.0, 0\.0, -1\.0\] on the tool is not possible .*"
                       r"feasible push directions here .*\(0\.0, 0\.0, 1\.0\)"):
        _rig("lwr4", [SoftPush(0.0, 2.0, 10.0, (0.0, 0.0, -1.0))])
    with pytest.raises(ValueError, match=r"^direction: events\[0\] \(SoftPush, human 0\)"):
        _rig("lwr4", [SoftPush(0.0, 2.0, 40.0, (-1.0, 0.0, 0.5))])
    # Pushing the KR5's tool toward the person (a pull: the palm would face back).
    with pytest.raises(ValueError, match=r"^direction: events\[0\] \(SoftPush, human 0\)"):
        _rig("kr5", [SoftPush(0.0, 2.0, 10.0, (1.0, 0.0, 0.0))])
    # A force one arm does not push with (refused on construction), and one a palm without
    # fingers cannot hold on a round handle (refused at the reset, for every robot).
    with pytest.raises(ValueError, match=r"^force_n: must be in \(0\.0, 110\.0\]"):
        SoftPush(0.0, 2.0, 120.0, (-1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match=r"^force_n: events\[0\] \(SoftPush, human 0\): 80 N "
                       r"is more than a palm presses .* at most 50 N"):
        _rig("kr5", [SoftPush(0.0, 2.0, 80.0, (-1.0, 0.0, 0.0))])
    with pytest.raises(ValueError, match=r"^hold_force_n: events\[0\] \(Hit, human 0\)"):
        _rig("lwr4", [Hit(0.0, "tool", 0.5, hold_s=1.0, hold_force_n=60.0)])


HOLD_GRID = [
    # robot, human, target, direction, hold force (N)
    ("kr5", 0, "tool", (-1.0, 0.0, 0.0), 20.0),
    ("kr5", 0, "tool", (-1.0, 0.0, 0.5), 50.0),
    ("kr5", 1, "link4", None, 25.0),
    ("lwr4", 0, "tool", (-1.0, 0.0, 0.0), 30.0),
    ("lwr4", 1, "link4", None, 20.0),
]


@pytest.mark.parametrize(("robot", "human", "target", "direction", "force_n"), HOLD_GRID)
def test_hit_hold_presses_with_its_hold_force(robot, human, target, direction, force_n):
    hit = Hit(t_start_s=0.0, target=target, speed_m_s=0.5, direction=direction, hold_s=2.0,
              hold_force_n=force_n, human=human, walk_s=1.0, reach_s=0.8,
              return_to_rest=False)
    log = SensorLog()
    rig = _rig(robot, [hit], command=log).run()
    label = rig.runner.labels()[0]
    assert label.missed_target is False and label.robot_bodies == (target,)
    d = np.array(label.direction)
    start = label.contact_start_s
    forces = rig.forces(human)
    if human != 0:  # the rig's sensor check reads person 0's contacts
        rig_forces = forces
        sel = _plateau(rig, start + HOLD_RAMP_S + 0.4, start + hit.hold_s - HOLD_RAMP_S - 0.1)
        along = rig_forces[sel] @ d
        assert np.max(np.abs(along - force_n)) < FORCE_TOLERANCE * force_n, (along.min(),
                                                                             along.max())
        return
    _check_plateau(rig, log, d, force_n, start + HOLD_RAMP_S + 0.4,
                   start + hit.hold_s - HOLD_RAMP_S - 0.1)


def test_block_braces_up_to_its_force_and_holds_its_place_below_it() -> None:
    """The KR5 drives its tool at 3 cm/s into a blocking hand for 4 s: the hand holds its
    place with the arm's own stiffness and a slow integral while the robot pushes less than
    ``max_force_n`` (under 2 cm given up to a third of it), then yields with the contact
    force at ``max_force_n`` within 10 %, never above it by more."""
    max_force_n = 30.0
    PUSH_S = 4.0
    probe = Rig("kr5", [], duration_s=0.1)
    handle = probe.data.site("tool_handle").xpos.copy()
    point = handle + np.array([0.06, 0.0, 0.0])  # in front of the handle, from human 0
    block = Block(t_start_s=0.0, duration_s=6.0, point_m=tuple(point), max_force_n=max_force_n,
                  walk_s=1.0, reach_s=0.8, return_to_rest=False)
    state: dict[str, float] = {}

    def drive(rig: Rig, t: float) -> np.ndarray:
        runtime = rig.runner._people[0].current
        if runtime is None or runtime.phase != "contact":
            return np.zeros(6)
        state.setdefault("t0", t)
        speed = 0.03 if t - state["t0"] < PUSH_S else 0.0
        return kr5_tool_velocity(rig, np.array([speed, 0.0, 0.0]))

    rig = Rig("kr5", [block], command=drive, measure_substeps=False).run()
    t, f = rig.times(), rig.forces(0)
    along = -f[:, 0]  # the robot pushes the hand toward the person (+x): force on it -x
    pushing = (t > state["t0"]) & (t < state["t0"] + PUSH_S)
    assert along[pushing].max() < (1.0 + FORCE_TOLERANCE) * max_force_n
    hand = np.array([s.hand_pos_m[0] for s in rig.samples])
    gave = np.linalg.norm(hand - point, axis=1)
    below = pushing & (along > 1.0) & (along < max_force_n / 3.0)
    assert below.sum() > 5 and gave[below].max() < 0.02, gave[below].max()
    late = pushing & (t > state["t0"] + PUSH_S - 1.0)  # the last second of the push
    assert late.sum() > 50
    assert np.all(np.abs(along[late] - max_force_n) < FORCE_TOLERANCE * max_force_n), (
        along[late].min(), along[late].max())
