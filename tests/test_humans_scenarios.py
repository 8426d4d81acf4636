"""Scenarios: validation of behaviours and timelines, the named scenarios' labels, the random
family's seeding, and short scenarios played on the simulator."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from phri_envs.humans import (
    SCENARIOS,
    Approach,
    Block,
    Hit,
    Idle,
    Retreat,
    Scenario,
    ScenarioRunner,
    SoftPush,
    make_scenario,
)
from phri_envs.robots.registry import make_world
from tests.test_humans_support import Rig

ROBOTS = ("kr5", "lwr4")

# Mariotti et al. Sec. IV, the times of Figs. 4-9 (s).
KR5_PAPER_CONTACTS_S = (16.0, 22.4, 30.4, 46.0, 58.0, 68.0, 71.0)


def _planned_labels(robot: str, scenario: Scenario):
    world = make_world(robot)
    world.reset()
    runner = ScenarioRunner(scenario)
    runner.reset(world.model, world.data, np.random.default_rng(0))
    return runner, runner.labels()


# -- validation ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("make", "argument"),
    [
        (lambda: SoftPush(0.0, 3.0, -5.0, (1, 0, 0)), "force_n"),
        (lambda: SoftPush(0.0, 3.0, 500.0, (1, 0, 0)), "force_n"),
        (lambda: SoftPush(0.0, 0.5, 10.0, (1, 0, 0)), "duration_s"),
        (lambda: SoftPush(0.0, 3.0, 10.0, (0, 0, 0)), "direction"),
        (lambda: SoftPush(0.0, 3.0, 10.0, (1, 0)), "direction"),
        (lambda: SoftPush(-1.0, 3.0, 10.0, (1, 0, 0)), "t_start_s"),
        (lambda: SoftPush(0.0, 3.0, 10.0, (1, 0, 0), hand="middle"), "hand"),
        (lambda: SoftPush(0.0, 3.0, 10.0, (1, 0, 0), human=-1), "human"),
        (lambda: Hit(0.0, "tool", 2.5), "speed_m_s"),
        (lambda: Hit(0.0, "tool", 0.0), "speed_m_s"),
        (lambda: Hit(0.0, "elbow", 1.0), "target"),
        (lambda: Hit(0.0, "link0", 1.0), "target"),
        (lambda: Hit(0.0, "tool", 1.0, hold_s=2.0), "hold_force_n"),
        (lambda: Hit(0.0, "tool", 1.0, hold_force_n=10.0), "hold_force_n"),
        (lambda: Hit(0.0, "tool", 1.0, hold_s=-1.0, hold_force_n=10.0), "hold_s"),
        (lambda: Hit(0.0, "tool", 1.0, direction=(np.nan, 0, 0)), "direction"),
        (lambda: Approach(0.0, 2.0, 0.3), "speed_m_s"),
        (lambda: Approach(0.0, 1.0, 0.0), "stop_distance_m"),
        (lambda: Idle(0.0, 0.0), "duration_s"),
        (lambda: Retreat(0.0, speed_m_s=1.7), "speed_m_s"),
        (lambda: Block(0.0, 2.0, max_force_n=-1.0), "max_force_n"),
        (lambda: Block(0.0, 2.0, point_m=(1.0, 2.0)), "point_m"),
    ],
)
def test_bad_behaviour_arguments_raise_naming_the_argument(make, argument) -> None:
    with pytest.raises(ValueError, match=rf"^{argument}\b") as error:
        make()
    text = str(error.value)
    assert any(word in text for word in ("must be", "valid choices", "expected"))


def test_iso_13855_speeds_are_the_limits() -> None:
    assert Hit(0.0, "tool", 2.0).speed_m_s == 2.0
    assert Approach(0.0, 1.6, 0.3).speed_m_s == 1.6
    with pytest.raises(ValueError, match=r"speed_m_s: must be in \(0.0, 2.0\]"):
        Hit(0.0, "tool", 2.01)
    with pytest.raises(ValueError, match=r"speed_m_s: must be in \(0.0, 1.6\]"):
        Approach(0.0, 1.61, 0.3)


def test_behaviours_are_frozen_and_normalise_their_direction() -> None:
    push = SoftPush(0.0, 3.0, 10.0, [2.0, 0.0, 0.0])
    assert push.direction == (1.0, 0.0, 0.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        push.force_n = 3.0  # type: ignore[misc]


def test_scenario_rejects_overlapping_events_of_one_person() -> None:
    hit = Hit(1.0, "tool", 1.0)
    with pytest.raises(ValueError, match=r"^events: events 0 \(hit.*and 1 \(hit.*overlap"):
        Scenario(events=[hit, Hit(hit.nominal_end_s - 0.5, "tool", 1.0)], duration_s=30.0)
    # The same times for two people are fine, and so is back to back.
    Scenario(events=[hit, Hit(1.0, "link4", 1.0, human=1)], duration_s=30.0)
    Scenario(events=[hit, Hit(hit.nominal_end_s, "tool", 1.0)], duration_s=30.0)
    # An open-ended approach gives way to the next event.
    Scenario(events=[Approach(1.0, 1.0, 0.3), Hit(1.5, "tool", 1.0)], duration_s=30.0)


def test_scenario_duration_must_cover_the_events() -> None:
    hit = Hit(1.0, "tool", 1.0)
    with pytest.raises(ValueError, match=r"^duration_s: must cover every event"):
        Scenario(events=[hit], duration_s=hit.nominal_end_s - 0.1)
    with pytest.raises(ValueError, match=r"^duration_s"):
        Scenario(events=[hit], duration_s=-1.0)
    with pytest.raises(ValueError, match=r"^events: unknown behaviour"):
        Scenario(events=["hit"], duration_s=10.0)  # type: ignore[list-item]


def test_make_scenario_unknown_name_lists_the_valid_ones() -> None:
    with pytest.raises(ValueError, match=r"^scenario: unknown 'nope'; valid choices") as error:
        make_scenario("nope", "kr5", np.random.default_rng(0))
    for name in SCENARIOS:
        assert name in str(error.value)
    with pytest.raises(ValueError, match=r"^robot: unknown 'ur5'"):
        make_scenario("paper", "ur5", np.random.default_rng(0))
    kr5_only = make_scenario("paper", "kr5")
    with pytest.raises(ValueError, match=r"^scenario: 'paper' is for 'kr5'"):
        make_scenario(kr5_only, "lwr4")
    assert make_scenario(kr5_only, "kr5") is kr5_only


def test_runner_rejects_what_the_model_does_not_have() -> None:
    world = make_world("kr5")
    world.reset()
    with pytest.raises(ValueError, match=r"^human: event 0 names person 2"):
        ScenarioRunner(Scenario([Hit(0.0, "tool", 1.0, human=2)], 10.0)).reset(
            world.model, world.data
        )
    with pytest.raises(ValueError, match=r"^target: unknown 'link7' for this robot"):
        ScenarioRunner(Scenario([Hit(0.0, "link7", 1.0)], 10.0)).reset(world.model, world.data)
    runner = ScenarioRunner(Scenario([Hit(0.0, "link7", 1.0)], 10.0))
    lwr4 = make_world("lwr4")
    lwr4.reset()
    # The LWR4 has a link7, but a palm cannot meet that 2.5 cm disc under the wrist's
    # sphere without touching link6 first: refused, naming what this person can strike.
    with pytest.raises(ValueError, match=r"^target: events\[0\] \(Hit, human 0\): 'link7' "
                       r"cannot be struck .*'link6'.*targets this person can strike: \["
                       r"'tool', .*'link6'\]$"):
        runner.reset(lwr4.model, lwr4.data)
    ScenarioRunner(Scenario([Hit(0.0, "link6", 1.0)], 10.0)).reset(lwr4.model, lwr4.data)


# -- named scenarios ------------------------------------------------------------------------------


def test_kr5_paper_follows_mariotti_et_al_timeline() -> None:
    scenario = make_scenario("paper", "kr5", np.random.default_rng(0))
    assert scenario.robot == "kr5" and scenario.duration_s >= 75.0
    contacts = sorted(e.nominal_contact_s for e in scenario.events)
    np.testing.assert_allclose(contacts, KR5_PAPER_CONTACTS_S, atol=1e-9)
    runner, labels = _planned_labels("kr5", scenario)
    by_time = {round(scenario.events[lab.index].nominal_contact_s, 1): lab for lab in labels}
    expected = {
        16.0: ("soft_push", "intentional", "tool", 0, "intentional_contact"),
        22.4: ("hit", "accidental", "tool", 0, "ee_collision"),
        30.4: ("hit", "accidental", "tool", 0, "ee_collision"),
        46.0: ("hit", "accidental", "link4", 1, "body_collision"),
        58.0: ("hit", "accidental", "link4", 1, "body_collision"),
        68.0: ("soft_push", "intentional", "tool", 0, "intentional_contact"),
        71.0: ("hit", "accidental", "link4", 1, "collision_during_collaboration"),
    }
    for t, (kind, intent, target, human, contact_class) in expected.items():
        lab = by_time[t]
        assert (lab.kind, lab.intent, lab.target, lab.human, lab.contact_class) == (
            kind,
            intent,
            target,
            human,
            contact_class,
        ), t
        assert not lab.started and lab.contact_start_s is None
    # Impulsive versus extended contacts: ~4 s at 30.4 s, ~3 s at 58 s.
    assert by_time[30.4].hold_s == pytest.approx(4.0)
    assert by_time[58.0].hold_s == pytest.approx(3.0)
    assert by_time[22.4].hold_s == 0.0 and by_time[46.0].hold_s == 0.0
    # Ground-truth intent over time.
    assert runner.intent_of(0, 17.0) == "intentional"
    assert runner.intent_of(0, 22.4) == "accidental"
    assert runner.intent_of(1, 71.0) == "accidental" and runner.intent_of(0, 71.0) == "intentional"
    assert runner.intent_of(0, 5.0) == "none" and runner.contact_intent(0, 5.0) == "accidental"
    assert runner.contact_intent(0, 17.0) == "intentional"
    # During the push only the pushing hand on the end effector is intentional.
    assert runner.contact_intent(0, 17.0, "human0/hand_right", "tool") == "intentional"
    assert runner.contact_intent(0, 17.0, "human0/upper_arm_right", "link5") == "accidental"
    assert runner.contact_intent(0, 17.0, "human0/hand_right", "link4") == "accidental"
    assert runner.contact_intent(1, 71.0, "human1/hand_right", "tool") == "accidental"


def test_lwr4_paper_walks_in_blocks_the_path_and_releases() -> None:
    scenario = make_scenario("paper", "lwr4", np.random.default_rng(0))
    _, labels = _planned_labels("lwr4", scenario)
    assert [lab.kind for lab in labels] == ["approach", "block"]
    assert [lab.intent for lab in labels] == ["none", "accidental"]
    approach, block = scenario.events
    assert approach.t_start_s < block.t_start_s < block.nominal_end_s <= scenario.duration_s
    assert block.duration_s == pytest.approx(5.0)


SINGLE_EVENT = {
    "soft_push": [("soft_push", "intentional", "tool", 0)],
    "ee_hit": [("hit", "accidental", "tool", 0)],
    "clamp": [("hit", "accidental", "tool", 0)],
    "link_hit": [("hit", "accidental", "link4", 1)],
    "collab_and_body_hit": [
        ("soft_push", "intentional", "tool", 0),
        ("hit", "accidental", "link4", 1),
    ],
    "approach": [("approach", "none", "none", 0)],
}


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("name", sorted(SINGLE_EVENT))
def test_single_event_scenarios_labels(name: str, robot: str) -> None:
    scenario = make_scenario(name, robot, np.random.default_rng(0))
    _, labels = _planned_labels(robot, scenario)
    assert [(lab.kind, lab.intent, lab.target, lab.human) for lab in labels] == SINGLE_EVENT[name]
    for event in scenario.events:
        if event.nominal_contact_s is not None:
            assert event.nominal_contact_s == pytest.approx(
                4.0 if event.human == 0 else 7.0 if name == "collab_and_body_hit" else 4.0
            )
    if name == "clamp":
        assert labels[0].hold_s == pytest.approx(3.0)
    if name == "collab_and_body_hit":
        assert labels[1].contact_class == "collision_during_collaboration"


@pytest.mark.parametrize("robot", ROBOTS)
def test_random_family_draws_only_what_the_people_can_do(robot: str) -> None:
    """Every event the random family draws passes feasibility on its robot (the runner's
    reset would refuse it otherwise): 40 seeds."""
    world = make_world(robot)
    for seed in range(40):
        world.reset()
        scenario = make_scenario("random", robot, np.random.default_rng(seed))
        ScenarioRunner(scenario, robot=robot).reset(world.model, world.data)


@pytest.mark.parametrize("robot", ROBOTS)
def test_random_family_same_seed_same_scenario(robot: str) -> None:
    first = make_scenario("random", robot, np.random.default_rng(11))
    again = make_scenario("random", robot, np.random.default_rng(11))
    other = make_scenario("random", robot, np.random.default_rng(12))
    assert first == again
    assert first != other
    kinds = {
        e.kind
        for seed in range(8)
        for e in make_scenario("random", robot, np.random.default_rng(seed)).events
    }
    assert {"soft_push", "hit", "approach", "idle", "retreat"} <= kinds
    holds = [
        e
        for seed in range(8)
        for e in make_scenario("random", robot, np.random.default_rng(seed)).events
        if isinstance(e, Hit) and e.hold_s > 0
    ]
    assert holds  # clamps too
    for e in first.events:
        assert e.nominal_end_s <= first.duration_s


# -- played on the simulator ------------------------------------------------------------------


def test_ee_hit_scenario_labels_its_contact_on_the_kr5() -> None:
    scenario = make_scenario("ee_hit", "kr5", np.random.default_rng(0))
    rig = Rig("kr5", list(scenario.events), duration_s=scenario.duration_s).run()
    (label,) = rig.runner.labels()
    assert label.finished and label.robot_bodies == ("tool",)
    assert label.contact_start_s == pytest.approx(4.0, abs=0.05)
    assert label.contact_end_s - label.contact_start_s < 0.05  # impulsive
    assert label.t_end_s == pytest.approx(scenario.events[0].nominal_end_s, abs=0.1)
    i = rig.first_contact(0)
    assert abs(rig.samples[i].t_s - label.contact_start_s) <= rig.dt_s
    assert rig.runner.intent_of(0, label.contact_start_s) == "accidental"
    assert rig.runner.done


def test_collab_and_body_hit_on_the_lwr4() -> None:
    scenario = make_scenario("collab_and_body_hit", "lwr4", np.random.default_rng(0))
    rig = Rig("lwr4", list(scenario.events), duration_s=scenario.duration_s).run()
    push, hit = rig.runner.labels()
    assert push.contact_start_s == pytest.approx(4.0, abs=0.3)
    # The arm gives way under the push (soft joint PD): the strike lands a little late.
    assert hit.contact_start_s == pytest.approx(7.0, abs=0.2)
    assert push.contact_start_s < hit.contact_start_s < push.contact_end_s
    assert hit.contact_class == "collision_during_collaboration"
    assert push.robot_bodies == ("tool",) and hit.robot_bodies == ("link4",)
    # Both people touched the robot at the same time, the intents stay apart.
    t = hit.contact_start_s
    assert rig.runner.intent_of(0, t) == "intentional"
    assert rig.runner.intent_of(1, t) == "accidental"
