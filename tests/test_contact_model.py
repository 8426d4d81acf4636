"""MuJoCo contact parameters of the human model against ISO/TS 15066's two-body spring."""

from __future__ import annotations

import math

import pytest

from phri_envs.core.iso_ts15066 import BODY_REGIONS, reduced_mass_kg
from phri_envs.sim.contact_model import (
    CONTACT_DAMPING_RATIO,
    contact_solref,
    impact_peak_force_n,
)

# Regions that reach the robot, with their Table A.3 effective mass (segment vs fixed link).
STRUCK_REGIONS = ("hands_fingers", "lower_arms_wrists", "upper_arms_elbows", "skull_forehead",
                  "chest", "neck")


@pytest.mark.parametrize("key", STRUCK_REGIONS)
@pytest.mark.parametrize("speed_m_s", [0.1, 0.5, 1.0, 2.0])
def test_impact_peak_force_is_the_iso_two_body_value(key: str, speed_m_s: float) -> None:
    """F_peak = v sqrt(m K) within 3.5 % (ISO/TS 15066 Annex A), from 0.1 to 2 m/s."""
    region = BODY_REGIONS[key]
    mass_kg = region.effective_mass_kg
    stiffness = region.spring_constant_n_per_m
    peak_n = impact_peak_force_n(stiffness, mass_kg, speed_m_s, contact_solref(key, mass_kg))
    assert peak_n == pytest.approx(speed_m_s * math.sqrt(mass_kg * stiffness), rel=0.035)


def test_peak_does_not_depend_on_friction_with_elliptic_cones() -> None:
    """With pyramidal cones it would: that is why the robot files set elliptic ones."""
    solref = contact_solref("hands_fingers", 0.6)
    elliptic = [impact_peak_force_n(75_000.0, 0.6, 1.0, solref, friction=mu) for mu in (0.3, 1.0)]
    assert elliptic[0] == pytest.approx(elliptic[1], rel=1e-6)
    pyramidal = [
        impact_peak_force_n(75_000.0, 0.6, 1.0, solref, friction=mu, cone="pyramidal")
        for mu in (0.3, 1.0)
    ]
    assert pyramidal[0] > 1.2 * pyramidal[1]


def test_solref_is_stiffness_per_unit_effective_mass() -> None:
    for key, region in BODY_REGIONS.items():
        mu_kg = reduced_mass_kg(region.effective_mass_kg, 9.0)
        k, b = contact_solref(key, mu_kg)
        assert -k * mu_kg == pytest.approx(region.spring_constant_n_per_m, rel=1e-12)
        assert -b == pytest.approx(2.0 * CONTACT_DAMPING_RATIO * math.sqrt(-k), rel=1e-12)
    assert contact_solref("hands_fingers", 0.6) == pytest.approx(
        (-125_000.0, -2.0 * CONTACT_DAMPING_RATIO * math.sqrt(125_000.0))
    )


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"effective_mass_kg": 0.0}, "effective_mass_kg"),
        ({"effective_mass_kg": math.inf}, "effective_mass_kg"),
        ({"effective_mass_kg": 0.6, "damping_ratio": -0.1}, "damping_ratio"),
    ],
)
def test_bad_arguments_name_the_argument(kwargs: dict[str, float], argument: str) -> None:
    with pytest.raises(ValueError, match=argument):
        contact_solref("hands_fingers", **kwargs)
    with pytest.raises(ValueError, match="region"):
        contact_solref("hand", 0.6)
