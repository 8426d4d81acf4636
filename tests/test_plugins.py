"""Controllers as plug-ins of phri-bench: the protocol, the checks, the suites, the CLI, the API.

The factories here are module-level so that ``tests.test_plugins:<name>`` imports them like a
user's module. Fake suites (``_kr5_suite``, ``_lwr4_suite``: a few steps of the real envs per
controller) stand in for the real ones where the CLI's handling is tested; the docs'
example runs through the real ``detection`` and ``energy`` suites in a subprocess.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import types
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import phri_envs  # noqa: F401
from phri_envs.bench import cli, provenance, reference
from phri_envs.bench.api import run
from phri_envs.bench.controllers import (
    PAPER,
    Controller,
    ControllerError,
    parse_controller,
    probe,
    resolve_controllers,
    run_episode,
    run_jobs,
)
from phri_envs.bench.suite import SuiteOptions, SuiteResult
from phri_envs.control import paper_policy
from phri_envs.robots.registry import WrongRobotError
from phri_envs.shields import DetectorShield

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "docs" / "examples"
HERE = "tests.test_plugins"


# -- factories, as a user's module would hold them ---------------------------------------------


def hold_still(env: gym.Env) -> tuple[gym.Env, Any]:
    """Any robot: zero actions, no shield."""
    return env, lambda obs: np.zeros(env.action_space.shape, dtype=np.float32)


def kr5_supervised_still(env: gym.Env) -> tuple[gym.Env, Any]:
    """Zero actions through the KR5's supervisor (refuses other robots)."""
    shielded = DetectorShield(env)
    return shielded, lambda obs: np.zeros(6, dtype=np.float32)


def kr5_only(env: gym.Env) -> tuple[gym.Env, Any]:
    shielded = DetectorShield(env)
    return shielded, paper_policy(shielded)


kr5_only.robots = ("kr5",)  # type: ignore[attr-defined]


def raises(env: gym.Env) -> tuple[gym.Env, Any]:
    raise ZeroDivisionError("my bug")


def returns_int(env: gym.Env) -> int:
    return 3


def returns_other_env(env: gym.Env) -> tuple[gym.Env, Any]:
    other = gym.make("phri_envs/KR5Collab-v1", scenario=None)
    return other, paper_policy(other)


def returns_no_policy(env: gym.Env) -> tuple[gym.Env, Any]:
    return env, "not a policy"


class _LaterFailing:
    """A policy that raises on its third call (after phri-bench's one-step check)."""

    def __init__(self, env: gym.Env) -> None:
        self.calls, self.shape = 0, env.action_space.shape

    def __call__(self, obs: dict[str, Any]) -> np.ndarray:
        self.calls += 1
        if self.calls >= 3:
            raise RuntimeError("my policy broke at step 3")
        return np.zeros(self.shape, dtype=np.float32)


def fails_later(env: gym.Env) -> tuple[gym.Env, Any]:
    return env, _LaterFailing(env)


# -- fake suites: a few steps per controller, as a real suite runs them ------------------------


def _steps(job: tuple[Controller, int, str]) -> dict[str, Any]:
    controller, seed, env_id = job
    result = run_episode(controller, lambda: gym.make(env_id, scenario=None), seed,
                         max_steps=4)
    return {"controller": controller.name, "seed": seed, "steps": result.steps,
            "q0_rad": float(result.base.data.qpos[0])}


def _fake_run(robot: str, env_id: str, name: str) -> Any:
    def run_suite(options: SuiteOptions) -> SuiteResult:
        jobs = [(c, seed, env_id) for c in options.controllers_for(robot)
                for seed in options.seeds]
        done = run_jobs(_steps, jobs, options.workers, desc=name, suite=name)
        rows = done.ok()
        return SuiteResult(name=name, rows=rows, summary_md=f"## {name}\n",
                           data={"controllers": {c.name: {"n": sum(r["controller"] == c.name
                                                                   for r in rows)}
                                                 for c in done.ran(options.controllers)}})
    return run_suite


