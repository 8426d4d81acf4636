"""The energy QP of the LWR4 energy paper (control/energy_qp.py), eqs. (7)-(17).

Constraints are checked with quantities recomputed here, independently of the QP's own
bookkeeping: the dynamics with RobotModel's methods and with MuJoCo, the energies with
MuJoCo's mass matrix and site Jacobian in closed loop.
"""

from __future__ import annotations

import math
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cache

import mujoco
import numpy as np
import pytest

from phri_envs.control.energy_qp import (
    LWR4_HOME_Q_RAD,
    ContactState,
    EnergyQP,
    EnergyQPParams,
    EnergyQPResult,
    HumanSensing,
    equivalent_mass_kg,
    kinetic_energy_limit_j,
    kinetic_energy_toward,
    potential_energy_j,
)
from phri_envs.core.assets import asset_path
from phri_envs.robots.model import RobotModel

SOLVERS = ("daqp", "proxqp", "osqp", "quadprog", "clarabel")
PIN = RobotModel.for_robot("lwr4")
LWR4_XML = asset_path("kuka_lwr4/lwr4.xml")
CONTROL_STEPS = 15  # physics steps (1 ms) per 15 ms control period
TOL = 1e-6
#: Backend agreement on tau (N m). The backends' residual tolerances (1e-9 ... 1e-12, see
#: DEFAULT_SOLVER_OPTIONS) are amplified by 1 / lambda_min(P) ~ 1e2 (the null-space posture
#: weight) and by |M| ~ 3 kg m^2: under 1e-6 N m; 1e-5 N m is also 5000 times below the
#: LWR4 torque sensors' noise (0.05 N m, robots/lwr4.py).
AGREEMENT_NM = 1e-5


@cache
def controller(solver: str = "daqp", **overrides: object) -> EnergyQP:
    return EnergyQP(PIN, EnergyQPParams(solver=solver, **overrides))  # type: ignore[arg-type]


@dataclass(frozen=True)
class State:
    q: np.ndarray
    q_dot: np.ndarray
    x_des: np.ndarray
    v_des: np.ndarray
    a_des: np.ndarray
    human: HumanSensing
    contact: ContactState | None


def random_states(count: int, seed: int = 0) -> Iterator[State]:
    """q within 90 % of the range, |q_dot| up to half the speed limits, a human 5 cm to 3 m
    away in a random direction, targets around the flange, a contact in 30 % of them."""
    rng = np.random.default_rng(seed)
    qp = controller()
    for _ in range(count):
        q = rng.uniform(0.9 * qp.q_min_rad, 0.9 * qp.q_max_rad)
        q_dot = rng.uniform(-0.5, 0.5, 7) * qp.speed_limits_rad_s
        x, _ = PIN.frame_pose(q, "flange")
        human = HumanSensing(float(rng.uniform(0.05, 3.0)), rng.normal(size=3))
        contact = ContactState() if rng.random() < 0.3 else None
        yield State(q, q_dot, x + rng.normal(0, 0.05, 3), rng.normal(0, 0.2, 3),
                    rng.normal(0, 1.0, 3), human, contact)


def solve(qp: EnergyQP, s: State, **kwargs: object) -> EnergyQPResult:
    return qp.solve(s.q, s.q_dot, s.x_des, s.v_des, s.a_des, s.human, s.contact, **kwargs)


def violations(qp: EnergyQP, s: State, r: EnergyQPResult) -> dict[str, float]:
    """Largest excess of each constraint, recomputed from RobotModel's methods."""
    p = qp.params
    dt = p.dt_limits_s
    q_ddot, tau = r.q_ddot_rad_s2, r.tau_nm
    M = PIN.mass_matrix(s.q)
    b = PIN.bias_forces(s.q, s.q_dot) - PIN.damping_forces(s.q_dot)
    q_next = s.q + s.q_dot * dt + 0.5 * q_ddot * dt**2
    q_dot_next = s.q_dot + q_ddot * dt
    J = PIN.frame_jacobian(s.q, "flange")[:3]
    jdot_qdot = PIN.frame_jdot_qdot(s.q, s.q_dot, "flange")[:3]
    n = s.human.direction
    J_c = n @ J
    m_eq = equivalent_mass_kg(J_c, M)
    # b drifts over the step as the robot moves on (predict_bias_drift, to first order).
    drift = PIN.bias_forces(s.q + p.delta_t_s * s.q_dot, s.q_dot) - PIN.bias_forces(s.q, s.q_dot)
    v_next = (J_c @ (s.q_dot + p.delta_t_s * q_ddot) + p.delta_t_s * n @ jdot_qdot
              - 0.5 * p.delta_t_s * J_c @ np.linalg.solve(M, drift))
    out = {
        "dynamics (13)": float(np.abs(M @ q_ddot + b - tau).max()),
        "position (14)": float(max((q_next - qp.q_max_rad).max(), (qp.q_min_rad - q_next).max())),
        "velocity (14)": float((np.abs(q_dot_next) - qp.speed_limits_rad_s).max()),
        "torque (14)": float((np.abs(tau) - qp.torque_limits_nm).max()),
        "kinetic energy (15)": 0.5 * m_eq * v_next**2 - r.kinetic_energy_bound_j,
    }
    if s.contact is not None:
        Lambda_inv = J @ np.linalg.solve(M, J.T)
        m_axes = 1.0 / np.diag(Lambda_inv)
        x, _ = PIN.frame_pose(s.q, "flange")
        e_p = potential_energy_j(m_axes, J @ q_ddot + jdot_qdot, s.x_des - x)
        out["potential energy (16)"] = float((e_p - p.potential_energy_limit_j).max())
    return out


# -- the paper's indicators ---------------------------------------------------------------


def test_kinetic_energy_limit_of_eqs_9_10_with_the_paper_parameters() -> None:
    p = EnergyQPParams()
    assert (p.e_c_safe_j, p.k_j_per_m, p.d_safe_m, p.d_max_m) == (0.02, 0.4, 0.3, 7.0)
    assert (p.delta_t_s, p.dt_limits_s) == (0.015, pytest.approx(0.075))
    assert kinetic_energy_limit_j(1.3, p) == pytest.approx(0.02 + 0.4 * 1.0)
    assert kinetic_energy_limit_j(0.3, p) == pytest.approx(0.02)
    assert kinetic_energy_limit_j(0.0, p) == pytest.approx(0.02)  # held at E_safe below d_safe
    assert kinetic_energy_limit_j(7.0, p) == pytest.approx(2.70)
    assert kinetic_energy_limit_j(50.0, p) == pytest.approx(2.70)  # E_c_max, continuous
    assert kinetic_energy_limit_j(math.inf, p) == pytest.approx(2.70)
    assert kinetic_energy_limit_j(50.0, EnergyQPParams(e_c_max_j=math.inf)) == math.inf
    assert p.potential_energy_limit_j == 0.02  # eq. (11): E_p_safe = E_c_safe


