"""Calibrate the KR5 supervisor's current thresholds (Mariotti et al. eqs. 8, 10) on the sim.

The paper's procedure, made explicit: run contact-free nominal motion, record the filtered
motor currents of joints 1-3 (|i_HPF| of eq. 7, i_LPF of eq. 9) with the commanded joint
velocities and accelerations, and choose, per joint, the thresholds of the form of eqs. (8)
and (10) with the lowest mean value that no nominal sample reaches (times a margin):
``phri_envs.control.thresholds.fit_threshold``. Nominal motion: the paper's cyclic task under
its kinematic control (several seeds: current and F/T noise differ), and random rest-to-rest
joint moves at up to a fraction of the speed limits (motions the task does not contain).

Writes the calibration module to ``--out`` (default ``out/calibration/kr5_calibration.py``),
so that a run leaves the checkout as it was; ``--write`` replaces the shipped
``phri_envs/control/kr5_calibration.py`` instead (then commit it with the figures that
moved). Run from the repository root::

    python -m baselines.calibrate_kr5 [--seconds S] [--seeds N] [--pushes N] [--out FILE]
    python -m baselines.calibrate_kr5 --write      # replace the shipped calibration

``--seconds``, ``--seeds`` and ``--pushes`` (how many of ``RESIDUAL_PUSHES`` calibrate eps_r)
set the budget; the shipped file is made with the defaults (about 10 minutes of one core).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import gymnasium as gym
import numpy as np

import phri_envs  # noqa: F401
from phri_envs.control.paper_policies import paper_policy
from phri_envs.control.supervisor import KR5Supervisor, SupervisorParams
from phri_envs.control.thresholds import VariableThreshold, fit_threshold
from phri_envs.robots.model import RobotModel

#: The shipped calibration (replaced only with ``--write``) and the default output.
SHIPPED = Path(__file__).resolve().parents[1] / "phri_envs" / "control" / "kr5_calibration.py"
DEFAULT_OUT = Path("out/calibration/kr5_calibration.py")
#: Normalisers of eqs. (8), (10): the paper's Table I v_max, a_max (deg/s, deg/s^2).
V_MAX_RAD_S = tuple(np.deg2rad([200.0, 125.0, 100.0]))
A_MAX_RAD_S2 = tuple(np.deg2rad([1200.0, 1050.0, 900.0]))
MARGIN = 1.25


def _never(n: int) -> VariableThreshold:
    big = (1e9,) * n
    return VariableThreshold(big, (0.0,) * n, (0.0,) * n, V_MAX_RAD_S, A_MAX_RAD_S2)


def record(env: gym.Env, policy, steps: int, seed: int) -> dict[str, np.ndarray]:
    """Filtered currents and commands of a contact-free run (the supervisor only watches)."""
    params = SupervisorParams(current_hpf=_never(3), current_lpf=_never(3),
                              force_hpf_threshold_n=1e9, force_lpf_threshold_n=1e9)
    watcher = KR5Supervisor(RobotModel.for_robot("kr5"), params)
    obs, _ = env.reset(seed=seed)
    watcher.reset(obs["q_rad"], obs["motor_current_abs_a"], obs["wrench_sensor"])
    rows: dict[str, list[np.ndarray]] = {"hpf": [], "lpf": [], "v": [], "a": [], "f": []}
    for _ in range(steps):
        action = policy(obs)
        out = watcher.step(obs["q_rad"], obs["motor_current_abs_a"], obs["wrench_sensor"],
                           action)
        obs, *_ = env.step(out.command_rad_s.astype(np.float32))
        signals = out.signals  # the features the supervisor's thresholds use
        rows["hpf"].append(signals.current_hpf_a)
        rows["lpf"].append(signals.current_lpf_a)
        rows["v"].append(signals.q_r_dot_rad_s)
        rows["a"].append(signals.q_r_ddot_rad_s2)
        rows["f"].append([signals.force_hpf_norm_n, signals.force_lpf_norm_n])
    return {k: np.asarray(v) for k, v in rows.items()}


class RandomJointMoves:
    """Rest-to-rest joint moves (quintic) to random targets near home, up to a speed fraction."""

    def __init__(self, env: gym.Env, fraction: float, seed: int) -> None:
        self.env = env.unwrapped
        self.rng = np.random.default_rng(seed)
        self.limit = fraction * self.env.action_space.high
        self.dt = self.env.dt
        self._plan: list[np.ndarray] = []

    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        if not self._plan:
            q = obs["q_rad"].astype(float)
            home = np.array([0.0, 0.2, 0.3, 0.0, 1.0708, 0.0])
            goal = home + self.rng.uniform(-0.5, 0.5, 6)
            delta = goal - q
            duration = max(float(np.max(1.875 * np.abs(delta) / self.limit)), 0.3)
            n = int(np.ceil(duration / self.dt))
            tau = (np.arange(n) + 0.5) / n
            profile = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / duration
            self._plan = [p * delta for p in profile] + [np.zeros(6)] * 10
        return self._plan.pop(0).astype(np.float32)


#: Soft pushes of the residual calibration: (force N, direction, touch time s), human 0's
#: side. Forces and directions span the "random" family's soft pushes; touch times spread
#: the pushes over the task's cycle.
RESIDUAL_PUSHES = (
    (10.0, (-1.0, 0.0, 0.0), 4.0),
    (20.0, (-1.0, 0.0, 0.0), 5.0),
    (30.0, (-1.0, 0.0, 0.0), 6.0),
    (15.0, (-0.7, -0.7, 0.0), 4.0),
    (25.0, (-0.7, -0.7, 0.0), 5.0),
    (15.0, (-0.7, 0.7, 0.0), 6.0),
    (20.0, (-0.8, 0.0, 0.6), 4.0),
    (12.0, (-0.8, 0.0, -0.6), 5.0),
)
#: Cycles this long after an accidental contact (s) are left out of the residual's peak.
ACCIDENT_EXCLUSION_S = 1.0


def residual_peak_nm(push_force_n: float, direction: tuple[float, float, float],
                     touch_s: float, seed: int) -> float | None:
    """Largest |r| of eq. (18), joints 1-3, while a person guides the tool and no one else
    touches the robot; None when no such cycle exists.

    The calibration knows the ground truth, as the paper's experimenters knew their nominal
    runs were collision-free: the cycles of collaboration (or release) within
    ``ACCIDENT_EXCLUSION_S`` of an accidental contact (a scripted reach whose elbow meets
    the moving wrist, a hand slipping off the handle into it) are not nominal and are left
    out.
    """
    from phri_envs.humans import Scenario, SoftPush
    from phri_envs.shields import DetectorShield

    push = SoftPush.touching_at(touch_s, duration_s=4.0, force_n=push_force_n,
                                direction=direction)
    scenario = Scenario(events=[push], duration_s=push.nominal_end_s + 0.5, name="cal",
                        robot="kr5")
    never = dataclasses.replace(SupervisorParams(), residual_threshold_nm=1e9)
    env = DetectorShield(gym.make("phri_envs/KR5Collab-v1", scenario=scenario), never)
    policy = paper_policy(env)
    obs, _ = env.reset(seed=seed)
    peak: float | None = None
    last_accident_s = -np.inf
    residual = np.zeros(3)
    original = env.supervisor.step

    def watch(*args, **kwargs):
        nonlocal residual
        out = original(*args, **kwargs)
        residual = np.abs(out.signals.residual_nm[:3])
        return out

    env.supervisor.step = watch  # type: ignore[method-assign]
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        done = terminated or truncated
        t_s = float(env.unwrapped.data.time)
        if info["contact_active"] and info["contact_intent"] == "accidental":
            last_accident_s = t_s
        if any(e["intent"] == "accidental" for e in info["contact_events_started"]):
            last_accident_s = t_s
        guided = info["supervisor_mode"] in ("collaboration", "release")
        if guided and t_s - last_accident_s > ACCIDENT_EXCLUSION_S:
            peak = max(peak or 0.0, float(residual.max()))
    return peak


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Calibrate the KR5 current thresholds.")
    parser.add_argument("--seconds", type=float, default=60.0, help="per nominal run")
    parser.add_argument("--seeds", type=int, default=3, help="runs of the paper task")
    parser.add_argument("--random-fraction", type=float, default=0.15,
                        help="speed fraction of the random joint moves")
    parser.add_argument("--pushes", type=int, default=len(RESIDUAL_PUSHES),
                        help="collaborations (the first N of RESIDUAL_PUSHES) that calibrate "
                             f"eps_r (default: all {len(RESIDUAL_PUSHES)})")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, metavar="FILE",
                        help=f"where to write the calibration module (default: {DEFAULT_OUT})")
    parser.add_argument("--write", action="store_true",
                        help="replace the shipped phri_envs/control/kr5_calibration.py "
                             "(not with --out)")
    args = parser.parse_args(argv)
    if args.seconds <= 0:
        parser.error(f"--seconds: must be > 0, got {args.seconds:g}")
    if args.seeds < 1:
        parser.error(f"--seeds: must be >= 1, got {args.seeds}")
    if not 1 <= args.pushes <= len(RESIDUAL_PUSHES):
        parser.error(f"--pushes: must be 1 to {len(RESIDUAL_PUSHES)}, got {args.pushes}")
    if not 0 < args.random_fraction <= 1:
        parser.error(f"--random-fraction: must be in (0, 1], got {args.random_fraction:g}")
    if args.write and args.out != DEFAULT_OUT:
        parser.error("--write replaces the shipped calibration: do not combine it with --out")
    output = SHIPPED if args.write else args.out
    env = gym.make("phri_envs/KR5Collab-v1", scenario=None)
    steps = int(args.seconds / env.unwrapped.dt)
    runs = [record(env, paper_policy(env), steps, seed) for seed in range(args.seeds)]
    runs.append(record(env, RandomJointMoves(env, args.random_fraction, 100), steps, 100))
    data = {k: np.concatenate([r[k] for r in runs]) for k in runs[0]}
    hpf = fit_threshold(data["hpf"], data["v"], data["a"], V_MAX_RAD_S, A_MAX_RAD_S2, MARGIN)
    lpf = fit_threshold(data["lpf"], data["v"], data["a"], V_MAX_RAD_S, A_MAX_RAD_S2, MARGIN)
    force_peaks = data["f"].max(axis=0)
    pushes = RESIDUAL_PUSHES[:args.pushes]
    peaks = [residual_peak_nm(f, d, t, k) for k, (f, d, t) in enumerate(pushes)]
    if not any(p is not None for p in peaks):
        raise SystemExit("calibrate_kr5: no collaboration cycle free of accidental contact; "
                         "raise --pushes")
    residual_peaks = [p for p in peaks if p is not None]
    residual_threshold = round(MARGIN * max(residual_peaks), 2)
    pushes_arg = "" if args.pushes == len(RESIDUAL_PUSHES) else f" --pushes {args.pushes}"
    text = f'''"""Calibrated thresholds of the simulated KR5, Mariotti et al. eqs. (8), (10).

