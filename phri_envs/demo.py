"""Demo (the main job until phri-bench exists): both scenes, a few seconds each, sensors printed.

KR5: holds ``home`` for 1 s (the F/T sensor reads the tool's weight), then turns joint 1 at
0.3 rad/s for 2 s. LWR4: holds ``home`` with gravity-compensating torques from the Pinocchio
model for 3 s (the joint torque sensors read g(q)). Run: ``python -m phri_envs.demo``.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

import phri_envs  # noqa: F401  (registers the ids)
from phri_envs.robots.registry import LWR4


def _fmt(values: np.ndarray, digits: int = 3) -> str:
    return "[" + " ".join(f"{v:+.{digits}f}" for v in np.ravel(values)) + "]"


def run_kr5(seconds_hold: float = 1.0, seconds_move: float = 2.0) -> None:
    env = gym.make("phri_envs/KR5Collab-v1")
    obs, _ = env.reset(seed=0)
    dt = env.unwrapped.dt
    print(f"KR5Collab-v1: control period {dt * 1e3:.0f} ms, humans "
          f"{env.unwrapped.world.n_humans}, robot effective mass "
          f"{env.unwrapped.world.masses.effective_mass_kg:.2f} kg")
    print(f"{'t (s)':>6}  {'q (rad)':<56}  wrench in ft_sensor frame (N, N m)")
    n_hold, n_move = round(seconds_hold / dt), round(seconds_move / dt)
    command = np.zeros(6, dtype=np.float32)
    for k in range(n_hold + n_move):
        if k == n_hold:
            command[0] = 0.3
        obs, *_ = env.step(command)
        if (k + 1) % round(0.5 / dt) == 0:
            print(f"{(k + 1) * dt:6.2f}  {_fmt(obs['q_rad']):<56}  {_fmt(obs['wrench_sensor'], 2)}")
    env.close()


def run_lwr4(seconds: float = 3.0) -> None:
    env = gym.make("phri_envs/LWR4Energy-v1")
    obs, _ = env.reset(seed=0)
    dt = env.unwrapped.dt
    model = LWR4.robot_model()
    print(f"LWR4Energy-v1: control period {dt * 1e3:.0f} ms, gravity compensation from "
          "Pinocchio")
    print(f"{'t (s)':>6}  {'tau_measured (N m)':<64}  flange (m)  human distance (m)")
    for k in range(round(seconds / dt)):
        tau = model.gravity(obs["q_rad"].astype(np.float64)).astype(np.float32)
        obs, *_ = env.step(tau)
        if (k + 1) % round(0.5 / dt) == 0:
            print(f"{(k + 1) * dt:6.2f}  {_fmt(obs['tau_measured_nm'], 2):<64}  "
                  f"{_fmt(obs['flange_pos_m'])}  {obs['human_distance_m'][0]:.3f}")
    env.close()


def main() -> None:
    """Run both demos and report the wall time."""
    start = time.perf_counter()
    run_kr5()
    print()
    run_lwr4()
    print(f"\ndone in {time.perf_counter() - start:.1f} s wall time")


if __name__ == "__main__":
    main()