def test_kinetic_energy_toward_matches_mujoco_operational_space_mass() -> None:
    """1/2 m_eq v^2 with 1/m_eq = n^T J M^-1 J^T n, J and M from MuJoCo (eqs. 2, 7)."""
    model = mujoco.MjModel.from_xml_path(str(LWR4_XML))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    for _ in range(20):
        data.qpos[:] = rng.uniform(-1.5, 1.5, 7)
        data.qvel[:] = rng.normal(0, 0.5, 7)
        mujoco.mj_forward(model, data)
        M = np.zeros((7, 7))
        mujoco.mj_fullM(model, data, M)
        jac = np.zeros((3, 7))
        mujoco.mj_jacSite(model, data, jac, None, model.site("flange").id)
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        Lambda = np.linalg.inv(jac @ np.linalg.solve(M, jac.T))  # 3 x 3 task-space inertia
        m_eq_expected = 1.0 / (n @ np.linalg.inv(Lambda) @ n)
        v = n @ jac @ data.qvel
        J_pin = PIN.frame_jacobian(data.qpos.copy(), "flange")[:3]
        M_pin = PIN.mass_matrix(data.qpos.copy())
        assert equivalent_mass_kg(n @ J_pin, M_pin) == pytest.approx(m_eq_expected, rel=1e-9)
        assert kinetic_energy_toward(J_pin, M_pin, data.qvel, 3.0 * n) == pytest.approx(
            0.5 * m_eq_expected * v * v, rel=1e-9
        )


def test_model_terms_of_one_forward_pass_equal_robot_model_methods() -> None:
    qp = controller(energy_frame="tool_tip")
    rng = np.random.default_rng(4)
    for _ in range(20):
        q = rng.uniform(-2.0, 2.0, 7)
        q_dot = rng.normal(0, 1.0, 7)
        x, J, jdot_qdot, M, Minv, b, J_e, jdot_qdot_e = qp._terms(q, q_dot)
        np.testing.assert_allclose(x, PIN.frame_pose(q, "flange")[0], atol=1e-12)
        np.testing.assert_allclose(J, PIN.frame_jacobian(q, "flange")[:3], atol=1e-12)
        np.testing.assert_allclose(jdot_qdot, PIN.frame_jdot_qdot(q, q_dot, "flange")[:3],
                                   atol=1e-10)
        np.testing.assert_allclose(M, PIN.mass_matrix(q), atol=1e-12)
        np.testing.assert_allclose(Minv @ M, np.eye(7), atol=1e-10)
        np.testing.assert_allclose(
            b, PIN.bias_forces(q, q_dot) - PIN.damping_forces(q_dot), atol=1e-10
        )
        np.testing.assert_allclose(J_e, PIN.frame_jacobian(q, "tool_tip")[:3], atol=1e-12)
        np.testing.assert_allclose(
            jdot_qdot_e, PIN.frame_jdot_qdot(q, q_dot, "tool_tip")[:3], atol=1e-10
        )


def test_point_c_terms_are_those_of_the_tool_point_nearest_the_sensed_human_point() -> None:
    """A human point on the tool's axis beyond its tip: C is the tip (radius 0), n the axis,
    and J_C, J_dot_C q_dot (from the flange's terms, eq. 2) equal the tool_tip frame's."""
    qp = controller(energy_segment_radius_m=0.0)
    rng = np.random.default_rng(12)
    for _ in range(20):
        q = rng.uniform(-2.0, 2.0, 7)
        q_dot = rng.normal(0, 1.0, 7)
        tip, rot = PIN.frame_pose(q, "tool_tip")
        axis = rot[:, 2]
        human = HumanSensing(0.2, rng.normal(size=3), point_m=tip + 0.2 * axis)
        *_, J_e, jdot_qdot_e = qp._terms(q, q_dot)
        n, J_c, a_c, point, _ = qp._energy_point(human, q_dot, J_e, jdot_qdot_e)
        np.testing.assert_allclose(point, tip, atol=1e-12)
        np.testing.assert_allclose(n, axis, atol=1e-12)
        np.testing.assert_allclose(J_c, PIN.frame_jacobian(q, "tool_tip")[:3], atol=1e-12)
        np.testing.assert_allclose(a_c, PIN.frame_jdot_qdot(q, q_dot, "tool_tip")[:3],
                                   atol=1e-10)
    # Beside the tool: C on its surface (radius 0.025 m), n normal to the axis.
    q = np.array(LWR4_HOME_Q_RAD)
    flange, rot = PIN.frame_pose(q, "flange")
    side = flange + 0.05 * rot[:, 2] + 0.3 * rot[:, 0]
    qp = controller()
    *_, J_e, jdot_qdot_e = qp._terms(q, np.zeros(7))
    sensed = HumanSensing(0.4, [0.0, 0.0, 1.0], point_m=side)
    n, _, _, point, d_now = qp._energy_point(sensed, np.zeros(7), J_e, jdot_qdot_e)
    assert d_now == pytest.approx(0.3 - 0.025, abs=1e-12)  # from C now, not the stale 0.4
    np.testing.assert_allclose(n, rot[:, 0], atol=1e-12)
    np.testing.assert_allclose(point, flange + 0.05 * rot[:, 2] + 0.025 * rot[:, 0],
                               atol=1e-12)


def test_the_bound_of_eq_15_holds_at_point_c() -> None:
    """The paper's method (segments="end_effector"): with sensed human points, (15) bounds
    the tool point's energy toward them (the first-order rows; the held-step prediction:
    test_the_held_step_prediction_...)."""
    qp = controller(predict_hold=False, segments="end_effector")
    checked = 0
    for s in random_states(60, seed=13):
        x, rot = PIN.frame_pose(s.q, "flange")
        point = x + 0.05 * rot[:, 2] + s.human.distance_m * s.human.direction
        human = HumanSensing(s.human.distance_m, s.human.direction, point_m=point)
        r = qp.solve(s.q, s.q_dot, s.x_des, s.v_des, s.a_des, human)
        if r.status != "optimal":
            continue
        *_, J_e, jdot_qdot_e = qp._terms(s.q, s.q_dot)
        n, J_c, a_c, *_ = qp._energy_point(human, s.q_dot, J_e, jdot_qdot_e)
        dt = qp.params.delta_t_s
        M = PIN.mass_matrix(s.q)
        drift = PIN.bias_forces(s.q + dt * s.q_dot, s.q_dot) - PIN.bias_forces(s.q, s.q_dot)
        J_n = n @ J_c
        v_next = (J_n @ (s.q_dot + dt * r.q_ddot_rad_s2) + dt * n @ a_c
                  - 0.5 * dt * J_n @ np.linalg.solve(M, drift))
        m_eq = equivalent_mass_kg(J_n, M)
        assert 0.5 * m_eq * v_next**2 <= r.kinetic_energy_bound_j + TOL
        assert r.kinetic_energy_next_j == pytest.approx(0.5 * m_eq * v_next**2, abs=1e-9)
        checked += 1
    assert checked > 40


# -- per segment --------------------------------------------------------------------------

