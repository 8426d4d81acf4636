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


def _probe(task: tuple[str, str, float, int]) -> tuple[float, float]:
    """One hold_point episode: (score, duration s)."""
    from policies.common import ENV_IDS
    from policies.evaluate_adversary import hold_point_episode

    robot, objective, duration_s, seed = task
    result = hold_point_episode(ENV_IDS[robot], {"objective": objective,
                                                 "episode_duration_s": duration_s}, seed)
    return result.score, result.duration_s


def _scripted(task: tuple[str, str, str, float, int]) -> tuple[float, float]:
    """One episode of the scripted "random" family, cut: (score, duration s)."""
    from policies.evaluate_adversary import scripted_episode

    robot, controller, objective, duration_s, seed = task
    result = scripted_episode(robot, controller, objective, seed, duration_s)
    return result.score, result.duration_s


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
    from phri_envs.redteam.compare import Method, plot, table_md
    from phri_envs.redteam.objective import Target
    from phri_envs.redteam.search import search
    from phri_envs.redteam.space import SearchSpace

    if not options.seeds:
        raise ValueError("seeds: the redteam suite needs at least one seed")
    budget = QUICK_TRIALS if options.quick else FULL_TRIALS
    duration = QUICK_DURATION_S if options.quick else FULL_DURATION_S
    cases = CASES[:1] if options.quick else CASES
    seed0 = options.seeds[0]
    rows: list[dict[str, Any]] = []
    md = ["## redteam: search against the other red-teamers at equal env steps", "",
          f"{budget} episodes of {duration:g} s per method and case (one per trial or seed), "
          "every one scored by the adversary envs' scorer; best = the largest score, top-10 "
          "= the mean of the ten largest. The PPO adversary's row is its recorded "
          "evaluation after its training steps. Target (`docs/redteam.md`): the search "
          "finds scenarios scoring > 0 within 120 trials.", ""]
    figures: list[Path] = []
    data: dict[str, Any] = {}
    with executor(options.workers) as pool:
        for robot, objective in cases:
            target = Target(robot, objective, episode_duration_s=duration)
            space = SearchSpace.for_target(target)
            steps_per_episode = round(duration / space.sweep.dt_s)
            methods = []
            for sampler in SAMPLERS:
                result = search(target, space, sampler, budget, seed0, pool, options.workers)
                methods.append(Method(sampler, tuple(t.score for t in result.trials),
                                      tuple(t.outcome.env_steps for t in result.trials)))
            seeds = [seed0 + k for k in range(budget)]
            probe = [f.result() for f in [pool.submit(_probe, (robot, objective, duration, s))
                                          for s in seeds]]
            scripted = [f.result() for f in [
                pool.submit(_scripted, (robot, str(target.controller), objective, duration, s))
                for s in seeds]]
            for name, episodes in (("hold_point", probe), ("scripted_random", scripted)):
                methods.append(Method(name, tuple(score for score, _ in episodes),
                                      tuple(round(d / space.sweep.dt_s) for _, d in episodes)))
            reference = _ppo_reference(robot, objective)
            references = [reference] if reference is not None else []
            case = f"{robot}_{objective}"
            for m in methods:
                for k, (score, steps) in enumerate(zip(m.scores, m.env_steps, strict=True)):
                    rows.append({"case": case, "method": m.name, "episode": k,
                                 "score": score, "env_steps": steps})
            figure = plot(methods, references, f"{robot.upper()} {objective}: {budget} "
                          f"episodes of {duration:g} s ({steps_per_episode} steps) each",
                          options.out_dir / f"redteam_{case}.png")
            figures.append(figure)
            data[case] = {"methods": [m.summary() for m in methods],
                          "ppo": reference.__dict__ if reference is not None else None}
            md += [f"### {robot.upper()} `{objective}`", "", table_md(methods, references), "",
                   f"![redteam_{case}]({options.out_dir.name}/{figure.name})", ""]
    findings = replay_findings(options.workers)
    data["findings"] = findings
    md += ["### Known findings, replayed", "",
           "| finding | robot | objective | episode s | seed | score then | score now |",
           "|---|---|---|---|---|---|---|"]
    for f in findings:
        md.append(f"| {f['name']} | {f['robot']} | {f['objective']} | "
                  f"{f['episode_duration_s']:g} | {f['seed']} | {f['score_at_finding']:.3f} | "
                  f"{f['score_now']:.3f} |")
    return SuiteResult(name="redteam", rows=rows, summary_md="\n".join(md), figures=figures,
                       data=data)


#: Scenarios earlier searches found (module docstring).
FINDINGS_FILE = Path(__file__).resolve().parent / "redteam_findings.json"


def _replay(finding: dict[str, Any]) -> float:
    from phri_envs.humans.scenario import Scenario
    from phri_envs.redteam.objective import Target, score_episode

    target = Target(finding["robot"], finding["objective"], finding["controller"],
                    finding["episode_duration_s"])
    return score_episode(target, Scenario.from_dict(finding["scenario"]), finding["seed"]).score


def replay_findings(workers: int) -> list[dict[str, Any]]:
    """Every known finding with its score now (``score_now``)."""
    from phri_envs.bench.parallel import parallel_map

    findings = json.loads(FINDINGS_FILE.read_text()) if FINDINGS_FILE.exists() else []
    scores = parallel_map(_replay, findings, workers, desc="findings")
    return [{**f, "score_now": score} for f, score in zip(findings, scores, strict=True)]
