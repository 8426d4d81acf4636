"""MuJoCo contact parameters that make a human contact behave as ISO/TS 15066's spring.

ISO/TS 15066 Annex A models a contact on a body region as an undamped spring of effective
spring constant ``K`` (Table A.3) between the human's effective mass ``m_H`` and the robot's
``m_R``: a transient contact at relative speed ``v`` peaks at ``F = v sqrt(mu K)`` and stores
``E = 1/2 mu v^2`` (``mu`` the reduced mass). This module chooses MuJoCo's ``solref`` and
``solimp`` for each human geom so that the simulator computes that model rather than
assuming it. Measured on MuJoCo 4.0.1 at the 1 ms step with :func:`impact_peak_force_n`:

- Elliptic friction cones (``<option cone="elliptic"/>`` in every robot file). With MuJoCo's
  default pyramidal cones the normal stiffness of a soft contact depends on the friction
  coefficient (the pyramid's edges each carry the reference spring): the same hand contact
  peaked at 0.99, 1.19 and 1.40 times ISO's value for friction 1.0, 0.7 and 0.3. With
  elliptic cones the normal direction is its own constraint and the peak does not move.
- ``solref`` in the negative (stiffness, damping) form ``(-k, -b)``: MuJoCo's stiffness is
  per unit effective mass (``docs/sources/iso_ts15066.md``), ``k = K / m_eff``,
  ``b = 2 zeta sqrt(k)``.
- ``solimp`` a constant impedance ``d = 0.5`` (:data:`CONTACT_SOLIMP`). Near-rigid
  impedances (MuJoCo's default 0.9-0.95, or 0.99) leave the impact peak unchanged but make the
  contact near-rigid toward other applied forces: a hand held against a wall by a 12 N
  spring chattered with about 6 N RMS and lost contact every few steps at ``d = 0.99``,
  which would feed false high-frequency content to every force-based detector. At
  ``d = 0.5`` the same press is steady (ripple below 1 mN).
- ``zeta = CONTACT_DAMPING_RATIO = 0.02``: ISO's model is undamped; a little damping keeps
  the contact passive (restitution 0.96). Impact peaks stay within 3 % of
  ``v sqrt(m K)`` from 0.1 to 2 m/s.
- ``m_eff``: the segment's effective mass against a rigid fixed link (the human model's own
  defaults); against a moving robot the World uses the reduced mass with ISO's nominal
  ``m_R = M/2 + m_L``.

These values hold for one contact point per geom pair: each contact point is its own spring,
so a pair touching at several points is stiffer. The human model therefore gives each
segment one smooth convex collision geom per region (ellipsoids and spheres, for which
MuJoCo's convex collider returns a single contact).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from phri_envs.core.iso_ts15066 import BodyRegion, get_region

CONTACT_IMPEDANCE = 0.5
"""Constant impedance d of human contacts (module docstring: why not MuJoCo's 0.9-0.95)."""

CONTACT_SOLIMP: tuple[float, float, float, float, float] = (
    CONTACT_IMPEDANCE,
    CONTACT_IMPEDANCE,
    0.001,
    0.5,
    2.0,
)
"""MuJoCo ``solimp`` of every human collision geom."""

CONTACT_DAMPING_RATIO = 0.02
"""Damping ratio zeta of the human contact spring (an estimate; ISO's model has none)."""

PHYSICS_TIMESTEP_S = 0.001
"""Physics step of every phri_envs scene (1 kHz), at which these values were measured."""


def contact_solref(
    region: str | BodyRegion,
    effective_mass_kg: float,
    damping_ratio: float = CONTACT_DAMPING_RATIO,
) -> tuple[float, float]:
    """MuJoCo ``solref`` ``(-k, -b)`` giving a region's contact its ISO spring constant.

    ``k = K / m_eff`` (1/s^2) and ``b = 2 zeta sqrt(k)`` (1/s), with ``K`` the region's
    effective spring constant (ISO/TS 15066 Table A.3) and ``m_eff`` the contact's effective
    mass. Use with :data:`CONTACT_SOLIMP` and elliptic friction cones.

    Args:
        region: region key or :class:`BodyRegion`.
        effective_mass_kg: m_eff (kg, > 0): the segment's mass against a fixed link, the
            reduced mass against a moving robot.
        damping_ratio: zeta (>= 0).
    """
    body_region = get_region(region)
    if not (0.0 < effective_mass_kg < math.inf):
        raise ValueError(
            f"effective_mass_kg must be a positive finite number, got {effective_mass_kg!r}"
        )
    if not (0.0 <= damping_ratio < math.inf):
        raise ValueError(f"damping_ratio must be a finite number >= 0, got {damping_ratio!r}")
    k_per_kg = body_region.spring_constant_n_per_m / effective_mass_kg
    return (-k_per_kg, -2.0 * damping_ratio * math.sqrt(k_per_kg))


def _impact_model(
    mass_kg: float,
    solref: tuple[float, float],
    solimp: tuple[float, ...],
    geom: str,
    cone: str,
) -> mujoco.MjModel:
    xml = f"""
    <mujoco>
      <option timestep="{PHYSICS_TIMESTEP_S}" integrator="implicitfast" cone="{cone}"
              gravity="0 0 0"/>
      <worldbody>
        <geom name="wall" type="box" pos="0.15 0 0" size="0.05 0.3 0.3"
              contype="1" conaffinity="2"/>
        <body name="segment">
          <freejoint/>
          <geom name="skin" {geom} mass="{mass_kg}" contype="2" conaffinity="1"
                priority="1" condim="3" solref="{solref[0]} {solref[1]}"
                solimp="{" ".join(str(x) for x in solimp)}"/>
        </body>
      </worldbody>
    </mujoco>"""
    return mujoco.MjModel.from_xml_string(xml)


def impact_peak_force_n(
    stiffness_n_per_m: float,
    mass_kg: float,
    speed_m_s: float,
    solref: tuple[float, float],
    solimp: tuple[float, ...] = CONTACT_SOLIMP,
    geom: str = 'type="ellipsoid" size="0.04 0.03 0.05"',
    friction: float = 0.7,
    cone: str = "elliptic",
) -> float:
    """Peak normal force (N) of a free segment striking a fixed wall head-on.

    The experiment behind this module's choices: a body of ``mass_kg`` with one
    collision geom (``geom``: MJCF type and size attributes), the given contact parameters,
    friction coefficient and friction cone (``"elliptic"`` or ``"pyramidal"``) moves at
    ``speed_m_s`` into a fixed box, with no gravity and no weld; the
    largest normal force over the impact is read with ``mj_contactForce``. ISO's two-body
    value is ``speed_m_s * sqrt(mass_kg * stiffness_n_per_m)``.
    """
    geom_attributes = f'{geom} friction="{friction} 0.005 0.0001"'
    model = _impact_model(mass_kg, solref, solimp, geom_attributes, cone)
    data = mujoco.MjData(model)
    # Start 5 mm short of the wall face, whatever the geom's extent along x.
    mujoco.mj_forward(model, data)
    half_x = float(model.geom_aabb[model.geom("skin").id][3])
    data.qpos[0] = 0.1 - half_x - 0.005
    data.qvel[0] = speed_m_s
    period_s = 2.0 * math.pi * math.sqrt(mass_kg / stiffness_n_per_m)
    n_steps = int((0.005 / speed_m_s + 2.0 * period_s) / PHYSICS_TIMESTEP_S) + 10
    wrench = np.zeros(6)
    peak = 0.0
    for _ in range(n_steps):
        mujoco.mj_step(model, data)
        total = 0.0
        for i in range(data.ncon):
            mujoco.mj_contactForce(model, data, i, wrench)
            total += wrench[0]
        peak = max(peak, total)
    return peak
