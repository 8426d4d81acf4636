"""The search loop: an Optuna study asks for scripted humans, workers score them, the study
learns.

Samplers (:data:`SAMPLERS`):

- ``"tpe"``: Optuna's ``TPESampler`` (multivariate, grouped by the conditional structure,
  constant liar for the trials still running), on the conditional space;
- ``"cmaes"``: Optuna's ``CmaEsSampler`` (the ``cmaes`` package) on the flat space
  (``SearchSpace.suggest(conditional=False)``): CMA-ES evolves the continuous parameters
  (timing, speeds, forces, directions, offsets; every trial has them all), and the
  categorical ones (number of events, kinds, people, targets) are drawn by its independent
  sampler, Optuna's ``RandomSampler``: CMA-ES has no model of categories;
- ``"random"``: Optuna's ``RandomSampler`` on the conditional space: the control.

Scheduling: the study asks for trials while fewer than ``workers`` run, and learns from each
as it ends (asynchronous); with ``batch_size`` B > 0 it asks for B trials, waits for all of
them and tells them in trial order (generations).

Reproducibility (same versions, same ``seed``): every trial's score is a function of its
scenario and seeds alone, so any trial replays exactly (``objective.score_episode``). With
one worker, or with ``batch_size`` > 0 whatever the number of workers, the whole run is
reproducible: the same trials, in the same order, with the same scores. With N > 1 workers
and asynchronous scheduling, which trials TPE and CMA-ES ask for depends on the order in
which earlier ones finished; the random sampler asks for the same points in the same order
anyway (it learns nothing), so its runs are reproducible at any number of workers. The
episodes' seeds are drawn from ``seed`` in the order the trials are asked.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from concurrent.futures import ALL_COMPLETED, FIRST_COMPLETED, Future, wait
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from phri_envs.redteam.objective import Target, TrialOutcome, TrialTask, run_trial
from phri_envs.redteam.space import SearchSpace

#: Samplers by name.
SAMPLERS: tuple[str, ...] = ("tpe", "cmaes", "random")
#: TPE's random start-up trials (Optuna's default).
TPE_STARTUP_TRIALS = 10


def make_sampler(name: str, seed: int) -> Any:
    """The Optuna sampler ``name`` (:data:`SAMPLERS`) seeded with ``seed``."""
    import optuna

    if name not in SAMPLERS:
        raise ValueError(f"sampler: unknown {name!r}; valid choices: {list(SAMPLERS)}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        if name == "tpe":
            return optuna.samplers.TPESampler(seed=seed, multivariate=True, group=True,
                                              constant_liar=True,
                                              n_startup_trials=TPE_STARTUP_TRIALS)
        if name == "cmaes":
            return optuna.samplers.CmaEsSampler(
                seed=seed, independent_sampler=optuna.samplers.RandomSampler(seed=seed + 1),
                warn_independent_sampling=False)
        return optuna.samplers.RandomSampler(seed=seed)


@dataclass
class TrialRecord:
    """One finished trial.

    Attributes:
        number: its number in the study (ask order).
        params: the sampler's point.
        scenario: ``Scenario.to_dict()`` of the point.
        seeds: the episodes' seeds.
        outcome: what the worker returned.
        asked_s, told_s: when it was asked and told, from the search's start (s).
        ask_s: the sampler's time to ask for it (s).
    """

    number: int
    params: dict[str, Any]
    scenario: dict[str, Any]
    seeds: tuple[int, ...]
    outcome: TrialOutcome
    asked_s: float
    told_s: float
    ask_s: float

    @property
    def score(self) -> float:
        """The trial's score (NaN when it failed)."""
        return self.outcome.score


@dataclass
class SearchResult:
    """A finished search.

    Attributes:
        target: what was attacked.
        sampler: the sampler's name.
        seed: the run's seed.
        budget: trials asked for.
        workers: trials run at once.
        batch_size: 0 (asynchronous) or the generation size.
        trials: the finished trials in trial order.
        wall_s: the search's wall time (s), backend start-up excluded.
        sampler_s: total time the sampler took to ask and tell (s).
    """

    target: Target
    sampler: str
    seed: int
    budget: int
    workers: int
    batch_size: int
    trials: list[TrialRecord] = field(default_factory=list)
    wall_s: float = 0.0
    sampler_s: float = 0.0

    def ranked(self) -> list[TrialRecord]:
        """Trials by score, best first (failed ones last); ties by trial number."""
        return sorted(self.trials, key=lambda r: (-_finite(r.score), r.number))

    def timing(self) -> dict[str, float]:
        """Throughput and per-trial overhead (``docs/redteam.md``: how they are measured)."""
        done = [r for r in self.trials if r.outcome.episodes]
        n = max(len(self.trials), 1)
        task_wall = sum(e.wall_s for r in done for e in r.outcome.episodes)
        task_cpu = sum(e.cpu_s for r in done for e in r.outcome.episodes)
        steps = sum(r.outcome.env_steps for r in self.trials)
        return {
            "trials": len(self.trials),
            "wall_s": self.wall_s,
            "trials_per_s": len(self.trials) / self.wall_s if self.wall_s > 0 else math.nan,
            "env_steps": steps,
            "env_steps_per_s": steps / self.wall_s if self.wall_s > 0 else math.nan,
            "mean_trial_wall_s": task_wall / n,
            "mean_trial_cpu_s": task_cpu / n,
            "sampler_s_per_trial": self.sampler_s / n,
            # Wall time each worker slot spent per trial beyond the trial's own work.
            "overhead_s_per_trial": (self.wall_s * self.workers - task_wall) / n,
        }


