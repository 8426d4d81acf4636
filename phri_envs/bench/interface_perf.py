"""Interface overhead per control cycle against raw ``mj_step`` of the same simulated time.

For each robot, on the same scene model: (a) raw physics, ``mj_step`` for one control period;
(b) the interface's own work per cycle (command conversion, latency pipeline, sensor
readout with noise and quantisation), timed alone. Target (issue: robot interfaces): the
interface's overhead no larger than the physics time itself. Run:
``python -m phri_envs.bench.interface_perf [--cycles N]``.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from phri_envs.robots.kr5 import KR5Interface
from phri_envs.robots.lwr4 import LWR4Interface
from phri_envs.robots.registry import make_world


@dataclass(frozen=True)
class InterfaceTiming:
    """Mean wall time per control cycle (s)."""

    robot: str
    cycle_s: float
    physics_s: float
    interface_s: float

    @property
    def ratio(self) -> float:
        """Interface overhead over physics time."""
        return self.interface_s / self.physics_s


def time_interface(robot: str, cycles: int = 2000, seed: int = 0) -> InterfaceTiming:
    """Time raw physics and the interface's per-cycle work on the robot's scene."""
    world = make_world(robot)
    world.reset()
    interface = KR5Interface(world) if robot == "kr5" else LWR4Interface(world)
    interface.reset(np.random.default_rng(seed))
    steps = round(interface.cycle_s / world.timestep_s)
    command = np.zeros(interface.n_joints)
    model, data = world.model, world.data

    start = time.perf_counter()
    for _ in range(cycles):
        mujoco.mj_step(model, data, nstep=steps)
    physics = (time.perf_counter() - start) / cycles

    world.reset()
    interface.reset(np.random.default_rng(seed))
    elapsed = 0.0
    for _ in range(cycles):
        t0 = time.perf_counter()
        interface.send(command)
        t1 = time.perf_counter()
        mujoco.mj_step(model, data, nstep=steps)
        t2 = time.perf_counter()
        interface.read()
        elapsed += (t1 - t0) + (time.perf_counter() - t2)
    return InterfaceTiming(robot, interface.cycle_s, physics, elapsed / cycles)


def main(argv: list[str] | None = None) -> None:
    """Print the table for both robots."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=2000, help="control cycles per robot")
    args = parser.parse_args(argv)
    if args.cycles < 1:
        parser.error("--cycles must be >= 1")
    print(f"{'robot':<6} {'cycle (ms)':>10} {'physics (us)':>13} {'interface (us)':>15} "
          f"{'ratio':>6}")
    for robot in ("kr5", "lwr4"):
        t = time_interface(robot, args.cycles)
        print(f"{t.robot:<6} {t.cycle_s * 1e3:>10.0f} {t.physics_s * 1e6:>13.1f} "
              f"{t.interface_s * 1e6:>15.1f} {t.ratio:>6.2f}")


if __name__ == "__main__":
    main()
