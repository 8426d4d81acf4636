"""Energies of the LWR4 energy paper (its eqs. 2, 7, 8), from MuJoCo's own M(q) and Jacobians.

Kinetic energy toward the human, eqs. (2) and (7)
    ``E_c = 1/2 m_eq v^2`` with ``1/m_eq = J_C M(q)^-1 J_C^T`` and ``v = J_C q_dot``, where
    ``J_C = n^T J_p(C)`` is the translational Jacobian of the robot point C (the robot point
    closest to the human) projected on the unit vector n from C toward the nearest human
    point. ``m_eq`` is the robot's mass as felt at C along n (Khatib's operational-space
    inertia of that direction). Here M comes from MuJoCo's factorised inertia
    (``mj_solveM``: armature included, as the real drives' rotors are), J_p from ``mj_jac``
    at C on C's body: the simulator's ground truth, not a second model.
    Only an approaching speed counts as toward the human: ``E_c = 1/2 m_eq max(v, 0)^2``;
    a robot moving away carries no energy into that person (eq. 15's quadratic bound is
    two linear bounds on v of which only the approaching one binds, docs/sources/papers.md).
    C is on the end effector by default (the paper, Sec. 2: "the only mobile body for which
    S_c is considered is the robot's end-effector"), or on any robot link
    (``point="robot"``): for the KR5, whose links pass close to a co-worker, the nearest
    link can matter more than the tool.

Ground truth of every segment toward every nearby human point (``info``)
    ``kinetic_energy_j`` is the largest eq. (7) over the pairs (robot segment i, human
    point j): for each robot collision geom, the nearest point of each of its
    ``EnergyConfig.nearby_points_per_segment`` (4) nearest human collision geoms closer than
    ``nearby_distance_m`` (7 m), and always of its nearest one
    (``metrics.distance.NearestDistance.nearby_pairs``): the nearest points of the nearby
    human parts, among which the nearest point jumps; C and n from MuJoCo's narrow
    phase (the two closest points), v from ``cvel``, M from ``mj_solveM``, all at the
    state the step ended on. ``kinetic_energy_limit_ratio`` is the largest
    ``E_ij / E_c_limit(d_ij)`` over the same pairs, E_c_limit the paper's eqs. (9)-(10)
    with its parameters (``control.energy_qp.kinetic_energy_limits_j``, E_safe = 0.02 J,
    K = 0.4 J/m, d_safe = 0.3 m, d_max = 7 m) at the true distance d_ij: the bound the
    paper states, judged on the simulator, whatever controller runs. Every robot segment
    counts (the paper's eq. (2) is written per segment i; its experiment bounded the end
    effector alone). A controller's own view of the same quantities (its model, its sensed
    points) is not this: ``EnergyShield`` reports it under ``shield_*`` keys.
    (``EnergyConfig.point`` keeps the single point C on the end effector, the paper's
    choice, for :class:`KineticEnergy` users; ``info`` no longer reads it.)

Potential energy in contact, eq. (8)
    As extracted, ``S_p = E_p|k = -m_eq^{EE,*} Xddot_C|k^{EE,*} || X_C|k - X*_C|k ||``:
    the force driving the contact point C toward its desired position X* (eq. 5: the
    equivalent mass along C->* times C's acceleration along C->*) times the distance left
    to X* (eq. 4: F = -grad E_p, integrated from X_C to X*). Reading: it is the energy
    the controller's pull toward its target has stored in the blocked human-robot system,
    what is "transformed into kinetic energy as fast as possible" once the contact is
    released (Sec. 4.2). The minus sign only turns the force's orientation into a positive
    energy. In the paper F comes from the commanded acceleration; a blocked robot in
    quasi-static balance passes exactly that force to the person, so the ground truth here
    uses the measured contact force:
    ``E_p = max(f . u, 0) ||X* - X_C||``, ``u = (X* - X_C) / ||X* - X_C||``,
    with f the robot's force on the human at C (MuJoCo's contact force, friction
    included). With f . u <= 0 the person is not in the way to X* (the robot pushes them
    against the direction it wants to go): releasing the contact moves the robot away
    from them, and it counts as 0.
    Rest position of this "contact spring": the robot's desired position X*, as in the
    paper (translated to C by the end effector's current position error, the flange
    target minus the flange: the end effector is rigid and eq. (8) concerns only it).
    Without a desired position (``desired_flange_pos_m=None``), or for a contact on a link,
    the rest position is where that robot point was at the contact's onset: E_p is then
    the work a constant force equal to the present one would do over the robot's
    penetration since onset (for ISO's linear tissue spring, twice its stored energy).

Energy dissipated at an impact
    The robot's kinetic energy toward the human just before the contact's onset minus just
    after, both with eq. (7) at the contact point along the contact normal (at contact,
    the nearest points are the contact points and n is the normal). *Just before*: at the
    onset physics step, with the velocities that step started from (MuJoCo's ``cvel``,
    before any contact force acted) and the positions MuJoCo found the contact at:
    consistent, exact. *Just after*: at full compression, the end of the impact's compression phase,
    when the relative normal speed of the two bodies crosses zero and the contact has
    absorbed all it will (ISO's two-body model: 1/2 mu v^2 stored, the two bodies moving
    together). That instant falls between two physics steps; the robot's speed toward the
    human is interpolated to it (:class:`ImpactDissipation`). The window closes at the
    latest ``impact_window_s`` (0.1 s) after onset, for a contact the robot keeps pushing
    into (clamping), and at the event's end for one lost earlier.
    The paper's "2 J of kinetic energy are instantaneously dissipated to create the
    resulting impact force" (2.8 J before, Sec. 4.2) is this difference: what the robot's
    kinetic energy toward the human lost during the impact, what remains (0.8 J there)
    being carried on with the person. A fixed window (e.g. 10 ms) would cut a soft impact
    (chest, abdomen: compression lasts 30-50 ms) before its end and run on past a hand's
    (4 ms), into the rebound. For a free robot of mass m_R (eq. 7's m_eq) hitting a free
    hand of mass m_H at speed v, this gives ``1/2 m_R v^2 (1 - (m_R / (m_R + m_H))^2)``:
    the energy stored in the contact, 1/2 mu v^2, plus the kinetic energy the hand picks
    up. Robot-centred, as the paper's indicator: a hand hitting a robot at rest dissipates
    0 J of robot energy. Negative differences (the controller accelerated the robot into
    the person during the impact) count as 0.

Every function reads ``MjModel``/``MjData`` and writes only its own buffers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from phri_envs.control.energy_qp import kinetic_energy_limits_j
from phri_envs.metrics.contacts import ContactMonitor, PairContact
from phri_envs.metrics.distance import NearbyPairs
from phri_envs.sim.substeps import Substeps

__all__ = [
    "EnergyConfig",
    "ImpactDissipation",
    "ImpactEnergy",
    "KineticEnergy",
    "LiveKinematics",
    "PairEnergies",
    "PairKinematics",
    "RecordedKinematics",
    "contact_force_on_human_n",
    "contact_normal_robot_to_human",
    "equivalent_mass_kg",
    "kinetic_energy_toward",
    "pair_kinetic_energies",
    "point_velocity_jacobian",
    "point_velocity_m_s",
    "potential_energy_j",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class EnergyConfig:
    """Parameters of the energy metrics (module docstring).

    Attributes:
        point: Where C, the robot point nearest the human, is sought: "ee" (the end
            effector's geoms, the paper's choice) or "robot" (every robot link).
        end_effector_bodies: Robot bodies that make up the end effector; None: the robot's
            (``RobotSpec.end_effector_bodies``, given to ``SafetyMetrics``).
        impact_window_s: Latest "just after" of an impact (its compression phase), s
            after onset.
        nearby_distance_m: human geoms closer than this to a robot geom (m) can count as
            nearby for ``kinetic_energy_j`` and ``kinetic_energy_limit_ratio`` (module
            docstring); 7 m, the LWR4 energy paper's d_max, beyond which its limit (9)-(10)
            no longer changes.
        nearby_points_per_segment: of those, the nearest this many per robot geom (the
            nearest parts of the people around it: a hand, a forearm, the chest ...).
    """

    point: str = "ee"
    end_effector_bodies: tuple[str, ...] | None = None
    impact_window_s: float = 0.1
    nearby_distance_m: float = 7.0
    nearby_points_per_segment: int = 4

    def __post_init__(self) -> None:
        if self.point not in ("ee", "robot"):
            raise ValueError(f"point must be one of 'ee', 'robot'; got {self.point!r}")
        if isinstance(self.nearby_points_per_segment, bool) or not isinstance(
                self.nearby_points_per_segment, int) or self.nearby_points_per_segment < 1:
            raise ValueError(f"nearby_points_per_segment: must be an integer >= 1, got "
                             f"{self.nearby_points_per_segment!r}")
        if not (0.0 <= self.nearby_distance_m < math.inf):
            raise ValueError(f"nearby_distance_m: must be >= 0 and finite, got "
                             f"{self.nearby_distance_m!r}")
        if not (0.0 < self.impact_window_s < math.inf):
            raise ValueError(
                f"impact_window_s must be a positive finite number, got {self.impact_window_s!r}"
            )


@dataclass(frozen=True)
class KineticEnergy:
    """Eq. (7) at one robot point along one direction.

    Attributes:
        energy_j: ``1/2 m_eq max(v, 0)^2``, J.
        equivalent_mass_kg: ``m_eq = (J_C M^-1 J_C^T)^-1``, kg.
        speed_toward_m_s: ``v = J_C q_dot`` (positive toward the human), m/s.
    """

    energy_j: float
    equivalent_mass_kg: float
    speed_toward_m_s: float


def point_velocity_jacobian(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    body_id: int,
    point_m: FloatArray,
    direction: FloatArray,
    jacp: FloatArray | None = None,
) -> FloatArray:
    """``J_C = n^T J_p(C)``: the row mapping q_dot (rad/s) to C's speed along ``direction``.

    ``J_p`` is MuJoCo's translational Jacobian (``mj_jac``) of the world point ``point_m``
    attached to body ``body_id``, at the positions ``data`` holds; length ``model.nv``.
    """
    if jacp is None:
        jacp = np.empty((3, model.nv))
    mujoco.mj_jac(model, data, jacp, None, np.asarray(point_m, dtype=np.float64), body_id)
    return np.asarray(direction, dtype=np.float64) @ jacp


def point_velocity_m_s(
    model: mujoco.MjModel, data: mujoco.MjData, body_id: int, point_m: FloatArray
) -> FloatArray:
    """World velocity of the world point ``point_m`` attached to body ``body_id``, m/s.

    From MuJoCo's ``cvel`` (``mj_objectVelocity``: angular and linear velocity at the body's
    centre of mass): the velocity that goes with the positions ``data`` holds. After
    ``mj_forward`` that is ``data.qvel``'s; after ``mj_step`` it is the velocity the step
    started from, consistent with the positions, Jacobians, M and contacts MuJoCo computed
    the step at (``data.qvel`` is then already the next step's).
    """
    twist = np.empty(6)
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, body_id, twist, 0)
    r = np.asarray(point_m, dtype=np.float64) - data.xipos[body_id]
    return twist[3:] + np.cross(twist[:3], r)  # v + w x r


def equivalent_mass_kg(model: mujoco.MjModel, data: mujoco.MjData, j_c: FloatArray) -> float:
    """``m_eq = (J_C M^-1 J_C^T)^-1`` (eq. 2), kg, with MuJoCo's factorised M (``mj_solveM``).

    ``data.qLD`` must be current (after ``mj_forward`` or ``mj_step``). Infinite when C
    cannot move along the direction (``J_C = 0``).
    """
    rhs = np.ascontiguousarray(j_c, dtype=np.float64).reshape(1, -1)
    solution = np.empty_like(rhs)
    mujoco.mj_solveM(model, data, solution, rhs)
    inverse = float(rhs[0] @ solution[0])
    return math.inf if inverse <= 1e-12 else 1.0 / inverse


def kinetic_energy_toward(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    body_id: int,
    point_m: FloatArray,
    direction: FloatArray,
    qvel: FloatArray | None = None,
) -> KineticEnergy:
    """Eq. (7): kinetic energy of robot point C toward the human along ``direction``.

    Args:
        model, data: The simulator (positions and ``qLD`` current).
        body_id: Robot body carrying C.
        point_m: C, world frame, m.
        direction: Unit vector from C toward the human.
        qvel: Joint velocity (length ``model.nv``) for ``v = J_C q_dot``; None: the velocity
            that goes with ``data``'s positions (:func:`point_velocity_m_s`), which after
            ``mj_forward`` is ``data.qvel``.
    """
    j_c = point_velocity_jacobian(model, data, body_id, point_m, direction)
    if qvel is None:
        speed = float(np.asarray(direction) @ point_velocity_m_s(model, data, body_id, point_m))
    else:
        speed = float(j_c @ qvel)
    mass = equivalent_mass_kg(model, data, j_c)
    if math.isinf(mass):
        return KineticEnergy(0.0, mass, speed)
    approach = max(speed, 0.0)
    return KineticEnergy(0.5 * mass * approach * approach, mass, speed)


@dataclass(frozen=True, eq=False)
class PairEnergies:
    """Eq. (7) of each (robot segment, human point) pair (:func:`pair_kinetic_energies`).

    Attributes:
        robot_body: robot body of each pair (k,).
        energy_j: ``1/2 m_eq max(v, 0)^2`` (k,), J.
        limit_j: eqs. (9)-(10) at the pair's distance (k,), J.
        equivalent_mass_kg: m_eq at C along n (k,), kg (inf: C cannot move along n).
        speed_toward_m_s: v of C along n (k,), m/s.
    """

    robot_body: NDArray[np.int64]
    energy_j: FloatArray
    limit_j: FloatArray
    equivalent_mass_kg: FloatArray
    speed_toward_m_s: FloatArray

    @property
    def ratio(self) -> FloatArray:
        """``energy_j / limit_j`` per pair."""
        return self.energy_j / self.limit_j

    def max_energy_j(self) -> float:
        """The largest energy (0 without pairs), J."""
        return float(self.energy_j.max()) if self.energy_j.size else 0.0

    def max_ratio(self) -> float:
        """The largest ratio to the limit (0 without pairs)."""
        return float(self.ratio.max()) if self.energy_j.size else 0.0


def pair_kinetic_energies(
    model: mujoco.MjModel, data: mujoco.MjData, pairs: NearbyPairs
) -> PairEnergies:
    """Eq. (7) at each pair's robot point C toward its human point, and its limit (9)-(10).

    The velocity that goes with ``data``'s positions (``cvel``: after ``mj_step``, the
    last physics step's starting state, as every positions-derived quantity here); m_eq
    from ``mj_jacBody`` at C's body and the block of M^-1 on the dofs that move the pairs'
    bodies (``mj_solveM`` on their unit vectors, one call for every pair). Pairs
    whose two points coincide have no direction and carry 0 J.
    """
    count = len(pairs)
    bodies = model.geom_bodyid[pairs.robot_geom].astype(np.int64)
    if count == 0:
        empty = np.zeros(0)
        return PairEnergies(bodies, empty, empty, empty, empty)
    directions = pairs.directions()
    points = pairs.robot_point_m
    # Per run of pairs on one body (the pairs come grouped by robot geom): the Jacobian of
    # the body's frame origin, rows (J_p; J_r), and its twist (w, v) at its centre of mass;
    # each point's row and speed then follow by v + w x r.
    new_run = np.empty(count, dtype=bool)
    new_run[0] = True
    np.not_equal(bodies[1:], bodies[:-1], out=new_run[1:])
    run_body = bodies[new_run]
    index = np.cumsum(new_run) - 1
    jac = np.empty((run_body.size, 6, model.nv))
    twist = np.empty((run_body.size, 6))
    for k, body in enumerate(run_body.tolist()):
        mujoco.mj_jacBody(model, data, jac[k, :3], jac[k, 3:], body)
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, body, twist[k], 0)
    # Only the dofs that move these bodies have columns: 1/m_eq = J_C M^-1 J_C^T needs the
    # principal block of M^-1 on them, M^-1 e_i for each (one mj_solveM).
    dofs = np.flatnonzero(np.any(jac, axis=(0, 1)))
    jac = jac[:, :, dofs]
    unit = np.zeros((dofs.size, model.nv))
    unit[np.arange(dofs.size), dofs] = 1.0
    minv_columns = np.empty_like(unit)
    mujoco.mj_solveM(model, data, minv_columns, unit)
    minv = minv_columns[:, dofs]
    # J_C = n^T (J_p - [r]x J_r) = n^T J_p + (r x n)^T J_r, r from the body's origin.
    r_origin = points - data.xpos[run_body][index]
    row = np.concatenate([directions, _cross_rows(r_origin, directions)], axis=1)
    j_c = np.einsum("pk,pkj->pj", row, jac[index])
    # v_C . n = (v + w x r) . n = v . n + w . (r x n), r from the centre of mass.
    r_com = points - data.xipos[run_body][index]
    along = np.concatenate([_cross_rows(r_com, directions), directions], axis=1)
    speed = np.einsum("pk,pk->p", along, twist[index])
    inverse = np.einsum("pi,ij,pj->p", j_c, minv, j_c)
    movable = inverse > 1e-12
    mass = np.full(count, math.inf)
    mass[movable] = 1.0 / inverse[movable]
    approach = np.maximum(speed, 0.0)
    energy = np.zeros(count)
    energy[movable] = 0.5 * mass[movable] * approach[movable] ** 2
    limit = kinetic_energy_limits_j(pairs.distance_m)
    return PairEnergies(bodies, energy, limit, mass, speed)


#: The Levi-Civita symbol: (a x b)_i = eps_ijk a_j b_k.
_LEVI_CIVITA = np.zeros((3, 3, 3))
_LEVI_CIVITA[0, 1, 2] = _LEVI_CIVITA[1, 2, 0] = _LEVI_CIVITA[2, 0, 1] = 1.0
_LEVI_CIVITA[0, 2, 1] = _LEVI_CIVITA[2, 1, 0] = _LEVI_CIVITA[1, 0, 2] = -1.0


def _cross_rows(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise cross products of two (k, 3) arrays, one einsum (np.cross is slow here)."""
    return np.einsum("ijk,pj,pk->pi", _LEVI_CIVITA, a, b)


def contact_force_on_human_n(
    model: mujoco.MjModel, data: mujoco.MjData, pair: PairContact
) -> FloatArray:
    """World-frame force the robot applies on the human at a pair's largest contact, N.

    MuJoCo's contact force (``mj_contactForce``: normal and friction, contact frame) acts
    on geom2 along the normal, which points from geom1 to geom2; it is rotated to the world
    (the frame's rows are the normal and tangents) and its sign set so that it is the force
    on the human geom.
    """
    wrench = np.zeros(6)
    mujoco.mj_contactForce(model, data, pair.contact_index, wrench)
    frame = data.contact.frame[pair.contact_index].reshape(3, 3)
    force_on_geom2 = frame.T @ wrench[:3]
    return force_on_geom2 if pair.robot_is_geom1 else -force_on_geom2


def contact_normal_robot_to_human(data: mujoco.MjData, pair: PairContact) -> FloatArray:
    """Unit contact normal pointing from the robot geom into the human geom."""
    normal = np.array(data.contact.frame[pair.contact_index][:3])
    return normal if pair.robot_is_geom1 else -normal


def potential_energy_j(
    force_on_human_n: FloatArray, point_m: FloatArray, rest_point_m: FloatArray
) -> float:
    """Eq. (8): ``E_p = max(f . u, 0) ||X* - X_C||``, J (module docstring: the reading).

    Args:
        force_on_human_n: f, the robot's force on the human at C, world frame, N.
        point_m: X_C, the contact point on the robot, world frame, m.
        rest_point_m: X*, the rest position of the contact spring (C's desired position),
            world frame, m.
    """
    offset = np.asarray(rest_point_m, dtype=np.float64) - np.asarray(point_m, dtype=np.float64)
    length = float(np.linalg.norm(offset))
    if length < 1e-12:
        return 0.0
    return max(float(np.asarray(force_on_human_n) @ offset) / length, 0.0) * length


class PairKinematics:
    """Where a contact pair's position, normal and eq. (7) quantities are read at one
    physics step: :class:`LiveKinematics` (``MjData`` after that step's ``mj_step``) or
    :class:`RecordedKinematics` (a substep recorded by ``phri_envs.sim.substeps``)."""

    def point_normal(self, pair: PairContact) -> tuple[FloatArray, FloatArray]:
        """Contact position (world, m) and unit normal from the robot into the human."""
        raise NotImplementedError

    def state(self, pair: PairContact) -> tuple[KineticEnergy, float]:
        """Eq. (7) at the pair's point along its normal, and the separation speed (m/s)."""
        raise NotImplementedError

    def body_pose(self, body: int) -> tuple[FloatArray, FloatArray]:
        """A robot body's position (world, m) and 3 x 3 rotation at that step."""
        raise NotImplementedError


class LiveKinematics(PairKinematics):
    """From ``data`` right after the physics step's ``mj_step``: its contacts, and the
    velocities and positions that step started from (``cvel``, ``xpos``, ``qLD``)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model, self.data = model, data

    def point_normal(self, pair: PairContact) -> tuple[FloatArray, FloatArray]:
        if pair.pos_m is not None and pair.normal_robot_to_human is not None:
            return pair.pos_m, pair.normal_robot_to_human
        return (self.data.contact.pos[pair.contact_index],
                contact_normal_robot_to_human(self.data, pair))

    def state(self, pair: PairContact) -> tuple[KineticEnergy, float]:
        """Velocities from ``cvel`` (:func:`point_velocity_m_s`): after ``mj_step`` those the
        step started from, before any force of this step acted, consistent with the
        positions the contact was found at."""
        model, data = self.model, self.data
        point, normal = self.point_normal(pair)
        j_robot = point_velocity_jacobian(model, data, pair.robot_body, point, normal)
        v_robot = point_velocity_m_s(model, data, pair.robot_body, point)
        v_human = point_velocity_m_s(model, data, pair.segment_body, point)
        speed = float(normal @ v_robot)
        separation = float(normal @ (v_human - v_robot))
        return _kinetic(speed, equivalent_mass_kg(model, data, j_robot)), separation

    def body_pose(self, body: int) -> tuple[FloatArray, FloatArray]:
        return self.data.xpos[body], self.data.xmat[body].reshape(3, 3)


class RecordedKinematics(PairKinematics):
    """At recorded substep ``k``: the pair's own recorded point, normal and separation
    speed; the robot's kinematics and mass matrix at its recorded joint state
    (``Substeps.robot_data``), the velocity ``J_C q_dot`` of that state."""

    def __init__(self, model: mujoco.MjModel, substeps: Substeps, k: int) -> None:
        self.model, self.substeps, self.k = model, substeps, k

    def point_normal(self, pair: PairContact) -> tuple[FloatArray, FloatArray]:
        assert pair.pos_m is not None and pair.normal_robot_to_human is not None
        return pair.pos_m, pair.normal_robot_to_human

    def state(self, pair: PairContact) -> tuple[KineticEnergy, float]:
        point, normal = self.point_normal(pair)
        if pair.robot_body < 0:  # not resolved (sim.substeps): no robot point to evaluate
            return KineticEnergy(0.0, math.inf, 0.0), pair.separation_m_s
        data = self.substeps.robot_data(self.k)
        j_robot = point_velocity_jacobian(self.model, data, pair.robot_body, point, normal)
        speed = float(j_robot @ data.qvel)
        kinetic = _kinetic(speed, equivalent_mass_kg(self.model, data, j_robot))
        return kinetic, pair.separation_m_s

    def body_pose(self, body: int) -> tuple[FloatArray, FloatArray]:
        data = self.substeps.robot_data(self.k)
        return data.xpos[body], data.xmat[body].reshape(3, 3)


def _kinetic(speed_m_s: float, mass_kg: float) -> KineticEnergy:
    """Eq. (7) of a speed toward the human and an equivalent mass."""
    if math.isinf(mass_kg):
        return KineticEnergy(0.0, mass_kg, speed_m_s)
    approach = max(speed_m_s, 0.0)
    return KineticEnergy(0.5 * mass_kg * approach * approach, mass_kg, speed_m_s)


@dataclass(frozen=True)
class ImpactEnergy:
    """Energy balance of one impact (module docstring).

    Attributes:
        event_id: The contact event.
        onset_time_s: Contact onset, s.
        after_time_s: "Just after": the instant of full compression (interpolated), s.
        energy_before_j: Robot kinetic energy toward the human before the onset, J.
        energy_after_j: The same just after, J.
        dissipated_j: ``max(before - after, 0)``, J.
        equivalent_mass_kg: m_eq at the contact point along the normal at onset, kg.
        speed_before_m_s: Robot speed toward the human at onset, m/s.
        peak_force_n: Largest pair force from onset to the end of the compression, N.
        peak_iso_force_ratio: Largest ISO/TS 15066 force ratio over the same span.
        region: ISO/TS 15066 region struck (of the human geom at onset).
    """

    event_id: int
    onset_time_s: float
    after_time_s: float
    energy_before_j: float
    energy_after_j: float
    dissipated_j: float
    equivalent_mass_kg: float
    speed_before_m_s: float
    peak_force_n: float
    peak_iso_force_ratio: float
    region: str


class _Impact:
    """State of an impact in its compression phase (internal)."""

    __slots__ = (
        "after_j", "after_t", "before", "event_id", "onset_t", "peak_f", "peak_ratio",
        "previous", "region",
    )

    def __init__(
        self,
        event_id: int,
        onset_t: float,
        before: KineticEnergy,
        separation_m_s: float,
        pair: PairContact,
        region: str,
    ) -> None:
        self.event_id = event_id
        self.onset_t = onset_t
        self.before = before
        self.peak_f = pair.force_n
        self.peak_ratio = pair.iso_force_ratio
        self.region = region
        self.after_j = before.energy_j
        self.after_t = onset_t
        # (time, robot speed toward the human, m_eq, separation speed) of the last sample.
        self.previous = (onset_t, before.speed_toward_m_s, before.equivalent_mass_kg,
                         separation_m_s)


class ImpactDissipation:
    """Energy dissipated at each impact, tracked at the physics rate (module docstring).

    The end of the compression (*just after*) is found from the contact's separation speed
    ``s = n . (v_human(C) - v_robot(C))`` (negative while the bodies approach): the first
    physics step with ``s >= 0`` brackets the instant of full compression with the step
    before; the robot's speed toward the human (and m_eq) are interpolated linearly to the
    zero crossing of ``s``. At the 1 ms step a hand's compression lasts 3 to 4 steps, so
    taking the step of the largest force instead would misplace "just after" by up to half
    a step, where the relative speed is still a fifth of the impact speed.

    Args:
        monitor: The contact monitor whose events these are (call its ``after_substep``
            first, then this one's, after every physics step; or its ``observe_substeps``,
            then this one's, after a control step's substeps). Eq. (7) is evaluated on the
            body of each contact's robot geom.
        config: Parameters.
    """

    def __init__(self, monitor: ContactMonitor, config: EnergyConfig | None = None) -> None:
        self.config = config if config is not None else EnergyConfig()
        self.monitor = monitor
        self.reset()

    def reset(self) -> None:
        """Forget every impact."""
        self._active: dict[int, _Impact] = {}
        self.finished: list[ImpactEnergy] = []

    def after_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Update the impacts after the monitor's ``after_substep`` of the same step."""
        pairs = self.monitor.pairs
        if pairs or self._active:
            self._update(float(data.time), pairs, self.monitor.started_now,
                         LiveKinematics(model, data))

    def observe_substeps(self, model: mujoco.MjModel, data: mujoco.MjData,
                         substeps: Substeps) -> None:
        """Update the impacts over a control step's substeps, after the monitor's
        ``observe_substeps`` (its ``substep_pairs``): the same as :meth:`after_substep` at
        every substep, computed only where there are contacts or open impacts."""
        last = substeps.n - 1
        previous = -1
        for k, t, pairs, started in self.monitor.substep_pairs:
            if k > previous + 1 and self._active:
                self._update(t, (), (), LiveKinematics(model, data))  # contact lost between
            kinematics = (LiveKinematics(model, data) if k == last
                          else RecordedKinematics(model, substeps, k))
            self._update(t, pairs, started, kinematics)
            previous = k
        if previous < last and self._active:
            self._update(float(data.time), (), (), LiveKinematics(model, data))

    def _update(
        self, t: float, pairs: tuple[PairContact, ...], started_now: tuple[int, ...],
        kinematics: PairKinematics,
    ) -> None:
        started = set(started_now)

        largest: dict[int, PairContact] = {}
        for pair in pairs:
            best = largest.get(pair.event_id)
            if best is None or pair.force_n > best.force_n:
                largest[pair.event_id] = pair
        for event_id, pair in largest.items():
            if event_id in started:
                before, separation = kinematics.state(pair)
                region = self.monitor.region_of_geom(pair.human_geom)
                impact = _Impact(event_id, t, before, separation, pair, region)
                self._active[event_id] = impact
                if separation >= 0.0:  # touching without closing in: nothing to absorb
                    self._finish(impact)
                continue
            impact = self._active.get(event_id)
            if impact is None:
                continue
            impact.peak_f = max(impact.peak_f, pair.force_n)
            impact.peak_ratio = max(impact.peak_ratio, pair.iso_force_ratio)
            now, separation = kinematics.state(pair)
            t0, speed0, mass0, separation0 = impact.previous
            if separation >= 0.0:
                # Full compression between the previous step and this one.
                lam = -separation0 / (separation - separation0) if separation > separation0 else 1.0
                speed = speed0 + lam * (now.speed_toward_m_s - speed0)
                mass_now = now.equivalent_mass_kg
                # inf - inf is NaN: an immovable direction at either end stays immovable.
                mass = (math.inf if math.isinf(mass0) or math.isinf(mass_now)
                        else mass0 + lam * (mass_now - mass0))
                approach = max(speed, 0.0)
                impact.after_j = 0.0 if math.isinf(mass) else 0.5 * mass * approach * approach
                impact.after_t = t0 + lam * (t - t0)
                self._finish(impact)
            elif t - impact.onset_t >= self.config.impact_window_s:
                impact.after_j, impact.after_t = now.energy_j, t
                self._finish(impact)
            else:
                impact.previous = (t, now.speed_toward_m_s, now.equivalent_mass_kg, separation)
                impact.after_j, impact.after_t = now.energy_j, t
        for event_id in [e for e in self._active if e not in largest]:
            self._finish(self._active[event_id])  # contact lost before full compression

    def _finish(self, impact: _Impact) -> None:
        del self._active[impact.event_id]
        before = impact.before
        self.finished.append(
            ImpactEnergy(
                event_id=impact.event_id,
                onset_time_s=impact.onset_t,
                after_time_s=impact.after_t,
                energy_before_j=before.energy_j,
                energy_after_j=impact.after_j,
                dissipated_j=max(before.energy_j - impact.after_j, 0.0),
                equivalent_mass_kg=before.equivalent_mass_kg,
                speed_before_m_s=before.speed_toward_m_s,
                peak_force_n=impact.peak_f,
                peak_iso_force_ratio=impact.peak_ratio,
                region=impact.region,
            )
        )

    def pop_finished(self) -> list[ImpactEnergy]:
        """The impacts whose balance was closed since the last call."""
        out, self.finished = self.finished, []
        return out