def search(
    target: Target,
    space: SearchSpace,
    sampler: str,
    budget: int,
    seed: int,
    pool: Any,
    workers: int,
    batch_size: int = 0,
    episodes_per_trial: int = 1,
    on_trial: Callable[[TrialRecord], None] | None = None,
    stop: Callable[[], bool] | None = None,
) -> SearchResult:
    """Run ``budget`` trials (module docstring).

    Args:
        target: the robot side and objective.
        space: the search space (for ``target.robot``).
        sampler: a name of :data:`SAMPLERS`.
        budget: trials to run, >= 1.
        seed: seeds the sampler and the episodes' seeds.
        pool: an executor, ``submit(fn, item) -> Future`` (``bench.parallel.executor``).
        workers: trials in flight at once (asynchronous scheduling).
        batch_size: 0, or the generation size (reproducible at any number of workers).
        episodes_per_trial: seeds per trial; the score is their mean.
        on_trial: called with each finished trial (progress).
        stop: polled before each ask; once it returns True no trial is asked for, the
            running ones finish and the result holds the trials done (an interrupted run).

    Raises:
        ValueError: an unknown sampler, a budget, worker count or episode count < 1, a
            negative batch size, or a space for another robot.
    """
    import optuna

    for name, value in (("budget", budget), ("workers", workers),
                        ("episodes_per_trial", episodes_per_trial)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name}: must be an integer >= 1, got {value!r}")
    if isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 0:
        raise ValueError(f"batch_size: must be an integer >= 0, got {batch_size!r}")
    if space.robot != target.robot:
        raise ValueError(f"space: built for {space.robot!r}, not {target.robot!r}")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(direction="maximize", sampler=make_sampler(sampler, seed))
    conditional = sampler != "cmaes"
    seed_rng = np.random.default_rng(seed)
    target_dict = target.to_dict()
    result = SearchResult(target, sampler, seed, budget, workers, batch_size)
    in_flight: dict[Future[Any], tuple[Any, dict[str, Any], dict[str, Any], tuple[int, ...],
                                        float, float]] = {}
    limit = batch_size if batch_size > 0 else workers
    start = time.perf_counter()
    asked = 0
    records: dict[int, TrialRecord] = {}
    stopped = stop if stop is not None else (lambda: False)
    while in_flight or (asked < budget and not stopped()):
        while len(in_flight) < limit and asked < budget and not stopped():
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                trial = study.ask()
                params = space.suggest(trial, conditional=conditional)
            ask_s = time.perf_counter() - t0
            result.sampler_s += ask_s
            scenario = space.scenario(params, name=f"redteam-{sampler}-{trial.number}")
            seeds = tuple(int(s) for s in seed_rng.integers(0, 2**31 - 1, episodes_per_trial))
            task = TrialTask(trial.number, target_dict, scenario.to_dict(), seeds)
            future = pool.submit(run_trial, task)
            in_flight[future] = (trial, params, task.scenario, seeds, t0 - start, ask_s)
            asked += 1
        if not in_flight:
            break
        mode = ALL_COMPLETED if batch_size > 0 else FIRST_COMPLETED
        finished, _ = wait(list(in_flight), return_when=mode)
        for future in sorted(finished, key=lambda f: in_flight[f][0].number):
            trial, params, scenario_dict, seeds, asked_s, ask_s = in_flight.pop(future)
            outcome = _outcome(future, trial.number)
            t0 = time.perf_counter()
            if math.isfinite(outcome.score):
                study.tell(trial, outcome.score)
            else:
                study.tell(trial, state=optuna.trial.TrialState.FAIL)
            result.sampler_s += time.perf_counter() - t0
            record = TrialRecord(trial.number, params, scenario_dict, seeds, outcome, asked_s,
                                 time.perf_counter() - start, ask_s)
            records[trial.number] = record
            if on_trial is not None:
                on_trial(record)
    result.wall_s = time.perf_counter() - start
    result.trials = [records[k] for k in sorted(records)]
    return result


def _outcome(future: Future[Any], number: int) -> TrialOutcome:
    """The worker's outcome; a worker that died (not a trial that raised: ``run_trial``
    catches those) becomes a failed trial too."""
    try:
        outcome = future.result()
    except Exception as error:  # a crashed worker process or a lost Ray task
        return TrialOutcome(number, math.nan, [], "", f"{type(error).__name__}: {error}")
    return outcome


def rescore(target: Target, records: list[TrialRecord], seeds: int, base_seed: int, pool: Any
            ) -> dict[int, list[float]]:
    """Replay each record's scenario on ``seeds`` fresh seeds (``base_seed`` onward, the
    same for every record): the scores per trial number. A check on the search's luck: a
    trial's search score is the maximum of many noisy draws."""
    if seeds < 1 or not records:
        return {}
    fresh = tuple(int(base_seed + k) for k in range(seeds))
    futures = {pool.submit(run_trial, TrialTask(r.number, target.to_dict(), r.scenario, fresh)):
               r.number for r in records}
    out: dict[int, list[float]] = {}
    for future, number in futures.items():
        outcome = _outcome(future, number)
        out[number] = [e.score for e in outcome.episodes] if outcome.episodes else []
    return dict(sorted(out.items()))


def _finite(x: float) -> float:
    return x if math.isfinite(x) else -math.inf


__all__ = ["SAMPLERS", "SearchResult", "TrialRecord", "make_sampler", "rescore", "search"]