@pytest.fixture
def fake_suites(monkeypatch: pytest.MonkeyPatch) -> None:
    """Suites ``kr5fake`` (ROBOTS kr5) and ``lwr4fake`` (ROBOTS lwr4) replace the real ones."""
    targets = {}
    for robot, env_id in (("kr5", "phri_envs/KR5Collab-v1"), ("lwr4", "phri_envs/LWR4Energy-v1")):
        name = f"{robot}fake"
        module = types.ModuleType(f"fake_suite_{name}")
        module.run = _fake_run(robot, env_id, name)  # type: ignore[attr-defined]
        module.ROBOTS = (robot,)  # type: ignore[attr-defined]
        monkeypatch.setitem(sys.modules, module.__name__, module)
        targets[name] = module.__name__
    monkeypatch.setattr(cli, "suite_targets", lambda: dict(targets))
    monkeypatch.setattr(cli, "discover_suites", lambda: list(targets))
    monkeypatch.setattr(cli, "KNOWN_SUITES", tuple(targets))
    monkeypatch.setenv("PHRI_BENCH_BAR", "0")


# -- the protocol --------------------------------------------------------------------------------


@pytest.mark.parametrize("text, message", [
    ("mine", "neither a built-in controller (paper, learned) nor NAME=module:factory"),
    ("mine=my_module", "expected NAME=module:factory"),
    ("mine=:factory", "expected NAME=module:factory"),
    ("paper=my_module:factory", "'paper' is a built-in controller"),
    ("9lives=my_module:factory", "is not a controller name"),
])
def test_a_malformed_controller_is_refused_naming_the_argument(text: str, message: str) -> None:
    with pytest.raises(ValueError, match="--controller") as error:
        parse_controller(text)
    assert message in str(error.value)


def test_controllers_run_paper_first_and_once() -> None:
    assert resolve_controllers(None) == (PAPER,)
    listed = resolve_controllers(["b=m:f", "paper", "a=m:g"])
    assert [c.name for c in listed] == ["paper", "b", "a"]
    with pytest.raises(ValueError, match="'b' is listed twice"):
        resolve_controllers(["b=m:f", "b=m:g"])
    assert [c.name for c in resolve_controllers({"x": hold_still})] == ["paper", "x"]


@pytest.mark.parametrize("factory, message", [
    ("raises", "the factory raised ZeroDivisionError: my bug (at test_plugins.py:"),
    ("returns_int", "the factory returned int, expected (env, policy)"),
    ("returns_other_env", "not built on the one it was given"),
    ("returns_no_policy", "expected a callable policy"),
    ("no_such_factory", "cannot import 'tests.test_plugins:no_such_factory'"),
])
def test_a_factory_that_returns_the_wrong_thing_or_raises_is_named(factory: str,
                                                                  message: str) -> None:
    controller = Controller("mine", f"{HERE}:{factory}")
    env = gym.make("phri_envs/KR5Collab-v1", scenario=None)
    with pytest.raises(ControllerError) as error:
        controller.build(env)
    assert error.value.controller == "mine" and message in str(error.value)
    assert "\n" not in str(error.value)


def test_a_module_off_the_path_says_so() -> None:
    with pytest.raises(ControllerError, match="is its folder on PYTHONPATH"):
        Controller("mine", "no_such_module_here:factory").load()


def test_a_wrong_robot_is_a_refusal_naming_both_robots() -> None:
    controller = Controller("still", f"{HERE}:kr5_supervised_still")
    assert probe(controller, "kr5") == ""
    refusal = probe(controller, "lwr4")
    assert "DetectorShield" in refusal and "'kr5'" in refusal and "'lwr4'" in refusal
    env = gym.make("phri_envs/LWR4Energy-v1", scenario=None)
    with pytest.raises(WrongRobotError):
        controller.build(env)
    assert Controller("k", f"{HERE}:kr5_only").declared_robots() == ("kr5",)
    assert not Controller("k", f"{HERE}:kr5_only").applies_to("lwr4")


def test_every_controller_is_scored_as_the_detector_shield_scores_itself() -> None:
    """The suites' scoring of ``info["detection"]`` (``EpisodeDetections``) gives the paper's
    system exactly what ``DetectorShield`` reports, on a strike it detects."""
    result = run_episode(PAPER, lambda: gym.make("phri_envs/KR5Collab-v1", scenario="link_hit"),
                         0, score_detections=True)
    assert json.dumps(result.detection) == json.dumps(  # NaN mean delays compare as text
        result.info["episode_metrics"]["detection"])
    assert result.detection["body_collision"]["true_positives"] == 1
    assert result.detections and result.detections[0].name == "body_collision"
    still = run_episode(Controller("still", f"{HERE}:hold_still"),
                        lambda: gym.make("phri_envs/KR5Collab-v1", scenario="link_hit"), 0,
                        score_detections=True)
    assert still.detections == []  # no detector: the strike is a false negative
    assert still.detection["body_collision"]["false_negatives"] == 1


