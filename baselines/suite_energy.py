"""phri-bench suite "energy": the LWR4 with and without the energy constraints, random approaches.

Each seed draws one approach (:func:`random_approach`) and runs it twice on
``LWR4Energy-v1``, both driven by ``paper_policy`` (the task QP tracking the A-B shuttle):

- ``free``: without the energy constraints (the energy paper's first experiment);
- ``shield``: inside ``EnergyShield`` (constraints (15), (16) of the energy paper).

An approach is (by seed: a hit for seeds 2, 5, 8, ..., a block for the others; the rest
drawn from the seed):

- ``block``: a person (human 0 from +x or human 1 from -y) puts a hand
  into the robot's path at a random point (25 % to 75 % of the way from A to B, moved by up
  to 5 cm on every axis), walking in over 0.6 to 1.5 s and reaching over 0.4 to 1.0 s,
  holds it 1.5 to 3 s against the robot bracing with 30 to 80 N, then withdraws: the robot
  runs into the hand at whatever speed it has at that point of its path (the paper's test
  case, randomised);
- ``hit``: a person strikes the moving robot (the tool, link 6 or, from
  human 1's side, link 5) at 0.3 to 1.5 m/s, setting off 0 to 1.5 s into the episode.

Per run: the energy dissipated at each impact, the peak impact force, the ISO/TS 15066
force ratio of every contact event per body region, and the ground truth's
``kinetic_energy_limit_ratio`` (every robot segment toward its nearby human parts, against
the limit (9)-(10) at the true distance): its largest value and the steps above 1.05, out
of contact (no contact force during the step nor in the ``RECOIL_S`` before: after a
contact the robot's motion is also the push's recoil). With depth sensing each step over
the limit is put down to what the pipeline reported then: the true nearest point seen by
no sensor ("occluded", status ``partially_occluded``), no human point at all ("unseen"), or
seen ("latency": its points 67 to 100 ms old and noisy). Ground truth from
``phri_envs.metrics``; the controllers see only the sensing (oracle by default; ``--full``
also runs the depth pipeline).

Quick: 6 seeds (12 episodes, about 25 s of one core); full: every seed of ``options.seeds``
with oracle and depth sensing. Episodes run in ``options.workers`` processes.

Controllers (``phri_envs.bench.controllers``): ``shield`` is the run of a controller; ``paper``
is ``EnergyShield`` + ``paper_policy`` above, and every other controller of the run that
applies to the LWR4 gets its own ``shield`` run of each approach (same scenario, same seed),
beside the one ``free`` run (the paper's policy without constraints, the baseline every
controller is compared with; its rows have ``controller`` "paper"). Tables and plots get a
row, column or colour per controller, ``paper`` first. ``data["controllers"][name]``:
``events`` and ``aggregate`` (keys ``"<sensing>/<variant>"``); the free run's are
``paper``'s.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from phri_envs.bench import controllers as bench_controllers
from phri_envs.bench.controllers import PAPER, Controller, run_jobs
from phri_envs.bench.suite import SuiteOptions, SuiteResult
from phri_envs.robots.registry import LWR4

#: Seeds of the quick run.
QUICK_SEEDS = 6
VARIANTS: tuple[str, ...] = ("free", "shield")
#: The robots this suite runs controllers on (``phri_envs.bench.suite``).
ROBOTS = ("lwr4",)
#: The energy paper's figures (Sec. 4): dissipated at impact without and with the constraints.
PAPER_DISSIPATED_J = {"free": 2.0, "shield": 0.02}
#: Half-length of the env's A-B path (m) along world y, about the path's midpoint (the
#: LWR4's nominal task, ``RobotSpec.task``: A and B at -0.4 and +0.4 m from home).
PATH_HALF_LENGTH_M = LWR4.task.points_from_home_m[1][1]
#: The ground truth's limit ratio tolerated (the targets: 5 % over the limit).
RATIO_TOLERANCE = 1.05
#: After a contact force, steps within this (s; the metrics' impact window) are not out of
#: contact: the robot's motion is (also) the recoil of the push.
RECOIL_S = 0.1
#: Causes of a step over the limit with depth sensing, by the pipeline's status then.
OVER_LIMIT_CAUSES = {"partially_occluded": "occluded", "no_human_points": "unseen",
                     "ok": "latency"}


def random_approach(seed: int) -> tuple[Any, dict[str, Any]]:
    """The scenario of one seed (module docstring) and a description of what was drawn."""
    from phri_envs.humans.behaviours import Block, Hit
    from phri_envs.humans.scenario import Scenario
    from phri_envs.humans.scenarios import LWR4_PATH_MIDPOINT_M

    rng = np.random.default_rng([seed, 8])
    human = int(rng.integers(2))
    if seed % 3 != 2:  # two blocks in three, stratified by seed
        fraction = float(rng.uniform(0.25, 0.75))
        offset = rng.uniform(-0.05, 0.05, 3)
        point = np.asarray(LWR4_PATH_MIDPOINT_M) + offset
        point[1] += PATH_HALF_LENGTH_M * (2.0 * fraction - 1.0)
        walk_s, reach_s = float(rng.uniform(0.6, 1.5)), float(rng.uniform(0.4, 1.0))
        hold_s, force_n = float(rng.uniform(1.5, 3.0)), float(rng.uniform(30.0, 80.0))
        t_start = float(rng.uniform(1.0, 2.5))
        event: Any = Block(t_start_s=t_start, duration_s=hold_s,
                           point_m=tuple(float(x) for x in point), max_force_n=force_n,
                           human=human, walk_s=walk_s, reach_s=reach_s, return_to_rest=False)
        described = {"kind": "block", "human": human, "target": "path",
                     "path_fraction": fraction, "hand_speed_m_s": 0.0,
                     "contact_s": event.nominal_contact_s}
    else:
        targets = ("tool", "link6") if human == 0 else ("tool", "link5")
        target = targets[int(rng.integers(len(targets)))]
        speed = float(rng.uniform(0.3, 1.5))
        event = Hit(t_start_s=float(rng.uniform(0.0, 1.5)), target=target, speed_m_s=speed,
                    human=human, return_to_rest=False)
        described = {"kind": "hit", "human": human, "target": target,
                     "path_fraction": math.nan, "hand_speed_m_s": speed,
                     "contact_s": event.nominal_contact_s}
    scenario = Scenario(events=[event], duration_s=event.nominal_end_s + 0.5,
                        name=f"energy_random_{seed}", robot="lwr4")
    return scenario, described


def free(env: Any) -> tuple[Any, Any]:
    """The ``free`` run's system: ``paper_policy`` without constraints (a controller
    factory, ``phri_envs.bench.controllers``)."""
    from phri_envs.control.paper_policies import paper_policy

    return env, paper_policy(env)


#: The free run (module docstring), reported under ``paper``.
FREE = Controller("paper", "baselines.suite_energy:free", builtin=True)


def run_episode(job: tuple[Controller, int, str, str]) -> dict[str, Any]:
    """One (controller, seed, variant, sensing) episode: its row and its contact events."""
    import gymnasium as gym

    import phri_envs  # noqa: F401

    controller, seed, variant, sensing = job
    scenario, described = random_approach(seed)
    run, over, braking = counted_episode(
        FREE if variant == "free" else controller,
        lambda: gym.make("phri_envs/LWR4Energy-v1", scenario=scenario, distance_sensing=sensing),
        seed)
    info, steps = run.info, run.steps
    m = info["episode_metrics"]
    events = [{"seed": seed, "variant": variant, "sensing": sensing, "region": e["region"],
               "robot_body": e["robot_body"], "peak_force_n": e["peak_force_n"],
               "peak_iso_force_ratio": e["peak_iso_force_ratio"],
               "dissipated_energy_j": e["dissipated_energy_j"]} for e in m["events"]]
    row = {"controller": controller.name, "seed": seed, "variant": variant,
           "sensing": sensing, **described,
           "n_contact_events": m["n_contact_events"],
           "peak_dissipated_energy_j": m["peak_dissipated_energy_j"],
           "total_dissipated_energy_j": m["total_dissipated_energy_j"],
           "peak_impact_force_n": m["peak_impact_force_n"],
           "peak_contact_force_n": m["peak_contact_force_n"],
           "peak_iso_force_ratio": m["peak_iso_force_ratio"],
           "iso_violation_events": m["iso_violation_events"],
           **over.summary(),
           "braking_steps": braking, "steps": steps,
           "sim_unstable": bool(info.get("sim_unstable", False))}
    return {"row": row, "events": events}


def counted_episode(controller: Controller, make: Callable[[], Any], seed: int
                    ) -> tuple[Any, over_limit_counter, int]:
    """One episode of ``controller`` on the env ``make`` builds
    (``bench_controllers.run_episode``), with the ground truth's limit ratio out of contact
    counted (:class:`over_limit_counter`) and the steps the shield braked (a QP status other
    than "optimal"): the run, the counter and that count."""
    over = over_limit_counter()
    tally = {"braking": 0}
    made: dict[str, Any] = {}

    def on_step(acted_on: dict[str, Any], info: dict[str, Any]) -> None:
        tally["braking"] += info.get("shield_qp_status", "optimal") != "optimal"
        over(info, float(made["base"].data.time))

    run = bench_controllers.run_episode(
        controller, make, seed, on_build=lambda stepped: made.update(base=stepped.unwrapped),
        on_step=on_step)
    return run, over, tally["braking"]


class over_limit_counter:  # noqa: N801 (a callable, used like a function)
    """The ground truth's limit ratio out of contact over an episode (module docstring):
    call with each step's info and end time; :meth:`summary` gives the row's keys."""

    def __init__(self) -> None:
        self.worst = 0.0
        self.checked = 0
        self.causes = {cause: 0 for cause in OVER_LIMIT_CAUSES.values()}
        self._last_contact_s = -math.inf

    def __call__(self, info: dict[str, Any], t_s: float) -> None:
        if info["contact_force_n"] > 0.0:
            self._last_contact_s = t_s
            return
        if t_s - self._last_contact_s <= RECOIL_S:
            return
        self.checked += 1
        ratio = float(info["kinetic_energy_limit_ratio"])
        self.worst = max(self.worst, ratio)
        if ratio > RATIO_TOLERANCE:
            status = str(info.get("distance_sensing_status", "oracle"))
            cause = OVER_LIMIT_CAUSES.get(status, "prediction")  # oracle: the model's
            self.causes[cause] = self.causes.get(cause, 0) + 1

    def summary(self) -> dict[str, Any]:
        return {"max_kinetic_energy_limit_ratio": self.worst,
                "steps_out_of_contact": self.checked,
                "steps_over_limit": sum(self.causes.values()),
                **{f"steps_over_limit_{cause}": n for cause, n in self.causes.items()}}


def _stats(values: list[float]) -> tuple[float, float, float]:
    """Median, 90th percentile and maximum (NaN for none)."""
    if not values:
        return math.nan, math.nan, math.nan
    a = np.asarray(values, dtype=float)
    return float(np.median(a)), float(np.percentile(a, 90)), float(a.max())


def _fmt(x: float) -> str:
    return "-" if not math.isfinite(x) else (f"{x:.3g}" if abs(x) < 100 else f"{x:.0f}")


def systems(rows: list[dict[str, Any]]) -> list[tuple[str, str]]:
    """The (controller, variant) pairs of the rows, in their order: ``("paper", "free")``,
    ``("paper", "shield")``, then each other controller's ``shield``."""
    return list(dict.fromkeys((r["controller"], r["variant"]) for r in rows))