#: The LWR4's moving segments and the MuJoCo geom of each (lwr4.xml).
SEGMENT_GEOMS = {"link1": "link1_collision", "link2": "link2_collision",
                 "link3": "link3_collision", "link4": "link4_collision",
                 "link5": "link5_collision", "link6": "link6_collision",
                 "link7": "link7_collision", "tool": "tool_collision"}


def points_near_the_arm(q: np.ndarray, rng: np.random.Generator, count: int) -> np.ndarray:
    """Human points 2 cm to 0.5 m off random segments' origins, in random directions."""
    names = list(SEGMENT_GEOMS)
    out = []
    for _ in range(count):
        origin, _ = PIN.frame_pose(q, names[int(rng.integers(len(names)))])
        direction = rng.normal(size=3)
        out.append(origin + rng.uniform(0.09, 0.55) * direction / np.linalg.norm(direction))
    return np.array(out)


def point_kinematics(q: np.ndarray, q_dot: np.ndarray, segment: str, point: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """J_C (3 x 7) and J_dot_C q_dot of a point fixed to a segment, from RobotModel's frame
    methods (the segment body's frame, then the rigid-body offset)."""
    origin, _ = PIN.frame_pose(q, segment)
    J6 = PIN.frame_jacobian(q, segment)
    acc = PIN.frame_jdot_qdot(q, q_dot, segment)
    r = point - origin
    w = J6[3:] @ q_dot
    J_c = J6[:3] + np.cross(J6[3:].T, r).T  # v + w x r
    a_c = acc[:3] + np.cross(acc[3:], r) + np.cross(w, np.cross(w, r))
    return J_c, a_c


def test_the_segments_point_c_and_distance_match_mujoco_geometry() -> None:
    """C, n and d of every pair against MuJoCo's collision geoms at the same q
    (``sensors.depth.points_to_geoms_distance_m``, the analytic point-to-geom distance):
    capsules, the sphere and the cylinders (link 7, the tool: flat ends), inside too."""
    from phri_envs.sensors.depth import points_to_geoms_distance_m

    model = mujoco.MjModel.from_xml_path(str(LWR4_XML))
    data = mujoco.MjData(model)
    qp = controller(energy_constraints=False, point_uncertainty_m=0.0)
    rng = np.random.default_rng(21)
    checked = {"other": 0, "cylinder": 0}
    for _ in range(20):
        q = rng.uniform(0.9 * qp.q_min_rad, 0.9 * qp.q_max_rad)
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        points = points_near_the_arm(q, rng, 6)
        r = qp.solve(q, np.zeros(7), PIN.frame_pose(q, "flange")[0], np.zeros(3), np.zeros(3),
                     HumanSensing(1.0, [1.0, 0.0, 0.0], points_m=points))
        pairs = r.pairs
        assert pairs is not None and len(pairs) == 8 * 6  # every segment with every point
        for k in range(len(pairs)):
            g = model.geom(SEGMENT_GEOMS[pairs.segment[k]]).id
            point = points[pairs.point_index[k]]
            true = float(points_to_geoms_distance_m(
                point[None], [model.geom_type[g]], model.geom_size[g][None],
                data.geom_xpos[g][None], data.geom_xmat[g][None])[0])
            if pairs.distance_m[k] >= 0.0:  # outside: C on the surface, n from C to P
                np.testing.assert_allclose(pairs.direction[k] * pairs.distance_m[k],
                                           point - pairs.point_c_m[k], atol=1e-12)
            else:  # inside the capsule: C is the point itself
                np.testing.assert_allclose(pairs.point_c_m[k], point, atol=1e-12)
            assert pairs.distance_m[k] == pytest.approx(true, abs=1e-9)
            cylinder = model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER
            checked["cylinder" if cylinder else "other"] += 1
    assert checked["other"] > 500 and checked["cylinder"] > 150


def test_the_bound_of_eq_15_holds_for_every_segment_and_point() -> None:
    """Per segment (the default): (15) bounds the energy of C on every segment toward every
    sensed point at its own distance and mass, recomputed here from RobotModel's frame
    Jacobians (first-order rows). Pruned pairs cannot reach their bound either."""
    qp = controller(predict_hold=False)
    assert qp.params.segments == "all"
    rng = np.random.default_rng(22)
    checked = binding = pruned = 0
    for s in random_states(60, seed=23):
        points = points_near_the_arm(s.q, rng, 4)
        human = HumanSensing(s.human.distance_m, s.human.direction, points_m=points)
        r = qp.solve(s.q, s.q_dot, s.x_des, s.v_des, s.a_des, human)
        if r.status != "optimal":
            continue
        pairs = r.pairs
        assert pairs is not None
        dt = qp.params.delta_t_s
        M = PIN.mass_matrix(s.q)
        drift = PIN.bias_forces(s.q + dt * s.q_dot, s.q_dot) - PIN.bias_forces(s.q, s.q_dot)
        for k in range(len(pairs)):
            J_c, a_c = point_kinematics(s.q, s.q_dot, pairs.segment[k], pairs.point_c_m[k])
            n = pairs.direction[k]
            J_n = n @ J_c
            v_next = (J_n @ (s.q_dot + dt * r.q_ddot_rad_s2) + dt * n @ a_c
                      - 0.5 * dt * J_n @ np.linalg.solve(M, drift))
            m_eq = equivalent_mass_kg(J_n, M)
            assert pairs.equivalent_mass_kg[k] == pytest.approx(m_eq, rel=1e-9)
            if math.isinf(m_eq):  # C cannot move along n (a point on joint 1's axis)
                assert pairs.kinetic_energy_next_j[k] == 0.0
                continue
            e_next = 0.5 * m_eq * v_next**2
            assert pairs.kinetic_energy_next_j[k] == pytest.approx(e_next, rel=1e-9, abs=1e-12)
            assert pairs.kinetic_energy_limit_j[k] == pytest.approx(
                kinetic_energy_limit_j(pairs.distance_m[k]))
            assert e_next <= pairs.kinetic_energy_bound_j[k] + TOL
            binding += e_next > 0.99 * pairs.kinetic_energy_bound_j[k]
            pruned += not pairs.constrained[k]
            checked += 1
        # The scalar fields are the pair with the largest ratio to its limit now.
        ratios = pairs.kinetic_energy_j / pairs.kinetic_energy_limit_j
        assert r.kinetic_energy_limit_ratio == pytest.approx(ratios.max())
        assert r.kinetic_energy_j == pytest.approx(pairs.kinetic_energy_j[ratios.argmax()])
    assert checked > 800 and binding > 30 and pruned > 10, (checked, binding, pruned)


@cache
def lwr4_with_probe() -> mujoco.MjModel:
    """lwr4.xml with a mocap probe: a 0.1 mm sphere that collides with nothing, whose
    ``mj_geomDistance`` to a robot geom gives that geom's nearest point to it."""
    spec = mujoco.MjSpec.from_file(str(LWR4_XML))
    probe = spec.worldbody.add_body(name="probe", mocap=True)
    probe.add_geom(name="probe", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[1e-4, 0.0, 0.0],
                   contype=0, conaffinity=0)
    return spec.compile()


def held_step_mujoco_at(s: State, tau: np.ndarray, segment: str, point: np.ndarray
                        ) -> tuple[float, float]:
    """v and 1/m_eq of the segment's nearest point to ``point`` toward it, after 15 ms
    under tau held, on lwr4.xml (MuJoCo's state, mass matrix, its narrow phase's nearest
    point and mj_jac there)."""
    model = lwr4_with_probe()
    data = mujoco.MjData(model)
    body = model.body(segment).id
    data.qpos[:], data.qvel[:], data.ctrl[:] = s.q, s.q_dot, tau
    data.mocap_pos[0] = point
    mujoco.mj_step(model, data, nstep=CONTROL_STEPS)
    mujoco.mj_forward(model, data)
    fromto = np.zeros(6)
    dist = mujoco.mj_geomDistance(model, data, model.geom(SEGMENT_GEOMS[segment]).id,
                                  model.geom("probe").id, 1.0, fromto)
    nearest = fromto[:3]
    n = (point - nearest) / np.linalg.norm(point - nearest) * (1.0 if dist >= 0 else -1.0)
    M = np.zeros((7, 7))
    jac = np.zeros((3, 7))
    mujoco.mj_fullM(model, data, M)
    mujoco.mj_jac(model, data, jac, None, nearest, body)
    J_c = n @ jac
    return float(J_c @ data.qvel[:7]), float(J_c @ np.linalg.solve(M, J_c))


def test_the_held_step_prediction_of_every_segment_matches_mujoco() -> None:
    """kinetic_energy_next_j of each constrained pair (held step, default) against MuJoCo
    after the 15 physics steps: the segment's nearest point at k+1 (links 1-7, the tool)
    toward the pair's human point, as MuJoCo's narrow phase finds it."""
    qp = controller()
    rng = np.random.default_rng(24)
    errors = []
    segments = set()
    for s in random_states(40, seed=25):
        if s.contact is not None:
            continue
        human = HumanSensing(1.0, [1.0, 0.0, 0.0], points_m=points_near_the_arm(s.q, rng, 3))
        r = qp.solve(s.q, s.q_dot, s.x_des, s.v_des, s.a_des, human)
        if r.status != "optimal" or r.pairs is None:
            continue
        pairs = r.pairs
        for k in np.flatnonzero(pairs.constrained).tolist():
            if pairs.kinetic_energy_next_j[k] < 0.5 * pairs.kinetic_energy_bound_j[k]:
                continue  # where the bound binds
            v, inv_m = held_step_mujoco_at(s, r.tau_nm, pairs.segment[k],
                                           pairs.human_point_m[k])
            e_mujoco = 0.5 * v * v / inv_m
            errors.append(abs(math.sqrt(e_mujoco / pairs.kinetic_energy_next_j[k]) - 1))
            segments.add(pairs.segment[k])
    errors_a = np.array(errors)
    assert errors_a.size > 100 and len(segments) == 8, (errors_a.size, segments)
    # Measured (speed error, 530 pairs, virtual points included): 0.73 % median, 3.6 % at
    # worst (129 real pairs before the virtual points: 0.59 %, 3.1 %). Less accurate than
    # at the end effector (0.11 %, 1.1 %: test_the_held_step_prediction_matches_mujoco):
    # the bound holds link points of large equivalent mass to a few cm/s, where the
    # simulator's soft Coulomb friction of the proximal joints, which the model's smoothed
    # one only approximates, weighs more (without friction on either side: 0.15 %, 0.66 %).
    assert np.median(errors_a) < 0.01 and errors_a.max() < 0.05, (np.median(errors_a),
                                                                  errors_a.max())


def test_a_switch_of_nearest_point_is_already_constrained() -> None:
    """The tool moves at 0.5 m/s toward a hand 0.4 m away while the torso, 0.3 m away, is
    across its motion: the paper's method bounds the speed toward the nearest point (the
    torso) only, so the energy toward the hand, the nearest point a few steps later, stays
    far above its limit; per segment, toward both points, it is bounded at once."""
    q = np.array(LWR4_HOME_Q_RAD)
    tip, _ = PIN.frame_pose(q, "tool_tip")
    J = PIN.frame_jacobian(q, "tool_tip")[:3]
    motion = np.array([0.0, 1.0, 0.0])
    q_dot = np.linalg.pinv(J) @ (0.5 * motion)
    hand = tip + 0.4 * motion + 0.025 * motion
    torso = tip + np.array([0.3 + 0.025, 0.0, 0.0])
    x, _ = PIN.frame_pose(q, "flange")
    v_des = motion  # the task wants to keep going
    results = {}
    for mode in ("end_effector", "all"):
        qp = controller(segments=mode)
        human = HumanSensing(0.3, [1.0, 0.0, 0.0], point_m=torso,
                             points_m=np.array([torso, hand]))
        r = qp.solve(q, q_dot, x + 0.015 * motion, v_des, np.zeros(3), human)
        assert r.status == "optimal", mode
        J_c, _ = point_kinematics(q, q_dot, "tool", tip)
        v_next = motion @ J_c @ (q_dot + 0.015 * r.q_ddot_rad_s2)
        m_eq = equivalent_mass_kg(motion @ J_c, PIN.mass_matrix(q))
        results[mode] = 0.5 * m_eq * v_next**2
    limit_hand = kinetic_energy_limit_j(0.4)
    assert results["end_effector"] > 5 * limit_hand, results  # the paper: unbounded
    assert results["all"] <= 1.05 * limit_hand, results


def test_contact_of_a_segment_gets_the_potential_energy_constraint() -> None:
    """A hand 1 cm from link 5 (below contact_distance_m) while the task pulls the flange
    5 cm along x: (16) bounds the energy stored at link 5's contact point."""
    q = np.array(LWR4_HOME_Q_RAD)
    origin, rot = PIN.frame_pose(q, "link5")
    hand = origin + rot @ np.array([0.0, 0.015, 0.095]) + (0.06 + 0.01) * np.array([1.0, 0, 0])
    x, _ = PIN.frame_pose(q, "flange")
    target = x + np.array([0.05, 0.0, 0.0])
    zero = np.zeros(3)
    human = HumanSensing(0.3, [1.0, 0.0, 0.0], points_m=hand[None],
                         point_segments=("link5",))
    r = controller(e_p_safe_j=0.0).solve(q, np.zeros(7), target, zero, zero, human)
    assert r.status == "optimal"
    assert "potential_energy_x[link5]" in r.active_constraints, r.active_constraints
    J_c, a_c = point_kinematics(q, np.zeros(7), "link5", r.pairs.point_c_m[0])
    assert (J_c @ r.q_ddot_rad_s2 + a_c)[0] == pytest.approx(0.0, abs=1e-9)
    free = controller(e_p_safe_j=0.0, segments="end_effector").solve(
        q, np.zeros(7), target, zero, zero, human)
    assert (J_c @ free.q_ddot_rad_s2)[0] > 0.1  # without it, pushed toward the target


def test_point_segments_pair_each_point_with_its_segment_only() -> None:
    q = np.array(LWR4_HOME_Q_RAD)
    points = points_near_the_arm(q, np.random.default_rng(26), 3)
    human = HumanSensing(1.0, [1.0, 0.0, 0.0], points_m=points,
                         point_segments=("link5", "tool", "link5"))
    r = controller().solve(q, np.zeros(7), PIN.frame_pose(q, "flange")[0], np.zeros(3),
                           np.zeros(3), human)
    assert r.pairs is not None
    real = ~r.pairs.virtual
    assert sorted(zip(np.array(r.pairs.segment)[real].tolist(),
                      r.pairs.point_index[real].tolist(), strict=True)) == [
        ("link5", 0), ("link5", 2), ("tool", 1)]
    # Four virtual points about each point closer than 100 point_uncertainty_m (0.5 m).
    close = real & (r.pairs.distance_m < 0.5)
    assert r.pairs.virtual.sum() == 4 * close.sum()
    only = controller(segments=("link5",)).solve(
        q, np.zeros(7), PIN.frame_pose(q, "flange")[0], np.zeros(3), np.zeros(3), human)
    assert set(only.pairs.segment) == {"link5"}


def test_bad_segments_and_points_name_the_argument() -> None:
    for bad in ("everything", (), ("link5", 3)):
        with pytest.raises(ValueError, match=r"^segments:"):
            EnergyQPParams(segments=bad)  # type: ignore[arg-type]
    for bad_list in (("link9",), ("base",), ("link5", "flange")):
        with pytest.raises(ValueError, match=r"^segments: .*valid choices: \['link1'"):
            EnergyQP(PIN, EnergyQPParams(segments=bad_list))
    for field, value in [("contact_distance_m", -0.01), ("e_c_safe_j", -0.02),
                         ("d_safe_m", -0.3), ("e_c_max_j", -1.0), ("k_j_per_m", -0.4)]:
        with pytest.raises(ValueError, match=field):
            EnergyQPParams(**{field: value})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"human\.points_m"):
        HumanSensing(1.0, [1.0, 0.0, 0.0], points_m=np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"human\.points_m"):
        HumanSensing(1.0, [1.0, 0.0, 0.0], points_m=np.full((1, 3), np.nan))
    with pytest.raises(ValueError, match=r"human\.point_segments"):
        HumanSensing(1.0, [1.0, 0.0, 0.0], points_m=np.zeros((2, 3)),
                     point_segments=("link5",))
    q = np.array(LWR4_HOME_Q_RAD)
    human = HumanSensing(1.0, [1.0, 0.0, 0.0], points_m=np.ones((1, 3)),
                         point_segments=("link9",))
    with pytest.raises(ValueError, match=r"human\.point_segments: 'link9'"):
        controller().solve(q, np.zeros(7), np.zeros(3), np.zeros(3), np.zeros(3), human)


