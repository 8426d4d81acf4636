"""Tests of phri_envs.core.iso_ts15066 against ISO/TS 15066:2016 Tables A.2 and A.3.

The expected values are transcribed independently from ISO/TS 15066:2016 Tables A.2 and A.3
(docs/sources/iso_ts15066.md).
"""

from __future__ import annotations

import dataclasses
import doctest
import math
from collections.abc import Callable

import pytest

from phri_envs.core import iso_ts15066
from phri_envs.core.iso_ts15066 import (
    BODY_REGIONS,
    REGION_KEYS,
    max_relative_speed_m_s,
    permissible_force_n,
    permissible_pressure_n_per_cm2,
    reduced_mass_kg,
    region_of_geom,
    robot_effective_mass_kg,
    transferable_energy_j,
)

# Table A.2 F (N), Table A.3 K (N/mm) and m_H (kg), in Table A.2's order.
TABLES = {
    "skull_forehead": (130.0, 150.0, 4.4),
    "face": (65.0, 75.0, 4.4),
    "neck": (150.0, 50.0, 1.2),
    "back_shoulders": (210.0, 35.0, 40.0),
    "chest": (140.0, 25.0, 40.0),
    "abdomen": (110.0, 10.0, 40.0),
    "pelvis": (180.0, 25.0, 40.0),
    "upper_arms_elbows": (150.0, 30.0, 3.0),
    "lower_arms_wrists": (160.0, 40.0, 2.0),
    "hands_fingers": (140.0, 75.0, 0.6),
    "thighs_knees": (220.0, 50.0, 75.0),
    "lower_legs": (130.0, 60.0, 75.0),
}


def test_region_keys_are_exactly_the_twelve_iso_regions() -> None:
    assert tuple(BODY_REGIONS) == tuple(TABLES)
    assert tuple(TABLES) == REGION_KEYS
    assert all(BODY_REGIONS[key].key == key for key in BODY_REGIONS)


@pytest.mark.parametrize("key", list(TABLES))
def test_force_spring_constant_and_mass_equal_tables(key: str) -> None:
    force_n, spring_n_per_mm, mass_kg = TABLES[key]
    region = BODY_REGIONS[key]
    assert region.quasi_static_force_n == force_n
    assert region.spring_constant_n_per_m == spring_n_per_mm * 1000.0
    assert region.effective_mass_kg == mass_kg
    assert region.transient_factor == 2.0
    assert region.transient_allowed == (key not in ("skull_forehead", "face"))


def test_pressure_values_of_a_few_areas() -> None:
    hands = BODY_REGIONS["hands_fingers"]
    assert hands.max_pressure_n_per_cm2 == {
        "forefinger_pad": 300.0,
        "forefinger_end_joint": 280.0,
        "thenar_eminence": 200.0,
        "palm": 260.0,
        "back_of_hand": 200.0,
    }
    assert hands.max_pressure_non_dominant_n_per_cm2["forefinger_pad"] == 270.0
    assert hands.max_pressure_non_dominant_n_per_cm2["forefinger_end_joint"] == 220.0
    assert hands.max_pressure_non_dominant_n_per_cm2["back_of_hand"] == 190.0
    assert hands.max_pressure_non_dominant_n_per_cm2["palm"] == 260.0
    assert BODY_REGIONS["skull_forehead"].max_pressure_n_per_cm2 == {
        "forehead": 130.0,
        "temple": 110.0,
    }
    assert BODY_REGIONS["chest"].max_pressure_n_per_cm2["sternum"] == 120.0
    assert BODY_REGIONS["lower_arms_wrists"].max_pressure_n_per_cm2["radial_bone"] == 190.0
    assert BODY_REGIONS["lower_legs"].max_pressure_n_per_cm2["middle_of_shin"] == 220.0


def test_transient_doubles_force_and_pressure_except_head() -> None:
    assert permissible_force_n("hands_fingers", transient=False) == 140.0
    assert permissible_force_n("hands_fingers", transient=True) == 280.0
    assert permissible_force_n(BODY_REGIONS["chest"], transient=True) == 280.0
    # Transient contact is not permitted on skull/forehead and face: the quasi-static limit.
    assert permissible_force_n("skull_forehead", transient=True) == 130.0
    assert permissible_force_n("face", transient=True) == 65.0
    assert permissible_pressure_n_per_cm2("hands_fingers", "palm", transient=True) == 520.0
    assert (
        permissible_pressure_n_per_cm2(
            "hands_fingers", "forefinger_pad", transient=False, dominant_hand=False
        )
        == 270.0
    )
    assert permissible_pressure_n_per_cm2("face", "masticatory_muscle", transient=True) == 110.0


