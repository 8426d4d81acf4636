"""No request is silently changed (hypothesis): over random behaviour specs, each either
raises ``ValueError`` before the first step (on construction, or at the scenario's reset:
``humans.feasibility``), naming the argument, or runs and does what it says within the
tolerances of ``test_humans_force_tracking`` and ``test_humans_aim``: a push delivers its
force along its direction, a hold its hold force, a strike's first contact is on its target,
a block puts the hand where asked and braces no harder than asked. Robots held still
(``test_humans_support.Rig``)."""

from __future__ import annotations

import math
import re

import numpy as np
from hypothesis import HealthCheck, Phase, event, given, settings
from hypothesis import strategies as st

from phri_envs.humans import Block, Hit, SoftPush
from phri_envs.humans.behaviours import HOLD_RAMP_S
from tests.test_humans_support import Rig

# Few examples (each is seconds of simulation), no shrinking, the same draws every run.
BOUNDED = settings(max_examples=16, deadline=None, derandomize=True, database=None,
                   phases=[Phase.explicit, Phase.generate],
                   suppress_health_check=[HealthCheck.too_slow])

TOLERANCE = 0.10
FORCE_FLOOR_N = 0.5
"""Absolute floor of the force tolerance (N): below 5 N, 10 % is smaller than what is left,
early in the plateau, of the touch's bounce and of an oblique press's friction creep, which
the push's slow integral (``FORCE_INTEGRAL_GAIN_1_S``) removes over about a second
(measured: 0.3 N at 1 N on the LWR4's tool)."""
LINKS = {"kr5": 6, "lwr4": 7}
ARGUMENTS = (r"(direction|force_n|hold_force_n|max_force_n|target|point_m|speed_m_s|hold_s|"
             r"duration_s)")


def _unit(azimuth_deg: float, elevation_deg: float) -> tuple[float, float, float]:
    a, e = math.radians(azimuth_deg), math.radians(elevation_deg)
    return (math.cos(a) * math.cos(e), math.sin(a) * math.cos(e), math.sin(e))


@st.composite
def requests(draw: st.DrawFn) -> tuple[str, dict]:
    robot = draw(st.sampled_from(["kr5", "lwr4"]))
    kind = draw(st.sampled_from(["push", "hit", "hold", "block"]))
    # Half the draws anywhere on the sphere, half toward the robot from person 0's side
    # (-x) within 60 deg of the horizontal plane: both refusals and runs get drawn.
    if draw(st.booleans()):
        direction = _unit(draw(st.floats(0.0, 360.0)), draw(st.floats(-90.0, 90.0)))
    else:
        direction = _unit(draw(st.floats(120.0, 240.0)), draw(st.floats(-60.0, 60.0)))
    common = {"t_start_s": 0.0, "walk_s": 1.0, "reach_s": 0.8, "return_to_rest": False}
    if kind == "push":
        return robot, {"kind": kind, "duration_s": 1.6, "ramp_s": 0.3,
                       "force_n": draw(st.floats(1.0, 120.0)), "direction": direction,
                       **common}
    target = draw(st.sampled_from(["tool", "tool", *(f"link{i}" for i in range(1, 9))]))
    human = draw(st.sampled_from([0, 1]))
    free = draw(st.booleans())
    hit = {"target": target, "human": human, "speed_m_s": draw(st.floats(0.2, 2.2)),
           "direction": None if free else direction, **common}
    if kind == "hit":
        return robot, {"kind": kind, **hit}
    if kind == "hold":
        return robot, {"kind": kind, **hit, "hold_s": 1.5,
                       "hold_force_n": draw(st.floats(5.0, 80.0))}
    offset = (draw(st.floats(-0.4, 0.6)), draw(st.floats(-0.5, 0.5)),
              draw(st.floats(-0.4, 0.8)))
    return robot, {"kind": kind, "offset": offset, "max_force_n": draw(st.floats(5.0, 130.0)),
                   "duration_s": 1.0, **common}


def _make(robot: str, spec: dict):
    spec = dict(spec)
    kind = spec.pop("kind")
    if kind == "push":
        return SoftPush(**spec)
    if kind in ("hit", "hold"):
        return Hit(**spec)
    offset = np.array(spec.pop("offset"))
    home = Rig(robot, [], duration_s=0.1).data.body("tool").xpos
    return Block(point_m=tuple(home + offset), **spec)