# -- the QP on random states --------------------------------------------------------------


@pytest.mark.parametrize("solver", SOLVERS)
def test_every_constraint_holds_on_random_states(solver: str) -> None:
    # (15) as violations() recomputes it: the first-order prediction (predict_hold=False);
    # the held-step one is checked against MuJoCo below.
    qp = controller(solver, predict_hold=False)
    worst: dict[str, float] = {}
    statuses: dict[str, int] = {}
    active: dict[str, int] = {}
    count = 150
    for s in random_states(count):
        r = solve(qp, s)
        statuses[r.status] = statuses.get(r.status, 0) + 1
        assert np.all(np.abs(r.tau_nm) <= qp.torque_limits_nm + TOL)  # braking too
        if r.status != "optimal":
            continue
        for name in r.active_constraints:
            key = name.split("[")[0]
            active[key] = active.get(key, 0) + 1
        for name, value in violations(qp, s, r).items():
            worst[name] = max(worst.get(name, -math.inf), value)
    assert statuses.get("optimal", 0) >= 0.9 * count, statuses
    assert "solver_error_braking" not in statuses, statuses
    assert all(value <= TOL for value in worst.values()), worst
    # The sample exercises binding constraints, not only the unconstrained optimum.
    assert active.get("kinetic_energy_approach", 0) + active.get("kinetic_energy_recede", 0) > 10
    assert sum(v for k, v in active.items() if k.startswith("potential_energy")) > 5, active
    assert sum(v for k, v in active.items() if k.startswith(("velocity", "position"))) > 5


