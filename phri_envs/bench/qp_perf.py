"""Energy QP timing: the QP solve per backend and the whole controller cycle.

On random LWR4 states (q within 90 % of the range, |q_dot| up to half the speed limits, a
human 5 cm to 3 m away in a random direction with the sensed nearest point, as
``EnergyShield`` passes it (so the point C of eq. (2) on the tool is computed), targets
around the flange, a contact in 30 % of them; the energy constraints on), per qpsolvers
backend:

- QP solve: the backend call through ``qpsolvers.solve_problem`` plus the solution check
  and, when the problem is infeasible, the braking QP (``EnergyQPResult.solve_time_s``);
- cycle: the whole ``EnergyQP.solve`` (argument checks, Pinocchio terms, building the QP,
  solving it, diagnostics; ``EnergyQPResult.cycle_time_s``).

For daqp (called directly by default, ``EnergyQPParams.daqp_direct``), the cycle is also
broken down: Pinocchio terms alone, through ``qpsolvers.solve_problem`` against the bare
``daqp.solve`` call on the same problems, and the cycle in CPU time (``time.process_time``
around each solve, best of three: robust to a loaded machine) with the direct call, through
qpsolvers, with C at the flange (no sensed point), and with the first-order prediction of
(15) instead of the held-step integration (``EnergyQPParams.predict_hold``: its cost).
Target (issue 6): controller cycle <= 60 us median, for the paper's end-effector constraint;
the per-segment constraints (the default: every segment toward the 8 nearest of 12 human
points around the arm) are timed beside it, against the 15 ms control period. Run:
``OMP_NUM_THREADS=1 python -m phri_envs.bench.qp_perf [--states N]`` (multithreaded BLAS
only slows these 7 x 7 products down).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import time
from collections.abc import Iterator
from ctypes import c_int
from dataclasses import dataclass

import numpy as np
import qpsolvers

from phri_envs.control.energy_qp import ContactState, EnergyQP, EnergyQPParams, HumanSensing
from phri_envs.robots.model import RobotModel

SOLVERS = ("daqp", "proxqp", "osqp", "quadprog", "clarabel")
CYCLE_TARGET_S = 60e-6
#: The LWR4 energy paper's control period (Sec. 4): the per-segment cycle must fit in it.
CONTROL_PERIOD_S = 0.015


@dataclass(frozen=True)
class BackendTiming:
    """Median and 99th percentile (s) of the QP solve and of the cycle, and the statuses."""

    solver: str
    solve_median_s: float
    solve_p99_s: float
    cycle_median_s: float
    cycle_p99_s: float
    statuses: dict[str, int]


#: Per-segment states: human parts around the arm, and the points each segment is given.
PARTS = 12
POINTS_PER_SEGMENT = 8


def random_states(count: int, seed: int = 0) -> Iterator[tuple]:
    """Arguments of ``EnergyQP.solve`` on random states (see the module docstring)."""
    model = RobotModel.for_robot("lwr4")
    qp = EnergyQP(model)
    assert qp.capsules is not None
    segments = qp.capsules.segments
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = rng.uniform(0.9 * qp.q_min_rad, 0.9 * qp.q_max_rad)
        q_dot = rng.uniform(-0.5, 0.5, 7) * qp.speed_limits_rad_s
        x, _ = model.frame_pose(q, "flange")
        x_flange, rot = model.frame_pose(q, "flange")
        distance, direction = float(rng.uniform(0.05, 3.0)), rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        point = x_flange + 0.05 * rot[:, 2] + distance * direction  # beside the tool
        # A person's parts 5 cm to 1 m off the arm; each segment gets its 8 nearest, as
        # the env's sensing gives them.
        origins = np.array([model.frame_pose(q, name)[0] for name in segments])
        offsets = rng.normal(size=(PARTS, 3))
        offsets *= rng.uniform(0.12, 1.0, (PARTS, 1)) / np.linalg.norm(offsets, axis=1)[:, None]
        parts = origins[rng.integers(len(segments), size=PARTS)] + offsets
        nearest = np.argsort(np.linalg.norm(parts[None] - origins[:, None], axis=2), axis=1)
        chosen = nearest[:, :POINTS_PER_SEGMENT]
        human = HumanSensing(distance, direction, point_m=point,
                             points_m=parts[chosen.ravel()],
                             point_segments=tuple(np.repeat(segments, POINTS_PER_SEGMENT)))
        contact = ContactState() if rng.random() < 0.3 else None
        yield (q, q_dot, x + rng.normal(0, 0.05, 3), rng.normal(0, 0.2, 3),
               rng.normal(0, 1.0, 3), human, contact)


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Silence C-level prints (OSQP reports polishing on stdout even when not verbose)."""
    saved = os.dup(1)
    with open(os.devnull, "w") as devnull:
        os.dup2(devnull.fileno(), 1)
        try:
            yield
        finally:
            os.dup2(saved, 1)
            os.close(saved)


