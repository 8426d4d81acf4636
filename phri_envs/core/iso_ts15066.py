"""ISO/TS 15066:2016 Annex A (power and force limiting) as data and functions.

The body model of ISO/TS 15066:2016, Annex A, as the project uses it:

- Table A.2: maximum permissible quasi-static force ``F`` per body region and maximum
  permissible quasi-static pressure ``p`` of its body areas. Transient contact may reach
  ``TRANSIENT_FACTOR`` (2) times both, except on the skull/forehead and the face, where
  transient contact is not permitted.
- Table A.3: effective spring constant ``K`` and effective mass ``m_H`` per body region.
- The two-body energy model: ``E = F^2 / (2 K) = 1/2 mu v_rel^2`` with the reduced mass
  ``mu = (1/m_H + 1/m_R)^-1`` and the robot's effective mass ``m_R = M/2 + m_L``, hence
  ``v_rel,max = F / sqrt(mu K)``.

All values are transcribed from ISO/TS 15066:2016 Tables A.2 and A.3 (the tables, with
their source, are in ``docs/sources/iso_ts15066.md``); Table A.3's ``K`` is given there in
N/mm and stored here in N/m (times 1000). The module is pure stdlib and knows nothing of
MuJoCo; turning a region's ``K`` into MuJoCo contact parameters is
``phri_envs.sim.contact_model``'s job.

Example (``docs/sources/iso_ts15066.md``: KR5 with M = 17.26 kg, m_L = 5 kg, transient
contact on the hand):

>>> m_r = robot_effective_mass_kg(17.26, 5.0)
>>> round(transferable_energy_j("hands_fingers", transient=True), 2)
0.52
>>> round(max_relative_speed_m_s("hands_fingers", m_r, transient=True), 2)
1.35
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

__all__ = [
    "BODY_REGIONS",
    "REGION_KEYS",
    "TRANSIENT_FACTOR",
    "BodyRegion",
    "get_region",
    "max_relative_speed_m_s",
    "permissible_force_n",
    "permissible_pressure_n_per_cm2",
    "reduced_mass_kg",
    "region_of_geom",
    "robot_effective_mass_kg",
    "transferable_energy_j",
]

TRANSIENT_FACTOR: float = 2.0
"""ISO/TS 15066 Annex A: transient contact may reach twice the quasi-static F and p."""


@dataclass(frozen=True)
class BodyRegion:
    """One body region of ISO/TS 15066:2016 Annex A (Tables A.2 and A.3).

    Attributes:
        key: Identifier used in code and in human geom names (``<region>__<part>``).
        name: The region as named in Table A.2.
        quasi_static_force_n: Maximum permissible quasi-static force F (Table A.2), N.
        max_pressure_n_per_cm2: Maximum permissible quasi-static pressure of each body
            area of the region (Table A.2), N/cm^2; for the hands the dominant-hand values.
        max_pressure_non_dominant_n_per_cm2: The same for the non-dominant hand; equal to
            ``max_pressure_n_per_cm2`` for regions without handedness and for hand areas
            that Table A.2 lists once.
        transient_allowed: Whether transient contact is permitted (Table A.2: not on the
            skull/forehead nor the face).
        spring_constant_n_per_m: Effective spring constant K (Table A.3, N/mm x 1000), N/m.
        effective_mass_kg: Effective mass m_H of the region (Table A.3), kg.
        transient_factor: Factor on F and p for transient contact where permitted.
    """

    key: str
    name: str
    quasi_static_force_n: float
    max_pressure_n_per_cm2: Mapping[str, float] = field(hash=False)
    max_pressure_non_dominant_n_per_cm2: Mapping[str, float] = field(hash=False)
    transient_allowed: bool
    spring_constant_n_per_m: float
    effective_mass_kg: float
    transient_factor: float = TRANSIENT_FACTOR


def _region(
    key: str,
    name: str,
    force_n: float,
    pressures_n_per_cm2: dict[str, float],
    spring_constant_n_per_mm: float,
    effective_mass_kg: float,
    *,
    transient_allowed: bool = True,
    non_dominant_n_per_cm2: dict[str, float] | None = None,
) -> BodyRegion:
    """Build a read-only :class:`BodyRegion` from the table values (K given in N/mm)."""
    non_dominant = dict(pressures_n_per_cm2)
    non_dominant.update(non_dominant_n_per_cm2 or {})
    return BodyRegion(
        key=key,
        name=name,
        quasi_static_force_n=force_n,
        max_pressure_n_per_cm2=MappingProxyType(dict(pressures_n_per_cm2)),
        max_pressure_non_dominant_n_per_cm2=MappingProxyType(non_dominant),
        transient_allowed=transient_allowed,
        spring_constant_n_per_m=spring_constant_n_per_mm * 1000.0,
        effective_mass_kg=effective_mass_kg,
    )


# ISO/TS 15066:2016 Table A.2 (F, p) and Table A.3 (K in N/mm, m_H): docs/sources/iso_ts15066.md.
_REGIONS: tuple[BodyRegion, ...] = (
    _region(
        "skull_forehead", "skull and forehead", 130.0,
        {"forehead": 130.0, "temple": 110.0}, 150.0, 4.4, transient_allowed=False,
    ),
    _region(
        "face", "face", 65.0,
        {"masticatory_muscle": 110.0}, 75.0, 4.4, transient_allowed=False,
    ),
    _region(
        "neck", "neck", 150.0,
        {"neck_muscle": 140.0, "seventh_neck_muscle": 210.0}, 50.0, 1.2,
    ),
    _region(
        "back_shoulders", "back and shoulders", 210.0,
        {"shoulder_joint": 160.0, "fifth_lumbar_vertebra": 210.0}, 35.0, 40.0,
    ),
    _region(
        "chest", "chest", 140.0,
        {"sternum": 120.0, "pectoral_muscle": 170.0}, 25.0, 40.0,
    ),
    _region(
        "abdomen", "abdomen", 110.0,
        {"abdominal_muscle": 140.0}, 10.0, 40.0,
    ),
    _region(
        "pelvis", "pelvis", 180.0,
        {"pelvic_bone": 210.0}, 25.0, 40.0,
    ),
    _region(
        "upper_arms_elbows", "upper arms and elbows", 150.0,
        {"deltoid_muscle": 190.0, "humerus": 220.0}, 30.0, 3.0,
    ),
    _region(
        "lower_arms_wrists", "lower arms and wrists", 160.0,
        {"radial_bone": 190.0, "forearm_muscle": 180.0, "arm_nerve": 180.0}, 40.0, 2.0,
    ),
    _region(
        "hands_fingers", "hands and fingers", 140.0,
        {
            "forefinger_pad": 300.0,
            "forefinger_end_joint": 280.0,
            "thenar_eminence": 200.0,
            "palm": 260.0,
            "back_of_hand": 200.0,
        },
        75.0, 0.6,
        non_dominant_n_per_cm2={
            "forefinger_pad": 270.0,
            "forefinger_end_joint": 220.0,
            "back_of_hand": 190.0,
        },
    ),
    _region(
        "thighs_knees", "thighs and knees", 220.0,
        {"thigh_muscle": 250.0, "kneecap": 220.0}, 50.0, 75.0,
    ),
    _region(
        "lower_legs", "lower legs", 130.0,
        {"middle_of_shin": 220.0, "calf_muscle": 210.0}, 60.0, 75.0,
    ),
)

BODY_REGIONS: Mapping[str, BodyRegion] = MappingProxyType({r.key: r for r in _REGIONS})
"""The twelve body regions of ISO/TS 15066:2016 Annex A, by key (read-only)."""

REGION_KEYS: tuple[str, ...] = tuple(BODY_REGIONS)
"""Region keys in Table A.2's order, head to feet."""


