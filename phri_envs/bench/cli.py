"""``phri-bench``: run the benchmark suites and write their results.

A suite is a module with ``run(options) -> SuiteResult`` (``phri_envs.bench.suite``),
registered under a name in the Python entry-point group ``phri_envs.suites`` (:data:`SUITE_GROUP`),
so the library never imports a suite package by name and any installed package can add
suites. The project's own (``baselines/suite_<name>.py``) are registered in its
``pyproject.toml``, one line each::

    [project.entry-points."phri_envs.suites"]
    paper = "baselines.suite_paper"

(a new entry appears after ``pip install -e .``, which ``make`` runs when ``pyproject.toml``
changes). ``KNOWN_SUITES`` are the suites the project plans, in the order they run; one
without an entry point is reported as unavailable. A suite module may set
``QUICK_DEFAULT = False`` to stay out of the default selection (it then runs only when named
with ``--suite``).

Usage (from anywhere, once installed; ``make bench`` runs the quick default)::

    phri-bench                              # every available suite, quick
    phri-bench --suite paper --suite perf   # just these
    phri-bench --full --seeds 0-19 --workers 2 --out out/bench-full
    phri-bench --list                       # the suites and whether they are available
    phri-bench --backend ray --workers 8    # episodes as Ray tasks (local instance)
    phri-bench --backend ray --address auto # ... on a running Ray cluster
    phri-bench --controller mine=my_module:my_factory   # your controller beside the papers'

Controllers (``phri_envs.bench.controllers``): ``--controller NAME=module:factory``
(repeatable) adds a controller plug-in, a factory ``env -> (env, policy)`` importable from
``PYTHONPATH``; a built-in by its name (``--list`` shows them). ``paper``, the papers' own
systems, always runs first; every suite that runs controllers runs each one that applies to
its robots on the same scenarios and seeds and puts them side by side. Before any suite
starts each plug-in is imported and tried for one step on the robots of the selected suites:
one that applies to none of them is an error; a suite whose robot it does not fit skips it,
saying so. The CLI is a thin layer over ``phri_envs.bench.run`` (``phri_envs.bench.api``).

Output folder (``--out``, default ``out/bench``): ``<suite>.csv`` (the suite's rows),
``<suite>.json`` (rows, data, figures, timing, options and ``provenance``: the versions of
Python, this package and every dependency that shapes the numbers, the CPU architecture and
the git commit the run started from; ``phri_envs.bench.provenance``), the suite's PNG figures
under ``<suite>/``, and ``summary.md``: the run's command, date, machine, versions and git
commit, the targets missed (every suite row whose ``verdict`` is "MISSED", as the perf suite
gives them), a status table, then every suite's Markdown section with its figures.

Exit status: 0 when every selected suite ran; 1 when a suite raised (the others still run;
the traceback goes to stderr and the summary) or a suite named with ``--suite`` is
unavailable; 2 on bad arguments (argparse's convention), with a message naming the argument
and the valid values, and when a controller plug-in failed: it does not import, returns the
wrong thing, raises, or applies to none of the selected suites. A failed controller is one
line on stderr (``phri-bench: --controller NAME: ...``; its traceback goes to the summary),
and the other controllers' results are written.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import dataclasses
import datetime as _dt
import importlib
import importlib.metadata
import json
import math
import os
import platform
import resource
import sys
import time
import traceback
from pathlib import Path
from typing import Any

from phri_envs.bench import provenance
from phri_envs.bench.controllers import (
    BUILTIN_CONTROLLERS,
    Controller,
    ControllerFailure,
    resolve_controllers,
)
from phri_envs.bench.suite import SuiteOptions, SuiteResult

#: The suites the project defines, in the order they run and appear in the summary.
KNOWN_SUITES: tuple[str, ...] = ("paper", "detection", "detection_map", "energy",
                                 "energy_links", "perf", "faults", "adversary", "redteam",
                                 "behaviours")
#: Entry-point group under which suites are registered (``name = "module"``).
SUITE_GROUP = "phri_envs.suites"
#: Default episode seeds: quick and ``--full``.
QUICK_SEEDS: tuple[int, ...] = (0, 1, 2, 3)
FULL_SEEDS: tuple[int, ...] = tuple(range(20))


@dataclasses.dataclass(frozen=True)
class SuiteOutcome:
    """What happened to one selected suite."""

    name: str
    status: str  # "ok", "failed", "unavailable", "skipped"
    wall_s: float = 0.0
    cpu_s: float = 0.0
    message: str = ""
    result: SuiteResult | None = None
    #: ``{controller: (status, message)}``: "skipped" (not run in this suite) or "partial"
    #: (run on some of its robots), and why.
    controller_notes: dict[str, tuple[str, str]] = dataclasses.field(default_factory=dict)
    controller_failures: tuple[ControllerFailure, ...] = ()


def suite_targets() -> dict[str, str]:
    """``{suite name: module}`` of every entry point in :data:`SUITE_GROUP`."""
    return {ep.name: ep.value
            for ep in importlib.metadata.entry_points(group=SUITE_GROUP)}


def discover_suites() -> list[str]:
    """Names of the registered suites, the ``KNOWN_SUITES`` first in their order."""
    order = {name: i for i, name in enumerate(KNOWN_SUITES)}
    return sorted(suite_targets(), key=lambda n: (order.get(n, len(order)), n))


def load_suite(name: str) -> Any:
    """The suite's module, or None when no entry point of that name is registered.

    An import error inside a registered suite module is not hidden: it propagates.
    """
    target = suite_targets().get(name)
    if target is None:
        return None
    module_name, _, attr = target.partition(":")
    module = importlib.import_module(module_name)
    return getattr(module, attr) if attr else module


def parse_seeds(text: str) -> tuple[int, ...]:
    """``"0-4"`` -> (0, 1, 2, 3, 4); ``"0,2,5"``; ``"0-2,7"``. Raises ValueError."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            raise ValueError(f"--seeds: empty item in {text!r}")
        lo, sep, hi = part.partition("-")
        try:
            if sep:
                a, b = int(lo), int(hi)
                if b < a:
                    raise ValueError(f"--seeds: range {part!r} runs backwards")
                seeds.extend(range(a, b + 1))
            else:
                seeds.append(int(part))
        except ValueError as error:
            if "--seeds" in str(error):
                raise
            raise ValueError(f"--seeds: {part!r} is not an integer or a range a-b "
                             f"(valid: '0-4', '0,1,2', '0-2,7')") from None
    if any(s < 0 for s in seeds):
        raise ValueError(f"--seeds: seeds must be >= 0, got {text!r}")
    return tuple(dict.fromkeys(seeds))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="phri-bench",
        description="Run the phri_envs benchmark suites (quick by default) and write CSV, "
                    "JSON, PNG plots and a Markdown summary.",
    )
    parser.add_argument("--suite", action="append", metavar="NAME",
                        help="suite to run (repeatable; default: every available suite "
                             f"that is in the quick default). Known: {', '.join(KNOWN_SUITES)}")
    parser.add_argument("--full", action="store_true",
                        help="the full benchmark instead of the quick one (minutes to hours)")
    parser.add_argument("--seeds", metavar="SPEC",
                        help="episode seeds, '0-4' or '0,1,2' (default: "
                             f"{QUICK_SEEDS[0]}-{QUICK_SEEDS[-1]} quick, "
                             f"{FULL_SEEDS[0]}-{FULL_SEEDS[-1]} full)")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="worker processes a suite may use (default: the CPU count, "
                             "at most 2)")
    parser.add_argument("--out", type=Path, default=Path("out/bench"), metavar="DIR",
                        help="output folder (default: out/bench)")
    parser.add_argument("--list", action="store_true", help="list the suites and exit")
    parser.add_argument("--backend", choices=("local", "ray"), default="local",
                        help="where the suites' episodes run: local (a process pool, the "
                             "default) or ray (Ray tasks: a local Ray instance of --workers "
                             "CPUs, or the cluster at --address)")
    parser.add_argument("--address", default=None, metavar="ADDR",
                        help="with --backend ray: a running Ray cluster (auto, host:port, "
                             "ray://host:port; default RAY_ADDRESS, else a local instance)")
    parser.add_argument("--controller", action="append", metavar="NAME=module:factory",
                        help="a controller to run beside the papers' (repeatable): a factory "
                             "env -> (env, policy) in a module on PYTHONPATH, or a built-in's "
                             f"name ({', '.join(BUILTIN_CONTROLLERS)}); 'paper' always runs "
                             "first (docs/plugins.md)")
    return parser


