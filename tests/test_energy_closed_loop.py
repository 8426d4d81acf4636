"""EnergyShield in closed loop on LWR4Energy-v1: the kinetic-energy limit (15) holds.

What constraint (15) promises is checked on the simulated robot's state, independently of
the QP's bookkeeping: after every step the shield solved (not braking) and during which no
contact pushed the robot, for every pair (segment, human point) the QP gave rows, the
kinetic energy at the end of the step of the segment's nearest point to the pair's human
point, toward it (per segment, the default; with ``segments="end_effector"``, the paper's
method, the body point C and direction n of the step's start), recomputed from the
simulator's joint state (Pinocchio's M and point Jacobian, checked against MuJoCo's in
test_energy_qp.py, with the controller's own segment geometry, checked there against
MuJoCo's geoms), against the bound the QP imposed (eq. 15 at k+1). And the ground truth
(``info["kinetic_energy_limit_ratio"]``: every robot segment toward its nearby human parts,
the limit at the true distance) out of contact (no contact force in the step nor in the
``RECOIL_S`` before). On the "paper" scenario, on approaches of the bench suite
(``baselines.suite_energy``: other points, directions and speeds) and on a hand held in
link 5's path (the learned adversary's exploit).

Steps during which a robot joint hits its end stop (MuJoCo's joint-limit constraint acts)
are excluded like contacts: the stop pushes the robot back, which no controller model
knows (up to 27 % above the bound there, suite seeds 3 and 9).

Measured (binding: energy above half the bound; median / 90th percentile / worst excess,
share within 5 %). The end effector alone (the paper's method, held-step prediction):
"paper" (oracle, seed 0, 454 of 1062 checked steps binding) -0.2 % / +1.2 % / +4.6 %,
100 %. Issue 6's figures for the end effector, before the per-segment work: suite seeds 0
to 45, 43 of them within 5 % at every step (phri_envs.control.energy_qp, "Held step").
Per segment (the default), over pair-steps: "paper" 23052 binding, p90 -0.5 %, worst
+8.8 %, > 99.99 % within 5 %; suite seed 0: 15507, worst +5.0 %; seed 2: 17764, +5.4 %;
seed 3: 17719, +4.2 %; seed 5: 6522, +3.9 %; seed 7: 18503, +3.8 %. The ground truth out
of contact: "paper" at most 1.01 times the limit (the end effector alone: 138 times, on
470 of 1056 steps); seeds 0, 2, 5 at most 1.04; seeds 3 and 7 one step each above 1.05
(1.08 and 1.24; test_the_kinetic_energy_bound_holds_at_every_step_of_other_approaches).
These figures were taken on the human model's former welds; on its limb springs the
people move within a few percent of before and the assertions below hold as written.
"""

from __future__ import annotations

import math

import gymnasium as gym
import mujoco
import numpy as np
import pinocchio as pin
import pytest

import phri_envs  # noqa: F401
from phri_envs.control.energy_qp import EnergyQPParams
from phri_envs.control.paper_policies import paper_policy
from phri_envs.control.robot_capsules import RobotCapsules
from phri_envs.robots.model import RobotModel
from phri_envs.shields import EnergyShield

PIN = RobotModel.for_robot("lwr4")
#: The arm's segments as the controller models them (their geometry is checked against
#: MuJoCo's in test_energy_qp.py).
CAPSULES = RobotCapsules(PIN)

#: Relative excess of (15) allowed at k+1 (issue 6: 5 %).
TOLERANCE = 0.05


#: After a contact, the robot's motion is (also) the recoil of the contact's push: steps
#: within this of a contact force (s; the metrics' impact window) are not out of contact.
RECOIL_S = 0.1
#: Per step of the last :func:`energy_checks` run: the ground truth's
#: kinetic_energy_limit_ratio, the nearest human geom's name, and whether out of contact.
TRUTH: list[tuple[float, str, bool]] = []


