"""The shipped reference results are what the code makes: a stale reference fails here.

``test_a_fresh_run_reproduces_the_shipped_reference`` runs the deterministic suites
(``phri_envs.bench.reference.DETERMINISTIC_SUITES``: paper, detection, energy, faults) with
the options and the OpenBLAS kernels the reference was made with (the quick default: seeds
0-3; ``OPENBLAS_CORETYPE``, ``phri_envs.bench.provenance``), in two worker
processes (the results do not depend on the count; about 90-100 s of CPU, a minute on 2
cores), and compares every figure with ``baselines/results/<suite>.json``: counts exactly,
floats within ``reference.REL_TOL`` (timings excluded). It skips, saying why, only when the
reference was made with other versions than the installed ones (or records none): a MuJoCo
release alone moves the contact figures, so there the reference cannot be reproduced and the
fix is to regenerate it with the pinned versions (``make reference``) or install them
(``make install``, ``constraints.txt``).

``PHRI_REFERENCE_DIR=DIR`` compares with another folder (a reference regenerated elsewhere).
The other tests check the comparison itself, fast.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import types
from pathlib import Path
from typing import Any

import pytest

from phri_envs.bench import cli, provenance, reference
from phri_envs.bench.suite import SuiteOptions, SuiteResult

REFERENCE = Path(os.environ.get("PHRI_REFERENCE_DIR", reference.REFERENCE_DIR))
SUITES = reference.DETERMINISTIC_SUITES


def _blas_coretype(suite: str) -> str:
    """The OpenBLAS kernels ``suite``'s reference was made with (the fresh run uses them)."""
    made_by = reference.load(REFERENCE, suite).get("provenance") or {}
    return str(made_by.get("blas_coretype", provenance.REFERENCE_BLAS_CORETYPE))


def _skip_reason(suite: str) -> str:
    """Why ``suite``'s reference cannot be reproduced here ("" when it must be): other
    versions or CPU architecture (the fresh run is given the reference's OpenBLAS kernels)."""
    made_by = reference.load(REFERENCE, suite).get("provenance")
    if not provenance.cpu_runs_blas_coretype(_blas_coretype(suite)):
        return (f"this CPU cannot run the reference's OpenBLAS kernels "
                f"({_blas_coretype(suite)}: no AVX2)")
    here = {**provenance.record(commit=""), "blas_coretype": _blas_coretype(suite)}
    return reference.describe_mismatch(reference.version_mismatch(made_by, here))


def _options(suite: str) -> tuple[bool, tuple[int, ...]]:
    options = reference.load(REFERENCE, suite)["options"]
    return bool(options["quick"]), tuple(int(s) for s in options["seeds"])