def held_step_mujoco(s: State, tau: np.ndarray) -> tuple[float, float]:
    """v toward n and 1/m_eq of the flange after 15 ms under tau held, on lwr4.xml (MuJoCo's
    state, mass matrix and site Jacobian)."""
    model = mujoco.MjModel.from_xml_path(str(LWR4_XML))
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:], data.ctrl[:] = s.q, s.q_dot, tau
    mujoco.mj_step(model, data, nstep=CONTROL_STEPS)
    mujoco.mj_forward(model, data)
    M = np.zeros((7, 7))
    jac = np.zeros((3, 7))
    mujoco.mj_fullM(model, data, M)
    mujoco.mj_jacSite(model, data, jac, None, model.site("flange").id)
    J_c = s.human.direction @ jac
    return float(J_c @ data.qvel), float(J_c @ np.linalg.solve(M, J_c))


def test_the_held_step_prediction_matches_mujoco() -> None:
    """kinetic_energy_next_j, the energy (15) predicts at k+1 under the returned torque,
    against MuJoCo's after the 15 physics steps the torque is held (lwr4.xml, friction
    included), on random states with a human in a random direction: the held-step
    prediction (default) against the first-order one."""
    errors: dict[bool, list[float]] = {True: [], False: []}
    for s in random_states(60, seed=5):
        if s.contact is not None:
            continue
        for hold in (True, False):
            r = solve(controller(predict_hold=hold), s)
            if r.status != "optimal":
                continue
            v, inv_m = held_step_mujoco(s, r.tau_nm)
            e_mujoco = 0.5 * v * v / inv_m
            # The held step's prediction at the returned torque meets (15) up to the
            # linearisation's tolerance (EnergyQPParams.hold_tolerance, on the speed).
            slack = (1.0 + controller().params.hold_tolerance) ** 2 if hold else 1.0
            assert r.kinetic_energy_next_j <= slack * r.kinetic_energy_bound_j + 1e-9
            if "kinetic_energy_approach" in r.active_constraints:
                assert r.kinetic_energy_next_j == pytest.approx(r.kinetic_energy_bound_j,
                                                                rel=slack - 1.0 + 1e-6)
            # Relative error of the speed (energy ~ speed^2), where the energy matters.
            if e_mujoco > 0.2 * r.kinetic_energy_limit_j:
                errors[hold].append(abs(math.sqrt(e_mujoco / r.kinetic_energy_next_j) - 1))
    held, first = np.array(errors[True]), np.array(errors[False])
    assert held.size > 20 and first.size > 20
    # Measured (speed error): held 0.11 % median, 1.1 % at worst; first-order 0.8 %, 9.2 %.
    assert np.median(held) < 0.005 and held.max() < 0.025, (np.median(held), held.max())
    assert np.median(first) > 3 * np.median(held), (np.median(first), np.median(held))


