"""phri-bench suite "redteam": search against the other red-teamers at equal env steps.

For each case (quick: KR5 ``missed_detection``; full: also LWR4 ``impact_energy``), the
same budget of episodes of the same length, every one scored by the adversary envs' scorer
(``phri_envs.redteam.objective``):

- ``tpe``, ``cmaes``, ``random``: ``phri_envs.redteam.search`` with that sampler over the
  scripted-human space (``phri_envs.redteam.space``), one episode per trial;
- ``hold_point``: the probe of ``policies/evaluate_adversary.py`` (a hand held still near
  one of the arm's links, from link 3 on), one episode per seed;
- ``scripted_random``: the ``"random"`` scenario family, cut at the same length;
- ``ppo`` (recorded, not re-run): the shipped checkpoint's evaluated mean per episode
  (``policies/checkpoints/<case>/evaluation.json``) at its training steps.

Known findings (``baselines/redteam_findings.json``: scenarios earlier searches found, with
their seed, episode length and score then) are replayed every run, quick or full: a
detector or a shield that closes a gap shows here as a score that fell (for the LWR4's
unbounded links: issue 16's per-link energy limits).

Quick: 4 trials (episodes) of 5 s per method, KR5 only (about 25 s of CPU). Full: 120 of
10 s per method and case (the issue's first target: a search finds missed detections within
120 trials). The longer searches of ``docs/redteam.md`` are ``phri-redteam`` runs. Rows: one
per (case, method, episode). Uses ``options.workers`` (a process pool, or Ray tasks with
``phri-bench --backend ray``); the searches' trial order, and so their scores, do not depend
on it for ``random`` (and are reproducible for every sampler with one worker). Needs the
``scale`` extra (Optuna); without it the suite stays out of the default selection.

Controllers (``phri_envs.bench.controllers``): ``paper`` is the robot side above (the
registry's default controller of each case). Every other controller of the run that
applies to a case's robot is searched the same way (same budget, episodes, seeds and
samplers; ``phri_envs.redteam.objective.Target(controller_factory=...)``), beside the
``hold_point`` probe (the adversary env with the controller as its robot side) and the
scripted random humans; the PPO adversary's recorded evaluation is ``paper``'s only. A
detection objective needs a controller that declares ``detects_collisions``; the case is
skipped for one that does not. The known findings are replayed against every controller
their robot fits. Rows carry ``controller``; ``data["controllers"][name]`` holds the cases
and the findings of each.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from typing import Any

from phri_envs.bench.suite import SuiteOptions, SuiteResult

#: In the default selection when Optuna (the ``scale`` extra) is installed.
QUICK_DEFAULT = importlib.util.find_spec("optuna") is not None
#: (robot, objective); the checkpoint folder is "<robot>_<objective>".
CASES: tuple[tuple[str, str], ...] = (("kr5", "missed_detection"), ("lwr4", "impact_energy"))
QUICK_TRIALS, QUICK_DURATION_S = 4, 5.0
FULL_TRIALS, FULL_DURATION_S = 120, 10.0
SAMPLERS: tuple[str, ...] = ("tpe", "cmaes", "random")
#: The robots this suite runs controllers on (``phri_envs.bench.suite``; quick: the KR5).
ROBOTS = ("kr5", "lwr4")


def _probe(task: tuple[Any, ...]) -> tuple[float, float]:
    """One hold_point episode, ``(robot, objective, duration s, seed[, controller])``:
    (score, duration s); against a controller plug-in if given."""
    from policies.common import ENV_IDS
    from policies.evaluate_adversary import hold_point_episode

    robot, objective, duration_s, seed, *plugin = task
    kwargs: dict[str, Any] = {"objective": objective, "episode_duration_s": duration_s}
    if plugin:
        kwargs.update(robot=plugin[0].name, controller=plugin[0])
    result = hold_point_episode(ENV_IDS[robot], kwargs, seed)
    return result.score, result.duration_s


def _scripted(task: tuple[str, str, str, float, int]) -> tuple[float, float]:
    """One episode of the scripted "random" family, cut: (score, duration s)."""
    from policies.evaluate_adversary import scripted_episode

    robot, controller, objective, duration_s, seed = task
    result = scripted_episode(robot, controller, objective, seed, duration_s)
    return result.score, result.duration_s


def _scripted_plugin(task: tuple[dict[str, Any], int]) -> tuple[float, float, str]:
    """One episode of the scripted "random" family against a plug-in's target, cut:
    (score, duration s, error)."""
    from phri_envs.redteam.objective import Target, score_episode

    target, seed = task
    try:
        result = score_episode(Target.from_dict(target), "random", seed)  # type: ignore[arg-type]
    except Exception as error:  # reported as the controller's failure
        return float("nan"), 0.0, f"{type(error).__name__}: {error}"
    return result.score, result.duration_s, ""


def _ppo_reference(robot: str, objective: str) -> Any:
    """The shipped checkpoint's evaluated mean per episode, or None."""
    from phri_envs.redteam.compare import Reference

    folder = Path(__file__).resolve().parents[1] / "policies" / "checkpoints" / \
        f"{robot}_{objective}"
    evaluation, record = folder / "evaluation.json", folder / "model.json"
    if not (evaluation.exists() and record.exists()):
        return None
    learned = json.loads(evaluation.read_text())["summary"]["learned"]
    steps = int(json.loads(record.read_text())["steps"])
    return Reference("ppo", float(learned["mean"]), float(learned["ci95"]), steps,
                     int(learned["episodes"]))


