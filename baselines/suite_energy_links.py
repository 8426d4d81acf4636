"""phri-bench suite "energy_links": the energy limit on every link, not only the end effector.

The LWR4 energy paper writes its kinetic-energy indicator (eq. 7) per robot segment i but
bounds the end effector's alone (Sec. 3). This suite puts a person's hand in the way of each
segment, ``link3`` ... ``link7`` and the ``tool``, on ``LWR4Energy-v1`` driven by
``paper_policy`` (the A-B shuttle), and runs it under:

- ``end_effector``: ``EnergyShield(params=EnergyQPParams(segments="end_effector"))``, the
  paper's method (the tool point nearest the nearest sensed point);
- ``segments``: ``EnergyShield`` with its default, every segment toward the human points
  sensed for it;
- ``free``: no energy constraints (``--full`` only).

Scenarios (deterministic; the robot's own path decides where):

- ``block``: the hand is held (``Block``, 40 N brace) where the segment's collision geom
  passes at a fraction of the robot's first A-to-B move (0.5; ``--full``: 0.25, 0.5, 0.75),
  as recorded on the unconstrained robot with nobody near: the robot then runs that
  segment into the hand, at whatever speed it has there;
- ``hit`` (``--full``): the hand strikes the moving segment at 1 m/s (``Hit``).

Per episode: the largest energy dissipated at an impact and the robot's energy toward the
hand before it (ground truth, ``phri_envs.metrics``), the peak impact force, and the ground
truth's ``kinetic_energy_limit_ratio`` out of contact (its largest value and the steps
above 1.05, counted as in ``baselines.suite_energy``). The distance comes from the oracle
(``--full``: also the depth pipeline).

Quick: blocks at 0.5 of ``link3``, ``link5`` and the ``tool``, ``end_effector`` and
``segments``, oracle (6 episodes of 4.6 s).

Controllers (``phri_envs.bench.controllers``): ``paper`` is the variants above (the energy
paper's method and the package's per-segment extension). Every other controller of the run
that applies to the LWR4 plays the same cases (same scenarios, seed 0), as a variant named
after it, a column beside the paper's in the table. Rows carry ``controller``;
``data["controllers"][name]["aggregate"]`` (keys ``"<sensing>/<segment>/<variant>"``).
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import numpy as np

from phri_envs.bench.controllers import PAPER, Controller, run_jobs
from phri_envs.bench.suite import SuiteOptions, SuiteResult

#: The segments a hand is put in the way of (quick: three of them, across the arm).
SEGMENTS: tuple[str, ...] = ("link3", "link4", "link5", "link6", "link7", "tool")
QUICK_SEGMENTS: tuple[str, ...] = ("link3", "link5", "tool")
#: Fractions of the first A-to-B move where the hand is held (quick, full).
QUICK_FRACTIONS: tuple[float, ...] = (0.5,)
FULL_FRACTIONS: tuple[float, ...] = (0.25, 0.5, 0.75)
#: Hand speed of the strikes (m/s).
HIT_SPEED_M_S = 1.0
#: Variants: the paper's end effector alone, every segment, no constraints (full only).
QUICK_VARIANTS: tuple[str, ...] = ("end_effector", "segments")
FULL_VARIANTS: tuple[str, ...] = ("free", "end_effector", "segments")
#: The paper's figure with its constraints (Sec. 4.3): dissipated at the impact (J).
PAPER_DISSIPATED_J = 0.02
#: The robots this suite runs controllers on (``phri_envs.bench.suite``).
ROBOTS = ("lwr4",)


@cache
def segment_points() -> dict[tuple[str, float], tuple[float, float, float]]:
    """Where each segment's collision geom is at each fraction of the first A-to-B move of
    the unconstrained robot with nobody near ((segment, fraction) -> world point, m)."""
    import gymnasium as gym

    import phri_envs  # noqa: F401
    from phri_envs.control.paper_policies import paper_policy

    env = gym.make("phri_envs/LWR4Energy-v1", scenario=None, distance_sensing="oracle")
    base = env.unwrapped
    lead = base.task_lead_in.period_s
    # The first move: from the first instant after the lead-in that the target moves.
    times = lead + np.arange(0.0, base.task_path.period_s, base.dt)
    moving = np.array([np.linalg.norm(base.task_target(t)[1]) > 1e-6 for t in times])
    start = int(np.argmax(moving))
    end = start + int(np.argmax(~moving[start:]))
    t_start, t_end = float(times[start]), float(times[end])
    wanted = sorted({(f, t_start + f * (t_end - t_start)) for f in FULL_FRACTIONS},
                    key=lambda x: x[1])
    geoms = {name: base.model.geom(f"{name}_collision").id for name in SEGMENTS}
    policy = paper_policy(env)
    obs, _ = env.reset(seed=0)
    out: dict[tuple[str, float], tuple[float, float, float]] = {}
    for fraction, t_at in wanted:
        while float(base.data.time) < t_at - 1e-9:
            obs, *_ = env.step(policy(obs))
        for name, g in geoms.items():
            out[(name, fraction)] = tuple(float(x) for x in base.data.geom_xpos[g])
    env.close()
    return out


def scenario_of(kind: str, segment: str, fraction: float) -> Any:
    """The scenario of one case (module docstring)."""
    from phri_envs.humans.behaviours import Block, Hit
    from phri_envs.humans.scenario import Scenario

    if kind == "block":
        event: Any = Block(t_start_s=0.5, duration_s=3.0,
                           point_m=segment_points()[(segment, fraction)], max_force_n=40.0,
                           walk_s=1.0, reach_s=0.6, return_to_rest=False)
    else:
        event = Hit(t_start_s=0.5, target=segment, speed_m_s=HIT_SPEED_M_S,
                    return_to_rest=False)
    return Scenario(events=[event], duration_s=event.nominal_end_s + 0.5,
                    name=f"energy_links_{kind}_{segment}", robot="lwr4")


def free(env: Any) -> tuple[Any, Any]:
    """The ``free`` variant: ``paper_policy`` without constraints (a controller factory)."""
    from phri_envs.control.paper_policies import paper_policy

    return env, paper_policy(env)


def end_effector(env: Any) -> tuple[Any, Any]:
    """The ``end_effector`` variant: the paper's constraint on the end effector alone."""
    from phri_envs.control.energy_qp import EnergyQPParams
    from phri_envs.control.paper_policies import paper_policy
    from phri_envs.shields import EnergyShield

    shield = EnergyShield(env, params=EnergyQPParams(segments="end_effector"))
    return shield, paper_policy(shield)