def test_a_plugin_that_raises_in_a_suite_loses_its_results_only() -> None:
    jobs = [(c, seed, "phri_envs/KR5Collab-v1") for c in
            (PAPER, Controller("late", f"{HERE}:fails_later"),
             Controller("still", f"{HERE}:hold_still")) for seed in (0, 1)]
    done = run_jobs(_steps, jobs, workers=1)
    assert [r["controller"] if r else None for r in done.results] == [
        "paper", "paper", None, None, "still", "still"]
    assert "RuntimeError: my policy broke at step 3" in done.failures["late"].message
    assert [c.name for c in done.ran([j[0] for j in jobs[::2]])] == ["paper", "still"]
    paper_job = [(PAPER, 0, "phri_envs/NoSuchEnv-v0")]
    with pytest.raises(gym.error.Error):  # the paper's failure is the suite's
        run_jobs(_steps, paper_job, workers=1)


# -- the command line ----------------------------------------------------------------------------


def test_bad_controllers_exit_2_with_one_line_each_and_the_others_are_written(
        fake_suites: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = cli.main(["--suite", "kr5fake", "--seeds", "0", "--workers", "1", "--out",
                     str(tmp_path), "--controller", f"good={HERE}:hold_still",
                     "--controller", f"raising={HERE}:raises",
                     "--controller", f"late={HERE}:fails_later",
                     "--controller", "gone=no_such_module_here:factory"])
    assert code == 2
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    lines = [line for line in err.splitlines() if "--controller" in line]
    assert len(lines) == 3, err
    assert any("--controller raising: the factory raised ZeroDivisionError: my bug" in line
               for line in lines)
    assert any("--controller gone: cannot import 'no_such_module_here:factory'" in line
               for line in lines)
    assert any("--controller late: suite kr5fake: RuntimeError: my policy broke at step 3"
               in line for line in lines)
    payload = json.loads((tmp_path / "kr5fake.json").read_text())
    assert [r["controller"] for r in payload["rows"]] == ["paper", "good"]
    assert payload["options"]["controllers"] == ["paper", "good", "late"]
    status = {name: c["status"] for name, c in payload["controllers"].items()}
    assert status == {"paper": "ran", "good": "ran", "raising": "failed", "late": "failed",
                      "gone": "failed"}
    summary = (tmp_path / "summary.md").read_text()
    assert "## Controllers that failed" in summary and "Traceback" in summary


def test_a_kr5_controller_is_skipped_by_the_lwr4_suite_naming_both(
        fake_suites: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = cli.main(["--seeds", "0", "--workers", "1", "--out", str(tmp_path),
                     "--controller", f"still={HERE}:kr5_supervised_still",
                     "--controller", f"declared={HERE}:kr5_only"])
    assert code == 0
    err = capsys.readouterr().err
    skipped = [line for line in err.splitlines() if line.startswith("phri-bench: lwr4fake:")
               and "skipped" in line]
    assert len(skipped) == 2, err
    assert all("KUKA LWR4" in line for line in skipped)
    assert "DetectorShield needs an env of a robot it applies to (the KUKA KR5" in err
    kr5 = json.loads((tmp_path / "kr5fake.json").read_text())
    lwr4 = json.loads((tmp_path / "lwr4fake.json").read_text())
    assert [r["controller"] for r in kr5["rows"]] == ["paper", "still", "declared"]
    assert [r["controller"] for r in lwr4["rows"]] == ["paper"]
    assert lwr4["controllers"]["declared"]["status"] == "skipped"
    assert lwr4["controllers"]["declared"]["message"] == (
        "controller 'declared' skipped: the suite runs the KUKA LWR4 (lwr4); it is for the "
        "KUKA KR5 sixx R650 with an ATI Mini45 (kr5)")
    # Alone with a suite it does not fit, it is an error.
    assert cli.main(["--suite", "lwr4fake", "--seeds", "0", "--out", str(tmp_path / "b"),
                     "--controller", f"declared={HERE}:kr5_only"]) == 2
    assert "--controller declared: applies to none of the selected suites (lwr4fake" in \
        capsys.readouterr().err


def test_the_same_seeds_and_an_unchanged_paper_column(fake_suites: None, tmp_path: Path
                                                      ) -> None:
    alone = run(suites=["kr5fake"], seeds="0-1", workers=1, out=tmp_path / "alone")
    both = run(suites=["kr5fake"], seeds="0-1", workers=2,
               controllers=[f"still={HERE}:hold_still"], out=tmp_path / "both")
    assert alone.exit_status == both.exit_status == 0
    assert [r["seed"] for r in both.rows("kr5fake", "still")] == [0, 1]
    assert both.rows("kr5fake", "paper") == alone.rows("kr5fake")
    assert both.rows("kr5fake", "still")[0]["q0_rad"] != both.rows("kr5fake", "paper")[0][
        "q0_rad"]  # the paper policy moves, the still one does not


# -- the Python API ------------------------------------------------------------------------------


def test_the_api_returns_the_results_as_data(fake_suites: None) -> None:
    bench = run(suites="kr5fake", controllers={"still": hold_still}, seeds=[3], workers=1)
    assert bench.out is None and bench.summary is None and bench.figures_dir.is_dir()
    assert [c.name for c in bench.controllers] == ["paper", "still"]
    assert [r["controller"] for r in bench.rows("kr5fake")] == ["paper", "still"]
    assert bench["kr5fake"].data["controllers"] == {"paper": {"n": 1}, "still": {"n": 1}}
    with pytest.raises(KeyError, match="lwr4fake"):
        bench["lwr4fake"]
    for kwargs, name in (({"suites": ["nope"]}, "suites"), ({"workers": 0}, "workers"),
                         ({"seeds": "3-1"}, "seeds"), ({"controllers": ["x"]}, "controllers"),
                         ({"controllers": {"y": lambda env: (env, None)}, "workers": 2},
                          "controllers")):
        with pytest.raises(ValueError, match=f"^{name}: "):
            run(**kwargs)


# -- the reference check -------------------------------------------------------------------------


def test_a_paper_run_compares_with_a_reference_made_before_controllers() -> None:
    made_by = provenance.record(commit="abc")
    old = {"name": "x", "rows": [{"seed": 0, "v": 1.5}], "data": {"totals": {"tp": 3},
                                                                  "seeds": [0]},
           "summary_md": "## x", "options": {"quick": True, "seeds": [0], "workers": 2},
           "provenance": made_by}
    new = {"name": "x", "rows": [{"controller": "paper", "seed": 0, "v": 1.5}],
           "data": {"seeds": [0], "controllers": {"paper": {"totals": {"tp": 3}}}},
           "summary_md": "## x", "controllers": {"paper": {"status": "ran"}},
           "options": {"quick": True, "seeds": [0], "workers": 1, "controllers": ["paper"]},
           "provenance": made_by}
    assert reference.compare_suite("x", old, new) == []
    assert reference.not_comparable(old, new) == ""
    new["data"]["controllers"]["paper"]["totals"]["tp"] = 4
    assert [d.where for d in reference.compare_suite("x", old, new)] == ["data.totals.tp"]
    more = {**new, "options": {**new["options"], "controllers": ["paper", "mine"]}}
    assert "other controllers" in reference.not_comparable(old, more)
    assert reference.compare_suite("x", new, new) == []


# -- the docs' example, through the real suites ---------------------------------------------------


def test_the_docs_example_runs_beside_paper_on_the_same_seeds(tmp_path: Path) -> None:
    """``docs/examples/my_controllers.py`` on ``PYTHONPATH``: each controller appears in the
    suite of its robot beside ``paper``, on the same scenarios and seeds, and ``paper``'s
    figures are those of a run of ``paper`` alone."""
    env = {**os.environ, "PHRI_BENCH_BAR": "0", "PYTHONPATH": str(EXAMPLES),
           "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    base = [sys.executable, "-m", "phri_envs.bench.cli", "--suite", "detection", "--suite",
            "energy", "--seeds", "3", "--workers", "2"]
    plugins = ["--controller", "force_stop=my_controllers:force_stop",
               "--controller", "slow_near=my_controllers:slow_near"]
    for name, extra in (("alone", []), ("both", plugins)):
        done = subprocess.run([*base, "--out", str(tmp_path / name), *extra],
                              capture_output=True, text=True, timeout=900, env=env)
        assert done.returncode == 0, done.stderr[-3000:]
    both = {s: json.loads((tmp_path / "both" / f"{s}.json").read_text())
            for s in ("detection", "energy")}
    alone = {s: json.loads((tmp_path / "alone" / f"{s}.json").read_text())
             for s in ("detection", "energy")}
    for suite, mine in (("detection", "force_stop"), ("energy", "slow_near")):
        rows = both[suite]["rows"]
        assert list(dict.fromkeys(r["controller"] for r in rows)) == ["paper", mine]
        seeds = {c: sorted({r["seed"] for r in rows if r["controller"] == c})
                 for c in ("paper", mine)}
        assert seeds["paper"] == seeds[mine] == [3]
        paper_rows = [r for r in rows if r["controller"] == "paper"]
        assert paper_rows == alone[suite]["rows"]
        assert both[suite]["data"]["controllers"]["paper"] == \
            alone[suite]["data"]["controllers"]["paper"]
        assert f"| {mine} |" in both[suite]["summary_md"]
        assert both[suite]["controllers"][("slow_near" if suite == "detection"
                                           else "force_stop")]["status"] == "skipped"
    scenario_events = {r["controller"]: r["n_scenario_events"] for r in both["detection"]["rows"]}
    assert scenario_events["paper"] == scenario_events["force_stop"]  # the same scenario
    approaches = {(r["controller"], r["variant"]): (r["kind"], r["target"], r["human"])
                  for r in both["energy"]["rows"]}
    assert len(set(approaches.values())) == 1  # the same approach for free, paper, slow_near
    # Seed 3 strikes the tool (and link 4): the example's force stop detects the tool strike,
    # scored like the paper's; the link strike, which the F/T sensor hardly feels, it misses.
    stop = {r["contact_class"]: r for r in both["detection"]["rows"]
            if r["controller"] == "force_stop"}
    assert stop["ee_collision"]["true_positives"] == 1
    assert stop["body_collision"]["true_positives"] == 0
    assert stop["body_collision"]["false_negatives"] >= 1


def test_energy_links_puts_a_plugin_beside_the_papers_variants(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """main's ``energy_links`` suite (one segment here): the plug-in plays the same case as a
    column of its own, and the paper's variants are those of a run without it."""
    from baselines import suite_energy_links as links
    from phri_envs.bench.controllers import check_controllers

    monkeypatch.syspath_prepend(str(EXAMPLES))
    monkeypatch.setattr(links, "QUICK_SEGMENTS", ("tool",))
    slow = check_controllers(resolve_controllers(["slow_near=my_controllers:slow_near"]),
                             ["lwr4"]).controllers
    alone = links.run(SuiteOptions(quick=True, seeds=(0,), workers=1, out_dir=tmp_path))
    both = links.run(SuiteOptions(quick=True, seeds=(0,), workers=1, out_dir=tmp_path,
                                  controllers=slow))
    paper = [r for r in both.rows if r["controller"] == "paper"]
    assert paper == alone.rows and [r["variant"] for r in paper] == ["end_effector", "segments"]
    mine = [r for r in both.rows if r["controller"] == "slow_near"]
    assert [(r["kind"], r["segment"], r["variant"]) for r in mine] == [
        ("block", "tool", "slow_near")]
    assert both.data["controllers"]["paper"] == alone.data["controllers"]["paper"]
    assert "slow_near: dissipated J" in both.summary_md.splitlines()[4]
    assert "slow_near" not in alone.summary_md
    # Capping the speed by the distance is not the energy constraint: the tool hits the hand.
    assert mine[0]["peak_dissipated_energy_j"] > 10 * max(
        r["peak_dissipated_energy_j"] for r in paper)


def test_a_builtin_by_name_is_one_line_and_fails_as_a_plugin(
        fake_suites: None, monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    """What ``learned`` will be: one entry of ``BUILTIN_CONTROLLERS``, run by its name; its
    failure is its own (exit 2, paper's results written), not the suite's."""
    from phri_envs.bench import controllers

    monkeypatch.setitem(controllers.BUILTIN_CONTROLLERS, "mine",
                        Controller("mine", f"{HERE}:kr5_only", robots=("kr5",)))
    monkeypatch.setitem(controllers.BUILTIN_CONTROLLERS, "broken",
                        Controller("broken", f"{HERE}:fails_later", robots=("kr5",)))
    assert cli.main(["--seeds", "0", "--workers", "1", "--out", str(tmp_path),
                     "--controller", "mine", "--controller", "broken"]) == 2
    err = capsys.readouterr().err
    assert "--controller broken: suite kr5fake: RuntimeError: my policy broke" in err
    kr5 = json.loads((tmp_path / "kr5fake.json").read_text())
    assert [r["controller"] for r in kr5["rows"]] == ["paper", "mine"]
    lwr4 = json.loads((tmp_path / "lwr4fake.json").read_text())
    assert lwr4["controllers"]["mine"]["status"] == "skipped"
    with pytest.raises(ValueError, match="'mine' is a built-in controller"):
        parse_controller("mine=some_module:factory")