Generated by ``python -m baselines.calibrate_kr5 --seconds {args.seconds:g} --seeds {args.seeds}
--random-fraction {args.random_fraction:g}{pushes_arg} --write``: contact-free nominal motion
({len(data["hpf"])} RSI cycles: the paper's task under its kinematic control over
{args.seeds} seeds, and random rest-to-rest joint moves at up to {args.random_fraction:.0%}
of the speed limits), thresholds of the form of eqs. (8) and (10) fitted by
``thresholds.fit_threshold`` with margin {MARGIN} (the paper's "tuned by trials in nominal
conditions for maximum dynamic sensitivity while avoiding false positives"). On those runs
the force filters peaked at ||f_HPF|| = {force_peaks[0]:.2f} N and
||f_LPF|| = {force_peaks[1]:.2f} N, below the paper's 10 N and 7 N. eps_r of eq. (18):
{MARGIN} times the largest |r| on joints 1-3 over {len(residual_peaks)} of {len(pushes)}
collaborations (soft pushes of 10-30 N in four directions; the cycles within
{ACCIDENT_EXCLUSION_S:g} s of an accidental contact left out; peaks, N m:
{", ".join(f"{r:.1f}" for r in residual_peaks)}). Do not edit by hand: rerun the script.
"""

from phri_envs.control.thresholds import VariableThreshold

CURRENT_HPF_THRESHOLD = {_source(hpf)}
CURRENT_LPF_THRESHOLD = {_source(lpf)}
RESIDUAL_THRESHOLD_NM = {residual_threshold!r}
'''
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(text)
    print(f"wrote {output}" + ("" if args.write else " (the shipped calibration is "
                               "unchanged; --write replaces it)"))
    print("HPF", hpf)
    print("LPF", lpf)
    print("force filter peaks (N)", force_peaks)
    print("residual peaks (N m)", np.round(residual_peaks, 2), "-> eps_r", residual_threshold)


def _source(threshold: VariableThreshold) -> str:
    """Python source of a threshold, one field a line, 4 significant digits."""
    lines = ["VariableThreshold("]
    for field in ("tau_min_a", "k_v_a", "k_a_a", "v_max_rad_s", "a_max_rad_s2"):
        values = ", ".join(f"{float(v):.4g}" for v in getattr(threshold, field))
        lines.append(f"    {field}=({values}),")
    return "\n".join([*lines, ")"])


if __name__ == "__main__":
    main()
