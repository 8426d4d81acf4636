"""Ray as a backend: the same results as the local pool and as one process, on a local
2-CPU Ray instance this module starts once (loopback only, no dashboard) and stops at its end.
"""

from __future__ import annotations

import json
import os
import socket
import sys
import types
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from phri_envs.bench.ray_backend import LOOPBACK_ENV

os.environ.setdefault(LOOPBACK_ENV, "0")  # loopback only: before Ray is first imported
pytest.importorskip("ray")
pytest.importorskip("optuna")

from phri_envs.bench import cli as bench_cli
from phri_envs.bench.parallel import InlineExecutor, executor, parallel_map, use_backend
from phri_envs.bench.ray_backend import BackendUnavailableError, connect
from phri_envs.bench.suite import SuiteOptions, SuiteResult
from phri_envs.redteam import cli as redteam_cli
from phri_envs.redteam.objective import Target, TrialTask, run_trial
from phri_envs.redteam.search import search
from phri_envs.redteam.space import SearchSpace
from tests.test_redteam import FOUND_KR5, FOUND_SEED

TARGET = Target("kr5", "missed_detection", episode_duration_s=1.2)


@pytest.fixture(scope="module")
def ray_instance() -> Iterator[Any]:
    """One local Ray instance of 2 CPUs for the module."""
    with connect(None, workers=2) as cluster:
        yield cluster


def _tasks() -> list[TrialTask]:
    return [TrialTask(k, TARGET.to_dict(), FOUND_KR5, (FOUND_SEED + k,)) for k in range(3)]


def _same(outcome: Any) -> tuple[Any, ...]:
    """What must not depend on where a trial ran (not its CPU time or worker)."""
    return (outcome.number, outcome.score, outcome.error,
            [(e.seed, e.score, e.totals, e.events, e.env_steps) for e in outcome.episodes])


def test_the_local_instance_has_2_cpus_on_the_loopback(ray_instance: Any) -> None:
    import ray

    assert ray_instance.started_local and ray_instance.cpus == 2.0
    assert ray.util.get_node_ip_address() == "127.0.0.1"
    assert all(node["NodeManagerAddress"] == "127.0.0.1" for node in ray.nodes())


def test_parallel_map_on_ray_gives_the_local_pools_results(ray_instance: Any) -> None:
    local = parallel_map(run_trial, _tasks(), 2)
    with use_backend("ray", workers=2) as cluster:
        assert cluster is not None and cluster.cpus == 2.0
        on_ray = parallel_map(run_trial, _tasks(), 2)
    assert [_same(o) for o in on_ray] == [_same(o) for o in local]
    assert len({o.worker for o in on_ray}) >= 1 and all(o.worker for o in on_ray)


def _fake_suite(options: SuiteOptions) -> SuiteResult:
    outcomes = parallel_map(run_trial, _tasks(), options.workers, desc="fake")
    rows = [{"trial": o.number, "score": o.score, "env_steps": o.env_steps} for o in outcomes]
    return SuiteResult(name="fake", rows=rows, summary_md="## fake\n", data={})


def test_phri_bench_backend_ray_gives_the_local_results(
        ray_instance: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    module = types.ModuleType("baselines.suite_fake")
    module.run = _fake_suite  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "baselines.suite_fake", module)
    monkeypatch.setattr(bench_cli, "discover_suites", lambda: ["fake"])
    monkeypatch.setattr(bench_cli, "suite_targets", lambda: {"fake": "baselines.suite_fake"})
    monkeypatch.setattr(bench_cli, "KNOWN_SUITES", ("fake",))
    monkeypatch.setenv("PHRI_BENCH_BAR", "0")
    rows = {}
    for backend in ("local", "ray"):
        out = tmp_path / backend
        code = bench_cli.main(["--suite", "fake", "--workers", "2", "--backend", backend,
                               "--out", str(out)])
        assert code == 0
        rows[backend] = json.loads((out / "fake.json").read_text())["rows"]
    assert rows["ray"] == rows["local"] and len(rows["ray"]) == 3
    assert import_ray_is_still_up()


def import_ray_is_still_up() -> bool:
    """An instance the caller started is not stopped by a backend block that found it."""
    import ray

    return bool(ray.is_initialized())


def test_batched_search_on_ray_repeats_the_one_process_run(ray_instance: Any) -> None:
    space = SearchSpace.for_target(TARGET)
    with use_backend("ray", workers=2), executor(2) as pool:
        on_ray = search(TARGET, space, "tpe", 4, seed=3, pool=pool, workers=2, batch_size=2)
    inline = search(TARGET, space, "tpe", 4, seed=3, pool=InlineExecutor(), workers=1,
                    batch_size=2)
    assert ([(t.params, t.scenario, t.seeds, t.score) for t in on_ray.trials]
            == [(t.params, t.scenario, t.seeds, t.score) for t in inline.trials])
    timing = on_ray.timing()
    assert timing["trials"] == 4 and timing["overhead_s_per_trial"] > 0


def test_random_search_on_two_ray_workers_repeats_the_one_worker_run(ray_instance: Any) -> None:
    space = SearchSpace.for_target(TARGET)
    with use_backend("ray", workers=2), executor(2) as pool:
        on_ray = search(TARGET, space, "random", 3, seed=4, pool=pool, workers=2)
    inline = search(TARGET, space, "random", 3, seed=4, pool=InlineExecutor(), workers=1)
    assert [(t.params, t.score) for t in on_ray.trials] == [(t.params, t.score)
                                                            for t in inline.trials]


def test_phri_redteam_runs_on_ray(ray_instance: Any, tmp_path: Path) -> None:
    code = redteam_cli.main(["--budget", "2", "--workers", "2", "--sampler", "random",
                             "--episode-duration-s", "1.2", "--rescore-seeds", "0", "--no-gif",
                             "--no-progress", "--out", str(tmp_path)])
    assert code == 0
    data = json.loads((tmp_path / "results.json").read_text())
    assert data["backend"] == "ray" and len(data["trials"]) == 2
    assert all(t["worker"] and t["error"] == "" for t in data["trials"])
    assert data["timing"]["cluster_cpus"] == 2.0


def test_an_unreachable_address_is_named() -> None:
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    for address in (f"127.0.0.1:{port}", f"ray://127.0.0.1:{port}", "nowhere"):
        with pytest.raises(BackendUnavailableError, match="address"):
            connect(address, workers=1)