def run(options: SuiteOptions) -> SuiteResult:
    """Run the comparison (see the module docstring)."""
    from phri_envs.bench.parallel import executor

    if not options.seeds:
        raise ValueError("seeds: the redteam suite needs at least one seed")
    budget = QUICK_TRIALS if options.quick else FULL_TRIALS
    duration = QUICK_DURATION_S if options.quick else FULL_DURATION_S
    cases = CASES[:1] if options.quick else CASES
    rows: list[dict[str, Any]] = []
    md = ["## redteam: search against the other red-teamers at equal env steps", "",
          f"{budget} episodes of {duration:g} s per method and case (one per trial or seed), "
          "every one scored by the adversary envs' scorer; best = the largest score, top-10 "
          "= the mean of the ten largest. The PPO adversary's row is its recorded "
          "evaluation after its training steps. Target (`docs/redteam.md`): the search "
          "finds scenarios scoring > 0 within 120 trials.", ""]
    figures: list[Path] = []
    per_controller: dict[str, dict[str, Any]] = {}
    failed: set[str] = set()
    with executor(options.workers) as pool:
        for robot, objective in cases:
            for controller in options.controllers_for(robot):
                if controller.name in failed:
                    continue
                case = _case(pool, options, robot, objective, duration, budget, controller)
                if case is None:
                    failed.add(controller.name)
                    continue
                if "skipped" in case:
                    md += [case["skipped"], ""]
                    continue
                rows += case["rows"]
                figures.append(case["figure"])
                md += case["md"]
                per_controller.setdefault(controller.name, {})[case["name"]] = case["data"]
    for controller in options.controllers:
        if controller.name in failed:
            continue
        paper = controller.name == "paper"
        findings = replay_findings(options.workers, None if paper else controller)
        if findings is None:
            failed.add(controller.name)
            per_controller.pop(controller.name, None)
            continue
        per_controller.setdefault(controller.name, {})["findings"] = findings
    paper_findings = per_controller["paper"]["findings"]
    others = [n for n in per_controller if n != "paper"]
    md += ["### Known findings, replayed", "",
           "| finding | robot | objective | episode s | seed | score then | score now |"
           + "".join(f" {n} |" for n in others),
           "|---|---|---|---|---|---|---|" + "---|" * len(others)]
    for k, f in enumerate(paper_findings):
        cells = []
        for n in others:
            mine = per_controller[n]["findings"][k]["score_now"]
            cells.append("-" if mine is None else f"{mine:.3f}")
        md.append(f"| {f['name']} | {f['robot']} | {f['objective']} | "
                  f"{f['episode_duration_s']:g} | {f['seed']} | {f['score_at_finding']:.3f} | "
                  f"{f['score_now']:.3f} |" + "".join(f" {c} |" for c in cells))
    return SuiteResult(name="redteam", rows=rows, summary_md="\n".join(md), figures=figures,
                       data={"controllers": {n: per_controller[n] for n in per_controller
                                             if n not in failed}})


