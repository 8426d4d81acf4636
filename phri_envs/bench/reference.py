"""Compare a ``phri-bench`` run with the reference results (``baselines/results/``).

The deterministic suites (``DETERMINISTIC_SUITES``: every figure is a function of the seeds,
the code and the versions of ``phri_envs.bench.provenance``) must reproduce the reference:
counts, labels and every other non-float value exactly, floats within ``REL_TOL`` (relative)
or ``ABS_TOL`` (absolute). Same versions on the same CPU architecture give bit-identical
results (``tests/test_determinism.py``), so any difference means the code changed the
figures and the reference is stale; the tolerance, far below the 3 significant digits the
summaries print and far above float64 rounding, only admits last-bit differences. Other
OpenBLAS kernels (another CPU) move the contact figures by more than that: a run is
comparable only with the reference's kernels (``provenance.blas_coretype``, which the
Makefile fixes). Not compared: the timings (``wall_s``,
``cpu_s``), the worker count (results do not depend on it) and the provenance itself.

Controllers: a run lists its controllers in ``options.controllers`` (``paper`` alone by
default) and keeps each one's figures under ``data["controllers"][name]`` and rows with a
``controller`` column. A reference made before controllers existed has neither; a run of
``paper`` alone is compared with it in its layout (:func:`paper_layout`: the rows without the
column, ``paper``'s data at the top), and a run with other controllers is not comparable
with it.

A comparison is meaningful only when the reference was made with the installed versions:
:func:`version_mismatch` says what differs (then regenerate the reference with the pinned
set, ``make reference``, or install the reference's versions, ``make install`` with
``constraints.txt``).

Usage, after ``make bench`` (which runs the first line; exit status 1 when a figure differs
from a reference made with the same versions and options, 0 when every figure agrees or the
run is not comparable, which it says; 2 on bad arguments)::

    python -m phri_envs.bench.reference out/bench                # against baselines/results
    python -m phri_envs.bench.reference out/bench --reference DIR --suite energy
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from phri_envs.bench import provenance

#: Suites whose figures do not depend on the machine's speed (not ``perf``; not
#: ``adversary``, whose reference also depends on the shipped checkpoints' training).
DETERMINISTIC_SUITES: tuple[str, ...] = ("paper", "detection", "energy", "faults")
#: Relative and absolute tolerance of float comparisons (module docstring).
REL_TOL, ABS_TOL = 1e-6, 1e-9
#: Top-level keys of a suite's JSON file that are not compared.
IGNORED_KEYS: frozenset[str] = frozenset({"wall_s", "cpu_s", "provenance"})
#: Keys of ``options`` that are not compared.
IGNORED_OPTIONS: frozenset[str] = frozenset({"workers"})
#: Keys that name a row (shown in a difference's location, in this order).
ROW_KEYS: tuple[str, ...] = ("controller", "reproduction", "robot", "condition", "scenario",
                             "seed", "variant", "sensing", "contact_class", "event", "person",
                             "quantity")
#: The repository's reference folder.
REFERENCE_DIR = Path(__file__).resolve().parents[2] / "baselines" / "results"


@dataclass(frozen=True)
class Difference:
    """One value that differs: where (suite file and path inside it), shipped and now."""

    suite: str
    where: str
    shipped: Any
    now: Any

    def __str__(self) -> str:
        return f"{self.suite}: {self.where}: shipped {_show(self.shipped)}, now {_show(self.now)}"


def _show(value: Any) -> str:
    text = json.dumps(value)
    return text if len(text) <= 120 else text[:117] + "..."


def _label(item: Any, index: int) -> str:
    """``[3]``, or ``[3] (seed=1, variant=shield)`` for a row with naming keys."""
    if not isinstance(item, dict):
        return f"[{index}]"
    names = [f"{k}={item[k]}" for k in ROW_KEYS if item.get(k) is not None]
    return f"[{index}]" + (f" ({', '.join(names)})" if names else "")


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def compare_values(shipped: Any, now: Any, where: str = "", rel_tol: float = REL_TOL,
                   abs_tol: float = ABS_TOL) -> list[tuple[str, Any, Any]]:
    """Every ``(path, shipped, now)`` where two JSON values differ: dicts key by key (a key
    on one side only is a difference), lists item by item (and by length), an int against
    an int and every non-number exactly, a float within the tolerances (null is NaN: equal
    to null only)."""
    if isinstance(shipped, dict) and isinstance(now, dict):
        out = []
        for key in dict.fromkeys([*shipped, *now]):
            path = f"{where}.{key}" if where else str(key)
            if key not in now:
                out.append((path, shipped[key], "(missing)"))
            elif key not in shipped:
                out.append((path, "(missing)", now[key]))
            else:
                out += compare_values(shipped[key], now[key], path, rel_tol, abs_tol)
        return out
    if isinstance(shipped, list) and isinstance(now, list):
        out = []
        if len(shipped) != len(now):
            out.append((f"{where} (length)", len(shipped), len(now)))
        for i, (a, b) in enumerate(zip(shipped, now, strict=False)):
            out += compare_values(a, b, f"{where}{_label(a, i)}", rel_tol, abs_tol)
        return out
    if _is_number(shipped) and _is_number(now):
        if isinstance(shipped, int) and isinstance(now, int):
            return [] if shipped == now else [(where, shipped, now)]
        if math.isclose(shipped, now, rel_tol=rel_tol, abs_tol=abs_tol):
            return []
        return [(where, shipped, now)]
    if isinstance(shipped, str) and isinstance(now, str) and shipped != now and (
            "\n" in shipped or "\n" in now):
        return _compare_lines(shipped, now, where)
    return [] if shipped == now and type(shipped) is type(now) else [(where, shipped, now)]


def _compare_lines(shipped: str, now: str, where: str) -> list[tuple[str, Any, Any]]:
    """A multi-line text (a summary, a table) line by line, so a difference names its line."""
    a, b = shipped.splitlines(), now.splitlines()
    out: list[tuple[str, Any, Any]] = [
        (f"{where} line {i + 1}", x, y) for i, (x, y) in enumerate(zip(a, b, strict=False))
        if x != y]
    if len(a) != len(b):
        out.append((f"{where} (lines)", len(a), len(b)))
    return out


def comparable(result: dict[str, Any]) -> dict[str, Any]:
    """A suite's JSON without the keys that are not compared (module docstring)."""
    out = {k: v for k, v in result.items() if k not in IGNORED_KEYS}
    if isinstance(out.get("options"), dict):
        out["options"] = {k: v for k, v in out["options"].items() if k not in IGNORED_OPTIONS}
    return out


