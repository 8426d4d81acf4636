"""ISO/TS 15066's two-body model, checked on the simulator with the metrics' own readings.

The scene's right hand (0.6 kg, ISO's m_H for the hands), its weld switched off, is thrown
at a robot link. ISO/TS 15066 Annex A: the energy that goes into the contact is
``E = 1/2 mu v^2`` with the reduced mass ``mu = (1/m_H + 1/m_R)^-1``, and the peak force
``F = v sqrt(mu K)``, so ``F^2 / (2 K) = E``.

Measured quantities:

- *absorbed energy*: hand-plus-robot kinetic energy at the contact's onset minus its
  smallest value during the compression (at the onset the robot is at rest, so all of the
  kinetic energy is relative motion; at full compression the relative speed is zero, so
  the loss is exactly the relative kinetic energy 1/2 mu v^2 in the ideal model);
- *peak force* from :class:`ContactMonitor` (the ``efc_force`` gather).

Tolerances, derived:

- The compression phase is a quarter oscillation of angular frequency
  ``omega = sqrt(k)``, with ``k`` MuJoCo's contact stiffness per unit effective mass
  (``-solref[0]``, sim/contact_model.py): about 365 rad/s for the hand against these
  robots. Sampled every ``dt = 1 ms``, the step nearest to full compression is within
  ``dt/2`` of it, where the relative speed is still up to ``v sin(omega dt/2)``: the
  absorbed energy reads low by up to ``sin^2(omega dt / 2)`` = 3.3 %. Joint damping and
  friction of the robot over the 9 ms contact change it by well under 1 %. Hence
  ``[1 - sin^2(omega dt/2) - 1 %, 1 + 1 %]``.
- ``F_peak^2 / (2 K_eff)`` with ``K_eff = k mu`` (MuJoCo's stiffness per unit mass times
  the contact's effective mass) is the elastic energy at full compression. The contact's
  damping ratio zeta = 0.02 leaves ``exp(-pi zeta)`` = 0.939 of the energy in the spring
  there; sampling the force peak within ``dt/2`` loses up to ``1 - cos^2(omega dt/2)``
  = 3.2 %; contact_model measured MuJoCo's soft-contact peaks within -3 %/+1 % of the ideal
  spring's. Hence ``[0.939 * 0.968 * 0.97, 1.01] = [0.88, 1.01]``.
- The ideal peak is proportional to v, so F/v is the same at every speed up to the same
  sampling (``1 - cos(omega dt/2)`` = 1.6 %) and the deviations above: 5 %.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from phri_envs.core.iso_ts15066 import reduced_mass_kg
from phri_envs.metrics.contacts import ContactMonitor
from phri_envs.metrics.energy import equivalent_mass_kg, point_velocity_jacobian
from phri_envs.robots.model import RobotModel
from phri_envs.robots.registry import make_world
from phri_envs.sim.contact_model import CONTACT_DAMPING_RATIO
from tests.test_metrics_support import (
    HAND,
    HAND_GEOM,
    HAND_MASS_KG,
    aim_hand,
    clearance_to_other_robot_geoms,
    hold_robot,
    segment_frame,
)

SPEEDS_M_S = (0.5, 1.0, 1.5)


def _strike(
    robot: str, target_geom: str, approach: np.ndarray | None, speed_m_s: float, fixed: bool
) -> dict[str, float]:
    """Throw the free hand at ``target_geom`` (``approach`` None: straight down across
    the geom's axis); energies and forces of the impact."""
    world = make_world(robot)
    world.reset()
    model, data = world.model, world.data
    if fixed:
        # A rigidly fixed link: rotor inertias of 1e9 kg m^2 make the robot's effective
        # mass at any point some 1e9 kg, so mu = m_H to 1e-9.
        model.dof_armature[world.dof_adr] = 1e9
    if approach is None:
        geom = model.geom(target_geom).id
        mujoco.mj_forward(model, data)
        axis = data.geom_xmat[geom].reshape(3, 3)[:, 2]
        down = np.array([0.0, 0.0, -1.0])
        approach = down - (down @ axis) * axis  # straight down, across the link's axis
    aim_hand(world, target_geom, approach, speed_m_s)
    clearance = clearance_to_other_robot_geoms(world, target_geom)
    robot_model = RobotModel.for_robot(robot)
    monitor = ContactMonitor(model)
    hand_dofs = segment_frame(model, HAND).dof_adr
    dofs = np.r_[world.dof_adr, np.arange(hand_dofs, hand_dofs + 6)]
    M = np.zeros((model.nv, model.nv))
    kinetic, force = [], []
    m_eq = math.inf
    for _ in range(80):
        hold_robot(world, robot_model)
        mujoco.mj_step(model, data)
        monitor.after_substep(model, data)
        if monitor.started_now:
            pair = monitor.pairs[0]
            normal = np.array(data.contact.frame[pair.contact_index][:3])
            normal = normal if pair.robot_is_geom1 else -normal
            j_c = point_velocity_jacobian(
                model, data, pair.robot_body, data.contact.pos[pair.contact_index], normal
            )
            m_eq = equivalent_mass_kg(model, data, j_c)
        mujoco.mj_fullM(model, data, M)
        qvel = data.qvel[dofs]
        kinetic.append(0.5 * qvel @ M[np.ix_(dofs, dofs)] @ qvel)
        force.append(max((p.force_n for p in monitor.pairs), default=0.0))
    force_n = np.array(force)
    kinetic_j = np.array(kinetic)
    onset = int(np.flatnonzero(force_n > 0.0)[0])
    peak = int(np.argmax(force_n))
    mu = reduced_mass_kg(HAND_MASS_KG, m_eq)
    k_per_kg = -float(model.geom_solref[model.geom(HAND_GEOM).id][0])
    return {
        "clearance_m": clearance,
        "robot_mass_kg": m_eq,
        "mu_kg": mu,
        "iso_energy_j": 0.5 * mu * speed_m_s**2,
        "absorbed_j": float(kinetic_j[onset - 1] - kinetic_j[onset:peak + 2].min()),
        "peak_force_n": float(force_n[peak]),
        "elastic_j": float(force_n[peak] ** 2 / (2.0 * k_per_kg * mu)),
        "omega_rad_s": math.sqrt(k_per_kg),
        "timestep_s": float(model.opt.timestep),
    }


def _sampling_loss(result: dict[str, float]) -> float:
    return math.sin(0.5 * result["omega_rad_s"] * result["timestep_s"]) ** 2


@pytest.mark.parametrize("speed_m_s", SPEEDS_M_S)
def test_hand_on_a_fixed_link_transfers_half_mu_v_squared(speed_m_s: float) -> None:
    """KR5 link 4 held rigid: mu = m_H, E = 1/2 m_H v^2 and F^2/(2K) = E (module doc)."""
    result = _strike("kr5", "link4_forearm_collision", None, speed_m_s, fixed=True)
    assert result["clearance_m"] > 0.02  # the hand meets link 4 and nothing else
    assert result["mu_kg"] == pytest.approx(HAND_MASS_KG, rel=1e-6)
    ratio = result["absorbed_j"] / result["iso_energy_j"]
    assert 1.0 - _sampling_loss(result) - 0.01 <= ratio <= 1.01
    elastic = result["elastic_j"] / result["iso_energy_j"]
    assert math.exp(-math.pi * CONTACT_DAMPING_RATIO) * 0.968 * 0.97 <= elastic <= 1.01


def test_peak_force_grows_linearly_with_speed() -> None:
    """ISO: F = v sqrt(mu K); within 5 % (module docstring) over 0.5 to 1.5 m/s."""
    per_speed = [
        _strike("kr5", "link4_forearm_collision", None, v, fixed=True)["peak_force_n"] / v
        for v in SPEEDS_M_S
    ]
    assert max(per_speed) / min(per_speed) < 1.05
    forces = [f * v for f, v in zip(per_speed, SPEEDS_M_S, strict=True)]
    assert forces[0] < forces[1] < forces[2]


def test_hand_on_a_free_lwr4_transfers_half_mu_v_squared_with_eq7_mass() -> None:
    """LWR4 under gravity compensation (no stiffness): the robot's mass at the contact is
    eq. (7)'s m_eq, and the contact absorbs 1/2 mu v^2 with mu = (1/m_H + 1/m_eq)^-1,
    not 1/2 m_H v^2."""
    result = _strike("lwr4", "tool_collision", np.array([0.0, 1.0, 0.0]), 1.0, fixed=False)
    assert result["clearance_m"] > 0.02
    assert 1.0 < result["robot_mass_kg"] < 10.0  # a light, moving end effector
    ratio = result["absorbed_j"] / result["iso_energy_j"]
    assert 1.0 - _sampling_loss(result) - 0.01 <= ratio <= 1.01
    # Discriminating: the fixed-link value would be off by m_H / mu - 1 (about 25 % here).
    hand_only = 0.5 * HAND_MASS_KG * 1.0**2
    assert result["absorbed_j"] < 0.9 * hand_only
