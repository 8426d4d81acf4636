"""The contract between ``phri-bench`` and its suites (the project's are in ``baselines/``).

A suite is a module with one function, registered in the entry-point group
``phri_envs.suites`` (``phri_envs.bench.cli``)::

    def run(options: SuiteOptions) -> SuiteResult: ...

``phri-bench`` builds the options from its command line, calls each selected suite, and
writes every ``SuiteResult`` into the output folder: ``<name>.csv`` (the rows),
``<name>.json`` (rows and data), the figures the suite saved, and one Markdown summary
joining every suite's ``summary_md``. A suite does its own work (and its own process
parallelism over ``options.workers``) and saves its figures under ``options.out_dir``.

Controllers (``phri_envs.bench.controllers``): ``options.controllers`` are the controllers of
the run, ``paper`` (the papers' systems) first, then the user's plug-ins. A suite that runs
controllers declares the robots it runs them on, ``ROBOTS = ("kr5",)`` (module attribute;
``phri-bench`` checks each plug-in on those robots before the run and says which suite skips
which controller), and then, for every robot it runs:

- builds the same jobs for every controller (same scenarios, same seeds) from
  ``options.controllers_for(robot)``, the controller inside each job;
- plays an episode with ``controllers.run_episode(job_controller, make_env, seed, ...)``
  (``make_env`` makes the suite's base env; the controller's factory wraps it; the suite
  scores the episode from the base env's ground-truth ``info`` and, with
  ``score_detections=True``, the controller's ``info["detection"]``);
- maps its episode function over the jobs with ``controllers.run_jobs(fn, jobs, workers,
  desc, suite=name)`` instead of ``parallel_map``: a plug-in that raises loses its results
  (reported, the others stand), a ``paper`` job that raises fails the suite as before;
- puts a ``controller`` column first in every row, keeps per-controller data under
  ``data["controllers"][name]`` (``paper`` first; what is the same for every controller,
  the jobs or seeds, beside it), and shows the controllers side by side in its tables and
  plots, ``paper`` first. With ``paper`` alone its Markdown is what it was before
  controllers existed (the reference check compares it), so extra columns appear only
  with more than one controller.

Adopting controllers in a suite that ran the papers' systems is a few lines: the episode
function takes ``(controller, seed)`` and calls ``run_episode`` where it built
``DetectorShield(env)`` + ``paper_policy``; ``run`` loops ``for controller in
options.controllers_for(robot)``. A suite without ``ROBOTS`` runs no controllers (``perf``:
the package's own speed) and ``phri-bench`` says so when plug-ins are listed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from phri_envs.bench.controllers import PAPER, Controller


@dataclass(frozen=True)
class SuiteOptions:
    """What the command line asks of a suite.

    Attributes:
        quick: the quick default (the whole quick bench finishes in under 3 minutes on 2
            cores) rather than ``--full``.
        seeds: episode seeds to run (a suite may use fewer when ``quick``).
        workers: processes the suite may use (1: run in this process).
        out_dir: folder for the suite's figures and any extra files (exists).
        controllers: the controllers to run, ``paper`` first (module docstring).
    """

    quick: bool
    seeds: tuple[int, ...]
    workers: int
    out_dir: Path
    controllers: tuple[Controller, ...] = (PAPER,)

    def controllers_for(self, robot: str) -> list[Controller]:
        """The controllers that apply to ``robot`` (a registered name), in order."""
        return [c for c in self.controllers if c.applies_to(robot)]


@dataclass(frozen=True)
class SuiteResult:
    """One suite's results.

    Attributes:
        name: the suite's name ("paper", "detection", "energy", "perf", "faults", ...).
        rows: a table, one dict per row, every row with the same keys (becomes the CSV);
            units in the keys (``delay_s``, ``energy_j``).
        summary_md: a Markdown section (starting with a ``##`` heading) for the summary,
            with the suite's tables beside the papers' numbers or targets where they exist.
        figures: paths of the PNG files the suite saved under ``out_dir``.
        data: anything else worth keeping, JSON-serialisable (goes in the JSON file).
    """

    name: str
    rows: list[dict[str, Any]]
    summary_md: str
    figures: list[Path] = field(default_factory=list)
    data: dict[str, Any] = field(default_factory=dict)