def _jsonable(value: Any) -> Any:
    """Numbers, strings, lists and dicts; numpy scalars and arrays turned into Python; NaN and
    infinities become None (null), so that the file is strict JSON."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    if hasattr(value, "tolist"):
        return _jsonable(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return _jsonable(dataclasses.asdict(value))
    return str(value)


def write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    """The rows as CSV; columns are the union of the rows' keys, in first-seen order."""
    columns: dict[str, None] = {}
    for row in rows:
        columns.update(dict.fromkeys(row))
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(columns))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _csv_cell(v) for k, v in row.items()})


def _csv_cell(value: Any) -> Any:
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(_jsonable(value))
    return value


def _cpu_s() -> float:
    """CPU time of this process and its finished children, s."""
    own = time.process_time()
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own + children.ru_utime + children.ru_stime


def run_suite(name: str, module: Any, options: SuiteOptions) -> SuiteOutcome:
    """Run one suite; a raising suite becomes a "failed" outcome with its traceback."""
    wall0, cpu0 = time.perf_counter(), _cpu_s()
    try:
        result = module.run(options)
        if not isinstance(result, SuiteResult):
            raise TypeError(f"suite {name!r}: run() returned {type(result).__name__}, "
                            "not a SuiteResult")
    except Exception:  # a broken suite must not stop the others
        message = traceback.format_exc()
        print(f"phri-bench: suite {name!r} failed:\n{message}", file=sys.stderr)
        return SuiteOutcome(name, "failed", time.perf_counter() - wall0, _cpu_s() - cpu0,
                            message)
    return SuiteOutcome(name, "ok", time.perf_counter() - wall0, _cpu_s() - cpu0, "", result)