def _case(pool: Any, options: SuiteOptions, robot: str, objective: str, duration: float,
          budget: int, controller: Any) -> dict[str, Any] | None:
    """One case against one controller: its rows, figure, Markdown and data; ``{"skipped":
    why}`` when its objective does not fit the controller; None when the controller failed
    (reported)."""
    from phri_envs.bench.controllers import report_failure
    from phri_envs.redteam.compare import Method, plot, table_md
    from phri_envs.redteam.objective import Target
    from phri_envs.redteam.search import search
    from phri_envs.redteam.space import SearchSpace

    paper = controller.name == "paper"
    seed0 = options.seeds[0]
    case = f"{robot}_{objective}"
    try:
        target = (Target(robot, objective, episode_duration_s=duration) if paper else
                  Target(robot, objective, controller.name, duration,
                         controller_factory=controller.entry_point))
    except ValueError as error:
        if not paper and str(error).startswith("objective:"):
            return {"skipped": f"`{controller.name}` is not searched on {robot.upper()} "
                               f"`{objective}`: {error}"}
        if paper:
            raise
        report_failure(controller.name, str(error), "redteam")
        return None
    try:
        space = SearchSpace.for_target(target)
    except Exception as error:
        if paper:
            raise
        report_failure(controller.name, f"its task sweep raised {type(error).__name__}: "
                       f"{error}", "redteam")
        return None
    steps_per_episode = round(duration / space.sweep.dt_s)
    methods = []
    errors: list[str] = []
    for sampler in SAMPLERS:
        result = search(target, space, sampler, budget, seed0, pool, options.workers)
        errors += [t.outcome.error for t in result.trials if t.outcome.error]
        methods.append(Method(sampler, tuple(t.score for t in result.trials),
                              tuple(t.outcome.env_steps for t in result.trials)))
    seeds = [seed0 + k for k in range(budget)]
    plugin = () if paper else (controller,)
    try:
        probe = [f.result() for f in [
            pool.submit(_probe, (robot, objective, duration, s, *plugin)) for s in seeds]]
    except Exception as error:
        if paper:
            raise
        errors.append(f"{type(error).__name__}: {error}")
    if paper:
        scripted = [f.result() for f in [
            pool.submit(_scripted, (robot, str(target.controller), objective, duration, s))
            for s in seeds]]
    else:
        played = [f.result() for f in [pool.submit(_scripted_plugin, (target.to_dict(), s))
                                       for s in seeds]]
        errors += [e for _, _, e in played if e]
        scripted = [(score, d) for score, d, _ in played]
    if errors and not paper:
        report_failure(controller.name, f"{len(errors)} episode(s) raised; the first: "
                       f"{errors[0].splitlines()[0]}", "redteam")
        return None
    for name, episodes in (("hold_point", probe), ("scripted_random", scripted)):
        methods.append(Method(name, tuple(score for score, _ in episodes),
                              tuple(round(d / space.sweep.dt_s) for _, d in episodes)))
    reference = _ppo_reference(robot, objective) if paper else None
    references = [reference] if reference is not None else []
    rows = [{"controller": controller.name, "case": case, "method": m.name, "episode": k,
             "score": score, "env_steps": steps}
            for m in methods
            for k, (score, steps) in enumerate(zip(m.scores, m.env_steps, strict=True))]
    suffix = "" if paper else f"_{controller.name}"
    against = "" if paper else f" against {controller.name}"
    figure = plot(methods, references, f"{robot.upper()} {objective}{against}: {budget} "
                  f"episodes of {duration:g} s ({steps_per_episode} steps) each",
                  options.out_dir / f"redteam_{case}{suffix}.png")
    heading = f"### {robot.upper()} `{objective}`" + (f" against `{controller.name}`"
                                                      if not paper else "")
    return {"name": case, "rows": rows, "figure": figure,
            "data": {"methods": [m.summary() for m in methods],
                     "ppo": reference.__dict__ if reference is not None else None},
            "md": [heading, "", table_md(methods, references), "",
                   f"![redteam_{case}{suffix}]({options.out_dir.name}/{figure.name})", ""]}


#: Scenarios earlier searches found (module docstring).
FINDINGS_FILE = Path(__file__).resolve().parent / "redteam_findings.json"


def _replay(task: dict[str, Any]) -> float | None:
    """A finding's score now, against its own controller or a plug-in (``controller``:
    name, ``controller_factory``); None when the plug-in does not fit its robot or
    objective."""
    from phri_envs.humans.scenario import Scenario
    from phri_envs.redteam.objective import Target, score_episode

    finding = task["finding"]
    if task.get("controller_factory") is None:
        target = Target(finding["robot"], finding["objective"], finding["controller"],
                        finding["episode_duration_s"])
    else:
        try:
            target = Target(finding["robot"], finding["objective"], task["controller"],
                            finding["episode_duration_s"],
                            controller_factory=task["controller_factory"])
        except ValueError:
            return None
    return score_episode(target, Scenario.from_dict(finding["scenario"]), finding["seed"]).score


def replay_findings(workers: int, controller: Any = None) -> list[dict[str, Any]] | None:
    """Every known finding with its score now (``score_now``), against the controller it was
    found against, or against a plug-in ``controller`` (``score_now`` None where it does not
    apply); None when the plug-in raised (reported)."""
    from phri_envs.bench.controllers import report_failure, run_jobs

    findings = json.loads(FINDINGS_FILE.read_text()) if FINDINGS_FILE.exists() else []
    if controller is None:
        tasks = [{"finding": f} for f in findings]
    else:
        tasks = [{"finding": f, "controller": controller,
                  "controller_factory": controller.entry_point}
                 for f in findings if controller.applies_to(f["robot"])]
    done = run_jobs(_replay_job, tasks, workers, desc="findings")
    if controller is not None and controller.name in done.failures:
        failure = done.failures[controller.name]
        report_failure(controller.name, f"replaying the findings: {failure.message}",
                       "redteam", failure.traceback)
        return None
    scores = iter(done.results)
    return [{**f, "score_now": next(scores) if controller is None
             or controller.applies_to(f["robot"]) else None} for f in findings]


def _replay_job(task: dict[str, Any]) -> float | None:
    """:func:`_replay` with the controller's name (the job's ``controller`` is a
    ``Controller``: ``run_jobs`` files a plug-in's exception under it)."""
    if "controller" in task:
        task = {**task, "controller": task["controller"].name}
    return _replay(task)