#: The controller every run has, and the only one of a reference made before controllers.
PAPER_CONTROLLER = "paper"


def before_controllers(result: dict[str, Any]) -> bool:
    """A suite's JSON made before ``phri-bench`` had controllers (no ``options.controllers``)."""
    options = result.get("options")
    return not (isinstance(options, dict) and "controllers" in options)


def paper_layout(result: dict[str, Any]) -> dict[str, Any]:
    """A run in the layout of a reference made before controllers (module docstring):
    ``paper``'s rows without their ``controller`` column, ``data["controllers"]["paper"]``
    merged into ``data``, no ``controllers`` in ``options`` nor at the top."""
    out = {k: v for k, v in result.items() if k != "controllers"}
    if isinstance(result.get("rows"), list):
        out["rows"] = [{k: v for k, v in row.items() if k != "controller"}
                       for row in result["rows"] if not isinstance(row, dict)
                       or row.get("controller", PAPER_CONTROLLER) == PAPER_CONTROLLER]
    data = result.get("data")
    if isinstance(data, dict) and isinstance(data.get("controllers"), dict):
        out["data"] = {**{k: v for k, v in data.items() if k != "controllers"},
                       **data["controllers"].get(PAPER_CONTROLLER, {})}
    if isinstance(result.get("options"), dict):
        out["options"] = {k: v for k, v in result["options"].items() if k != "controllers"}
    return out


def compare_suite(suite: str, shipped: dict[str, Any], now: dict[str, Any],
                  rel_tol: float = REL_TOL, abs_tol: float = ABS_TOL) -> list[Difference]:
    """The differences between two JSON files of ``suite`` (``phri-bench`` output); a run
    against a reference made before controllers in that reference's layout
    (:func:`paper_layout`)."""
    if before_controllers(shipped) and not before_controllers(now):
        now = paper_layout(now)
    return [Difference(suite, where, a, b) for where, a, b in
            compare_values(comparable(shipped), comparable(now), "", rel_tol, abs_tol)]


