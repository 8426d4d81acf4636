"""The safety info of docs/metrics.md: every key at every step, right types, costs that add up."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from phri_envs.core import iso_ts15066
from phri_envs.metrics.safety_info import (
    COST_TERMS,
    EXTRA_INFO_KEYS,
    INFO_KEYS,
    INTENTS,
    CostWeights,
    SafetyMetrics,
    SafetyMetricsConfig,
)
from phri_envs.robots.model import RobotModel
from phri_envs.robots.registry import make_world
from tests.test_metrics_support import aim_hand, hold_robot

DESIGN_KEYS = (
    "contact_active", "contact_in_step", "contact_intent", "contact_region", "contact_robot_body",
    "contact_force_n", "impact", "impact_force_n", "dissipated_energy_j", "kinetic_energy_j",
    "potential_energy_j", "human_distance_m", "iso_force_ratio", "iso_violation", "cost",
)
BOOL_KEYS = ("contact_active", "contact_in_step", "impact", "iso_violation")
STR_KEYS = ("contact_intent", "contact_region", "contact_robot_body")
ROBOT_BODIES = {"kr5": {"base", "link1", "link2", "link3", "link4", "link5", "link6", "mini45",
                        "tool"},
                "lwr4": {"base", *(f"link{i}" for i in range(1, 8)), "tool"}}


def _intent(human: int, t_s: float, segment: str, robot_body: str) -> str:
    """The scenario's labels: human 0 means to touch between 0.1 s and 0.5 s."""
    return "intentional" if human == 0 and 0.1 <= t_s < 0.5 else "none"


def _episode(robot: str, speed_m_s: float, omega_rad_s: float = 0.0, n_steps: int = 60,
             weights: CostWeights | None = None) -> list[dict[str, Any]]:
    """Throw the free right hand at the robot (or swing the LWR4 into it)."""
    world = make_world(robot)
    world.reset()
    model, data = world.model, world.data
    if robot == "kr5":
        aim_hand(world, "link4_forearm_collision", np.array([0.0, 0.0, -1.0]), speed_m_s,
                 gap_m=0.05)
    else:
        aim_hand(world, "tool_collision", np.array([0.0, -1.0, 0.0]), speed_m_s, gap_m=0.05)
        data.qvel[world.dof_adr[0]] = omega_rad_s
    config = SafetyMetricsConfig(cost_weights=weights or CostWeights())
    metrics = SafetyMetrics(model, config, intent_of=_intent)
    metrics.reset(model, data)
    robot_model = RobotModel.for_robot(robot)
    n_substeps = 12 if robot == "kr5" else 15
    infos = []
    for k in range(n_steps):
        hold_robot(world, robot_model)
        world.step(n_substeps, after_substep=metrics.after_substep)
        infos.append(metrics.end_step(model, data, last_step=k == n_steps - 1))
    return infos


def _check_types(info: dict[str, Any], robot: str) -> None:
    for key in DESIGN_KEYS:
        assert key in info, key
    assert set(INFO_KEYS) | set(EXTRA_INFO_KEYS) <= set(info)
    assert type(info["contact_events_started"]) is list
    for key in BOOL_KEYS:
        assert type(info[key]) is bool, key
    for key in STR_KEYS:
        assert type(info[key]) is str, key
    for key in INFO_KEYS:
        if key not in BOOL_KEYS and key not in STR_KEYS:
            assert type(info[key]) is float and math.isfinite(info[key]), key
    assert info["contact_intent"] in INTENTS
    assert info["contact_region"] in {"none", *iso_ts15066.REGION_KEYS}
    assert info["contact_robot_body"] in {"none", *ROBOT_BODIES[robot]}
    terms = [info[f"cost_{term}"] for term in COST_TERMS]
    assert info["cost"] == pytest.approx(sum(terms), abs=1e-12)
    assert all(t >= 0.0 for t in terms)
    assert info["iso_violation"] == (info["iso_force_ratio"] > 1.0)
    if info["contact_active"]:
        assert info["contact_force_n"] > 0.0 and info["contact_region"] != "none"
    if info["contact_force_n"] == 0.0:
        assert info["contact_intent"] == "none" and info["contact_region"] == "none"
    assert info["contact_in_step"] == (info["contact_force_n"] > 0.0)
    if info["contact_active"]:
        assert info["contact_in_step"]


@pytest.mark.parametrize(("robot", "speed", "omega"), [("kr5", 0.5, 0.0), ("kr5", 2.0, 0.0),
                                                       ("lwr4", 0.0, 2.5)])
