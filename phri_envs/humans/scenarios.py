"""Named scenarios: ``SCENARIOS[name](robot, np_random) -> Scenario``.

``robot`` is a registered robot's name (``phri_envs.robots.robot_names()``); every scenario
but "paper" works for any of them (a robot's paper experiment is its spec's
``paper_scenario``; the random family strikes its spec's ``random_targets``). What happens:

- ``"paper"``, KR5: Mariotti et al. Sec. IV. A soft push starts a collaboration (touch at
  16 s); an impulsive hit on the tool (22.4 s); a hit followed by 4 s of contact (30.4 s);
  an impulsive hit on link 4 (46 s); 3 s of extended contact on the arm (58 s); human 0
  guides the tool (68-75 s) while human 1 hits the arm (71 s). 80 s.
- ``"paper"``, LWR4: the LWR4 energy paper Sec. 4.2. While the robot shuttles between A and
  B, a person walks up (2 s) and puts a hand into its path (in place at 7 s, where the tool
  was at 5 s), holds it there 5 s against the robot, releases it and leaves. 16 s.
- ``"soft_push"``, any robot: human 0 pushes the tool, 15 N toward the robot for 4 s
  (touch at 4 s).
- ``"ee_hit"``, any robot: human 0 hits the tool at 1.0 m/s (4 s).
- ``"clamp"``, any robot: human 0 hits the tool at 0.5 m/s and stays pressed 3 s with 25 N
  (4 s).
- ``"link_hit"``, any robot with a link 4: human 1 hits it from the side at 1.0 m/s (4 s).
- ``"collab_and_body_hit"``, any robot with a link 4: human 0 pushes the tool for 6 s
  (touch at 4 s) while human 1 hits link 4 (7 s).
- ``"approach"``, any robot: human 0 walks toward the robot at 1.0 m/s and stops 0.3 m
  from it.
- ``"random"``, any robot: 2 to 4 events per person; types, times, targets, directions and
  magnitudes drawn from ``np_random`` (same seed, same scenario).

Times are nominal contact times (a robot that holds still); the labels of
:class:`~phri_envs.humans.scenario.ScenarioRunner` report the real ones. Human 0 faces the
robot along -x, human 1 along -y (both scenes). Targets suit those vantage points: from
human 0's side the tool (and the KR5's wrist) is in front; link 4 is struck from human 1's
side, across the arm.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from types import MappingProxyType

import numpy as np

from phri_envs.humans.behaviours import (
    Approach,
    Behaviour,
    Block,
    Hit,
    Idle,
    Retreat,
    SoftPush,
)
from phri_envs.humans.scenario import Scenario
from phri_envs.robots.registry import KR5, LWR4, get_robot, robot_names

ScenarioFactory = Callable[[str, np.random.Generator], Scenario]
"""``(robot, np_random) -> Scenario``."""

TOWARD_ROBOT_FROM_HUMAN0 = (-1.0, 0.0, 0.0)
"""Human 0 stands on the +x side facing -x: a push toward the robot's base."""

def _check_robot(robot: str, name: str) -> None:
    if robot not in robot_names():
        raise ValueError(f"robot: scenario {name!r} is for {list(robot_names())}, got "
                         f"{robot!r}")


def kr5_paper_scenario() -> Scenario:
    """Mariotti et al. Sec. IV with the KR5 (module docstring): ``RobotSpec.paper_scenario``
    of the KR5."""
    events: list[Behaviour] = [
        SoftPush.touching_at(
            16.0,
            duration_s=3.0,
            force_n=15.0,
            direction=TOWARD_ROBOT_FROM_HUMAN0,
            return_to_rest=False,
        ),
        Hit.striking_at(
            22.4, target="tool", speed_m_s=1.0, walk_s=0.8, reach_s=0.8, return_to_rest=False
        ),
        Hit.striking_at(
            30.4, target="tool", speed_m_s=0.8, hold_s=4.0, hold_force_n=20.0, walk_s=1.0
        ),
        Hit.striking_at(46.0, target="link4", speed_m_s=1.0, human=1),
        Hit.striking_at(
            58.0, target="link4", speed_m_s=0.6, hold_s=3.0, hold_force_n=25.0, human=1
        ),
        SoftPush.touching_at(
            68.0, duration_s=7.0, force_n=12.0, direction=TOWARD_ROBOT_FROM_HUMAN0
        ),
        Hit.striking_at(71.0, target="link4", speed_m_s=1.0, human=1),
    ]
    return Scenario(events=events, duration_s=80.0, name="paper", robot=KR5.name)


#: Midpoint of LWR4Energy-v1's A-B path: the flange at ``home`` (world, m), where the robot
#: passes at full speed. ``tests/test_energy_shield.py`` checks it against the env's path.
LWR4_PATH_MIDPOINT_M = (0.5500, 0.0, 0.4215)