@pytest.fixture(scope="module")
def fresh_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One phri-bench run of every comparable suite with the reference's options."""
    out = tmp_path_factory.mktemp("bench")
    groups: dict[tuple[bool, tuple[int, ...], str], list[str]] = {}
    for suite in SUITES:
        if not _skip_reason(suite):
            groups.setdefault((*_options(suite), _blas_coretype(suite)), []).append(suite)
    workers = str(max(1, min(os.cpu_count() or 1, 2)))
    for (quick, seeds, blas), suites in groups.items():
        env = {**os.environ, "PHRI_BENCH_BAR": "0",
               "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
        if blas == "auto":
            env.pop(provenance.BLAS_CORETYPE_VARIABLE, None)
        else:
            env[provenance.BLAS_CORETYPE_VARIABLE] = blas
        argv = [sys.executable, "-m", "phri_envs.bench.cli", "--out", str(out), "--workers",
                workers, "--seeds", ",".join(map(str, seeds)),
                *(["--full"] if not quick else []), *[a for s in suites for a in ("--suite", s)]]
        done = subprocess.run(argv, capture_output=True, text=True, timeout=1800, env=env)
        assert done.returncode == 0, f"{' '.join(argv)} failed:\n{done.stderr[-4000:]}"
    return out


@pytest.mark.parametrize("suite", SUITES)
def test_a_fresh_run_reproduces_the_shipped_reference(suite: str,
                                                      request: pytest.FixtureRequest) -> None:
    reason = _skip_reason(suite)
    if reason:
        pytest.skip(f"{REFERENCE / (suite + '.json')}: {reason}")
    out: Path = request.getfixturevalue("fresh_run")
    differences = reference.compare_suite(suite, reference.load(REFERENCE, suite),
                                          reference.load(out, suite))
    assert not differences, (
        f"the reference {REFERENCE / (suite + '.json')} is stale: {len(differences)} value(s) "
        "differ from a fresh run (regenerate with 'make reference' and commit, saying which "
        "figures moved and why):\n" + reference.format_differences(differences))


# -- the comparison ------------------------------------------------------------------------


def _result(**changes: Any) -> dict[str, Any]:
    """A suite JSON as phri-bench writes it, made now."""
    payload: dict[str, Any] = {
        "name": "energy",
        "rows": [{"seed": 0, "variant": "free", "n_contact_events": 2,
                  "peak_impact_force_n": 164.54323226463708, "delay_s": None},
                 {"seed": 0, "variant": "shield", "n_contact_events": 1,
                  "peak_impact_force_n": 45.66018447023673, "delay_s": 0.012}],
        "data": {"totals": {"tp": 3}, "table": "| a | b |\n|---|---|\n| 1 | 2.50 |"},
        "figures": ["energy/energy_suite.png"], "summary_md": "## energy\n\nfine",
        "wall_s": 9.0, "cpu_s": 16.5,
        "options": {"quick": True, "seeds": [0, 1, 2, 3], "workers": 2},
        "provenance": provenance.record(commit="abc"),
    }
    payload.update(changes)
    return payload


def test_identical_results_agree_and_timings_workers_provenance_are_not_compared() -> None:
    shipped = _result()
    now = _result(wall_s=30.0, cpu_s=1.0, options={"quick": True, "seeds": [0, 1, 2, 3],
                                                   "workers": 1},
                  provenance={**provenance.record(commit="def"), "system": "other"})
    assert reference.compare_suite("energy", shipped, now) == []


def test_a_count_differs_exactly_and_the_difference_names_suite_row_and_key() -> None:
    shipped = _result()
    now = json.loads(json.dumps(shipped))
    now["rows"][1]["n_contact_events"] = 2
    (difference,) = reference.compare_suite("energy", shipped, now)
    assert (difference.shipped, difference.now) == (1, 2)
    assert str(difference) == ("energy: rows[1] (seed=0, variant=shield).n_contact_events: "
                               "shipped 1, now 2")


def test_floats_agree_within_the_tolerance_only() -> None:
    value = 164.54323226463708
    close = value * (1 + 0.5 * reference.REL_TOL)
    far = value * (1 + 2 * reference.REL_TOL)
    assert reference.compare_values(value, close) == []
    assert reference.compare_values(value, far) == [("", value, far)]
    assert reference.compare_values(0.0, 0.5 * reference.ABS_TOL) == []
    assert reference.compare_values(None, 0.0) == [("", None, 0.0)]  # NaN is not 0
    assert reference.compare_values(1, 1.0) == []  # an integer-valued float
    assert reference.compare_values(True, 1) == [("", True, 1)]


def test_structure_differences_are_reported() -> None:
    shipped, now = _result(), _result()
    now["rows"] = now["rows"][:1]
    del now["data"]["totals"]
    now["data"]["table"] = "| a | b |\n|---|---|\n| 1 | 2.49 |"
    where = [d.where for d in reference.compare_suite("energy", shipped, now)]
    assert where == ["rows (length)", "data.totals", "data.table line 3"]


def test_version_mismatch_names_what_differs() -> None:
    now = provenance.record(commit="")
    assert reference.version_mismatch(now, now) == {}
    older = json.loads(json.dumps(now))
    older["versions"]["mujoco"] = "4.0.1"
    older["versions"]["phri_envs"] = "0.0.1"  # the package itself: what the check tests
    older["git_commit"] = "0" * 40
    assert reference.version_mismatch(older, now) == {
        "mujoco": ("4.0.1", now["versions"]["mujoco"])}
    assert "mujoco 4.0.1 / " in reference.describe_mismatch(
        reference.version_mismatch(older, now))
    assert "records no versions" in reference.describe_mismatch(
        reference.version_mismatch(None, now))
    other_cpu = {**now, "machine": "aarch64"}
    assert "machine" in reference.version_mismatch(other_cpu, now)


def test_command_line_fails_on_a_stale_reference_only(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    ref, run = tmp_path / "ref", tmp_path / "run"
    ref.mkdir()
    run.mkdir()
    shipped = _result()
    (ref / "energy.json").write_text(json.dumps(shipped))
    stale = json.loads(json.dumps(shipped))
    stale["rows"][0]["peak_impact_force_n"] = 170.0
    (run / "energy.json").write_text(json.dumps(stale))
    assert reference.main([str(run), "--reference", str(ref)]) == 1
    printed = capsys.readouterr().out
    assert "rows[0] (seed=0, variant=free).peak_impact_force_n: shipped 164.54" in printed
    stale["provenance"]["versions"]["numpy"] = "0.1"
    (run / "energy.json").write_text(json.dumps(stale))
    assert reference.main([str(run), "--reference", str(ref)]) == 0
    assert "not comparable" in capsys.readouterr().out
    (run / "energy.json").write_text(json.dumps(shipped))
    assert reference.main([str(run), "--reference", str(ref)]) == 0
    assert "energy: reproduces the reference" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exit_info:
        reference.main([str(tmp_path / "nowhere")])
    assert exit_info.value.code == 2


def test_phri_bench_records_the_versions_and_the_commit(monkeypatch: pytest.MonkeyPatch,
                                                        tmp_path: Path) -> None:
    def run(options: SuiteOptions) -> SuiteResult:
        return SuiteResult(name="fake", rows=[{"seed": 0}], summary_md="## fake\n")

    module = types.ModuleType("baselines.suite_fake")
    module.run = run  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "baselines.suite_fake", module)
    monkeypatch.setattr(cli, "discover_suites", lambda: ["fake"])
    monkeypatch.setattr(cli, "suite_targets", lambda: {"fake": "baselines.suite_fake"})
    monkeypatch.setenv("PHRI_BENCH_BAR", "0")
    assert cli.main(["--suite", "fake", "--out", str(tmp_path), "--workers", "1"]) == 0
    made_by = json.loads((tmp_path / "fake.json").read_text())["provenance"]
    assert made_by["versions"] == provenance.versions()
    assert set(provenance.NUMERICS_DISTRIBUTIONS) <= set(made_by["versions"])
    assert made_by["machine"] and made_by["git_commit"]
    summary = (tmp_path / "summary.md").read_text()
    mujoco_version = provenance.distribution_version("mujoco")
    assert f"- versions: Python {made_by['versions']['python']}, " in summary
    assert f"mujoco {mujoco_version}" in summary


def test_the_reference_kernels_run_only_where_the_cpu_has_them() -> None:
    avx2 = "processor\t: 0\nflags\t\t: fpu sse2 avx avx2 fma\n"
    older = "processor\t: 0\nflags\t\t: fpu sse2 sse4_2 avx\n"  # Sandy Bridge: no AVX2
    assert provenance.cpu_runs_blas_coretype("Haswell", avx2)
    assert not provenance.cpu_runs_blas_coretype("Haswell", older)
    assert provenance.cpu_runs_blas_coretype("auto", older)