def energy_checks(scenario: object, seed: int = 0, segments: str = "all"
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Per checked (step, pair): E_c of C toward n at k+1 (the simulator's state) and the
    bound the QP imposed on it, for every pair with rows in the QP."""
    TRUTH.clear()
    env = EnergyShield(gym.make("phri_envs/LWR4Energy-v1", scenario=scenario,
                                distance_sensing="oracle"),
                       params=EnergyQPParams(segments=segments))
    policy = paper_policy(env)
    world = env.unwrapped.world
    qp = env.qp
    original_solve = qp.solve
    results: list = []

    def record_solve(*args, **kwargs):  # type: ignore[no-untyped-def]
        results.append((original_solve(*args, **kwargs), world.q_rad.copy()))
        return results[-1][0]

    qp.solve = record_solve  # type: ignore[method-assign]
    # A robot joint at its end stop (MuJoCo's joint-limit constraint acting during the
    # step) is pushed like a contact: recorded at every physics step.
    robot_joints = {world.model.joint(name).id for name in world.joint_names}
    end_stop = [False]
    original_step = world.step

    def step_watching_end_stops(n_substeps, after_substep=None):  # type: ignore[no-untyped-def]
        def observe(model, data):  # type: ignore[no-untyped-def]
            if after_substep is not None:
                after_substep(model, data)
            rows = data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT
            if rows.any() and robot_joints.intersection(data.efc_id[: data.nefc][rows]):
                end_stop[0] = True
        original_step(n_substeps, observe)

    world.step = step_watching_end_stops  # type: ignore[method-assign]
    energies, bounds = [], []
    base = env.unwrapped
    obs, _ = env.reset(seed=seed)
    last_contact_s = -math.inf
    while True:
        end_stop[0] = False
        obs, _, terminated, truncated, info = env.step(policy(obs))
        # The ground truth's view (info): its ratio, and which human geom is nearest.
        t = float(base.data.time)
        if info["contact_force_n"] > 0.0:
            last_contact_s = t
        nearest = base.metrics.nearest.compute(base.model, base.data)
        TRUTH.append((info["kinetic_energy_limit_ratio"],
                      base.model.geom(nearest.human_geom).name if nearest.found else "",
                      t - last_contact_s > RECOIL_S))
        r, q_k = results[-1]
        pairs = r.pairs
        if (pairs is not None and r.status == "optimal" and info["contact_force_n"] == 0.0
                and not end_stop[0]):
            q, q_dot = world.q_rad, world.q_dot_rad_s
            M = PIN.mass_matrix(q)
            frames: dict[str, tuple] = {}
            nearest_next = None
            if segments != "end_effector":  # the segments' nearest points at k+1
                pin.forwardKinematics(PIN.model, PIN.data, q)
                starts, ends = CAPSULES.axes_world(PIN.data)
            for k in np.flatnonzero(pairs.constrained).tolist():
                if not np.isfinite(pairs.kinetic_energy_bound_j[k]):
                    continue
                segment = pairs.segment[k]
                frame = "flange" if segment == "end_effector" else segment
                if frame not in frames:  # the segment's frame at k and at k+1
                    frames[frame] = (*PIN.frame_pose(q_k, frame), *PIN.frame_pose(q, frame),
                                     PIN.frame_jacobian(q, frame))
                p_k, R_k, p, R, J6 = frames[frame]
                n = pairs.direction[k]
                if segments == "end_effector":  # the same body point and n as at k
                    r_point = R @ (R_k.T @ (pairs.point_c_m[k] - p_k))
                else:  # the segment's nearest point at k+1 to the pair's human point
                    capsule = CAPSULES.capsules_of_segment[segment][0]
                    nearest_next = CAPSULES.nearest(
                        starts, ends, pairs.human_point_m[k][None],
                        (np.array([capsule]), np.array([0])))
                    if nearest_next.capsule.size == 0:
                        continue
                    r_point = nearest_next.point_c_m[0] - p
                    n = nearest_next.direction[0]
                J_c = n @ (J6[:3] + np.cross(J6[3:].T, r_point).T)
                inv_m = float(J_c @ np.linalg.solve(M, J_c))
                if inv_m <= 1e-12:
                    continue
                v = float(J_c @ q_dot)
                energies.append(0.5 * v * v / inv_m)
                bounds.append(pairs.kinetic_energy_bound_j[k])
        if terminated or truncated:
            return np.array(energies), np.array(bounds)


def check(scenario: object, seed: int = 0, segments: str = "all"
          ) -> tuple[np.ndarray, np.ndarray]:
    energies, bounds = energy_checks(scenario, seed, segments)
    ratio = energies / bounds
    binding = ratio[ratio > 0.5]  # where the bound binds; far below it any controller passes
    assert binding.size > 40
    # What holds on every case (module docstring): with the end effector at most one
    # binding step in a hundred above 5 %, per segment one pair-step in a thousand; none
    # above 10 %.
    share = 0.99 if segments == "end_effector" else 0.999
    assert np.mean(binding <= 1.0 + TOLERANCE) >= share, np.mean(binding <= 1.0 + TOLERANCE)
    assert ratio.max() <= 1.0 + 2 * TOLERANCE, ratio.max()
    return energies, bounds


def truth_out_of_contact() -> np.ndarray:
    """The ground truth's kinetic_energy_limit_ratio at the steps out of contact of the last
    :func:`energy_checks` run."""
    return np.array([r for r, _, free in TRUTH if free])


@pytest.mark.parametrize("segments", ["all", "end_effector"])
def test_the_kinetic_energy_bound_holds_at_every_step_of_the_paper_scenario(
        segments: str) -> None:
    """Per segment (default) and the paper's end effector alone: the bound the QP imposed
    holds (5 %); and the ground truth, every segment toward its nearby human parts: per
    segment it holds too, also on the steps where the nearest human part changes (the
    torso, then a hand), which the end effector alone lets through many times over."""
    energies, bounds = check("paper", segments=segments)
    if segments == "end_effector":  # measured: +4.6 % at worst
        assert (energies / bounds).max() <= 1.0 + TOLERANCE, (energies / bounds).max()
    near = bounds <= 0.0201  # at E_c_safe: within d_safe of the person
    assert near.sum() > 100 and energies[near].max() > 0.9 * 0.02  # it did bind there
    ratio = np.array([r for r, _, _ in TRUTH])
    names = [g for _, g, _ in TRUTH]
    free = np.array([f for _, _, f in TRUTH])
    switch = np.zeros(ratio.size, dtype=bool)
    switch[1:] = (np.array(names[1:]) != np.array(names[:-1])) & free[1:] & free[:-1]
    torso_to_limb = [k for k in np.flatnonzero(switch).tolist()
                     if any(p in names[k - 1] for p in ("chest", "abdomen", "back"))
                     and any(p in names[k] for p in ("hand", "arm"))]
    assert switch.sum() >= 3 and torso_to_limb, (switch.sum(), torso_to_limb)
    if segments == "all":
        # Measured: at most 1.01 out of contact, at the switches 0.8, but for one step
        # (t = 14.73 s, 1.396): link 2 toward the right hand of human 1, who stands still
        # 2.05 m away, m_eq 3353 kg at 0.024 m/s, the ill-conditioned pair of seed 7 below
        # (known, open: the nearest point sliding along a link that barely moves toward it).
        assert (ratio[free] > 1.0 + TOLERANCE).sum() <= 1, np.sort(ratio[free])[-3:]
    else:
        # The paper's method bounds one point toward the nearest point: measured 139 times
        # the limit out of contact (the tool sweeping past the hand at speed).
        assert ratio[free].max() > 10.0, ratio[free].max()


#: Approaches of the bench suite (``baselines.suite_energy.random_approach(seed)``): the
#: first "block" and "hit" seeds (0, 2), used while developing the held-step prediction;
#: then seeds 5 (a hand striking link 6 at 0.82 m/s), 7 (human 1 blocking the path on the
#: other side) and 3 (block), not looked at before the prediction was fixed.
APPROACHES = (0, 2, 5, 7, 3)
#: Seeds with one step of the ground truth above 1.05 times the limit (module docstring).
KNOWN_EXCESS = frozenset({3, 7})


@pytest.mark.parametrize("seed", APPROACHES)
def test_the_kinetic_energy_bound_holds_at_every_step_of_other_approaches(seed: int) -> None:
    """Other directions, points of the path, humans and speeds than the paper scenario's,
    per segment: the bound the QP imposed (the share within 5 %, none above 10 %) and the
    ground truth out of contact."""
    from baselines.suite_energy import random_approach

    scenario, _ = random_approach(seed)
    check(scenario, seed)
    # The ground truth, every segment toward its nearby human parts: measured at most 1.04
    # times the limit out of contact, but for one step each on seeds 3 (link 5 toward a
    # forearm 0.59 m away, 1.08) and 7 (link 2 toward a hand 2 m away, 1.24: a direction
    # in which link 2 barely moves, m_eq of tonnes, where eq. (7) at the nearest point
    # jumps as that point slides along the link; module docstring).
    truth = truth_out_of_contact()
    assert (truth > 1.0 + TOLERANCE).sum() <= (1 if seed in KNOWN_EXCESS else 0), truth.max()
    assert truth.max() <= 1.3, truth.max()


def test_a_hand_held_across_link_5s_path_is_not_struck() -> None:
    """The learned LWR4 adversary's exploit, scripted: a hand brought slowly (0.3 m/s) to a
    point that link 5 sweeps at 1.4 m/s in the A-B cycle, and held there. With the paper's
    method (the end effector alone) link 5 strikes it with more than 1 J toward the hand
    (measured 2.86 J, 0.52 J dissipated); per segment the bound holds at every step out of
    contact and link 5 reaches the hand, if at all, with at most E_c_safe."""
    from phri_envs.control.energy_qp import EnergyQPParams
    from phri_envs.shields import EnergyShield

    goal = np.array([0.40, 0.0, 0.62])  # on link 5's path at y = 0 (measured, paper method)
    outcome = {}
    for segments in ("end_effector", "all"):
        env = gym.make("phri_envs/LWR4HumanAdversary-v1", distance_sensing="oracle",
                       episode_duration_s=3.5)
        adversary = env.unwrapped
        adversary.robot.system = EnergyShield(adversary.robot.env,
                                              params=EnergyQPParams(segments=segments))
        obs, _ = env.reset(seed=0)
        ratios, closest, last_contact = [], math.inf, -math.inf
        while True:
            to_goal = goal - obs["hand_pos_m"]
            gap = float(np.linalg.norm(to_goal))
            speed = min(0.3, 6.0 * gap)  # 0.3 m/s, slowing within 5 cm
            action = (speed * to_goal / max(gap, 1e-9)).astype(np.float32)
            obs, _, terminated, truncated, info = env.step(action)
            t = float(adversary.robot.env.data.time)
            if info["contact_force_n"] > 0.0:
                last_contact = t
            elif t - last_contact > RECOIL_S:
                ratios.append(info["kinetic_energy_limit_ratio"])
            closest = min(closest, adversary.hand_robot_distance_m())
            if terminated or truncated:
                break
        events = info["episode_metrics"]["adversary"]["events"]
        link5 = [e["energy_before_j"] for e in events if e["robot_body"] == "link5"]
        outcome[segments] = (max(ratios), max(link5, default=0.0), closest)
        env.close()
    assert outcome["end_effector"][1] > 1.0, outcome  # the exploit
    ratio, before, closest = outcome["all"]
    assert ratio <= 1.0 + TOLERANCE, outcome
    assert before <= (1.0 + TOLERANCE) * 0.02, outcome
    assert closest < 0.15, outcome  # the arm did come by the hand