def segments(env: Any) -> tuple[Any, Any]:
    """The ``segments`` variant: ``EnergyShield``'s default, every segment."""
    from phri_envs.control.paper_policies import paper_policy
    from phri_envs.shields import EnergyShield

    shield = EnergyShield(env)
    return shield, paper_policy(shield)


#: ``paper``'s variants as controllers (module docstring).
PAPER_VARIANTS: dict[str, Controller] = {
    v: Controller(PAPER.name, f"baselines.suite_energy_links:{v}", builtin=True)
    for v in FULL_VARIANTS}


def run_episode(job: tuple[str, str, float, str, str, Controller]) -> dict[str, Any]:
    """One (kind, segment, fraction, variant, sensing, controller) episode: its row
    (``variant`` is the controller's name for a controller other than ``paper``)."""
    import gymnasium as gym

    import phri_envs  # noqa: F401
    from baselines.suite_energy import counted_episode

    kind, segment, fraction, variant, sensing, controller = job
    run, over, braking = counted_episode(
        PAPER_VARIANTS[variant] if controller.name == PAPER.name else controller,
        lambda: gym.make("phri_envs/LWR4Energy-v1",
                         scenario=scenario_of(kind, segment, fraction), distance_sensing=sensing),
        0)
    info = run.info
    m = info["episode_metrics"]
    before = [e["energy_before_j"] for e in m["events"] if math.isfinite(e["energy_before_j"])]
    return {"controller": controller.name, "kind": kind, "segment": segment,
            "fraction": fraction, "variant": variant,
            "sensing": sensing, "n_contact_events": m["n_contact_events"],
            "contact_bodies": ",".join(sorted(m["contact_events_by_robot_body"])),
            "peak_dissipated_energy_j": m["peak_dissipated_energy_j"],
            "max_energy_before_impact_j": max(before, default=0.0),
            "peak_impact_force_n": m["peak_impact_force_n"],
            **over.summary(), "braking_steps": braking,
            "sim_unstable": bool(info.get("sim_unstable", False))}


def _fmt(x: float) -> str:
    return "-" if not math.isfinite(x) else (f"{x:.3g}" if abs(x) < 100 else f"{x:.0f}")