def _check_push(rig: Rig, event: SoftPush) -> None:
    label = rig.runner.labels()[0]
    assert label.missed_target is False, label
    t, f = rig.times(), rig.forces(0)
    start = label.contact_start_s
    sel = (t > start + event.ramp_s + 0.1) & (t < start + event.duration_s - event.ramp_s - 0.1)
    along = f[sel] @ np.array(event.direction)
    allowed = max(TOLERANCE * event.force_n, FORCE_FLOOR_N)
    assert sel.sum() > 20 and np.max(np.abs(along - event.force_n)) < allowed, (
        along.min(), along.max())


def _check_hold(rig: Rig, event: Hit) -> None:
    label = rig.runner.labels()[0]
    assert label.missed_target is False, label
    t, f = rig.times(), rig.forces(event.human)
    start = label.contact_start_s
    sel = (t > start + HOLD_RAMP_S + 0.4) & (t < start + event.hold_s - HOLD_RAMP_S - 0.1)
    along = f[sel] @ np.array(label.direction)
    assert sel.sum() > 10
    allowed = max(TOLERANCE * event.hold_force_n, FORCE_FLOOR_N)
    assert np.max(np.abs(along - event.hold_force_n)) < allowed, (along.min(), along.max())


class PhaseLog:
    """Records person 0's behaviour phase once per control step (a ``Rig`` command hook)."""

    def __init__(self) -> None:
        self.t: list[float] = []
        self.phase: list[str] = []

    def __call__(self, rig: Rig, t: float) -> None:
        runtime = rig.runner._people[0].current
        self.t.append(t)
        self.phase.append("" if runtime is None else str(runtime.phase))

    def started(self, phase: str) -> float:
        return next(t for t, p in zip(self.t, self.phase, strict=True) if p == phase)


def _check_block(rig: Rig, event: Block, log: PhaseLog) -> None:
    t = rig.times()
    label = rig.runner.labels()[0]
    start = log.started("contact")
    hold = (t > start + 0.3) & (t < start + event.duration_s)
    hand = np.array([s.hand_pos_m[0] for s in rig.samples])[hold]
    touching = rig.active(0)[hold]
    free = hand[~touching]
    if free.size:
        assert np.max(np.linalg.norm(free - np.array(event.point_m), axis=1)) < 0.02
    along = np.linalg.norm(rig.forces(0)[hold], axis=1)
    assert along.max(initial=0.0) <= (1.0 + TOLERANCE) * event.max_force_n
    assert label.finished


@BOUNDED
@given(request=requests())
def test_every_request_is_done_or_refused_before_the_first_step(request) -> None:
    robot, spec = request
    try:
        behaviour = _make(robot, spec)
    except ValueError as error:  # on construction: out of the documented range
        assert re.match(rf"^{ARGUMENTS}: ", str(error)), error
        event(f"{spec['kind']}: refused on construction")
        return
    kind = spec["kind"]
    try:
        log = PhaseLog()
        # Walks may take longer than their nominal time (a far person, the speed limit).
        rig = Rig(robot, [behaviour], duration_s=behaviour.nominal_end_s + 3.0,
                  measure_substeps=kind == "hit", lwr4_hold_hz=4.0, command=log)
    except ValueError as error:  # at the reset: a part this robot lacks, or what the
        # person cannot do here (feasibility: the event, the argument, what is possible)
        text = str(error)
        assert re.match(rf"^{ARGUMENTS}: ", text), error
        assert text.startswith("target: unknown") or re.match(
            rf"^{ARGUMENTS}: events\[0\] \({type(behaviour).__name__}, human "
            rf"{behaviour.human}\): ", text), error
        event(f"{kind}: refused at the reset ({text.split(':', 1)[0]})")
        return
    event(f"{kind}: done")
    rig.run()
    if kind == "push":
        _check_push(rig, behaviour)
    elif kind == "hold":
        _check_hold(rig, behaviour)
    elif kind == "hit":
        label = rig.runner.labels()[0]
        assert label.missed_target is False, (label, rig.runner._records[0].first_contact_bodies)
    else:
        _check_block(rig, behaviour, log)