def test_backends_agree_on_the_torque() -> None:
    states = list(random_states(100, seed=1))
    reference = [solve(controller("daqp"), s) for s in states]
    for solver in SOLVERS[1:]:
        worst = 0.0
        for s, ref in zip(states, reference, strict=True):
            r = solve(controller(solver), s)
            assert r.status == ref.status, (solver, r.status, ref.status)
            if r.status == "optimal":
                worst = max(worst, float(np.abs(r.tau_nm - ref.tau_nm).max()))
        assert worst <= AGREEMENT_NM, (solver, worst)


def test_the_daqp_fast_path_gives_the_same_solution_as_qpsolvers() -> None:
    """daqp_direct calls daqp.solve on the arrays qpsolvers' wrapper builds: bit for bit."""
    fast, wrapped = controller(), controller(daqp_direct=False)
    statuses = set()
    for s in random_states(80, seed=14):
        for tau_policy in (None, np.random.default_rng(1).normal(0, 50.0, 7)):
            a = solve(fast, s, tau_policy=tau_policy)
            b = solve(wrapped, s, tau_policy=tau_policy)
            assert a.status == b.status
            np.testing.assert_array_equal(a.tau_nm, b.tau_nm)
            assert a.active_constraints == b.active_constraints
            statuses.add(a.status)
    assert statuses == {"optimal", "infeasible_braking"}  # the braking QP too


def test_dynamics_of_the_command_match_mujoco() -> None:
    """tau applied in MuJoCo (friction loss off) gives the QP's q_ddot: eq. (13) holds for the
    simulated robot, damping and armature included."""
    model = mujoco.MjModel.from_xml_path(str(LWR4_XML))
    model.dof_frictionloss[:] = 0.0
    data = mujoco.MjData(model)
    qp = controller()
    for s in random_states(40, seed=2):
        r = solve(qp, s)
        data.qpos[:], data.qvel[:], data.ctrl[:] = s.q, s.q_dot, r.tau_nm
        mujoco.mj_forward(model, data)
        assert data.nefc == 0  # no joint limit or contact in play
        np.testing.assert_allclose(data.qacc, r.q_ddot_rad_s2, atol=1e-8)


def test_task_acceleration_is_achieved_when_nothing_binds() -> None:
    """Human far away, moderate speeds: J q_ddot + J_dot q_dot = X_ddot_c of eq. (12)."""
    qp = controller()
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(50):
        q = np.array(LWR4_HOME_Q_RAD) + rng.normal(0, 0.3, 7)
        q_dot = rng.normal(0, 0.2, 7)
        x, _ = PIN.frame_pose(q, "flange")
        r = qp.solve(q, q_dot, x + rng.normal(0, 0.02, 3), rng.normal(0, 0.1, 3),
                     rng.normal(0, 0.5, 3), HumanSensing(10.0, [1.0, 0.0, 0.0]))
        assert r.status == "optimal"
        if r.active_constraints:
            continue
        J = PIN.frame_jacobian(q, "flange")[:3]
        achieved = J @ r.q_ddot_rad_s2 + PIN.frame_jdot_qdot(q, q_dot, "flange")[:3]
        # Only eps ||tau||^2 and the damped projector's leak cost the task (1e-3 relative).
        error = np.linalg.norm(achieved - r.task_accel_m_s2)
        assert error <= 2e-3 * np.linalg.norm(r.task_accel_m_s2) + 1e-3
        checked += 1
    assert checked >= 40


def test_no_human_and_no_energy_constraints_drop_eq_15() -> None:
    s = next(random_states(1, seed=7))
    fast = State(s.q, np.array(s.q_dot), s.x_des, s.v_des, s.a_des,
                 HumanSensing(0.05, s.human.direction), None)
    with_human = solve(controller(), fast)
    free = controller().solve(fast.q, fast.q_dot, fast.x_des, fast.v_des, fast.a_des)
    off = solve(controller(energy_constraints=False), fast)
    assert math.isnan(free.kinetic_energy_j) and math.isnan(free.kinetic_energy_limit_j)
    names = free.active_constraints + off.active_constraints
    assert not any(name.startswith("kinetic") for name in names)
    assert math.isfinite(off.kinetic_energy_next_j)  # still reported
    slack = (1.0 + controller().params.hold_tolerance) ** 2  # the held step's (15)
    assert with_human.kinetic_energy_next_j <= slack * with_human.kinetic_energy_bound_j + TOL


def test_potential_energy_bounds_the_push_toward_the_target_in_contact() -> None:
    """Blocked 5 cm short of the target along x, the robot may store at most E_p_safe: with
    E_p_safe = 0 (the paper's experiment) it does not accelerate toward the target."""
    q = np.array(LWR4_HOME_Q_RAD)
    x, _ = PIN.frame_pose(q, "flange")
    target = x + np.array([0.05, 0.0, 0.0])
    zero = np.zeros(3)
    free = controller().solve(q, np.zeros(7), target, zero, zero)
    for e_p_safe in (0.0, 0.02):
        r = controller(e_p_safe_j=e_p_safe).solve(q, np.zeros(7), target, zero, zero,
                                                  contact=ContactState())
        assert r.status == "optimal"
        assert "potential_energy_x" in r.active_constraints
        assert r.potential_energy_j[0] == pytest.approx(e_p_safe, abs=1e-9)
        a_x = (PIN.frame_jacobian(q, "flange")[:3] @ r.q_ddot_rad_s2)[0]
        assert a_x < (PIN.frame_jacobian(q, "flange")[:3] @ free.q_ddot_rad_s2)[0]
        if e_p_safe == 0.0:
            assert a_x == pytest.approx(0.0, abs=1e-9)
    unbounded = controller(energy_constraints=False).solve(q, np.zeros(7), target, zero, zero,
                                                          contact=ContactState())
    assert unbounded.potential_energy_j[0] > 10 * 0.02  # reported, not bounded (Sec. 4.2)
    x_star = ContactState(x_star_m=x + np.array([0.0, 0.0, -0.05]))
    r = controller().solve(q, np.zeros(7), target, zero, zero, contact=x_star)
    assert r.potential_energy_j[2] <= 0.02 + TOL and r.potential_energy_j[0] == 0.0