def _positive(value: float, argument: str, *, allow_inf: bool = False) -> float:
    """Return ``value`` as a float, or raise ValueError naming ``argument``."""
    number = float(value)
    if not (number > 0.0) or (math.isinf(number) and not allow_inf):
        valid = "a positive number (math.inf allowed)" if allow_inf else "a positive finite number"
        raise ValueError(f"{argument} must be {valid}, got {value!r}")
    return number


def get_region(region: str | BodyRegion) -> BodyRegion:
    """Return the :class:`BodyRegion` for a region key (a BodyRegion is passed through).

    Raises:
        ValueError: ``region`` is not one of :data:`REGION_KEYS`.
    """
    if isinstance(region, BodyRegion):
        return region
    try:
        return BODY_REGIONS[region]
    except (KeyError, TypeError):
        raise ValueError(
            f"region must be one of {', '.join(REGION_KEYS)}; got {region!r}"
        ) from None


def permissible_force_n(region: str | BodyRegion, transient: bool) -> float:
    """Maximum permissible contact force of a body region (ISO/TS 15066 Table A.2), N.

    Quasi-static contact: ``F``. Transient contact: ``2 F`` where Table A.2 permits it.
    On the skull/forehead and the face transient contact is not permitted at all; for
    them this returns the quasi-static ``F`` whatever ``transient`` says (the strictest
    value ISO gives; callers that need to flag the contact itself check
    ``BodyRegion.transient_allowed``).

    Args:
        region: Region key (see :data:`REGION_KEYS`) or a :class:`BodyRegion`.
        transient: Whether the contact is transient (an impact the body can recoil from)
            rather than quasi-static (clamping).
    """
    body_region = get_region(region)
    if transient and body_region.transient_allowed:
        return body_region.transient_factor * body_region.quasi_static_force_n
    return body_region.quasi_static_force_n