def summarise(rows: list[dict[str, Any]], events: list[dict[str, Any]]
              ) -> tuple[str, dict[str, dict[str, Any]]]:
    """The Markdown section and the aggregate numbers per controller (``events`` with their
    ``controller``)."""
    sensings = sorted({r["sensing"] for r in rows}, key=["oracle", "depth"].index)
    seeds = sorted({r["seed"] for r in rows})
    runs = systems(rows)
    several = len({c for c, _ in runs}) > 1
    label = {(c, v): (v if not several else "free" if v == "free" else c) for c, v in runs}
    md = ["## energy: the LWR4 with and without the energy constraints", "",
          f"{len(seeds)} random approaches (seeds {seeds[0]}-{seeds[-1]}; `baselines."
          "suite_energy`), each run without (`free`) and with (`shield`) the constraints, "
          "both driven by `paper_policy`. Medians, 90th percentiles and maxima: of the "
          "energy dissipated at an episode's largest impact over every approach (0 J when "
          "the robot touched nobody), of forces and ISO ratios over the approaches with a "
          "contact.", "",
          "| sensing | variant | approaches with contact | dissipated (J) med / p90 / max | "
          "paper (J) | peak impact force (N) med / p90 / max | peak ISO ratio med / max | "
          "E_c / limit out of contact, max | steps over 1.05 (of out of contact) | "
          "braking steps |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    if several:
        others = ", ".join(f"`{c}`" for c, _ in runs[2:])
        md[2] = md[2].replace(" the constraints, both driven", " the constraints (`paper`: "
                              f"`EnergyShield`), and under {others}, all driven", 1).replace(
            "both driven by `paper_policy`", "the paper's driven by `paper_policy`")
        md[4] = md[4].replace("| variant |", "| controller |", 1)
    aggregate: dict[str, dict[str, Any]] = {}
    for sensing in sensings:
        for controller, variant in runs:
            sel = [r for r in rows if r["sensing"] == sensing and r["variant"] == variant
                   and r["controller"] == controller]
            touched = [r for r in sel if r["n_contact_events"] > 0]
            diss = _stats([r["peak_dissipated_energy_j"] for r in sel])  # 0 J: no contact
            force = _stats([r["peak_impact_force_n"] for r in touched])
            iso = _stats([r["peak_iso_force_ratio"] for r in touched])
            over = max((r["max_kinetic_energy_limit_ratio"] for r in sel), default=math.nan)
            n_over = sum(r["steps_over_limit"] for r in sel)
            n_free = sum(r["steps_out_of_contact"] for r in sel)
            causes = {c: sum(r[f"steps_over_limit_{c}"] for r in sel)
                      for c in OVER_LIMIT_CAUSES.values()}
            causes["prediction"] = n_over - sum(causes.values())
            braking = sum(r["braking_steps"] for r in sel)
            aggregate.setdefault(controller, {})[f"{sensing}/{variant}"] = {
                "dissipated_j": diss, "impact_force_n": force, "iso_ratio": iso,
                "energy_over_limit": over, "steps_over_limit": n_over,
                "steps_out_of_contact": n_free, "over_limit_causes": causes,
                "with_contact": len(touched)}
            why = ", ".join(f"{c} {n}" for c, n in causes.items() if n)
            md.append(f"| {sensing} | {label[controller, variant]} | {len(touched)} / "
                      f"{len(sel)} | {' / '.join(_fmt(x) for x in diss)} | "
                      f"{PAPER_DISSIPATED_J[variant]:g} | "
                      f"{' / '.join(_fmt(x) for x in force)} | {_fmt(iso[0])} / "
                      f"{_fmt(iso[2])} | {_fmt(over)} | {n_over} / {n_free}"
                      f"{f' ({why})' if why and sensing == 'depth' else ''} | {braking} |")
    md += ["", "ISO/TS 15066 force ratio (peak force over the region's limit) of every contact "
           "event, per body region:", "",
           "| sensing | region | " + " | ".join(f"{label[run]}: events, ratio med / max"
                                             for run in runs) + " |",
           "|---|---|" + "---|" * len(runs)]
    for sensing in sensings:
        regions = sorted({e["region"] for e in events if e["sensing"] == sensing})
        for region in regions:
            cells = []
            for controller, variant in runs:
                ratios = [e["peak_iso_force_ratio"] for e in events if e["region"] == region
                          and e["variant"] == variant and e["sensing"] == sensing
                          and e["controller"] == controller]
                med, _, top = _stats(ratios)
                cells.append(f"{len(ratios)}, {_fmt(med)} / {_fmt(top)}")
            md.append(f"| {sensing} | {region} | " + " | ".join(cells) + " |")
    paper_rows = [r for r in rows if r["controller"] == PAPER.name]
    md += ["", *notes(paper_rows, aggregate[PAPER.name])]
    return "\n".join(md), aggregate


def notes(rows: list[dict[str, Any]], aggregate: dict[str, Any]) -> list[str]:
    """Why figures differ from the paper's by more than 2x, from this run's numbers."""
    out = ["Against the paper (2 J dissipated without the constraints, 0.02 J with them):", ""]
    free = aggregate.get("oracle/free")
    shield = aggregate.get("oracle/shield")
    if free and math.isfinite(free["dissipated_j"][0]) and free["dissipated_j"][0] < 1.0:
        # Below half the paper's 2 J.
        out.append(
            f"- Without the constraints the median is {_fmt(free['dissipated_j'][0])} J, below "
            "the paper's 2 J: the approaches are random, so the robot meets the hand at every "
            "speed of its path, not only at full speed; and a struck hand (0.6 kg ISO/TS "
            "15066 effective mass on a soft arm) recoils, so the robot keeps much of its "
            "energy (the paper's person braced the hand). People's own hits at up to 1.5 m/s "
            "also count, where the robot's energy toward the hand is small.")
    if shield and math.isfinite(shield["dissipated_j"][2]) and shield["dissipated_j"][2] > 0.04:
        worst = [r for r in rows if r["variant"] == "shield" and r["sensing"] == "oracle"
                 and r["peak_dissipated_energy_j"] > 0.04]
        kinds = ", ".join(f"seed {r['seed']} ({r['kind']} {r['target']}, "
                          f"{_fmt(r['peak_dissipated_energy_j'])} J)" for r in worst)
        out.append(
            f"- With the constraints the worst approaches dissipate more than 2 x 0.02 J "
            f"({kinds}): a person who moves into the robot adds to what it dissipates "
            "(the ground truth's energy is the robot's, but the impact's duration is the "
            "person's too).")
    for name, agg in (("oracle", shield), ("depth", aggregate.get("depth/shield"))):
        if not agg or not agg["steps_over_limit"]:
            continue
        causes = ", ".join(f"{n} {c}" for c, n in agg["over_limit_causes"].items() if n)
        out.append(
            f"- {name}: {agg['steps_over_limit']} of {agg['steps_out_of_contact']} steps out "
            f"of contact above 1.05 times the limit (largest {_fmt(agg['energy_over_limit'])};"
            f" by the pipeline's status: {causes}). 'latency': the points the shield had "
            "were 67 to 100 ms old (and extrapolated, control.human_points) while the person "
            "moved; 'occluded' / 'unseen': the true nearest point was in no sensor's view; "
            "'prediction': the model's held-step prediction, the extrapolated point's error "
            "(EnergyQPParams.point_uncertainty_m) or a braking step (see braking steps).")
    depth = aggregate.get("depth/shield")
    if depth and shield and math.isfinite(depth["dissipated_j"][0]):
        out.append(
            f"- Depth sensing (30 Hz, 67 ms latency, 1 cm self-filter padding): median "
            f"{_fmt(depth['dissipated_j'][0])} J (max {_fmt(depth['dissipated_j'][2])} J) "
            f"with the constraints against {_fmt(shield['dissipated_j'][0])} J (max "
            f"{_fmt(shield['dissipated_j'][2])} J) with the oracle.")
    return out


def plot(rows: list[dict[str, Any]], events: list[dict[str, Any]], out_dir: Path
         ) -> list[Path]:
    """Dissipated energy per approach, free against each controller, and ISO ratios per
    region."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = systems(rows)
    controllers = [c for c, v in runs if v != "free"]
    several = len(controllers) > 1
    paths = []
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for controller in controllers:
        for sensing, marker in (("oracle", "o"), ("depth", "s")):
            pairs: dict[int, dict[str, float]] = {}
            for r in rows:
                if r["sensing"] == sensing and (r["variant"] == "free"
                                                or r["controller"] == controller):
                    pairs.setdefault(r["seed"], {})[r["variant"]] = r["peak_dissipated_energy_j"]
            xy = np.array([(p["free"], p["shield"]) for p in pairs.values()
                           if "free" in p and "shield" in p])
            if xy.size:
                axes[0].scatter(xy[:, 0], xy[:, 1], marker=marker,
                                label=f"{controller}, {sensing}" if several else sensing)
    axes[0].axhline(0.02, color="r", ls="--", label="E_c_safe = 0.02 J")
    axes[0].plot([1e-4, 3], [1e-4, 3], "k:", lw=0.8, label="equal")
    axes[0].set_xscale("symlog", linthresh=1e-3)
    axes[0].set_yscale("symlog", linthresh=1e-3)
    axes[0].set_xlabel("dissipated without the constraints (J)")
    axes[0].set_ylabel("dissipated with EnergyShield (J)" if not several
                       else "dissipated under each controller (J)")
    axes[0].set_title("largest impact of each approach")
    axes[0].legend(fontsize=8)
    regions = sorted({e["region"] for e in events})
    width = 0.76 / len(runs)
    for k, (controller, variant) in enumerate(runs):
        top = [max((e["peak_iso_force_ratio"] for e in events
                    if e["region"] == region and e["variant"] == variant
                    and e["controller"] == controller), default=0.0)
               for region in regions]
        axes[1].bar(np.arange(len(regions)) + (k - (len(runs) - 1) / 2) * width, top, width,
                    label=variant if not several else "free" if variant == "free"
                    else controller)
    axes[1].axhline(1.0, color="r", ls="--", label="ISO/TS 15066 limit")
    axes[1].set_xticks(np.arange(len(regions)), regions, rotation=30, ha="right", fontsize=8)
    axes[1].set_ylabel("max peak force / limit")
    axes[1].set_title("ISO/TS 15066 force ratio per region")
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    paths.append(Path(out_dir) / "energy_suite.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def run(options: SuiteOptions) -> SuiteResult:
    """The suite (module docstring)."""
    seeds = tuple(options.seeds) or tuple(range(QUICK_SEEDS))
    if options.quick:
        seeds = seeds[:QUICK_SEEDS]
    sensings = ("oracle",) if options.quick else ("oracle", "depth")
    controllers = options.controllers_for("lwr4")
    jobs = [(controller, seed, variant, sensing) for sensing in sensings for seed in seeds
            for controller, variant in [(PAPER, "free"), *((c, "shield") for c in controllers)]]
    done = run_jobs(run_episode, jobs, max(1, options.workers), desc="energy", suite="energy")
    results = done.ok()
    rows = [r["row"] for r in results]
    events = [{"controller": r["row"]["controller"], **e} for r in results for e in r["events"]]
    summary_md, aggregate = summarise(rows, events)
    figures = plot(rows, events, options.out_dir)
    summary_md += "\n\n" + "\n".join(f"![{p.stem}]({Path(options.out_dir).name}/{p.name})"
                                     for p in figures)
    per_controller = {
        name: {"events": [{k: v for k, v in e.items() if k != "controller"} for e in events
                          if e["controller"] == name], "aggregate": aggregate[name]}
        for name in aggregate}
    return SuiteResult(name="energy", rows=rows, summary_md=summary_md, figures=figures,
                       data={"sensings": list(sensings), "seeds": list(seeds),
                             "controllers": per_controller})