def test_shield_objective_returns_an_admissible_policy_torque_unchanged() -> None:
    s = next(random_states(1, seed=8))
    far = HumanSensing(5.0, s.human.direction)
    b = PIN.bias_forces(s.q, np.zeros(7)) - PIN.damping_forces(np.zeros(7))
    r = controller().solve(s.q, np.zeros(7), s.x_des, s.v_des, s.a_des, far, tau_policy=b)
    assert r.status == "optimal" and not r.active_constraints
    # Shrunk by eps ||tau||^2 only: with the kinetic metric (tau - b)^T M^-1 (tau - b) +
    # eps ||tau||^2 the optimum is q_ddot = -eps (I + eps M)^-1 b (1e-3 N m here).
    M = PIN.mass_matrix(s.q)
    expected = b - M @ np.linalg.solve(np.eye(7) + 1e-5 * M, 1e-5 * b)
    np.testing.assert_allclose(r.tau_nm, expected, atol=1e-7)
    torque = EnergyQP(PIN, EnergyQPParams(shield_metric="torque"))
    r = torque.solve(s.q, np.zeros(7), s.x_des, s.v_des, s.a_des, far, tau_policy=b)
    np.testing.assert_allclose(r.tau_nm, b / (1 + 1e-5), atol=1e-7)


def test_the_default_held_step_solution_keeps_every_other_constraint() -> None:
    """predict_hold (the default) re-solves with a changed right-hand side of (15): the
    dynamics, joint limits and (16) still hold within 1e-6 (its (15) is checked against
    MuJoCo in test_the_held_step_prediction_matches_mujoco)."""
    qp = controller()
    assert qp.params.predict_hold
    checked = 0
    for s in random_states(150):
        r = solve(qp, s)
        assert np.all(np.abs(r.tau_nm) <= qp.torque_limits_nm + TOL)
        if r.status != "optimal":
            continue
        others = {k: v for k, v in violations(qp, s, r).items() if "(15)" not in k}
        assert all(v <= TOL for v in others.values()), others
        checked += 1
    assert checked > 100


def test_shield_objective_corrects_a_policy_that_breaks_the_limits() -> None:
    qp = controller(predict_hold=False)  # violations() recomputes the first-order (15)
    corrected = 0
    for s in random_states(60, seed=9):
        wild = np.random.default_rng(0).normal(0, 150.0, 7)
        r = solve(qp, s, tau_policy=wild)
        assert np.all(np.abs(r.tau_nm) <= qp.torque_limits_nm + TOL)
        if r.status != "optimal":
            continue
        assert all(v <= TOL for v in violations(qp, s, r).values())
        corrected += bool(np.abs(r.tau_nm - wild).max() > 1.0)
    assert corrected > 30


# -- closed loop on MuJoCo ----------------------------------------------------------------


