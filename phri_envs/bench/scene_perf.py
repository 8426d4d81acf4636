"""The physics of one control step with every person awake, per scene.

Run as ``python -m phri_envs.bench.scene_perf [--steps N]``. The scene of each robot as the
envs build it (``make_world(robot, sleep=True, control_dt_s=...)``: limb springs, the recorded
substeps' sensors), both people kept awake and moving (every target of both swaying by
1 cm at 1 Hz, so that no segment can fall asleep: the worst case of a scene with both people
at work), the robot's servos holding it (KR5) or its motors off (LWR4). Timed with CPU time
(``time.process_time``) over ``steps`` control steps, in interleaved rounds with the same
scene with both people asleep (idle); the figure is the median round's microseconds per
control step of ``World.step`` (the spring sync once, then the substeps in one MuJoCo call)
and MuJoCo's own timers per substep (``MjData.timer``). Target (perf issue): the KR5 step
with both people awake at most 300 us.
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

import mujoco
import numpy as np

from phri_envs.robots.registry import make_world
from phri_envs.sim.world import World

#: Control periods of the scenes (s): the envs' defaults.
CONTROL_DT_S = {"kr5": 0.012, "lwr4": 0.015}
#: Target: physics of a KR5 step with both people awake (us).
KR5_AWAKE_TARGET_US = 300.0
_TIMERS = ("mjTIMER_POS_KINEMATICS", "mjTIMER_POS_COLLISION", "mjTIMER_POS_MAKE",
           "mjTIMER_CONSTRAINT", "mjTIMER_VELOCITY", "mjTIMER_ADVANCE", "mjTIMER_STEP")


def _world(robot: str) -> tuple[World, np.ndarray, np.ndarray]:
    world = make_world(robot, sleep=True, control_dt_s=CONTROL_DT_S[robot])
    world.reset()
    mocap = np.concatenate([world.springs.target_mocap,
                            [world.model.body(f"human{k}/base").mocapid[0]
                             for k in range(world.n_humans)]])
    return world, mocap, world.data.mocap_pos[mocap].copy()


def _run(world: World, mocap: np.ndarray, rest: np.ndarray, steps: int, awake: bool,
         t0: int) -> float:
    """CPU s of ``steps`` control steps."""
    data = world.data
    c0 = time.process_time()
    for k in range(t0, t0 + steps):
        if awake:
            sway = 0.01 * np.sin(2.0 * np.pi * k * world.frame_skip * world.timestep_s)
            data.mocap_pos[mocap] = rest + sway
        world.step(world.frame_skip)
    return time.process_time() - c0


def measure(robot: str, steps: int = 200, rounds: int = 5) -> dict[str, Any]:
    """One robot's scene, people awake and asleep (module docstring); a row dict."""
    awake_world, mocap_a, rest_a = _world(robot)
    idle_world, mocap_i, rest_i = _world(robot)
    for w, m, r, a in ((awake_world, mocap_a, rest_a, True), (idle_world, mocap_i, rest_i,
                                                               False)):
        _run(w, m, r, 50, a, 0)  # warm up: the idle people fall asleep
    awake_us, idle_us = [], []
    for i in range(rounds):
        awake_us.append(1e6 * _run(awake_world, mocap_a, rest_a, steps, True, 50 + i * steps)
                        / steps)
        idle_us.append(1e6 * _run(idle_world, mocap_i, rest_i, steps, False, 0) / steps)
    data = awake_world.data
    for t in data.timer:
        t.duration, t.number = 0.0, 0
    _run(awake_world, mocap_a, rest_a, steps, True, 0)
    n_substeps = steps * awake_world.frame_skip
    timers = {name[8:].lower(): data.timer[int(getattr(mujoco.mjtTimer, name))].duration
              * 1e6 / n_substeps for name in _TIMERS}
    return {
        "robot": robot,
        "awake_us_per_step": statistics.median(awake_us),
        "asleep_us_per_step": statistics.median(idle_us),
        "awake_trees": int(data.ntree_awake),
        "target_awake_us": KR5_AWAKE_TARGET_US if robot == "kr5" else 0.0,
        **{f"substep_{k}_us": v for k, v in timers.items()},
    }


def rows(steps: int = 200, rounds: int = 5) -> list[dict[str, Any]]:
    """One row per robot."""
    return [measure(robot, steps, rounds) for robot in CONTROL_DT_S]


def format_table(table: list[dict[str, Any]]) -> str:
    """Markdown: per robot, us per control step awake and asleep, MuJoCo's timers."""
    timers = [k for k in table[0] if k.startswith("substep_")]
    head = ["robot", "both awake (us/step)", "target", "both asleep (us/step)", "awake trees",
            *(k[8:-3] + " (us/substep)" for k in timers)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in table:
        target = f"<= {r['target_awake_us']:.0f}" if r["target_awake_us"] else "-"
        cells = [r["robot"], f"{r['awake_us_per_step']:.0f}", target,
                 f"{r['asleep_us_per_step']:.0f}", str(r["awake_trees"]),
                 *(f"{r[k]:.1f}" for k in timers)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200)
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error("--steps must be >= 1")
    print(format_table(rows(args.steps)))


if __name__ == "__main__":
    main()
