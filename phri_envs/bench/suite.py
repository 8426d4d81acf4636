"""The contract between ``phri-bench`` and its suites (the project's are in ``baselines/``).

A suite is a module with one function, registered in the entry-point group
``phri_envs.suites`` (``phri_envs.bench.cli``)::

    def run(options: SuiteOptions) -> SuiteResult: ...

``phri-bench`` builds the options from its command line, calls each selected suite, and
writes every ``SuiteResult`` into the output folder: ``<name>.csv`` (the rows),
``<name>.json`` (rows and data), the figures the suite saved, and one Markdown summary
joining every suite's ``summary_md``. A suite does its own work (and its own process
parallelism over ``options.workers``) and saves its figures under ``options.out_dir``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class SuiteOptions:
    """What the command line asks of a suite.

    Attributes:
        quick: the quick default (the whole quick bench finishes in under 3 minutes on 2
            cores) rather than ``--full``.
        seeds: episode seeds to run (a suite may use fewer when ``quick``).
        workers: processes the suite may use (1: run in this process).
        out_dir: folder for the suite's figures and any extra files (exists).
    """

    quick: bool
    seeds: tuple[int, ...]
    workers: int
    out_dir: Path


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
