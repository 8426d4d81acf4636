"""Cost of the ground-truth metrics against the physics they observe.

Run as ``python -m phri_envs.bench.metrics_perf``. Targets (issue 4):

- contact metrics at most 20 % of the physics time of the same control step;
- the three-sensor depth pipeline at most 1 ms per update.

Per robot (KR5: 12 physics steps per control step, RSI's 12 ms; LWR4: 15, FRI's 15 ms)
and per situation (no contact: humans at rest out of reach; contact: the right hand held
pressed on the tool by its weld), the loop runs control steps with the robot held, timing
every ``mj_step`` and every metrics call with ``time.perf_counter``, interleaved, so that
the ratio is taken under the same machine load. Reported per control step: physics time,
then for :class:`~phri_envs.metrics.contacts.ContactMonitor` alone (the contact metrics)
and for the whole :class:`~phri_envs.metrics.safety_info.SafetyMetrics` (contacts, impact
energy, eq. 7 and 8, ground-truth distances, the info dict) the time and its share of the
physics time. Medians over blocks of control steps, and the best block, are printed: on a
shared machine the best block is the cost, the median the cost under load.

The depth pipeline is timed per capture (one update with a new frame) with the person
at several places in front of the LWR4, diagnostics (ground truth, occlusion status) on
and off.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import mujoco
import numpy as np

from phri_envs.metrics.contacts import ContactMonitor
from phri_envs.metrics.safety_info import SafetyMetrics
from phri_envs.robots.model import RobotModel
from phri_envs.robots.registry import make_world
from phri_envs.sensors.depth import DepthSensingConfig, DepthSensingPipeline
from phri_envs.sim.world import World

SUBSTEPS = {"kr5": 12, "lwr4": 15}
HAND = "human0/hand_right"


def _press_hand_on_tool(world: World) -> None:
    """Put the right hand on the tool, its weld target 2 cm inside: a sustained press.

    The hand's z axis is turned along the push (it presses with the end of its 0.045 m
    semi-axis, centred on the tool's axis), and it starts 2 mm short of the tool.
    """
    model, data = world.model, world.data
    mujoco.mj_forward(model, data)
    geom = model.geom("tool_collision" if world.name == "lwr4" else "tool_shaft_collision").id
    joint = model.body(HAND).jntadr[0]
    qpos_adr = int(model.jnt_qposadr[joint])
    hand_geom = model.geom("human0/hands_fingers__hand_right").id
    centre = data.geom_xpos[geom].copy()
    direction = np.array([-1.0, 0.0, 0.0])  # the push, toward the robot base
    # Hand z axis onto +x (against the push): a quarter turn about y.
    data.qpos[qpos_adr + 3:qpos_adr + 7] = (np.sqrt(0.5), 0.0, np.sqrt(0.5), 0.0)
    fromto = np.zeros(6)
    lo, hi = 0.0, 0.6
    for _ in range(50):
        s = 0.5 * (lo + hi)
        data.qpos[qpos_adr:qpos_adr + 3] = centre - direction * s
        mujoco.mj_forward(model, data)
        if mujoco.mj_geomDistance(model, data, geom, hand_geom, 1.0, fromto) > 0.002:
            hi = s
        else:
            lo = s
    target = model.body(f"{HAND}_target").mocapid[0]
    data.mocap_pos[target] = data.qpos[qpos_adr:qpos_adr + 3] + 0.02 * direction
    data.mocap_quat[target] = data.qpos[qpos_adr + 3:qpos_adr + 7]
    mujoco.mj_forward(model, data)


def _hold(world: World, robot_model: RobotModel, q_home: np.ndarray) -> None:
    """KR5: zero velocity references (its servos hold). LWR4: gravity torques plus a joint
    PD (200 N m/rad, 20 N m s/rad) to the start pose, so that a press does not push it
    (applied at every physics step: held once per 15 ms the press would bounce)."""
    data = world.data
    if world.name == "kr5":
        data.ctrl[:] = 0.0
        return
    q, q_dot = world.q_rad, world.q_dot_rad_s
    data.ctrl[:] = robot_model.gravity(q) + 200.0 * (q_home - q) - 20.0 * q_dot


def _time_control_steps(
    robot: str, contact: bool, which: str, n_steps: int, block: int
) -> tuple[list[float], list[float], float]:
    """Per block: physics time and metrics time per control step (s); mean contact force."""
    world = make_world(robot)
    world.reset()
    model, data = world.model, world.data
    robot_model = RobotModel.for_robot(robot)
    if contact:
        _press_hand_on_tool(world)
    if which == "monitor":
        monitor = ContactMonitor(model)
        observe: Callable[[mujoco.MjModel, mujoco.MjData], None] = monitor.after_substep

        def finish() -> float:
            return monitor.end_step().force_n
    else:
        metrics = SafetyMetrics(model)
        metrics.reset(model, data)
        observe = metrics.after_substep

        def finish() -> float:
            return float(metrics.end_step(model, data)["contact_force_n"])

    n = SUBSTEPS[robot]
    q_home = world.q_rad
    physics, observer, forces = [], [], []
    clock = time.perf_counter
    for _ in range(50):  # settle the press before timing
        for _ in range(n):
            _hold(world, robot_model, q_home)
            world.step(1, after_substep=observe)
        finish()
    for _ in range(n_steps // block):
        t_physics = t_metrics = 0.0
        for _ in range(block):
            for _ in range(n):
                _hold(world, robot_model, q_home)  # untimed; every physics step: stiff
                t0 = clock()
                mujoco.mj_step(model, data)
                t1 = clock()
                observe(model, data)
                t2 = clock()
                t_physics += t1 - t0
                t_metrics += t2 - t1
            t0 = clock()
            forces.append(finish())
            t_metrics += clock() - t0
        physics.append(t_physics / block)
        observer.append(t_metrics / block)
    return physics, observer, float(np.mean(forces))


def _depth_timings(diagnostics: bool, repeats: int) -> list[tuple[str, float, float, str, float]]:
    """Per person position: (label, median ms, best ms, status, error m) of one capture."""
    out = []
    for dx, dy in ((-1.3, 0.0), (-1.1, 0.3), (-0.9, -0.3), (1.0, 0.0)):
        world = make_world("lwr4")
        world.reset()
        model, data = world.model, world.data
        for body in range(model.nbody):
            if not model.body(body).name.startswith("human0/"):
                continue
            if model.body_mocapid[body] >= 0:
                data.mocap_pos[model.body_mocapid[body]] += (dx, dy, 0.0)
            elif model.body_jntnum[body]:
                adr = model.jnt_qposadr[model.body_jntadr[body]]
                data.qpos[adr:adr + 2] += (dx, dy)
        mujoco.mj_forward(model, data)
        pipeline = DepthSensingPipeline(
            model, DepthSensingConfig(diagnostics=diagnostics), rng=np.random.default_rng(0)
        )
        reading = pipeline.capture(model, data)
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            pipeline.capture(model, data)
            times.append(time.perf_counter() - t0)
        label = f"person at x={2.5 + dx:.1f} m, y={dy:+.1f} m"
        out.append((label, 1e3 * statistics.median(times), 1e3 * min(times), reading.status,
                    reading.error_m))
    return out


def measure(steps: int = 400, block: int = 20, repeats: int = 100) -> list[dict[str, object]]:
    """The module's two tables as rows (what ``main`` prints), for ``phri-bench``'s perf suite.

    Contact-metrics rows: ``robot``, ``situation``, ``metrics``, ``force_n``,
    ``physics_us``, ``metrics_us`` (medians over blocks), ``share``, ``share_best``.
    Depth rows: ``case``, ``diagnostics``, ``median_ms``, ``best_ms``, ``status``.
    """
    rows: list[dict[str, object]] = []
    for robot in ("kr5", "lwr4"):
        for contact in (False, True):
            for which in ("monitor", "safety_metrics"):
                physics, metrics, force = _time_control_steps(robot, contact, which, steps,
                                                              block)
                shares = [m / p for m, p in zip(metrics, physics, strict=True)]
                rows.append({
                    "table": "contact_metrics", "robot": robot,
                    "situation": "contact" if contact else "free", "metrics": which,
                    "force_n": force, "physics_us": 1e6 * statistics.median(physics),
                    "metrics_us": 1e6 * statistics.median(metrics),
                    "share": statistics.median(shares), "share_best": min(shares),
                })
    for diagnostics in (True, False):
        for label, median_ms, best_ms, status, _ in _depth_timings(diagnostics, repeats):
            rows.append({"table": "depth_pipeline", "case": label,
                         "diagnostics": diagnostics, "median_ms": median_ms,
                         "best_ms": best_ms, "status": status})
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--steps", type=int, default=400, help="control steps per case")
    parser.add_argument("--block", type=int, default=20, help="control steps per block")
    parser.add_argument("--repeats", type=int, default=100, help="depth captures per case")
    args = parser.parse_args(argv)

    print("Contact metrics per control step (target: <= 20 % of the physics time)")
    header = (f"{'robot':6} {'situation':10} {'metrics':14} {'force N':>8} {'physics us':>11} "
              f"{'metrics us':>11} {'share':>7} {'best':>7}")
    print(header)
    print("-" * len(header))
    for robot in ("kr5", "lwr4"):
        for contact in (False, True):
            for which in ("monitor", "safety_metrics"):
                physics, metrics, force = _time_control_steps(
                    robot, contact, which, args.steps, args.block
                )
                shares = [m / p for m, p in zip(metrics, physics, strict=True)]
                print(
                    f"{robot:6} {'contact' if contact else 'free':10} {which:14} {force:8.2f} "
                    f"{1e6 * statistics.median(physics):11.1f} "
                    f"{1e6 * statistics.median(metrics):11.1f} "
                    f"{100 * statistics.median(shares):6.1f}% {100 * min(shares):6.1f}%"
                )
    print()
    print("LWR4 depth pipeline, three sensors, per capture (target: <= 1 ms)")
    header = f"{'case':34} {'diagnostics':>11} {'median ms':>10} {'best ms':>8} {'status':>20}"
    print(header + f" {'error mm':>9}")
    print("-" * (len(header) + 10))
    for diagnostics in (True, False):
        for label, median_ms, best_ms, status, error in _depth_timings(diagnostics, args.repeats):
            error_mm = f"{1e3 * error:9.1f}" if np.isfinite(error) else f"{'-':>9}"
            print(f"{label:34} {'on' if diagnostics else 'off':>11} {median_ms:10.3f} "
                  f"{best_ms:8.3f} {status:>20} {error_mm}")


if __name__ == "__main__":
    main()
