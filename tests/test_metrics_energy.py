"""Energies of the LWR4 energy paper against independent computations.

- Eq. (7) from MuJoCo (``mj_jac``, ``mj_solveM``) against Pinocchio's M(q) and Jacobian of
  the same robot file (``RobotModel``), at random states of both robots in their scenes.
- The energy dissipated at an impact against the two-body model with eq. (7)'s mass.
- Eq. (8) on a held press, and its reading of the rest position.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from phri_envs.metrics.energy import (
    equivalent_mass_kg,
    kinetic_energy_toward,
    point_velocity_jacobian,
    potential_energy_j,
)
from phri_envs.metrics.safety_info import SafetyMetrics
from phri_envs.robots.model import RobotModel
from phri_envs.robots.registry import make_world
from tests.test_metrics_support import HAND, HAND_MASS_KG, aim_hand, hold_robot


def test_the_ground_truth_over_segments_and_nearby_points_matches_an_independent_one() -> None:
    """``kinetic_energy_j`` and ``kinetic_energy_limit_ratio`` (info) from
    ``nearby_pairs`` and ``pair_kinetic_energies`` against a brute-force computation: every
    robot-human geom pair through ``mj_geomDistance``, of each robot geom its 4 nearest
    human geoms (the defaults of ``EnergyConfig``: within 7 m), eq. (7) from Pinocchio's
    M(q) and segment Jacobians with the joint velocities, the limit (9)-(10) at each pair's
    distance. On the "paper" scenario's approach and contact without the constraints
    (states copied and ``mj_forward``-ed, so that the velocity is ``qvel``'s)."""
    import gymnasium as gym

    import phri_envs  # noqa: F401
    from phri_envs.control.energy_qp import kinetic_energy_limit_j
    from phri_envs.control.paper_policies import paper_policy
    from phri_envs.metrics.energy import pair_kinetic_energies

    env = gym.make("phri_envs/LWR4Energy-v1", scenario="paper", distance_sensing="oracle")
    base = env.unwrapped
    model, world, metrics = base.model, base.world, base.metrics
    pin_model = RobotModel.for_robot("lwr4")
    copy = mujoco.MjData(model)
    policy = paper_policy(env)
    obs, _ = env.reset(seed=0)
    robot_geoms = metrics.monitor.robot_geom_ids
    human_geoms = metrics.monitor.human_geom_ids
    fromto = np.zeros(6)
    compared = near = 0
    for step in range(420):
        obs, *_ = env.step(policy(obs))
        if step % 6:
            continue
        copy.qpos[:], copy.qvel[:] = base.data.qpos, base.data.qvel
        copy.mocap_pos[:], copy.mocap_quat[:] = base.data.mocap_pos, base.data.mocap_quat
        mujoco.mj_forward(model, copy)
        config = metrics.config.energy
        pairs = metrics.nearest.nearby_pairs(model, copy, config.nearby_distance_m,
                                             config.nearby_points_per_segment)
        ours = pair_kinetic_energies(model, copy, pairs)
        q, q_dot = copy.qpos[world.qpos_adr], copy.qvel[world.dof_adr]
        M = pin_model.mass_matrix(q)
        energies, ratios = [], []
        for g in robot_geoms:
            found = []
            for h in human_geoms:
                dist = mujoco.mj_geomDistance(model, copy, g, h, 10.0, fromto)
                found.append((float(dist), fromto.copy()))
            found.sort(key=lambda f: f[0])  # the 4 nearest within 7 m, and the nearest
            kept = [f for k, f in enumerate(found[:4]) if k == 0 or f[0] < 7.0]
            body = model.body(int(model.geom_bodyid[g])).name
            if body == "base":
                energies += [0.0] * len(kept)
                ratios += [0.0] * len(kept)
                continue
            origin, _ = pin_model.frame_pose(q, body)
            J6 = pin_model.frame_jacobian(q, body)
            for dist, ft in kept:
                delta = ft[3:] - ft[:3]
                n = (1.0 if dist >= 0 else -1.0) * delta / np.linalg.norm(delta)
                J_point = J6[:3] + np.cross(J6[3:].T, ft[:3] - origin).T
                j_c = n @ J_point
                inv_m = float(j_c @ np.linalg.solve(M, j_c))
                # C cannot move along n (link 1 toward a point straight above it): 0 J.
                energy = (0.0 if inv_m <= 1e-12
                          else 0.5 / inv_m * max(float(j_c @ q_dot), 0.0) ** 2)
                energies.append(energy)
                ratios.append(energy / kinetic_energy_limit_j(dist))
        assert len(pairs) == len(energies)
        assert ours.max_energy_j() == pytest.approx(max(energies), rel=1e-7, abs=1e-12)
        assert ours.max_ratio() == pytest.approx(max(ratios), rel=1e-7, abs=1e-12)
        compared += 1
        near += len(pairs) > len(robot_geoms)
        assert len(pairs) <= 4 * len(robot_geoms)
    env.close()
    assert (config.nearby_distance_m, config.nearby_points_per_segment) == (7.0, 4)
    assert compared == 70 and near > 20  # several parts of a person per segment


@pytest.mark.parametrize("robot", ["kr5", "lwr4"])
def test_eq7_matches_pinocchio(robot: str) -> None:
    """1/m_eq = J_C M^-1 J_C^T and v = J_C q_dot at the tool tip, 20 random states."""
    world = make_world(robot)
    model, data = world.model, world.data
    pin_model = RobotModel.for_robot(robot)
    rng = np.random.default_rng(7)
    tool = model.body("tool").id
    for _ in range(20):
        world.reset()
        q = rng.uniform(pin_model.lower_limits_rad, pin_model.upper_limits_rad) * 0.8
        q_dot = rng.normal(0.0, 1.0, q.size)
        data.qpos[world.qpos_adr] = q
        data.qvel[world.dof_adr] = q_dot
        mujoco.mj_forward(model, data)
        point = data.site("tool_tip").xpos.copy()
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        result = kinetic_energy_toward(model, data, tool, point, direction)

        J = pin_model.frame_jacobian(q, "tool_tip")[:3]
        M = pin_model.mass_matrix(q)
        j_c = direction @ J
        m_eq = 1.0 / float(j_c @ np.linalg.solve(M, j_c))
        speed = float(j_c @ q_dot)
        assert result.equivalent_mass_kg == pytest.approx(m_eq, rel=1e-8)
        assert result.speed_toward_m_s == pytest.approx(speed, rel=1e-8, abs=1e-12)
        assert result.energy_j == pytest.approx(0.5 * m_eq * max(speed, 0.0) ** 2, rel=1e-8,
                                                abs=1e-15)
        # Only approaching counts: the opposite direction sees the opposite speed.
        away = kinetic_energy_toward(model, data, tool, point, -direction)
        assert away.speed_toward_m_s == pytest.approx(-speed, rel=1e-8, abs=1e-12)
        assert min(result.energy_j, away.energy_j) == 0.0
        assert max(result.energy_j, away.energy_j) == pytest.approx(
            0.5 * m_eq * speed**2, rel=1e-8, abs=1e-15
        )


def test_eq7_single_moving_joint_speed_is_omega_cross_r() -> None:
    """Only joint 1 turns: the tool tip's velocity is omega z x r (hand computation)."""
    world = make_world("lwr4")
    world.reset()
    model, data = world.model, world.data
    data.qvel[world.dof_adr[0]] = 0.7
    mujoco.mj_forward(model, data)
    point = data.site("tool_tip").xpos.copy()
    velocity = np.cross([0.0, 0.0, 0.7], point - data.body("link1").xpos)
    direction = velocity / np.linalg.norm(velocity)
    result = kinetic_energy_toward(model, data, model.body("tool").id, point, direction)
    assert result.speed_toward_m_s == pytest.approx(np.linalg.norm(velocity), rel=1e-10)
    # A point that cannot move along the direction (the axis itself) has infinite mass.
    j_c = point_velocity_jacobian(
        model, data, model.body("link1").id, data.body("link1").xpos, np.array([0, 0, 1.0])
    )
    assert math.isinf(equivalent_mass_kg(model, data, j_c))


def _robot_swings_into_free_hand(omega_rad_s: float) -> tuple[SafetyMetrics, list[dict]]:
    """LWR4 turning about A1 (gravity compensated, no other torque) into a free hand at
    rest 1 cm ahead of its tool."""
    world = make_world("lwr4")
    world.reset()
    model, data = world.model, world.data
    aim_hand(world, "tool_collision", np.array([0.0, -1.0, 0.0]), 0.0, gap_m=0.01)
    data.qvel[world.dof_adr[0]] = omega_rad_s  # the tool moves along +y, into the hand
    mujoco.mj_forward(model, data)
    metrics = SafetyMetrics(model)
    metrics.reset(model, data)
    robot_model = RobotModel.for_robot("lwr4")
    infos = []
    for _ in range(40):
        hold_robot(world, robot_model)
        world.step(1, after_substep=metrics.after_substep)
        infos.append(metrics.end_step(model, data))
    return metrics, infos


@pytest.mark.parametrize("omega_rad_s", [0.8, 1.5])
def test_dissipated_energy_is_the_two_body_loss(omega_rad_s: float) -> None:
    """Free robot (m_R = eq. 7's m_eq at the contact) on a free hand: at full compression
    both move at v_c = m_R v / (m_R + m_H), so the robot loses
    1/2 m_R v^2 (1 - (m_R / (m_R + m_H))^2). Tolerance 3 %: joint damping and friction
    act over the 4 ms, and the interpolation to full compression is linear."""
    metrics, infos = _robot_swings_into_free_hand(omega_rad_s)
    (record,) = metrics._records.values()
    impact = record.impact
    assert impact is not None
    m_r, v = impact.equivalent_mass_kg, impact.speed_before_m_s
    assert v > 0.3 and 1.0 < m_r < 5.0
    assert impact.energy_before_j == pytest.approx(0.5 * m_r * v**2, rel=1e-12)
    retained = (m_r / (m_r + HAND_MASS_KG)) ** 2
    assert impact.dissipated_j == pytest.approx(0.5 * m_r * v**2 * (1.0 - retained), rel=0.03)
    assert 0.0 < impact.after_time_s - impact.onset_time_s < 0.008
    # The info reports it once, at the step it was closed; the impact flag at its onset.
    reported = [i["dissipated_energy_j"] for i in infos if i["dissipated_energy_j"] > 0.0]
    assert reported == [pytest.approx(impact.dissipated_j)]
    assert sum(i["impact"] for i in infos) == 1
    # Before the contact eq. (7) toward the hand is the same energy (nearest points, 7 ms on).
    onset_step = next(k for k, i in enumerate(infos) if i["impact"])
    assert infos[onset_step - 1]["kinetic_energy_j"] == pytest.approx(
        impact.energy_before_j, rel=0.05
    )


def test_hand_hitting_a_robot_at_rest_dissipates_no_robot_energy() -> None:
    world = make_world("kr5")
    world.reset()
    model, data = world.model, world.data
    aim_hand(world, "link4_forearm_collision", np.array([0.0, 0.0, -1.0]), 1.0)
    metrics = SafetyMetrics(model)
    metrics.reset(model, data)
    infos = []
    for _ in range(5):
        data.ctrl[:] = 0.0
        world.step(12, after_substep=metrics.after_substep)
        infos.append(metrics.end_step(model, data))
    assert any(i["impact"] for i in infos)
    assert max(i["contact_force_n"] for i in infos) > 100.0
    (record,) = metrics._records.values()
    assert record.impact is not None
    assert record.impact.energy_before_j == pytest.approx(0.0, abs=1e-9)
    assert record.impact.dissipated_j == pytest.approx(0.0, abs=1e-6)


def test_potential_energy_eq8_reading() -> None:
    """E_p = max(f . u, 0) ||X* - X_C||: the force toward the rest position times the way
    left to it."""
    x_c = np.zeros(3)
    x_star = np.array([0.3, 0.0, 0.0])
    assert potential_energy_j(np.array([10.0, 0.0, 0.0]), x_c, x_star) == pytest.approx(3.0)
    assert potential_energy_j(np.array([10.0, 7.0, 0.0]), x_c, x_star) == pytest.approx(3.0)
    assert potential_energy_j(np.array([-10.0, 0.0, 0.0]), x_c, x_star) == 0.0
    assert potential_energy_j(np.array([10.0, 0.0, 0.0]), x_c, x_c) == 0.0


def test_potential_energy_on_a_press_uses_the_desired_position() -> None:
    """KR5 held still, a hand pressed on its tool; the task wants the flange 0.1 m further
    into the hand (rest position behind the hand) or 0.1 m away (in front of it)."""
    world = make_world("kr5")
    world.reset()
    model, data = world.model, world.data
    approach = aim_hand(world, "tool_shaft_collision", np.array([-1.0, 0.0, 0.0]), 0.0,
                        gap_m=0.005, free=False)
    target = model.body(f"{HAND}_target").mocapid[0]
    data.mocap_pos[target] += 0.03 * approach  # the weld presses the hand on the tool
    metrics = SafetyMetrics(model)
    metrics.reset(model, data)
    for _ in range(60):
        data.ctrl[:] = 0.0
        world.step(12, after_substep=metrics.after_substep)
        metrics.end_step(model, data)
    data.ctrl[:] = 0.0
    world.step(12, after_substep=metrics.after_substep)
    # Rest position: 0.1 m from the flange, against the hand's push (into the hand).
    flange = data.site("flange").xpos.copy()
    into = metrics.end_step(model, data, desired_flange_pos_m=flange - 0.1 * approach)
    assert into["contact_active"] and into["contact_robot_body"] == "tool"
    force = into["contact_force_n"]
    assert 2.0 < force < 20.0  # the 300 N/m weld, 3 cm deep
    # f is along -approach (the robot pushes back on the hand), so E_p = F * 0.1 m.
    assert into["potential_energy_j"] == pytest.approx(0.1 * force, rel=0.1)
    world.step(12, after_substep=metrics.after_substep)
    away = metrics.end_step(model, data, desired_flange_pos_m=flange + 0.1 * approach)
    assert away["contact_active"] and away["potential_energy_j"] == 0.0


def test_nearest_direction_points_into_the_human_in_penetration() -> None:
    """In contact the nearest points overlap; eq. (7)'s direction must still point from the
    robot into the human: it matches the contact normal."""
    world = make_world("kr5")
    world.reset()
    model, data = world.model, world.data
    aim_hand(world, "link4_forearm_collision", np.array([0.0, 0.0, -1.0]), 0.0, gap_m=-0.002)
    metrics = SafetyMetrics(model)
    metrics.reset(model, data)
    nearest = metrics.nearest.compute(model, data)
    assert nearest.distance_m < 0.0
    contact = data.contact[0]
    human_is_geom2 = contact.geom2 == nearest.human_geom
    normal = np.array(contact.frame[:3]) * (1.0 if human_is_geom2 else -1.0)
    assert nearest.direction is not None
    assert float(nearest.direction @ normal) > 0.99