def time_backend(solver: str, states: list[tuple]) -> BackendTiming:
    """Solve every state with ``solver`` (after a warm-up pass over the first 50)."""
    qp = EnergyQP(RobotModel.for_robot("lwr4"), EnergyQPParams(solver=solver))
    solve_s, cycle_s = [], []
    statuses: dict[str, int] = {}
    with _quiet_stdout():
        for args in states[:50]:
            qp.solve(*args)
        for args in states:
            r = qp.solve(*args)
            solve_s.append(r.solve_time_s)
            cycle_s.append(r.cycle_time_s)
            statuses[r.status] = statuses.get(r.status, 0) + 1
    return BackendTiming(solver, float(np.median(solve_s)), float(np.percentile(solve_s, 99)),
                         float(np.median(cycle_s)), float(np.percentile(cycle_s, 99)), statuses)


def daqp_breakdown(states: list[tuple]) -> tuple[float, float, float]:
    """Medians (s): Pinocchio terms, qpsolvers + daqp, bare ``daqp.solve`` on the same QPs."""
    import daqp

    qp = EnergyQP(RobotModel.for_robot("lwr4"))
    terms_s = []
    for args in states:
        t0 = time.perf_counter()
        qp._terms(args[0], args[1])
        terms_s.append(time.perf_counter() - t0)
    problems = []
    qp = EnergyQP(RobotModel.for_robot("lwr4"), EnergyQPParams(daqp_direct=False))
    call = qp._call_backend

    def capture(*problem):  # type: ignore[no-untyped-def]
        problems.append(problem)
        return call(*problem)

    qp._call_backend = capture  # type: ignore[method-assign]
    for args in states:
        qp.solve(*args)
    wrapped_s, bare_s = [], []
    for P, c, G, h, lb, ub in problems:
        t0 = time.perf_counter()
        qpsolvers.solve_problem(qpsolvers.Problem(P, c, G, h, lb=lb, ub=ub), "daqp")
        wrapped_s.append(time.perf_counter() - t0)
        n_box = 0 if lb is None else lb.size
        upper = np.concatenate((ub, h)) if n_box else h
        lower = np.concatenate((lb, np.full(h.size, -1e30))) if n_box else np.full(h.size, -1e30)
        sense = np.zeros(n_box + h.size, dtype=c_int)
        t0 = time.perf_counter()
        daqp.solve(P, c, G, upper, lower, sense)
        bare_s.append(time.perf_counter() - t0)
    return float(np.median(terms_s)), float(np.median(wrapped_s)), float(np.median(bare_s))