def _relative(path: Path, out: Path) -> str:
    """``path`` relative to the output folder when inside it (POSIX form)."""
    try:
        return Path(path).resolve().relative_to(out.resolve()).as_posix()
    except ValueError:
        return Path(path).as_posix()


def _figure_md(figure: Path, out: Path) -> str:
    return f"![{Path(figure).stem}]({_relative(figure, out)})"


def _controller_status(outcome: SuiteOutcome, controllers: tuple[Controller, ...],
                       listed: tuple[Controller, ...], failures: list[ControllerFailure]
                       ) -> dict[str, dict[str, Any]]:
    """Each listed controller in one suite: factory, robots, status ("ran", "skipped",
    "failed") and the message."""
    out: dict[str, dict[str, Any]] = {}
    usable = {c.name: c for c in controllers}
    failed = {f.controller: f.message for f in failures if not f.suite}
    failed.update({f.controller: f.message for f in outcome.controller_failures})
    for c in listed:
        entry = (usable.get(c.name) or c).describe()
        if c.name in failed:
            entry.update(status="failed", message=failed[c.name])
        else:
            status, message = outcome.controller_notes.get(c.name, ("ran", ""))
            entry.update(status=status, message=message)
        out[c.name] = entry
    return out


def write_outputs(outcomes: list[SuiteOutcome], options: SuiteOptions, out: Path,
                  argv: list[str], total_wall_s: float, commit: str | None = None, *,
                  controllers: tuple[Controller, ...] | None = None,
                  failures: list[ControllerFailure] | None = None,
                  listed: tuple[Controller, ...] | None = None) -> Path:
    """The per-suite CSV and JSON files and ``summary.md``; returns the summary's path.

    ``commit``: the git commit the run started from (default: taken now). ``controllers``:
    those the run used (default ``options.controllers``), ``listed`` those asked for,
    ``failures`` the controllers that failed.
    """
    made_by = provenance.record(commit)
    controllers = options.controllers if controllers is None else controllers
    listed = controllers if listed is None else listed
    failures = list(failures or [])
    for o in outcomes:
        if o.result is None:
            continue
        r = o.result
        write_csv(out / f"{o.name}.csv", r.rows)
        payload = {
            "name": r.name, "rows": r.rows, "data": r.data,
            "figures": [_relative(f, out) for f in r.figures],
            "summary_md": r.summary_md, "wall_s": o.wall_s, "cpu_s": o.cpu_s,
            "options": {"quick": options.quick, "seeds": list(options.seeds),
                        "workers": options.workers,
                        "controllers": [c.name for c in controllers]},
            "controllers": _controller_status(o, controllers, listed, failures),
            "provenance": made_by,
        }
        (out / f"{o.name}.json").write_text(
            json.dumps(_jsonable(payload), indent=1, allow_nan=False) + "\n")

    lines = [
        "# phri-bench results", "",
        f"- command: `phri-bench {' '.join(argv)}`".rstrip(),
        f"- mode: {'full' if not options.quick else 'quick'}, seeds "
        f"{','.join(map(str, options.seeds))}, workers {options.workers}",
        f"- date: {_dt.datetime.now(_dt.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}",
        f"- machine: {platform.machine()}, {os.cpu_count()} CPUs, Python "
        f"{platform.python_version()}, {platform.system()} {platform.release()}",
        f"- versions: {provenance.describe(made_by)}",
        f"- git commit: {made_by['git_commit']}",
        "- controllers: " + ", ".join(
            f"{c.name} (`{c.entry_point or c.factory!r}`)" for c in listed),
        f"- total wall time: {total_wall_s:.1f} s; CPU time {sum(o.cpu_s for o in outcomes):.1f} s "
        "(this process and its workers; on a loaded machine compare this, not the wall time)",
        "",
    ]
    misses = [(o.name, r) for o in outcomes if o.result is not None
              for r in o.result.rows if r.get("verdict") == "MISSED"]
    if misses:
        lines += ["## Targets missed", "",
                  "| suite | subject | case | quantity | value | target |",
                  "|---|---|---|---|---|---|"]
        for name, r in misses:
            value = r.get("value")
            shown = f"{value:.3g}" if isinstance(value, float) else str(value)
            lines.append(f"| {name} | {r.get('subject', '')} | {r.get('case', '')} | "
                         f"{r.get('quantity', '')} | {shown} | {r.get('target', '')} |")
        lines.append("")
    lines += ["| suite | status | wall (s) | CPU (s, with workers) | note |",
              "|---|---|---|---|---|"]
    for o in outcomes:
        note = o.message.strip().splitlines()[-1] if o.message else ""
        note = "; ".join([note] * bool(note) + [m for _, m in o.controller_notes.values()] + [
            f"controller {f.controller!r} failed: {f.message}" for f in o.controller_failures])
        lines.append(f"| {o.name} | {o.status} | {o.wall_s:.1f} | {o.cpu_s:.1f} | "
                     f"{note.replace('|', '/')} |")
    lines.append("")
    if failures:
        lines += ["## Controllers that failed", ""]
        for f in failures:
            lines += [f"- {f.line()}"]
            if f.traceback:
                lines += ["", "  ```", *(f"  {t}" for t in f.traceback.rstrip().splitlines()),
                          "  ```"]
        lines.append("")
    for o in outcomes:
        if o.result is None:
            if o.status == "failed":
                lines += [f"## {o.name}", "", "Failed:", "", "```", o.message.rstrip(), "```",
                          ""]
            continue
        lines += [o.result.summary_md.rstrip(), ""]
        missing = [f for f in o.result.figures if Path(f).name not in o.result.summary_md]
        if missing:
            lines += [_figure_md(f, out) for f in missing] + [""]
    summary = out / "summary.md"
    summary.write_text("\n".join(lines))
    return summary


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``phri-bench``; returns the exit status (see the module docstring)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    available = discover_suites()
    valid = list(dict.fromkeys([*KNOWN_SUITES, *available]))
    if args.list:
        for name in valid:
            module = load_suite(name) if name in available else None
            quick = getattr(module, "QUICK_DEFAULT", True) if module else False
            state = ("available" + ("" if quick else ", not in the quick default")
                     if module else f"unavailable (no entry point {name!r} in {SUITE_GROUP})")
            robots = getattr(module, "ROBOTS", ()) if module else ()
            state += f"; controllers on {', '.join(robots)}" if robots else ""
            print(f"{name:<10} {state}")
        print("built-in controllers: " + ", ".join(
            f"{name} ({c.factory})" for name, c in BUILTIN_CONTROLLERS.items()))
        return 0
    if args.suite:
        unknown = [s for s in args.suite if s not in valid]
        if unknown:
            parser.error(f"--suite: unknown {', '.join(map(repr, unknown))}; valid suites: "
                         f"{', '.join(valid)}")
    if args.workers is not None and args.workers < 1:
        parser.error(f"--workers: must be >= 1, got {args.workers}")
    try:
        seeds = parse_seeds(args.seeds) if args.seeds else (FULL_SEEDS if args.full
                                                              else QUICK_SEEDS)
        controllers = resolve_controllers(args.controller or [], "--controller")
    except ValueError as error:
        parser.error(str(error))
    workers = args.workers if args.workers is not None else max(1, min(os.cpu_count() or 1, 2))
    out: Path = args.out
    commit = provenance.git_commit()  # before the run writes anything (--out may be tracked)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        parser.error(f"--out: cannot create {str(out)!r}: {error.strerror}")

    from phri_envs.bench.api import run
    from phri_envs.bench.parallel import use_backend

    if args.address is not None and args.backend != "ray":
        parser.error("--address: only with --backend ray")
    stack = contextlib.ExitStack()
    try:
        stack.enter_context(use_backend(args.backend, args.address, workers))
    except ValueError as error:  # Ray missing or the address unreachable
        parser.error(f"--{error}")
    with stack:
        bench = run(suites=args.suite, controllers=controllers, seeds=seeds,
                    quick=not args.full, workers=workers, out=out, backend=None, argv=argv,
                    commit=commit)
    by_status = {status: [o.name for o in bench.outcomes if o.status == status]
                 for status in ("ok", "failed", "unavailable", "skipped")}
    print(f"phri-bench: wrote {bench.summary}; " + "; ".join(
        f"{status}: {', '.join(names)}" for status, names in by_status.items() if names))
    return bench.exit_status


def console_main() -> None:
    """``sys.exit(main())``."""
    sys.exit(main())


if __name__ == "__main__":
    console_main()