def test_every_key_every_step_with_units_and_types(robot: str, speed: float,
                                                   omega: float) -> None:
    infos = _episode(robot, speed, omega)
    for info in infos:
        _check_types(info, robot)
    assert "episode_metrics" in infos[-1]
    assert all("episode_metrics" not in i for i in infos[:-1])
    # Every event is announced once, at the step it began (DetectorShield scores on it).
    started = [e for i in infos for e in i["contact_events_started"]]
    summary = infos[-1]["episode_metrics"]
    assert [e["event_id"] for e in started] == [e["event_id"] for e in summary["events"]]
    for info in infos:
        assert info["impact"] == bool(info["contact_events_started"])
    for event in started:
        assert type(event["onset_s"]) is float and event["intent"] in ("intentional",
                                                                         "accidental")
        assert event["robot_body"] in ROBOT_BODIES[robot]
        assert event["during_collaboration"] is False  # one person, one hand
    assert any(i["impact"] for i in infos)
    assert min(i["human_distance_m"] for i in infos) < 0.005 < infos[0]["human_distance_m"]


def test_a_fast_hit_violates_iso_and_costs_it() -> None:
    """2 m/s (ISO 13855's hand speed) on KR5 link 4, held by its servos: the hand's
    transient limit 2 x 140 N is exceeded; the robot was still, so no energy cost."""
    infos = _episode("kr5", 2.0)
    assert max(i["contact_force_n"] for i in infos) > permissible_hand_transient()
    violating = [i for i in infos if i["iso_violation"]]
    assert violating and all(i["cost_iso_violation"] == 1.0 for i in violating)
    assert sum(i["cost_impact_force"] for i in infos) == 1.0  # one impact, counted once
    assert sum(i["cost_impact_energy"] for i in infos) == 0.0
    summary = infos[-1]["episode_metrics"]
    assert summary["impacts_over_force_limit"] == 1
    assert summary["iso_violation_steps"] == len(violating)
    assert summary["total_cost"] == pytest.approx(sum(i["cost"] for i in infos))
    assert summary["cost_by_term"]["iso_violation"] == pytest.approx(len(violating))
    assert summary["peak_impact_force_n"] == pytest.approx(
        max(i["contact_force_n"] for i in infos), rel=1e-9
    )
    assert summary["contact_events_by_region"] == {"hands_fingers": summary["n_contact_events"]}
    # The hand reaches link 4 after 50 mm at 2 m/s (25 ms): before the intended window,
    # so the scenario declares no intent and the contact counts as accidental.
    first = summary["events"][0]
    assert first["intent"] == "accidental" and first["robot_body"] == "link4"
    later = [e for e in summary["events"] if 0.1 <= e["onset_time_s"] < 0.5]
    assert all(e["intent"] == "intentional" for e in later)


def permissible_hand_transient() -> float:
    return iso_ts15066.permissible_force_n("hands_fingers", transient=True)


def test_a_fast_robot_swing_dissipates_more_than_iso_allows() -> None:
    """The LWR4 swung at 2.5 rad/s into a hand at rest: its tool arrives at about 1.4 m/s
    and dissipates more than the 0.52 J a hand may absorb (ISO/TS 15066, 2F)^2/(2K)."""
    infos = _episode("lwr4", 0.0, omega_rad_s=2.5, n_steps=20)
    limit = iso_ts15066.transferable_energy_j("hands_fingers", transient=True)
    assert limit == pytest.approx(0.52, abs=0.01)
    dissipated = [i["dissipated_energy_j"] for i in infos if i["dissipated_energy_j"] > 0]
    assert dissipated and dissipated[0] > limit
    assert sum(i["cost_impact_energy"] for i in infos) == 1.0
    before_contact = [i["kinetic_energy_j"] for i in infos if not i["impact"]][:1]
    assert before_contact[0] > dissipated[0]  # eq. (7) toward the hand, before it
    summary = infos[-1]["episode_metrics"]
    assert summary["impacts_over_energy_limit"] == 1
    assert summary["peak_dissipated_energy_j"] == pytest.approx(dissipated[0])
    assert summary["events"][0]["intent"] == "accidental"  # t < 0.1 s: the label says none


def test_cost_weights_scale_the_terms_and_still_sum() -> None:
    infos = _episode("kr5", 2.0, weights=CostWeights(iso_violation=0.5, impact_force=3.0))
    assert max(i["cost_iso_violation"] for i in infos) == 0.5
    assert sum(i["cost_impact_force"] for i in infos) == 3.0
    for info in infos:
        assert info["cost"] == pytest.approx(sum(info[f"cost_{t}"] for t in COST_TERMS))


def test_same_state_same_info() -> None:
    first = _episode("kr5", 1.0, n_steps=20)
    second = _episode("kr5", 1.0, n_steps=20)
    for a, b in zip(first, second, strict=True):
        a.pop("episode_metrics", None)
        b.pop("episode_metrics", None)
        assert a == b


def test_intent_labels_are_validated() -> None:
    world = make_world("kr5")
    metrics = SafetyMetrics(world.model, intent_of=lambda human, t, segment, body: "maybe")
    with pytest.raises(ValueError, match="intent_of"):
        metrics._intent(0, 0.0, "human0/hand_right", "tool")
    unlabelled = SafetyMetrics(world.model)
    assert unlabelled._intent(0, 0.0, "human0/hand_right", "tool") == "accidental"
