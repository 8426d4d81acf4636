"""phri-bench's command line: arguments, suite discovery, failures, the files it writes.

Fake suites (modules put into ``sys.modules`` and registered in place of the entry points of
``phri_envs.suites``) stand in for the real ones, which take minutes; the real suites run in
the benchmark, not here.
"""

from __future__ import annotations

import csv
import json
import sys
import types
from pathlib import Path

import pytest

from phri_envs.bench import cli
from phri_envs.bench.suite import SuiteOptions, SuiteResult

ROOT = Path(__file__).resolve().parents[1]


def _fake_suite(monkeypatch: pytest.MonkeyPatch, name: str, run: object) -> None:
    """A module ``fake_suite_<name>`` with ``run``, registered as suite ``name`` (the
    registered suites become the fakes alone)."""
    module = types.ModuleType(f"fake_suite_{name}")
    module.run = run  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, module.__name__, module)
    targets = cli.suite_targets() if getattr(cli.suite_targets, "fake", False) else {}
    targets[name] = module.__name__
    fake = lambda: dict(targets)  # noqa: E731
    fake.fake = True  # type: ignore[attr-defined]
    monkeypatch.setattr(cli, "suite_targets", fake)


def _good(options: SuiteOptions) -> SuiteResult:
    figure = options.out_dir / "plot.png"
    figure.write_bytes(b"\x89PNG")
    return SuiteResult(name="good", rows=[{"seed": s, "value_n": 2.5 * s} for s in options.seeds],
                       summary_md="## good\n\nall fine", figures=[figure],
                       data={"seeds": list(options.seeds), "quick": options.quick,
                             "delay_s": float("nan")})


def _bad(options: SuiteOptions) -> SuiteResult:
    raise RuntimeError("this suite is broken")


def test_parse_seeds() -> None:
    assert cli.parse_seeds("0-4") == (0, 1, 2, 3, 4)
    assert cli.parse_seeds("0,1,2") == (0, 1, 2)
    assert cli.parse_seeds("0-2,7,1") == (0, 1, 2, 7)
    for bad in ("3-1", "a", "1,,2", "-1"):
        with pytest.raises(ValueError, match="--seeds"):
            cli.parse_seeds(bad)


@pytest.mark.parametrize("argv, message", [
    (["--suite", "nope"], "valid suites: paper, detection"),
    (["--seeds", "x"], "--seeds"),
    (["--workers", "0"], "--workers"),
])
def test_bad_arguments_exit_2_naming_them(argv: list[str], message: str,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        cli.main(argv)
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err


def test_real_suites_are_discovered() -> None:
    found = cli.discover_suites()
    assert {"paper", "detection", "perf"} <= set(found)
    assert found.index("paper") < found.index("perf")  # KNOWN_SUITES order
    assert cli.load_suite("paper").__name__ == "baselines.suite_paper"  # an entry point
    assert cli.load_suite("no_such_suite") is None


def test_the_library_finds_suites_without_importing_baselines() -> None:
    """``phri_envs`` names no suite package: the suites come from the entry points."""
    import ast

    for path in (ROOT / "phri_envs").rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            elif isinstance(node, ast.Constant) and isinstance(node.value, str):
                names = [node.value] if node.value.startswith("baselines.") else []
            else:
                continue
            assert not any(n == "baselines" or n.startswith("baselines.") for n in names), path


def test_outputs_failure_and_unavailable(monkeypatch: pytest.MonkeyPatch,
                                         tmp_path: Path) -> None:
    monkeypatch.setenv("PHRI_BENCH_BAR", "0")
    _fake_suite(monkeypatch, "good", _good)
    _fake_suite(monkeypatch, "bad", _bad)
    monkeypatch.setattr(cli, "discover_suites", lambda: ["good", "bad"])
    monkeypatch.setattr(cli, "KNOWN_SUITES", ("good", "bad", "missing"))
    out = tmp_path / "bench"
    code = cli.main(["--out", str(out), "--seeds", "1-3", "--workers", "1"])
    assert code == 1  # "bad" raised; "good" still ran
    with (out / "good.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [float(r["value_n"]) for r in rows] == [2.5, 5.0, 7.5]
    payload = json.loads((out / "good.json").read_text())
    assert payload["data"] == {"seeds": [1, 2, 3], "quick": True, "delay_s": None}
    assert payload["figures"] == ["good/plot.png"]
    summary = (out / "summary.md").read_text()
    assert "| good | ok |" in summary and "| bad | failed |" in summary
    assert "this suite is broken" in summary
    assert "| missing | unavailable |" in summary
    assert "![plot](good/plot.png)" in summary
    assert not (out / "bad.csv").exists()


def test_named_unavailable_suite_is_reported_not_a_crash(monkeypatch: pytest.MonkeyPatch,
                                                          tmp_path: Path) -> None:
    monkeypatch.setenv("PHRI_BENCH_BAR", "0")
    _fake_suite(monkeypatch, "good", _good)
    monkeypatch.setattr(cli, "discover_suites", lambda: ["good"])
    monkeypatch.setattr(cli, "KNOWN_SUITES", ("good", "missing"))
    code = cli.main(["--suite", "missing", "--suite", "good", "--out", str(tmp_path)])
    assert code == 1
    assert (tmp_path / "good.csv").exists()
    assert "| missing | unavailable |" in (tmp_path / "summary.md").read_text()


def test_a_suite_out_of_the_quick_default_runs_only_when_named(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("PHRI_BENCH_BAR", "0")
    _fake_suite(monkeypatch, "good", _good)
    _fake_suite(monkeypatch, "slow", _good)
    sys.modules["fake_suite_slow"].QUICK_DEFAULT = False  # type: ignore[attr-defined]
    monkeypatch.setattr(cli, "discover_suites", lambda: ["good", "slow"])
    monkeypatch.setattr(cli, "KNOWN_SUITES", ("good", "slow"))
    assert cli.main(["--out", str(tmp_path / "a")]) == 0
    assert not (tmp_path / "a" / "slow.csv").exists()
    assert "| slow | skipped |" in (tmp_path / "a" / "summary.md").read_text()
    assert cli.main(["--suite", "slow", "--out", str(tmp_path / "b")]) == 0
    assert (tmp_path / "b" / "slow.csv").exists()


def test_parallel_map_keeps_the_order_in_processes_and_inline(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from phri_envs.bench.parallel import parallel_map

    monkeypatch.setenv("PHRI_BENCH_BAR", "0")
    items = [-3, 1, -2, 5]
    assert parallel_map(abs, items, workers=2) == [3, 1, 2, 5]
    assert parallel_map(abs, items, workers=1) == [3, 1, 2, 5]
    with pytest.raises(ValueError, match="workers"):
        parallel_map(abs, items, workers=0)
