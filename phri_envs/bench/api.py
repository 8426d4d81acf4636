"""The benchmark as a Python call: ``phri_envs.bench.run(...)``, what ``phri-bench`` runs.

::

    from phri_envs.bench import run

    bench = run(suites=["detection"], controllers={"force_stop": "my_controllers:force_stop"},
                seeds=range(4), workers=2)
    bench["detection"].summary_md            # the suite's Markdown, tables side by side
    bench.rows("detection", "force_stop")    # its rows of one controller
    bench.failures                           # controllers that could not be run, and why

:func:`run` selects the suites (entry points of ``phri_envs.suites``, ``phri_envs.bench.cli``),
checks the controllers (``phri_envs.bench.controllers``: each plug-in is loaded and tried on
the robots of the selected suites before any suite starts), runs every suite with the
controllers that apply to it, and returns a :class:`BenchRun`: the suites' results as data
(``SuiteResult``: rows, data, Markdown, figures). With ``out`` it also writes what
``phri-bench --out`` writes (CSV, JSON, figures, ``summary.md``); without, the figures go to
a temporary folder (``BenchRun.figures_dir``) and nothing else is written.

Controller failures do not raise: a plug-in that does not import, returns the wrong thing or
raises is left out (of the whole run, or of the suite where it raised) and listed in
``BenchRun.failures``; the other controllers' results stand. Bad arguments raise ValueError
naming the argument.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
import tempfile
import time
import traceback
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from phri_envs.bench.controllers import (
    Controller,
    ControllerFailure,
    check_controllers,
    collect_failures,
    resolve_controllers,
)
from phri_envs.bench.suite import SuiteOptions, SuiteResult
from phri_envs.robots.registry import get_robot

if TYPE_CHECKING:
    from phri_envs.bench.cli import SuiteOutcome

__all__ = ["BenchRun", "run"]


@dataclass(frozen=True)
class BenchRun:
    """What :func:`run` returns.

    Attributes:
        outcomes: one per selected suite, in the order they ran (``SuiteOutcome``: name,
            status "ok", "failed", "unavailable" or "skipped", timings, ``result``).
        controllers: the controllers the run used (``paper`` first; each with the robots it
            was found to apply to).
        failures: controllers that could not be run (before the run or in a suite).
        notes: what the run skipped and why (a controller that does not apply to a suite).
        options: the options the suites got (``out_dir`` is the run's folder).
        out: the output folder (None: nothing written but the figures).
        figures_dir: where the suites' figures are (``out``, or a temporary folder).
        summary: ``summary.md`` (None without ``out``).
        explicit_unavailable: a suite named in ``suites`` has no entry point.
    """

    outcomes: tuple[SuiteOutcome, ...]
    controllers: tuple[Controller, ...]
    failures: tuple[ControllerFailure, ...] = ()
    notes: tuple[str, ...] = ()
    options: SuiteOptions | None = None
    out: Path | None = None
    figures_dir: Path | None = None
    summary: Path | None = None
    explicit_unavailable: bool = False

    def __getitem__(self, suite: str) -> SuiteResult:
        """The result of ``suite``.

        Raises:
            KeyError: it did not run (naming those that did).
        """
        for o in self.outcomes:
            if o.name == suite and o.result is not None:
                return o.result
        ran = [o.name for o in self.outcomes if o.result is not None]
        raise KeyError(f"suite {suite!r} has no result in this run; results: {ran}")

    @property
    def results(self) -> dict[str, SuiteResult]:
        """``{suite: SuiteResult}`` of the suites that ran."""
        return {o.name: o.result for o in self.outcomes if o.result is not None}

    def rows(self, suite: str, controller: str | None = None) -> list[dict[str, Any]]:
        """The rows of ``suite``, or of one controller's (rows without a ``controller``
        column belong to none)."""
        rows = self[suite].rows
        return rows if controller is None else [r for r in rows
                                                if r.get("controller") == controller]

    @property
    def exit_status(self) -> int:
        """``phri-bench``'s: 2 when a controller failed, else 1 when a suite failed or a
        named suite is unavailable, else 0."""
        if self.failures:
            return 2
        failed = any(o.status == "failed" for o in self.outcomes)
        return 1 if failed or self.explicit_unavailable else 0


def _seeds(seeds: Any, quick: bool) -> tuple[int, ...]:
    from phri_envs.bench import cli

    if seeds is None:
        return cli.QUICK_SEEDS if quick else cli.FULL_SEEDS
    if isinstance(seeds, str):
        try:
            return cli.parse_seeds(seeds)
        except ValueError as error:
            raise ValueError(str(error).replace("--seeds", "seeds")) from None
    try:
        values = tuple(int(s) for s in seeds)
    except (TypeError, ValueError):
        raise ValueError(f"seeds: expected integers or a spec like '0-4', got {seeds!r}"
                         ) from None
    if any(s < 0 for s in values):
        raise ValueError(f"seeds: must be >= 0, got {list(values)}")
    return tuple(dict.fromkeys(values))


def suite_robots(module: Any) -> tuple[str, ...]:
    """The robots a suite module runs controllers on (its ``ROBOTS``; () for none)."""
    robots = getattr(module, "ROBOTS", ())
    return (robots,) if isinstance(robots, str) else tuple(robots)


def _title(robot: str) -> str:
    return f"the {get_robot(robot).title} ({robot})"


def run(suites: str | Iterable[str] | None = None,
        controllers: Iterable[str | Controller] | Mapping[str, Any] | None = None,
        seeds: str | Iterable[int] | None = None, quick: bool = True,
        workers: int | None = None, out: str | Path | None = None,
        backend: str | None = "local", address: str | None = None, *,
        argv: list[str] | None = None, commit: str | None = None) -> BenchRun:
    """Run benchmark suites with controllers; the results as data (module docstring).

    Args:
        suites: suite names (default: every available suite of the quick default).
        controllers: the controllers beside ``paper`` (which always runs first): strings
            ``NAME=module:factory`` or a built-in's name, ``Controller`` objects, or a
            mapping ``{name: factory}`` (``"module:factory"`` or a callable; with
            ``workers`` > 1 a callable must be importable by name in a worker process).
        seeds: episode seeds (integers or a spec ``"0-4"``; default 0-3, ``quick=False``
            0-19).
        quick: the quick benchmark (``phri-bench``'s default) rather than ``--full``.
        workers: processes a suite may use (default the CPU count, at most 2).
        out: output folder (created); None: write nothing but the figures, to a
            temporary folder.
        backend: ``"local"`` or ``"ray"`` (connected for the call, at ``address``); None:
            whatever backend is active (``phri-bench`` connects it itself).
        address: with ``backend="ray"``: a running cluster.
        argv: the command line, for the summary (``phri-bench`` passes its own).
        commit: the git commit the run starts from (default: taken now).

    Raises:
        ValueError: a bad argument (an unknown suite, a malformed or duplicate controller,
            bad seeds or workers, an unusable backend), naming it.
    """
    from phri_envs.bench import cli, provenance
    from phri_envs.bench.parallel import use_backend

    selected, explicit = _selection(suites)
    seed_list = _seeds(seeds, quick)
    if workers is None:
        workers = max(1, min(os.cpu_count() or 1, 2))
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers: must be an integer >= 1, got {workers!r}")
    listed = resolve_controllers(controllers, "controllers")
    commit = provenance.git_commit() if commit is None else commit
    if out is not None:
        out = Path(out)
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise ValueError(f"out: cannot create {str(out)!r}: {error.strerror}") from None
        folder = out
    else:
        folder = Path(tempfile.mkdtemp(prefix="phri-bench-"))
    for c in listed:
        if workers > 1 and not isinstance(c.factory, str) and not _picklable(c.factory):
            raise ValueError(f"controllers: {c.name!r}: its factory cannot be sent to a worker "
                             "process (define it in an importable module, or pass "
                             "'module:factory', or workers=1)")
    stack = contextlib.ExitStack()
    if backend is not None:
        stack.enter_context(use_backend(backend, address, workers))
    with stack:
        return _run(cli, selected, explicit, seed_list, quick, workers, listed, out, folder,
                    argv if argv is not None else [], commit)


def _picklable(value: Any) -> bool:
    import pickle

    try:
        pickle.dumps(value)
    except Exception:
        return False
    return True


def _selection(suites: str | Iterable[str] | None) -> tuple[list[str], bool]:
    """(selected suite names, named explicitly)."""
    from phri_envs.bench import cli

    available = cli.discover_suites()
    if suites is None:
        return list(available), False
    names = [suites] if isinstance(suites, str) else list(suites)
    valid = list(dict.fromkeys([*cli.KNOWN_SUITES, *available]))
    unknown = [s for s in names if s not in valid]
    if unknown:
        raise ValueError(f"suites: unknown {', '.join(map(repr, unknown))}; valid suites: "
                         f"{', '.join(valid)}")
    return list(dict.fromkeys(names)), True


def _run(cli: Any, selected: list[str], explicit: bool, seeds: tuple[int, ...], quick: bool,
         workers: int, listed: tuple[Controller, ...], out: Path | None, folder: Path,
         argv: list[str], commit: str) -> BenchRun:
    """The suite loop of :func:`run` (on the backend it set up)."""
    from tqdm import tqdm

    available = cli.discover_suites()
    start = time.perf_counter()
    modules: dict[str, Any] = {}
    outcomes: list[Any] = []
    explicit_unavailable = False
    for name in selected:  # import first: the controllers are checked on the suites' robots
        try:
            module = cli.load_suite(name)
        except Exception:  # the module exists but does not import
            message = traceback.format_exc()
            print(f"phri-bench: suite {name!r} does not import:\n{message}", file=sys.stderr)
            outcomes.append(cli.SuiteOutcome(name, "failed", message=message))
            continue
        if module is None:
            explicit_unavailable |= explicit
            message = f"no entry point {name!r} in {cli.SUITE_GROUP}"
            print(f"phri-bench: suite {name!r} is unavailable ({message})", file=sys.stderr)
            outcomes.append(cli.SuiteOutcome(name, "unavailable", message=message))
        elif not explicit and not getattr(module, "QUICK_DEFAULT", True):
            outcomes.append(cli.SuiteOutcome(name, "skipped", message="not in the default "
                                             f"selection; run it with --suite {name}"))
        else:
            modules[name] = module
    robots = [r for m in modules.values() for r in suite_robots(m)]
    check = check_controllers(listed, robots)
    failures = list(check.failures)
    usable: list[Controller] = []
    # {suite: {controller: (status, message)}}: "skipped" (not run there) or "partial"
    notes: dict[str, dict[str, tuple[str, str]]] = {name: {} for name in modules}
    for c in check.controllers:
        fits = {name: [r for r in suite_robots(m) if c.applies_to(r)]
                for name, m in modules.items() if suite_robots(m)}
        if not c.builtin and not any(fits.values()):
            why = "; ".join(f"{_title(r)}: {m}" for r, m in check.refusals.get(c.name,
                                                                              {}).items())
            taking = ", ".join(fits) or "none of them runs controllers"
            failures.append(ControllerFailure(
                c.name, f"applies to none of the selected suites ({taking}"
                + (f"; {why}" if why else "") + ")"))
            continue
        usable.append(c)
        for name, robots_of_suite in fits.items():
            missing = [r for r in suite_robots(modules[name]) if r not in robots_of_suite]
            reasons = "; ".join(
                f"the suite runs {_title(r)}" + (f"; {why}" if (why := check.refusals.get(
                    c.name, {}).get(r, "")) else "")
                for r in missing)
            if missing:
                notes[name][c.name] = (
                    ("skipped", f"controller {c.name!r} skipped: {reasons}")
                    if not robots_of_suite else
                    ("partial", f"controller {c.name!r} runs on {', '.join(robots_of_suite)} "
                     f"only: {reasons}"))
    for name, module in modules.items():
        if not suite_robots(module):
            for c in usable:
                if not c.builtin:
                    notes[name][c.name] = ("skipped", f"controller {c.name!r} skipped: the "
                                           "suite runs no controllers")
    for failure in failures:
        print(f"phri-bench: {failure.line()}", file=sys.stderr)

    bar = tqdm(list(modules), desc="phri-bench", unit="suite", file=sys.stderr,
               disable=os.environ.get("PHRI_BENCH_BAR", "1") == "0", dynamic_ncols=True)
    ran: dict[str, Any] = {}
    for name in bar:
        bar.set_postfix_str(name)
        for _, note in notes[name].values():
            tqdm.write(f"phri-bench: {name}: {note}", file=sys.stderr)
        suite_dir = folder / name
        suite_dir.mkdir(parents=True, exist_ok=True)
        options = SuiteOptions(quick=quick, seeds=seeds, workers=workers, out_dir=suite_dir,
                               controllers=tuple(usable))
        with collect_failures() as in_suite:
            outcome = cli.run_suite(name, modules[name], options)
        in_suite = [ControllerFailure(f.controller, f.message, f.suite or name, f.traceback)
                    for f in in_suite]
        for failure in in_suite:
            tqdm.write(f"phri-bench: {failure.line()}"
                       + (f" (traceback in {out / 'summary.md'})" if out is not None else ""),
                       file=sys.stderr)
        failures += in_suite
        ran[name] = dataclasses.replace(outcome, controller_notes=notes[name],
                                        controller_failures=tuple(in_suite))
        tqdm.write(f"phri-bench: {name}: {outcome.status} in {outcome.wall_s:.1f} s",
                   file=sys.stderr)
    bar.close()
    order = {name: i for i, name in enumerate(selected)}
    outcomes = sorted([*outcomes, *ran.values()], key=lambda o: order[o.name])
    if not explicit:
        for name in cli.KNOWN_SUITES:
            if name not in available:
                outcomes.append(cli.SuiteOutcome(name, "unavailable",
                                                 message=f"no entry point {name!r} in "
                                                         f"{cli.SUITE_GROUP}"))
    options = SuiteOptions(quick=quick, seeds=seeds, workers=workers, out_dir=folder,
                           controllers=tuple(usable))
    summary = None
    if out is not None:
        summary = cli.write_outputs(outcomes, options, out, argv, time.perf_counter() - start,
                                    commit, controllers=tuple(usable), failures=failures,
                                    listed=listed)
    return BenchRun(tuple(outcomes), tuple(usable), tuple(failures),
                    tuple(f"{name}: {note}" for name, n in notes.items()
                          for _, note in n.values()),
                    options, out, folder, summary, explicit_unavailable)