def cpu_cycles(states: list[tuple]) -> dict[str, float]:
    """Median CPU time (s) of ``EnergyQP.solve`` (best of 3 per state), daqp, four ways."""
    end_effector = EnergyQPParams(segments="end_effector")
    variants = {
        "per segment (default)": (EnergyQPParams(), False),
        "per segment, no virtual points (point_uncertainty_m=0)":
            (EnergyQPParams(point_uncertainty_m=0.0), False),
        "per segment, every pair's rows (prune_unreachable=False)":
            (EnergyQPParams(prune_unreachable=False), False),
        "per segment, first-order (15) (predict_hold=False)":
            (EnergyQPParams(predict_hold=False), False),
        "end effector (segments='end_effector'), direct daqp": (end_effector, False),
        "end effector, through qpsolvers":
            (EnergyQPParams(segments="end_effector", daqp_direct=False), False),
        "end effector, C at the flange": (end_effector, True),
        "end effector, first-order (15)":
            (EnergyQPParams(segments="end_effector", predict_hold=False), False),
    }
    out = {}
    for name, (params, flange) in variants.items():
        qp = EnergyQP(RobotModel.for_robot("lwr4"), params)
        times = []
        for args in states:
            if flange:
                human = args[5]
                args = (*args[:5], HumanSensing(human.distance_m, human.direction), args[6])
            best = float("inf")
            for _ in range(3):
                t0 = time.process_time()
                qp.solve(*args)
                best = min(best, time.process_time() - t0)
            times.append(best)
        out[name] = float(np.median(times))
    return out


def problem_sizes(states: list[tuple]) -> dict[str, float]:
    """Medians over the states of the per-segment pairs, constrained pairs and (15) rows."""
    qp = EnergyQP(RobotModel.for_robot("lwr4"))
    pairs, constrained = [], []
    for args in states:
        r = qp.solve(*args)
        if r.pairs is not None:
            pairs.append(len(r.pairs))
            constrained.append(int(r.pairs.constrained.sum()))
    rows = 2 * np.asarray(constrained) if qp.params.bound_receding else np.asarray(constrained)
    return {"pairs": float(np.median(pairs)), "constrained": float(np.median(constrained)),
            "rows": float(np.median(rows))}


def main(argv: list[str] | None = None) -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=1000, help="random states per backend")
    parser.add_argument("--solvers", nargs="+", default=list(SOLVERS),
                        help=f"backends to time (default: {' '.join(SOLVERS)})")
    args = parser.parse_args(argv)
    if args.states < 1:
        parser.error("--states must be >= 1")
    unknown = sorted(set(args.solvers) - set(qpsolvers.available_solvers))
    if unknown:
        parser.error(f"unknown solvers {unknown}; installed: {qpsolvers.available_solvers}")
    states = list(random_states(args.states))
    print(f"{args.states} random LWR4 states (energy constraints on, 30 % in contact)")
    print(f"{'backend':<9} {'QP median (us)':>14} {'QP p99 (us)':>12} "
          f"{'cycle median (us)':>17} {'cycle p99 (us)':>15}  statuses")
    for solver in args.solvers:
        t = time_backend(solver, states)
        print(f"{t.solver:<9} {t.solve_median_s * 1e6:>14.1f} {t.solve_p99_s * 1e6:>12.1f} "
              f"{t.cycle_median_s * 1e6:>17.1f} {t.cycle_p99_s * 1e6:>15.1f}  {t.statuses}")
    if "daqp" in args.solvers:
        terms, wrapped, bare = daqp_breakdown(states)
        print(f"daqp cycle breakdown (medians): Pinocchio terms {terms * 1e6:.1f} us, "
              f"qpsolvers + daqp {wrapped * 1e6:.1f} us, bare daqp.solve {bare * 1e6:.1f} us")
        cpu = cpu_cycles(states)
        print("daqp cycle, CPU time (median of best of 3):")
        for name, t in cpu.items():
            print(f"  {name}: {t * 1e6:.1f} us")
        sizes = problem_sizes(states)
        print(f"per segment: pairs {sizes['pairs']:.0f}, of which constrained "
              f"{sizes['constrained']:.0f}, rows of (15) {sizes['rows']:.0f} (medians)")
        print(f"target: cycle median <= {CYCLE_TARGET_S * 1e6:.0f} us (end effector); "
              f"the control period is {CONTROL_PERIOD_S * 1e3:.0f} ms")


if __name__ == "__main__":
    main()