def quintic(a: np.ndarray, b: np.ndarray, duration_s: float, t_s: float
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rest-to-rest straight line a -> b, minimum-jerk timing."""
    s = min(max(t_s / duration_s, 0.0), 1.0)
    pos = 10 * s**3 - 15 * s**4 + 6 * s**5
    vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration_s
    acc = (60 * s - 180 * s**2 + 120 * s**3) / duration_s**2
    return a + (b - a) * pos, (b - a) * vel, (b - a) * acc


@dataclass
class Run:
    tracking_error_m: np.ndarray
    distance_m: np.ndarray
    approach_speed_m_s: np.ndarray
    kinetic_energy_j: np.ndarray  # eq. (7) from MuJoCo's state, both signs of v
    limit_j: np.ndarray
    statuses: set[str]


def closed_loop(params: EnergyQPParams, human_point: np.ndarray | None, duration_s: float,
                move_s: float = 1.0, frictionless: bool = False) -> Run:
    """Home -> B along a straight line on lwr4.xml alone, the QP every 15 ms, its torque
    held for 15 physics steps; a static virtual human point fed as HumanSensing."""
    model = mujoco.MjModel.from_xml_path(str(LWR4_XML))
    if frictionless:
        model.dof_frictionloss[:] = 0.0
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    site = model.site("flange").id
    a = data.site_xpos[site].copy()
    b = a + np.array([-0.15, 0.5, 0.05])
    qp = EnergyQP(PIN, params)
    M = np.zeros((7, 7))
    jac = np.zeros((3, 7))
    logs: dict[str, list[float]] = {k: [] for k in ("err", "d", "v", "e", "lim")}
    statuses: set[str] = set()
    n = np.array([1.0, 0.0, 0.0])
    for k in range(round(duration_s / params.delta_t_s)):
        x_des, v_des, a_des = quintic(a, b, move_s, k * params.delta_t_s)
        p = data.site_xpos[site].copy()
        human = None
        if human_point is not None:
            to_human = human_point - p
            d = float(np.linalg.norm(to_human))
            n = to_human / d if d > 1e-9 else n
            human = HumanSensing(d, n)
            mujoco.mj_fullM(model, data, M)
            mujoco.mj_jacSite(model, data, jac, None, site)
            J_c = n @ jac
            v = float(J_c @ data.qvel)
            logs["d"].append(d)
            logs["v"].append(v)
            logs["e"].append(0.5 * v * v / float(J_c @ np.linalg.solve(M, J_c)))
            logs["lim"].append(kinetic_energy_limit_j(d, params))
        logs["err"].append(float(np.linalg.norm(x_des - p)))
        r = qp.solve(data.qpos.copy(), data.qvel.copy(), x_des, v_des, a_des, human)
        statuses.add(r.status)
        data.ctrl[:] = r.tau_nm
        mujoco.mj_step(model, data, nstep=CONTROL_STEPS)
    return Run(np.array(logs["err"]), np.array(logs["d"]), np.array(logs["v"]),
               np.array(logs["e"]), np.array(logs["lim"]), statuses)


def human_on_path(offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """A point 60 % of the way from home's flange position to B (closed_loop), shifted."""
    model = mujoco.MjModel.from_xml_path(str(LWR4_XML))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    a = data.site_xpos[model.site("flange").id].copy()
    return a + 0.6 * np.array([-0.15, 0.5, 0.05]) + np.array(offset_m)


@pytest.mark.parametrize("frictionless", [False, True])
def test_closed_loop_tracks_a_straight_line_and_converges(frictionless: bool) -> None:
    run = closed_loop(EnergyQPParams(), None, duration_s=2.0, frictionless=frictionless)
    assert run.statuses == {"optimal"}
    assert run.tracking_error_m.max() < 0.01  # 0.53 m in 1 s, peak 1 m/s
    # Coulomb friction (0.05-0.2 N m, lwr4.xml) is not in the model: a steady offset of a
    # millimetre or two under the PD; without it the error vanishes.
    assert run.tracking_error_m[-10:].max() < (5e-4 if frictionless else 3e-3)


@pytest.mark.parametrize(
    ("offset_m", "move_s", "frictionless"),
    [((0.0, 0.0, 0.0), 1.0, False), ((0.0, 0.0, 0.05), 0.6, False),
     ((0.0, 0.0, -0.1), 1.0, True)],
)
def test_closed_loop_kinetic_energy_toward_a_human_on_the_path_stays_under_the_limit(
    offset_m: tuple[float, float, float], move_s: float, frictionless: bool
) -> None:
    human = human_on_path(offset_m)
    run = closed_loop(EnergyQPParams(), human, 3.0, move_s, frictionless)
    free = closed_loop(EnergyQPParams(energy_constraints=False), human, 3.0, move_s,
                       frictionless)
    assert run.statuses == {"optimal"}
    approaching = run.approach_speed_m_s > 0
    ratio = np.where(approaching, run.kinetic_energy_j / run.limit_j, 0.0)
    assert ratio.max() <= 1.05, (ratio.max(), run.distance_m[ratio.argmax()])
    assert (approaching & (run.distance_m < 0.3)).sum() > 10  # it did approach, slowly
    free_near = np.where((free.approach_speed_m_s > 0) & (free.distance_m < 0.3),
                         free.kinetic_energy_j, 0.0)
    run_near = np.where(approaching & (run.distance_m < 0.3), run.kinetic_energy_j, 0.0)
    assert run_near.max() <= 1.05 * 0.02
    assert free_near.max() > 20 * run_near.max()
    assert run.tracking_error_m[-10:].max() < 0.01  # it still gets to B, around the point


# -- infeasibility ------------------------------------------------------------------------


def test_rushing_at_a_close_human_is_infeasible_and_brakes_within_the_torque_limits() -> None:
    """2 m/s toward a human 5 cm away: no torque slows it to the E_safe speed in 15 ms."""
    qp = controller()
    q = np.array(LWR4_HOME_Q_RAD)
    J = PIN.frame_jacobian(q, "flange")[:3]
    q_dot = np.linalg.pinv(J) @ np.array([0.0, 2.0, 0.0])
    x, _ = PIN.frame_pose(q, "flange")
    r = qp.solve(q, q_dot, x, np.zeros(3), np.zeros(3), HumanSensing(0.05, [0.0, 1.0, 0.0]))
    assert r.status == "infeasible_braking" and r.braking
    assert np.all(np.abs(r.tau_nm) <= qp.torque_limits_nm + TOL)
    M = PIN.mass_matrix(q)
    q_dot_next = q_dot + r.q_ddot_rad_s2 * qp.params.delta_t_s
    assert q_dot_next @ M @ q_dot_next < 0.9 * (q_dot @ M @ q_dot)  # kinetic energy falls
    assert r.kinetic_energy_next_j < 0.9 * r.kinetic_energy_j
    # The brake: q_ddot = -q_dot / T (T = 75 ms) within the torque limits, up to eps ||tau||^2.
    np.testing.assert_allclose(r.q_ddot_rad_s2, -q_dot / qp.params.brake_time_s, atol=0.01)


def test_a_state_beyond_the_position_limits_is_infeasible_and_brakes() -> None:
    """Pushed 0.1 rad through joint 2's range (an impact): (14) cannot bring q_{k+1} back
    inside within dt = 75 ms at the joint's speed limit."""
    qp = controller()
    q = np.array(LWR4_HOME_Q_RAD)
    q[1] = qp.q_max_rad[1] + 0.1
    q_dot = np.zeros(7)
    q_dot[0] = 1.0
    x, _ = PIN.frame_pose(q, "flange")
    r = qp.solve(q, q_dot, x, np.zeros(3), np.zeros(3))
    assert r.status == "infeasible_braking"
    assert np.all(np.abs(r.tau_nm) <= qp.torque_limits_nm + TOL)
    assert r.q_ddot_rad_s2[0] < 0  # decelerates joint 1


def test_a_solver_failure_brakes_instead_of_raising() -> None:
    qp = EnergyQP(PIN, EnergyQPParams(solver_options={"no_such_option": 1}))
    s = next(random_states(1, seed=10))
    r = solve(qp, s)
    assert r.status == "solver_error_braking"
    assert np.all(np.abs(r.tau_nm) <= qp.torque_limits_nm + TOL)
    M = PIN.mass_matrix(s.q)
    q_dot_next = s.q_dot + r.q_ddot_rad_s2 * qp.params.delta_t_s
    assert q_dot_next @ M @ q_dot_next < s.q_dot @ M @ s.q_dot


# -- arguments ----------------------------------------------------------------------------


def test_unknown_solver_is_a_value_error_listing_the_installed_ones() -> None:
    with pytest.raises(ValueError, match=r"solver: unknown 'gurobi'.*daqp"):
        EnergyQPParams(solver="gurobi")


@pytest.mark.parametrize("argument", ["q", "q_dot", "x_des", "v_des", "a_des", "tau_policy"])
def test_bad_shapes_and_nan_name_the_argument(argument: str) -> None:
    s = next(random_states(1, seed=11))
    args = {"q": s.q, "q_dot": s.q_dot, "x_des": s.x_des, "v_des": s.v_des, "a_des": s.a_des,
            "tau_policy": np.zeros(7)}
    for bad in (np.zeros(args[argument].size + 1), np.full(args[argument].size, np.nan),
                np.full(args[argument].size, np.inf), "abc"):
        with pytest.raises(ValueError, match=rf"^{argument}:"):
            controller().solve(**{**args, argument: bad})


def test_bad_sensing_and_params_name_the_argument() -> None:
    with pytest.raises(ValueError, match=r"human\.distance_m"):
        HumanSensing(float("nan"), [1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"human\.distance_m"):
        HumanSensing(-0.1, [1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"human\.direction"):
        HumanSensing(1.0, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"human\.direction"):
        HumanSensing(1.0, [0.0, np.nan, 1.0])
    with pytest.raises(ValueError, match=r"contact\.x_star_m"):
        ContactState(x_star_m=np.zeros(2))
    with pytest.raises(ValueError, match="human:"):
        controller().solve(np.zeros(7), np.zeros(7), np.zeros(3), np.zeros(3), np.zeros(3),
                           human=0.5)  # type: ignore[arg-type]
    for field, value in [("e_c_safe_j", 0.0), ("k_j_per_m", -1.0), ("d_max_m", 0.2),
                         ("delta_t_s", float("nan")), ("eps", 0.0), ("e_p_safe_j", -1.0),
                         ("hold_steps", 0), ("hold_iterations", 1.5), ("hold_tolerance", -0.1),
                         ("hold_friction_smoothing_rad_s", float("inf"))]:
        with pytest.raises(ValueError, match=field):
            EnergyQPParams(**{field: value})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="task_frame"):
        EnergyQP(PIN, EnergyQPParams(task_frame="nowhere"))
    with pytest.raises(ValueError, match="posture_rad"):
        EnergyQP(PIN, EnergyQPParams(posture_rad=(0.0, 0.0)))
    with pytest.raises(ValueError, match="speed_limits_rad_s"):
        EnergyQP(PIN, EnergyQPParams(speed_limits_rad_s=(1.0,) * 6 + (0.0,)))


def test_speed_limits_come_from_the_mjcf_custom_numeric() -> None:
    model = mujoco.MjModel.from_xml_path(str(LWR4_XML))
    np.testing.assert_allclose(controller().speed_limits_rad_s,
                               model.numeric("joint_max_speed_rad_s").data)
    np.testing.assert_allclose(controller().torque_limits_nm, model.actuator_ctrlrange[:, 1])


def test_the_controller_module_does_not_import_mujoco() -> None:
    code = ("import sys, phri_envs.control.energy_qp; "
            "sys.exit(1 if 'mujoco' in sys.modules else 0)")
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0