def lwr4_paper_scenario() -> Scenario:
    """The LWR4 energy paper's Sec. 4.2 (module docstring): ``RobotSpec.paper_scenario`` of
    the LWR4."""
    events: list[Behaviour] = [
        Approach(t_start_s=2.0, speed_m_s=1.2, stop_distance_m=0.8),
        Block(t_start_s=5.0, duration_s=5.0, point_m=LWR4_PATH_MIDPOINT_M, max_force_n=60.0,
              walk_s=1.0),
    ]
    return Scenario(events=events, duration_s=16.0, name="paper", robot=LWR4.name)


def paper(robot: str, np_random: np.random.Generator | None = None) -> Scenario:
    """The paper's experiment for that robot (``RobotSpec.paper_scenario``; module
    docstring)."""
    del np_random
    _check_robot(robot, "paper")
    return get_robot(robot).make_paper_scenario()


def soft_push(robot: str, np_random: np.random.Generator | None = None) -> Scenario:
    """Human 0 pushes the tool toward the robot, 15 N for 4 s."""
    del np_random
    _check_robot(robot, "soft_push")
    push = SoftPush.touching_at(
        4.0, duration_s=4.0, force_n=15.0, direction=TOWARD_ROBOT_FROM_HUMAN0
    )
    return Scenario(
        events=[push], duration_s=push.nominal_end_s + 1.0, name="soft_push", robot=robot
    )


def ee_hit(robot: str, np_random: np.random.Generator | None = None) -> Scenario:
    """Human 0 hits the tool at 1 m/s."""
    del np_random
    _check_robot(robot, "ee_hit")
    hit = Hit.striking_at(4.0, target="tool", speed_m_s=1.0)
    return Scenario(events=[hit], duration_s=hit.nominal_end_s + 1.0, name="ee_hit", robot=robot)


def clamp(robot: str, np_random: np.random.Generator | None = None) -> Scenario:
    """Human 0 hits the tool at 0.5 m/s and stays pressed 3 s with 25 N."""
    del np_random
    _check_robot(robot, "clamp")
    hit = Hit.striking_at(4.0, target="tool", speed_m_s=0.5, hold_s=3.0, hold_force_n=25.0)
    return Scenario(events=[hit], duration_s=hit.nominal_end_s + 1.0, name="clamp", robot=robot)


def link_hit(robot: str, np_random: np.random.Generator | None = None) -> Scenario:
    """Human 1 hits link 4 from the side at 1 m/s."""
    del np_random
    _check_robot(robot, "link_hit")
    hit = Hit.striking_at(4.0, target="link4", speed_m_s=1.0, human=1)
    return Scenario(events=[hit], duration_s=hit.nominal_end_s + 1.0, name="link_hit", robot=robot)


def collab_and_body_hit(robot: str, np_random: np.random.Generator | None = None) -> Scenario:
    """Human 0 pushes the tool for 6 s while human 1 hits link 4."""
    del np_random
    _check_robot(robot, "collab_and_body_hit")
    push = SoftPush.touching_at(
        4.0, duration_s=6.0, force_n=12.0, direction=TOWARD_ROBOT_FROM_HUMAN0
    )
    hit = Hit.striking_at(7.0, target="link4", speed_m_s=1.0, human=1)
    end = max(push.nominal_end_s, hit.nominal_end_s) + 1.0
    return Scenario(events=[push, hit], duration_s=end, name="collab_and_body_hit", robot=robot)


def approach(robot: str, np_random: np.random.Generator | None = None) -> Scenario:
    """Human 0 walks toward the robot at 1 m/s and stops 0.3 m from it."""
    del np_random
    _check_robot(robot, "approach")
    walk = Approach(t_start_s=1.0, speed_m_s=1.0, stop_distance_m=0.3)
    return Scenario(events=[walk], duration_s=10.0, name="approach", robot=robot)


RANDOM_KINDS: tuple[str, ...] = ("soft_push", "hit", "clamp", "approach", "idle")
"""Event types the random family draws from."""


def random_scenario(
    robot: str, np_random: np.random.Generator, *, n_events_range: tuple[int, int] = (2, 4)
) -> Scenario:
    """A random timeline drawn from ``np_random`` (same generator state, same scenario).

    Per person (0 and 1), ``n_events_range`` events (inclusive), each of a kind drawn from
    :data:`RANDOM_KINDS`, separated by gaps of 0.5 to 3 s:

    - soft push (human 0 only; human 1 hits instead, and so does human 0 on a robot whose
      ``RobotSpec.random_push_tilt_max_deg`` is None): force 8-30 N for 2-6 s, direction
      toward the robot turned by up to 40 deg about the vertical and tilted by up to that
      angle (15 deg on the KR5, horizontal on the LWR4);
    - hit: a target of the robot's ``RobotSpec.random_targets`` for that person, 0.3-1.8
      m/s, along the default direction;
    - clamp: a hit at 0.3-1.0 m/s pressed for 1-4 s with 10-40 N;
    - approach: 0.5-1.5 m/s to 0.2-0.6 m, then a retreat;
    - idle: 1-3 s.
    """
    _check_robot(robot, "random")
    low, high = n_events_range
    events: list[Behaviour] = []
    for human in (0, 1):
        t = float(np_random.uniform(0.5, 3.0))
        for _ in range(int(np_random.integers(low, high + 1))):
            kind = RANDOM_KINDS[int(np_random.integers(len(RANDOM_KINDS)))]
            if kind == "soft_push" and (
                    human != 0 or get_robot(robot).random_push_tilt_max_deg is None):
                kind = "hit"
            made = _random_event(kind, robot, human, t, np_random)
            events.extend(made)
            t = max(_busy_until(e) for e in made) + float(np_random.uniform(0.5, 3.0))
    end = max(_busy_until(e) for e in events) + 1.0
    return Scenario(events=events, duration_s=end, name="random", robot=robot)


