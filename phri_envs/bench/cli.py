"""``phri-bench``: run the benchmark suites of ``baselines/`` and write their results.

A suite is a module ``baselines.suite_<name>`` with ``run(options) -> SuiteResult``
(``phri_envs.bench.suite``); suites are found by module name, so a new one appears as soon as
its module exists. ``KNOWN_SUITES`` are the suites the project plans; one whose module is
missing is reported as unavailable. A suite module may set ``QUICK_DEFAULT = False`` to stay
out of the default selection (it then runs only when named with ``--suite``).

Usage (from anywhere, once installed; ``make bench`` runs the quick default)::

    phri-bench                              # every available suite, quick
    phri-bench --suite paper --suite perf   # just these
    phri-bench --full --seeds 0-19 --workers 2 --out out/bench-full
    phri-bench --list                       # the suites and whether they are available

Output folder (``--out``, default ``out/bench``): ``<suite>.csv`` (the suite's rows),
``<suite>.json`` (rows, data, figures, timing, options), the suite's PNG figures under
``<suite>/``, and ``summary.md``: the run's command, date, machine and git commit, a status
table, then every suite's Markdown section with its figures.

Exit status: 0 when every selected suite ran; 1 when a suite raised (the others still run;
the traceback goes to stderr and the summary) or a suite named with ``--suite`` is
unavailable; 2 on bad arguments (argparse's convention), with a message naming the argument
and the valid values.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import datetime as _dt
import importlib
import json
import math
import os
import pkgutil
import platform
import resource
import subprocess
import sys
import time
import traceback
from pathlib import Path
from typing import Any

from phri_envs.bench.suite import SuiteOptions, SuiteResult

#: The suites the project defines, in the order they run and appear in the summary.
KNOWN_SUITES: tuple[str, ...] = ("paper", "detection", "energy", "perf", "faults", "adversary",
                                 "behaviours")
#: Package that holds the suite modules.
SUITE_PACKAGE = "baselines"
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


def discover_suites() -> list[str]:
    """Names of the suite modules present in ``baselines`` (``suite_<name>``)."""
    try:
        package = importlib.import_module(SUITE_PACKAGE)
    except ImportError:
        return []
    names = [m.name[len("suite_"):] for m in pkgutil.iter_modules(package.__path__)
             if m.name.startswith("suite_")]
    order = {name: i for i, name in enumerate(KNOWN_SUITES)}
    return sorted(names, key=lambda n: (order.get(n, len(order)), n))


def load_suite(name: str) -> Any:
    """The suite's module, or None when ``baselines.suite_<name>`` does not exist.

    An import error inside an existing suite module is not hidden: it propagates.
    """
    module_name = f"{SUITE_PACKAGE}.suite_{name}"
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as error:
        if error.name in (module_name, SUITE_PACKAGE):
            return None
        raise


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
    return parser


def _git_commit() -> str:
    root = Path(__file__).resolve().parents[2]
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out + (" (uncommitted changes)" if dirty else "")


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


def write_outputs(outcomes: list[SuiteOutcome], options: SuiteOptions, out: Path,
                  argv: list[str], total_wall_s: float) -> Path:
    """The per-suite CSV and JSON files and ``summary.md``; returns the summary's path."""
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
                        "workers": options.workers},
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
        f"- git commit: {_git_commit()}",
        f"- total wall time: {total_wall_s:.1f} s; CPU time {sum(o.cpu_s for o in outcomes):.1f} s "
        "(this process and its workers; on a loaded machine compare this, not the wall time)",
        "",
        "| suite | status | wall (s) | CPU (s, with workers) | note |", "|---|---|---|---|---|",
    ]
    for o in outcomes:
        note = o.message.strip().splitlines()[-1] if o.message else ""
        lines.append(f"| {o.name} | {o.status} | {o.wall_s:.1f} | {o.cpu_s:.1f} | "
                     f"{note.replace('|', '/')} |")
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
                     if module else "unavailable (no module baselines.suite_" + name + ")")
            print(f"{name:<10} {state}")
        return 0
    if args.suite:
        unknown = [s for s in args.suite if s not in valid]
        if unknown:
            parser.error(f"--suite: unknown {', '.join(map(repr, unknown))}; valid suites: "
                         f"{', '.join(valid)}")
        selected = list(dict.fromkeys(args.suite))
    else:
        selected = list(available)
    if args.workers is not None and args.workers < 1:
        parser.error(f"--workers: must be >= 1, got {args.workers}")
    try:
        seeds = parse_seeds(args.seeds) if args.seeds else (FULL_SEEDS if args.full
                                                              else QUICK_SEEDS)
    except ValueError as error:
        parser.error(str(error))
    workers = args.workers if args.workers is not None else max(1, min(os.cpu_count() or 1, 2))
    out: Path = args.out
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        parser.error(f"--out: cannot create {str(out)!r}: {error.strerror}")

    from tqdm import tqdm

    outcomes: list[SuiteOutcome] = []
    explicit_unavailable = False
    start = time.perf_counter()
    bar = tqdm(selected, desc="phri-bench", unit="suite", file=sys.stderr,
               disable=os.environ.get("PHRI_BENCH_BAR", "1") == "0", dynamic_ncols=True)
    for name in bar:
        bar.set_postfix_str(name)
        try:
            module = load_suite(name)
        except Exception:  # the module exists but does not import
            message = traceback.format_exc()
            print(f"phri-bench: suite {name!r} does not import:\n{message}", file=sys.stderr)
            outcomes.append(SuiteOutcome(name, "failed", message=message))
            continue
        if module is None:
            explicit_unavailable |= bool(args.suite)
            message = f"no module {SUITE_PACKAGE}.suite_{name}"
            tqdm.write(f"phri-bench: suite {name!r} is unavailable ({message})", file=sys.stderr)
            outcomes.append(SuiteOutcome(name, "unavailable", message=message))
            continue
        if not args.suite and not getattr(module, "QUICK_DEFAULT", True):
            outcomes.append(SuiteOutcome(name, "skipped", message="not in the default "
                                         f"selection; run it with --suite {name}"))
            continue
        suite_dir = out / name
        suite_dir.mkdir(exist_ok=True)
        options = SuiteOptions(quick=not args.full, seeds=seeds, workers=workers,
                               out_dir=suite_dir)
        outcome = run_suite(name, module, options)
        outcomes.append(outcome)
        tqdm.write(f"phri-bench: {name}: {outcome.status} in {outcome.wall_s:.1f} s",
                   file=sys.stderr)
    bar.close()
    if not args.suite:
        for name in KNOWN_SUITES:
            if name not in available:
                outcomes.append(SuiteOutcome(name, "unavailable",
                                             message=f"no module {SUITE_PACKAGE}.suite_{name}"))
    options = SuiteOptions(quick=not args.full, seeds=seeds, workers=workers, out_dir=out)
    summary = write_outputs(outcomes, options, out, argv, time.perf_counter() - start)
    by_status = {status: [o.name for o in outcomes if o.status == status]
                 for status in ("ok", "failed", "unavailable", "skipped")}
    print(f"phri-bench: wrote {summary}; " + "; ".join(
        f"{status}: {', '.join(names)}" for status, names in by_status.items() if names))
    failed = by_status["failed"]
    return 1 if failed or explicit_unavailable else 0


def console_main() -> None:
    """``sys.exit(main())``."""
    sys.exit(main())


if __name__ == "__main__":
    console_main()