def load(folder: Path, suite: str) -> dict[str, Any]:
    """``<folder>/<suite>.json``. Raises FileNotFoundError naming the file."""
    path = Path(folder) / f"{suite}.json"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such result file (run phri-bench --suite {suite} "
                                f"--out {folder})")
    return json.loads(path.read_text())


def version_mismatch(made_by: dict[str, Any] | None,
                     current: dict[str, Any] | None = None) -> dict[str, tuple[str, str]]:
    """``{name: (reference's, installed)}`` for every version (and the CPU architecture)
    that differs; ``{"provenance": ("none recorded", ...)}`` for a reference that records
    none. ``current`` defaults to this process's ``provenance.record()``."""
    current = provenance.record(commit="") if current is None else current
    now = provenance.numerics_key(current)
    if not made_by:
        return {"provenance": ("none recorded", provenance.describe(current))}
    then = provenance.numerics_key(made_by)
    return {k: (then.get(k, "not recorded"), now.get(k, "not recorded"))
            for k in dict.fromkeys([*then, *now]) if then.get(k) != now.get(k)}


def describe_mismatch(mismatch: dict[str, tuple[str, str]]) -> str:
    """:func:`version_mismatch` in words ("" for none)."""
    if "provenance" in mismatch:
        return ("the reference records no versions (made before phri-bench recorded them): "
                "regenerate it with the pinned versions (make reference)")
    return "" if not mismatch else "made with other versions (reference / installed): " + \
        ", ".join(f"{k} {a} / {b}" for k, (a, b) in mismatch.items())


def not_comparable(shipped: dict[str, Any], now: dict[str, Any]) -> str:
    """Why two runs of a suite need not agree ("" when they must): other versions, or other
    options (``--full``, ``--seeds``)."""
    reason = describe_mismatch(version_mismatch(shipped.get("provenance"),
                                                now.get("provenance")))
    if reason:
        return reason
    if before_controllers(shipped) and not before_controllers(now):
        listed = now["options"]["controllers"]
        if listed != [PAPER_CONTROLLER]:
            return (f"other controllers (reference: {PAPER_CONTROLLER} alone, made before "
                    f"controllers; run: {', '.join(listed)})")
        now = paper_layout(now)
    a, b = comparable(shipped).get("options"), comparable(now).get("options")
    if a != b:
        return f"other options (reference {a}, run {b})"
    return ""


def format_differences(differences: list[Difference], limit: int = 40) -> str:
    """One difference a line, the first ``limit`` of them, and how many more."""
    lines = [str(d) for d in differences[:limit]]
    if len(differences) > limit:
        lines.append(f"... and {len(differences) - limit} more")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Compare a run folder with the reference; 0 when every suite agrees, 1 otherwise."""
    parser = argparse.ArgumentParser(
        prog="python -m phri_envs.bench.reference",
        description="Compare a phri-bench output folder with the reference results.")
    parser.add_argument("run", type=Path, help="phri-bench output folder (e.g. out/bench)")
    parser.add_argument("--reference", type=Path, default=REFERENCE_DIR, metavar="DIR",
                        help="reference folder (default: baselines/results)")
    parser.add_argument("--suite", action="append", choices=DETERMINISTIC_SUITES,
                        help="suite to compare (repeatable; default: the deterministic ones "
                             "present in the run folder)")
    args = parser.parse_args(argv)
    if not args.run.is_dir():
        parser.error(f"run: {str(args.run)!r} is not a folder")
    suites = args.suite or [s for s in DETERMINISTIC_SUITES if (args.run / f"{s}.json").is_file()]
    if not suites:
        parser.error(f"run: no result of {', '.join(DETERMINISTIC_SUITES)} in {args.run}")
    failed = False
    for suite in suites:
        try:
            shipped, now = load(args.reference, suite), load(args.run, suite)
        except FileNotFoundError as error:
            print(f"{suite}: {error}")
            failed = True
            continue
        reason = not_comparable(shipped, now)
        differences = compare_suite(suite, shipped, now)
        if not differences:
            print(f"{suite}: reproduces the reference")
        elif reason:
            print(f"{suite}: {len(differences)} value(s) differ, but the run is not comparable "
                  f"with the reference: {reason}")
        else:
            failed = True
            print(f"{suite}: {len(differences)} value(s) differ from the reference "
                  f"({args.reference / (suite + '.json')}):")
            print(format_differences(differences))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