RETREAT_ALLOWANCE_S = 4.0
"""Time the random family leaves for a retreat (1.6 m at 1 m/s, minimum-jerk: 3 s)."""


def _busy_until(event: Behaviour) -> float:
    """When a random event is over: its nominal end, with walking time for a retreat."""
    if isinstance(event, Retreat):
        return event.t_start_s + RETREAT_ALLOWANCE_S
    return event.nominal_end_s


def _random_event(
    kind: str, robot: str, human: int, t: float, rng: np.random.Generator
) -> list[Behaviour]:
    if kind == "soft_push":
        yaw = np.deg2rad(rng.uniform(-40.0, 40.0))
        tilt_max = get_robot(robot).random_push_tilt_max_deg or 0.0
        tilt = np.deg2rad(rng.uniform(-tilt_max, tilt_max))
        direction = (-np.cos(yaw) * np.cos(tilt), np.sin(yaw) * np.cos(tilt), np.sin(tilt))
        return [
            SoftPush(
                t_start_s=t,
                duration_s=float(rng.uniform(2.0, 6.0)),
                force_n=float(rng.uniform(8.0, 30.0)),
                direction=direction,
                human=human,
            )
        ]
    targets = get_robot(robot).random_targets[human]
    if kind == "hit":
        target = targets[int(rng.integers(len(targets)))]
        return [Hit(t, target=target, speed_m_s=float(rng.uniform(0.3, 1.8)), human=human)]
    if kind == "clamp":
        target = targets[int(rng.integers(len(targets)))]
        return [
            Hit(
                t,
                target=target,
                speed_m_s=float(rng.uniform(0.3, 1.0)),
                hold_s=float(rng.uniform(1.0, 4.0)),
                hold_force_n=float(rng.uniform(10.0, 40.0)),
                human=human,
            )
        ]
    if kind == "approach":
        walk = Approach(
            t,
            speed_m_s=float(rng.uniform(0.5, 1.5)),
            stop_distance_m=float(rng.uniform(0.2, 0.6)),
            human=human,
        )
        # Walking 1.5 m takes under 4 s at these speeds; then the person goes back.
        return [walk, Retreat(t + 4.0 + float(rng.uniform(0.5, 2.0)), human=human)]
    return [Idle(t, duration_s=float(rng.uniform(1.0, 3.0)), human=human)]


SCENARIOS: Mapping[str, ScenarioFactory] = MappingProxyType(
    {
        "paper": paper,
        "soft_push": soft_push,
        "ee_hit": ee_hit,
        "clamp": clamp,
        "link_hit": link_hit,
        "collab_and_body_hit": collab_and_body_hit,
        "approach": approach,
        "random": random_scenario,
    }
)
"""Scenario factories by name (module docstring: which robot each one is for)."""



def make_scenario(
    name_or_scenario: str | Scenario, robot: str, np_random: np.random.Generator | None = None
) -> Scenario:
    """A scenario by name (``SCENARIOS``) for ``robot``, or a ``Scenario`` passed through.

    Args:
        name_or_scenario: a key of :data:`SCENARIOS` or a :class:`Scenario`.
        robot: a registered robot's name.
        np_random: the episode's generator (the random family draws from it; a fresh
            unseeded one if None).

    Raises:
        ValueError: an unknown name (listing the valid ones), an unknown robot, or a
            ``Scenario`` written for another robot.
    """
    if robot not in robot_names():
        raise ValueError(f"robot: unknown {robot!r}; valid choices: {list(robot_names())}")
    if isinstance(name_or_scenario, Scenario):
        if name_or_scenario.robot not in (None, robot):
            raise ValueError(
                f"scenario: {name_or_scenario.name!r} is for {name_or_scenario.robot!r}, "
                f"not {robot!r}"
            )
        return name_or_scenario
    if not isinstance(name_or_scenario, str) or name_or_scenario not in SCENARIOS:
        raise ValueError(
            f"scenario: unknown {name_or_scenario!r}; valid choices: {sorted(SCENARIOS)}"
        )
    rng = np_random if np_random is not None else np.random.default_rng()
    return SCENARIOS[name_or_scenario](robot, rng)