def summarise(rows: list[dict[str, Any]], variants: tuple[str, ...]
              ) -> tuple[str, dict[str, dict[str, Any]]]:
    """The Markdown section and the aggregate numbers per controller (``variants``:
    ``paper``'s; every other controller's rows are a variant named after it)."""
    columns = [(PAPER.name, v) for v in variants] + [
        (c, c) for c in dict.fromkeys(r["controller"] for r in rows) if c != PAPER.name]
    md = ["## energy_links: the energy limit on every link", "",
          "A hand held where each segment passes (`block`, at fractions of the robot's first "
          "A-B move) or striking it at 1 m/s (`hit`), `LWR4Energy-v1` driven by "
          "`paper_policy` (`baselines.suite_energy_links`). Per segment and variant, over "
          "its cases: the largest energy dissipated at an impact (the paper: "
          f"{PAPER_DISSIPATED_J:g} J with its constraints), the robot's largest energy "
          "toward the hand before an impact, the largest ratio of the ground truth's energy "
          "to its limit out of contact and the steps above 1.05 (of the steps out of "
          "contact).", ""]
    header = "| sensing | segment | cases | " + " | ".join(
        f"{v}: dissipated J / before J / ratio max / steps > 1.05" for _, v in columns) + " |"
    md += [header, "|---|---|---|" + "---|" * len(columns)]
    aggregate: dict[str, dict[str, Any]] = {}
    sensings = sorted({r["sensing"] for r in rows}, key=["oracle", "depth"].index)
    for sensing in sensings:
        for segment in [s for s in SEGMENTS if any(r["segment"] == s for r in rows)]:
            cells, cases = [], 0
            for controller, variant in columns:
                sel = [r for r in rows if r["sensing"] == sensing and r["segment"] == segment
                       and r["variant"] == variant and r["controller"] == controller]
                cases = len(sel)
                diss = max((r["peak_dissipated_energy_j"] for r in sel), default=math.nan)
                before = max((r["max_energy_before_impact_j"] for r in sel), default=math.nan)
                ratio = max((r["max_kinetic_energy_limit_ratio"] for r in sel),
                            default=math.nan)
                n_over = sum(r["steps_over_limit"] for r in sel)
                n_free = sum(r["steps_out_of_contact"] for r in sel)
                aggregate.setdefault(controller, {})[f"{sensing}/{segment}/{variant}"] = {
                    "dissipated_j": diss, "energy_before_j": before, "ratio_max": ratio,
                    "steps_over_limit": n_over, "steps_out_of_contact": n_free}
                cells.append(f"{_fmt(diss)} / {_fmt(before)} / {_fmt(ratio)} / "
                             f"{n_over} of {n_free}")
            md.append(f"| {sensing} | {segment} | {cases} | " + " | ".join(cells) + " |")
    return "\n".join(md), aggregate


def run(options: SuiteOptions) -> SuiteResult:
    """The suite (module docstring)."""
    fractions = QUICK_FRACTIONS if options.quick else FULL_FRACTIONS
    variants = QUICK_VARIANTS if options.quick else FULL_VARIANTS
    sensings = ("oracle",) if options.quick else ("oracle", "depth")
    segments = QUICK_SEGMENTS if options.quick else SEGMENTS
    cases = [("block", s, f) for s in segments for f in fractions]
    if not options.quick:
        cases += [("hit", s, math.nan) for s in SEGMENTS]
    segment_points()  # once, before the workers fork
    others = [c for c in options.controllers_for("lwr4") if c.name != PAPER.name]
    jobs = [(kind, segment, fraction, variant, sensing, controller) for sensing in sensings
            for kind, segment, fraction in cases
            for variant, controller in [*((v, PAPER) for v in variants),
                                        *((c.name, c) for c in others)]]
    done = run_jobs(run_episode, jobs, max(1, options.workers), desc="energy_links",
                    suite="energy_links")
    rows = done.ok()
    summary_md, aggregate = summarise(rows, variants)
    return SuiteResult(name="energy_links", rows=rows, summary_md=summary_md,
                       data={"controllers": {n: {"aggregate": a} for n, a in aggregate.items()},
                             "variants": list(variants),
                             "sensings": list(sensings),
                             "points_m": {f"{s}@{f}": p for (s, f), p in
                                          segment_points().items()}})