def permissible_pressure_n_per_cm2(
    region: str | BodyRegion, area: str, transient: bool, dominant_hand: bool = True
) -> float:
    """Maximum permissible pressure on one body area (ISO/TS 15066 Table A.2), N/cm^2.

    Same transient rule as :func:`permissible_force_n`: ``2 p`` for transient contact
    where permitted, ``p`` otherwise.

    Args:
        region: Region key or :class:`BodyRegion`.
        area: Body area key of that region (see ``BodyRegion.max_pressure_n_per_cm2``).
        transient: Whether the contact is transient.
        dominant_hand: Use the dominant-hand values (only the hands differ).

    Raises:
        ValueError: Unknown region or area.
    """
    body_region = get_region(region)
    table = (
        body_region.max_pressure_n_per_cm2
        if dominant_hand
        else body_region.max_pressure_non_dominant_n_per_cm2
    )
    if area not in table:
        raise ValueError(
            f"area must be one of {', '.join(table)} for region {body_region.key!r}; "
            f"got {area!r}"
        )
    pressure = table[area]
    if transient and body_region.transient_allowed:
        return body_region.transient_factor * pressure
    return pressure


def robot_effective_mass_kg(moving_mass_kg: float, payload_kg: float) -> float:
    """Robot effective mass of ISO/TS 15066 Annex A: ``m_R = M / 2 + m_L``, kg.

    Args:
        moving_mass_kg: Total mass M of the robot's moving parts, kg (> 0).
        payload_kg: Effective payload m_L (tool and workpiece), kg (>= 0).
    """
    moving = _positive(moving_mass_kg, "moving_mass_kg")
    payload = float(payload_kg)
    if not (0.0 <= payload < math.inf):
        raise ValueError(f"payload_kg must be a finite number >= 0, got {payload_kg!r}")
    return moving / 2.0 + payload


def reduced_mass_kg(human_mass_kg: float, robot_mass_kg: float) -> float:
    """Reduced mass of the two-body model: ``mu = (1/m_H + 1/m_R)^-1``, kg.

    Args:
        human_mass_kg: Effective mass m_H of the human body region, kg (> 0).
        robot_mass_kg: Effective mass m_R of the robot, kg (> 0); ``math.inf`` stands for
            a fixed, rigid obstacle and gives ``mu = m_H``.
    """
    m_h = _positive(human_mass_kg, "human_mass_kg")
    m_r = _positive(robot_mass_kg, "robot_mass_kg", allow_inf=True)
    return 1.0 / (1.0 / m_h + 1.0 / m_r)


def transferable_energy_j(region: str | BodyRegion, transient: bool) -> float:
    """Largest energy transferable to a body region: ``E = F^2 / (2 K)``, J.

    ``F`` is :func:`permissible_force_n` (so ``2 F`` for a transient contact where
    permitted) and ``K`` the region's effective spring constant (Table A.3).
    """
    body_region = get_region(region)
    force_n = permissible_force_n(body_region, transient)
    return force_n**2 / (2.0 * body_region.spring_constant_n_per_m)


def max_relative_speed_m_s(
    region: str | BodyRegion, robot_effective_mass_kg: float, transient: bool
) -> float:
    """Largest permissible robot-human relative speed: ``v = F / sqrt(mu K)``, m/s.

    From ``E = F^2 / (2 K) = 1/2 mu v^2`` with ``mu`` the reduced mass of the region's
    effective mass m_H (Table A.3) and the robot's effective mass m_R (see
    :func:`robot_effective_mass_kg`).

    Args:
        region: Region key or :class:`BodyRegion`.
        robot_effective_mass_kg: m_R, kg (> 0; ``math.inf`` for a fixed obstacle).
        transient: Whether the contact is transient (uses ``2 F`` where permitted).
    """
    body_region = get_region(region)
    m_r = _positive(robot_effective_mass_kg, "robot_effective_mass_kg", allow_inf=True)
    mu_kg = reduced_mass_kg(body_region.effective_mass_kg, m_r)
    force_n = permissible_force_n(body_region, transient)
    return force_n / math.sqrt(mu_kg * body_region.spring_constant_n_per_m)


def region_of_geom(name: str) -> str:
    """ISO/TS 15066 region key carried by a human geom name.

    Human geoms are named ``<region>__<part>`` (``hands_fingers__palm_left``,
    ``hands_fingers__palm_left_visual``), optionally behind one or more attachment
    prefixes ending in ``/`` (``human0/chest__sternum``).

    Raises:
        ValueError: The name carries no valid region.
    """
    if not isinstance(name, str):
        raise ValueError(f"name must be a geom name string, got {name!r}")
    local = name.rsplit("/", 1)[-1]
    region, separator, part = local.partition("__")
    if not separator or not part or region not in BODY_REGIONS:
        raise ValueError(
            f"geom name {name!r} carries no ISO/TS 15066 region: expected "
            f"'[prefix/]<region>__<part>' with region one of {', '.join(REGION_KEYS)}"
        )
    return region