def test_kr5_worked_example_of_reference() -> None:
    """docs/sources/iso_ts15066.md: KR5, M = 17.26 kg, m_L = 5 kg, transient contact on the hand."""
    m_r = robot_effective_mass_kg(17.26, 5.0)
    assert m_r == pytest.approx(13.63)
    energy_j = transferable_energy_j("hands_fingers", transient=True)
    assert energy_j == pytest.approx(280.0**2 / (2.0 * 75000.0))
    assert round(energy_j, 2) == 0.52
    speed_m_s = max_relative_speed_m_s("hands_fingers", m_r, transient=True)
    assert speed_m_s == pytest.approx(1.35, abs=0.005)
    # Same energy through the two-body side: E = 1/2 mu v^2.
    mu_kg = reduced_mass_kg(0.6, m_r)
    assert 0.5 * mu_kg * speed_m_s**2 == pytest.approx(energy_j)


def test_reduced_mass() -> None:
    assert reduced_mass_kg(2.0, 2.0) == pytest.approx(1.0)
    assert reduced_mass_kg(0.6, 13.63) == pytest.approx(reduced_mass_kg(13.63, 0.6))
    assert reduced_mass_kg(0.6, math.inf) == 0.6
    assert reduced_mass_kg(0.6, 13.63) < 0.6


def test_energy_is_quasi_static_for_the_face_even_if_transient() -> None:
    assert transferable_energy_j("face", transient=True) == pytest.approx(65.0**2 / 150000.0)


@pytest.mark.parametrize(
    ("name", "region"),
    [
        ("hands_fingers__palm_left", "hands_fingers"),
        ("hands_fingers__palm_left_visual", "hands_fingers"),
        ("human0/lower_arms_wrists__forearm_right", "lower_arms_wrists"),
        ("scene/human1/chest__sternum", "chest"),
        ("human12/skull_forehead__forehead", "skull_forehead"),
    ],
)
def test_region_of_geom_parses_prefixed_names(name: str, region: str) -> None:
    assert region_of_geom(name) == region


@pytest.mark.parametrize(
    "name",
    [
        "",
        "floor",
        "link1",
        "human0/floor",
        "palm_left",
        "hands__palm_left",
        "hands_fingers__",
        "hands_fingers_palm_left",
        "hands_fingers__palm/left",
        "human0/",
    ],
)
def test_region_of_geom_rejects_names_without_region(name: str) -> None:
    with pytest.raises(ValueError, match="hands_fingers"):
        region_of_geom(name)


@pytest.mark.parametrize(
    ("call", "argument"),
    [
        (lambda: permissible_force_n("hand", transient=True), "region"),
        (lambda: transferable_energy_j("HANDS_FINGERS", transient=True), "region"),
        (lambda: robot_effective_mass_kg(0.0, 5.0), "moving_mass_kg"),
        (lambda: robot_effective_mass_kg(17.26, -1.0), "payload_kg"),
        (lambda: reduced_mass_kg(0.0, 13.63), "human_mass_kg"),
        (lambda: reduced_mass_kg(0.6, -1.0), "robot_mass_kg"),
        (lambda: reduced_mass_kg(math.nan, 1.0), "human_mass_kg"),
        (lambda: max_relative_speed_m_s("hands_fingers", 0.0, transient=True),
         "robot_effective_mass_kg"),
        (lambda: permissible_pressure_n_per_cm2("chest", "palm", transient=False), "area"),
    ],
)
def test_invalid_arguments_raise_naming_the_argument(
    call: Callable[[], object], argument: str
) -> None:
    with pytest.raises(ValueError, match=argument):
        call()


def test_unknown_region_lists_valid_choices() -> None:
    with pytest.raises(ValueError) as excinfo:
        permissible_force_n("knee", transient=False)
    message = str(excinfo.value)
    assert all(key in message for key in REGION_KEYS)


def test_regions_are_read_only() -> None:
    region = BODY_REGIONS["hands_fingers"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        region.quasi_static_force_n = 1000.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        region.max_pressure_n_per_cm2["palm"] = 1000.0  # type: ignore[index]
    with pytest.raises(TypeError):
        BODY_REGIONS["hands_fingers"] = region  # type: ignore[index]
    assert hash(region) == hash(BODY_REGIONS["hands_fingers"])


def test_module_docstring_example() -> None:
    result = doctest.testmod(iso_ts15066, raise_on_error=False, verbose=False)
    assert result.attempted >= 3
    assert result.failed == 0
