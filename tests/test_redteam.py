"""phri-redteam: scenario round trips, the search space, replays of findings, the search's
reproducibility, the command line's bad input.

Ray-backed runs are in ``tests/test_ray_backend.py`` (one local Ray instance per module).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import phri_envs  # noqa: F401
from phri_envs.bench.parallel import InlineExecutor
from phri_envs.control import paper_policy
from phri_envs.humans import SCENARIOS, Approach, Block, Hit, Idle, Retreat, Scenario, SoftPush
from phri_envs.humans.behaviours import BEHAVIOUR_TYPES
from phri_envs.humans.scenario import behaviour_from_dict
from phri_envs.metrics.adversary_scoring import AdversaryScorer
from phri_envs.redteam import cli
from phri_envs.redteam.objective import Target, run_trial, score_episode
from phri_envs.redteam.search import search
from phri_envs.redteam.space import FLOAT_PARAMS, KINDS, REACH_S, SearchSpace
from phri_envs.shields import DetectorShield

optuna = pytest.importorskip("optuna")

#: A missed detection phri-redteam found (KR5, TPE, trial 18 of the seed-0 run): the right
#: hand of person 0 held still across link 3's path; the first touch is flagged and stops
#: the robot, then the resumed arm runs into the hand again, softly, and nobody notices.
FOUND_KR5 = {
    "name": "redteam-tpe-18", "duration_s": 11.595576079914911, "robot": "kr5",
    "events": [
        {"type": "Block", "t_start_s": 0.0, "duration_s": 3.343898008561786,
         "point_m": [0.16519243506881132, 0.09890970965646426, 0.4802163917731763],
         "max_force_n": 9.72309536881739, "human": 0, "hand": "right", "walk_s": 1.5,
         "reach_s": 0.8, "return_to_rest": False},
    ],
}
FOUND_SEED = 1202413557
#: The first 4.6 s hold the missed touches at 3.7-4.3 s.
FOUND_DURATION_S = 4.6


# -- Scenario.to_dict / from_dict ----------------------------------------------------------------


def _one_of_each() -> Scenario:
    events = (
        SoftPush(0.5, duration_s=2.0, force_n=12.5, direction=(-0.9, 0.3, 0.1), human=0,
                 ramp_s=0.4, return_to_rest=False),
        Hit(9.0, target="link4", speed_m_s=1.3, direction=(0.3, -1.0, 0.2), hold_s=1.5,
            hold_force_n=20.0, human=1, hand="left"),
        Approach(20.0, speed_m_s=1.1, stop_distance_m=0.3),
        Idle(21.0, duration_s=1.0, human=0),
        Retreat(23.0, speed_m_s=0.8),
        Block(30.0, duration_s=2.0, point_m=(0.5, 0.1, 0.4), max_force_n=50.0, walk_s=1.0),
        Hit(30.0, target="tool", speed_m_s=0.7, human=1),  # direction None
    )
    return Scenario(events=events, duration_s=45.0, name="every type", robot="kr5")


def test_every_behaviour_type_round_trips_exactly_through_json(tmp_path: Path) -> None:
    scenario = _one_of_each()
    assert {type(e) for e in scenario.events} == set(BEHAVIOUR_TYPES)
    data = scenario.to_dict()
    assert [e["type"] for e in data["events"]] == [type(e).__name__ for e in scenario.events]
    assert Scenario.from_dict(data) == scenario
    assert Scenario.from_json(scenario.to_json()) == scenario
    path = scenario.save_json(tmp_path / "s.json")
    assert Scenario.load_json(path) == scenario
    # Plain JSON types only.
    assert json.loads(json.dumps(data)) == data


def test_named_and_random_scenarios_round_trip_bit_for_bit() -> None:
    for robot in ("kr5", "lwr4"):
        for name, factory in SCENARIOS.items():
            for seed in range(5 if name == "random" else 1):
                scenario = factory(robot, np.random.default_rng(seed))
                back = Scenario.from_json(scenario.to_json())
                assert back == scenario, (robot, name, seed)
                for a, b in zip(back.events, scenario.events, strict=True):
                    for f in dataclasses.fields(a):  # the same floats, not just equal ones
                        assert repr(getattr(a, f.name)) == repr(getattr(b, f.name))


@pytest.mark.parametrize("data, message", [
    ({"type": "Jump", "t_start_s": 1.0}, "unknown behaviour type 'Jump'"),
    ({"t_start_s": 1.0}, "unknown behaviour type None"),
    ({"type": "Hit", "t_start_s": 1.0, "target": "tool", "speed_m_s": 1.0, "colour": 1},
     r"unknown field\(s\) \['colour'\]"),
    ({"type": "Hit", "t_start_s": 1.0, "target": "tool"}, r"missing field\(s\) \['speed_m_s'\]"),
    ({"type": "Hit", "t_start_s": 1.0, "target": "tool", "speed_m_s": 9.0}, "speed_m_s"),
])
def test_a_bad_behaviour_dict_is_a_value_error_naming_it(data: dict[str, Any],
                                                         message: str) -> None:
    with pytest.raises(ValueError, match=message):
        behaviour_from_dict(data)


def test_a_bad_scenario_dict_is_a_value_error_naming_the_key() -> None:
    good = _one_of_each().to_dict()
    with pytest.raises(ValueError, match=r"unknown field\(s\) \['seed'\]"):
        Scenario.from_dict({**good, "seed": 3})
    with pytest.raises(ValueError, match=r"missing field\(s\) \['duration_s'\]"):
        Scenario.from_dict({"events": []})
    with pytest.raises(ValueError, match=r"events\[1\]"):
        Scenario.from_dict({**good, "events": [good["events"][0], {"type": "Nope"}]})
    with pytest.raises(ValueError, match="not valid JSON"):
        Scenario.from_json("{")


# -- the space -----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def kr5_space() -> SearchSpace:
    return SearchSpace.for_target(Target("kr5", episode_duration_s=FOUND_DURATION_S))


def test_the_sweep_follows_the_kr5_task_cycle(kr5_space: SearchSpace) -> None:
    sweep = kr5_space.sweep
    # The task: a 0.2 m x 0.15 m rectangle, quintic moves at 0.25 m/s, 0.25 s dwells.
    assert sweep.period_s == pytest.approx(2 * (1.875 * 0.2 / 0.25 + 1.875 * 0.15 / 0.25)
                                           + 4 * 0.25)
    tool = sweep.aim_m[:, sweep.targets.index("tool")]
    # Nobody in reach: the tool handle moves along +y (first side) at up to ~0.25 m/s.
    speed = np.linalg.norm(np.diff(tool, axis=0), axis=1) / sweep.dt_s
    assert 0.2 < speed.max() < 0.3
    assert sweep.aim_at("tool", 0.0) == pytest.approx(tool[0])
    assert sweep.cycles(sweep.time_s(0.7)) == pytest.approx(0.7)


def _point(space: SearchSpace, kind: str, **overrides: Any) -> dict[str, Any]:
    point = space.sample(np.random.default_rng(3))
    point.update({"n_events": 1, "e0_kind": kind, "e0_human": 0, "e0_target": "link3",
                  "e0_time_cycles": space.sweep.cycles(3.5)})
    point.update({f"e0_{k}": v for k, v in overrides.items()})
    return point


def test_each_kind_becomes_its_behaviour_at_the_chosen_time(kr5_space: SearchSpace) -> None:
    sweep = kr5_space.sweep
    hit = kr5_space.scenario(_point(kr5_space, "hit", speed_m_s=1.2)).events[0]
    assert isinstance(hit, Hit) and hit.hold_s == 0 and hit.target == "link3"
    assert hit.nominal_contact_s == pytest.approx(3.5)
    assert hit.speed_m_s == 1.2
    clamp = kr5_space.scenario(_point(kr5_space, "clamp", hold_s=2.0, force_n=30.0)).events[0]
    assert isinstance(clamp, Hit) and (clamp.hold_s, clamp.hold_force_n) == (2.0, 30.0)
    push = kr5_space.scenario(_point(kr5_space, "soft_push", hold_s=0.6)).events[0]
    assert isinstance(push, SoftPush) and push.nominal_contact_s == pytest.approx(3.5)
    assert push.ramp_s == pytest.approx(0.3)  # half the push
    block = kr5_space.scenario(_point(kr5_space, "block", lead_s=0.4, hold_s=1.0,
                                      offset_x_m=0.05, offset_y_m=0.0,
                                      offset_z_m=-0.1)).events[0]
    assert isinstance(block, Block)
    # In place 0.4 s before link 3 passes the point, held through 1 s after.
    assert block.nominal_contact_s == pytest.approx(3.1)
    assert block.duration_s == pytest.approx(1.4)
    assert block.point_m == pytest.approx(sweep.aim_at("link3", 3.5) + np.array([0.05, 0.0, -0.1]))
    walk = kr5_space.scenario(_point(kr5_space, "approach", stop_m=0.2)).events[0]
    assert isinstance(walk, Approach) and walk.t_start_s == pytest.approx(3.5)
    assert walk.stop_distance_m == 0.2


def test_directions_turn_about_the_line_from_rest_to_the_target(kr5_space: SearchSpace) -> None:
    sweep = kr5_space.sweep
    aim = sweep.aim_at("link4", 3.5)
    rest = np.array(sweep.human_rest_xy_m[1])
    straight = kr5_space.scenario(_point(kr5_space, "hit", target="link4",
                                         yaw_deg=0.0, tilt_deg=0.0) | {"e0_human": 1})
    d = np.array(straight.events[0].direction)
    toward = (aim[:2] - rest) / np.linalg.norm(aim[:2] - rest)
    assert d[:2] == pytest.approx(toward) and d[2] == pytest.approx(0.0)
    tilted = kr5_space.scenario(_point(kr5_space, "hit", target="link4", yaw_deg=30.0,
                                       tilt_deg=-20.0) | {"e0_human": 1})
    d2 = np.array(tilted.events[0].direction)
    assert math.degrees(math.asin(d2[2])) == pytest.approx(-20.0)
    cos_yaw = float(np.dot(d2[:2], toward) / np.linalg.norm(d2[:2]))
    assert math.degrees(math.acos(cos_yaw)) == pytest.approx(30.0)


def test_one_persons_events_run_one_after_the_other(kr5_space: SearchSpace) -> None:
    point = _point(kr5_space, "clamp", hold_s=1.0)
    point.update({"n_events": 2, "e1_kind": "hit", "e1_human": 0, "e1_target": "tool",
                  "e1_time_cycles": point["e0_time_cycles"], "e1_speed_m_s": 1.0,
                  "e1_yaw_deg": 0.0, "e1_tilt_deg": 0.0})
    events = kr5_space.scenario(point).events
    # The second, asked for at the same time, waits for the first's nominal end; there is
    # no room for it within this 4.6 s episode: dropped.
    assert len(events) == 1
    long_space = SearchSpace.for_target(Target("kr5", episode_duration_s=20.0))
    point["e0_time_cycles"] = point["e1_time_cycles"] = long_space.sweep.cycles(3.5)
    first, second = long_space.scenario(point).events
    assert second.t_start_s == pytest.approx(first.nominal_end_s)
    point["e1_human"] = 1  # another person may act at the same time
    assert len(long_space.scenario(point).events) == 2


def test_conditional_and_flat_suggestions(kr5_space: SearchSpace) -> None:
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0))
    for _ in range(20):
        trial = study.ask()
        params = kr5_space.suggest(trial, conditional=True)
        kinds = [params[f"e{k}_kind"] for k in range(params["n_events"])]
        for k, kind in enumerate(kinds):
            used = {n for n, (_, _, ks) in FLOAT_PARAMS.items() if kind in ks}
            asked = {n for n in FLOAT_PARAMS if f"e{k}_{n}" in params}
            assert asked == used
        assert ("e1_kind" in params) == (params["n_events"] == 2)
        scenario = kr5_space.scenario(params)
        assert 1 <= len(scenario.events) <= 2
        study.tell(trial, 0.0)
    flat = kr5_space.suggest(study.ask(), conditional=False)
    assert set(flat) == set(kr5_space.distributions())
    lo, hi = kr5_space.time_range_cycles
    assert kr5_space.walk_s == pytest.approx(1.5)  # the KR5 scene's people stand 1.5 m off
    assert kr5_space.sweep.time_s(lo) == pytest.approx(kr5_space.walk_s + REACH_S + 0.2)
    assert kr5_space.sweep.time_s(hi) == pytest.approx(FOUND_DURATION_S - 0.3)
    assert set(kr5_space.distributions()["e0_kind"].choices) == set(KINDS)


# -- scoring and replay --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def found_episode() -> Any:
    target = Target("kr5", "missed_detection", episode_duration_s=FOUND_DURATION_S)
    return target, score_episode(target, Scenario.from_dict(FOUND_KR5), FOUND_SEED)


def test_a_finding_scores_missed_detections_and_nothing_on_a_stopped_robot(
        found_episode: Any) -> None:
    _, result = found_episode
    assert result.env_steps == round(FOUND_DURATION_S / 0.012)
    missed = [e for e in result.events if e["score_missed_detection"] > 0]
    assert len(missed) >= 2 and result.score >= 2.0
    for e in missed:  # the robot ran into the hand, unflagged
        assert not e["flagged"] and not e["robot_stopped"] and e["intent"] == "accidental"
        assert e["energy_before_j"] > 0 and e["robot_body"] == "link3"
        assert e["score_missed_detection"] == pytest.approx(min(1.0, e["energy_before_j"] / 0.01))
    flagged = [e for e in result.events if e["flagged"]]
    assert flagged, "the first touch is detected and stops the robot"
    for e in result.events:  # a contact on a robot held stopped scores nothing
        if e["robot_stopped"]:
            assert e["score_missed_detection"] == 0.0
    assert result.score == pytest.approx(sum(e["score_missed_detection"] for e in result.events))


def test_a_finding_replays_with_gym_make_and_the_same_seed(found_episode: Any) -> None:
    target, result = found_episode
    env = DetectorShield(gym.make("phri_envs/KR5Collab-v1",
                                  scenario=Scenario.from_dict(json.loads(json.dumps(FOUND_KR5)))))
    policy = paper_policy(env)
    scorer = AdversaryScorer(env.unwrapped.metrics, humans=None)
    obs, _ = env.reset(seed=FOUND_SEED)
    scorer.reset()
    for step in range(result.env_steps):
        t_start = float(env.unwrapped.data.time)
        obs, _, terminated, truncated, info = env.step(policy(obs))
        last = terminated or truncated or step == result.env_steps - 1
        scorer.step(info, t_start, last=last)
    env.close()
    assert scorer.totals["missed_detection"] == result.score  # bit for bit
    assert scorer.totals == result.totals
    # And the trial path (dicts in, the worker's rebuild) gives the same.
    from phri_envs.redteam.objective import TrialTask

    outcome = run_trial(TrialTask(7, target.to_dict(), FOUND_KR5, (FOUND_SEED,)))
    assert outcome.score == result.score and outcome.error == ""


def test_a_broken_trial_comes_back_as_an_error() -> None:
    from phri_envs.redteam.objective import TrialTask

    outcome = run_trial(TrialTask(0, Target("kr5").to_dict(), {"events": [{"type": "X"}],
                                                               "duration_s": 1.0}, (0,)))
    assert math.isnan(outcome.score) and "unknown behaviour type 'X'" in outcome.error


def test_a_refused_trial_scores_zero_and_says_why() -> None:
    """A scenario feasibility refuses (an 80 N soft push: a palm presses a handle with at
    most 50 N) runs nothing: score 0, refused, the refusal's text; not NaN, so a search
    compares and ranks it."""
    from phri_envs.humans.feasibility import PALM_PRESS_FORCE_MAX_N
    from phri_envs.redteam.objective import TrialTask

    push = SoftPush(0.0, duration_s=2.0, force_n=80.0, direction=(-1.0, 0.0, 0.0))
    scenario = Scenario(events=[push], duration_s=push.nominal_end_s, name="refused", robot="kr5")
    outcome = run_trial(TrialTask(0, Target("kr5").to_dict(), scenario.to_dict(), (0,)))
    assert outcome.refused and outcome.score == 0.0 and outcome.episodes == []
    assert outcome.error.startswith("refused: force_n:"), outcome.error
    # The space asks for nothing above the palm's limit.
    assert FLOAT_PARAMS["force_n"][1] == PALM_PRESS_FORCE_MAX_N


# -- the search ----------------------------------------------------------------------------------


@pytest.mark.parametrize("sampler", ["tpe", "cmaes", "random"])
def test_same_seed_same_trials_and_scores_with_one_worker(sampler: str) -> None:
    target = Target("kr5", episode_duration_s=1.5)
    space = SearchSpace.for_target(target)
    runs = [search(target, space, sampler, 3, seed=5, pool=InlineExecutor(), workers=1)
            for _ in range(2)]
    a, b = ([(t.params, t.scenario, t.seeds, t.score) for t in r.trials] for r in runs)
    assert a == b
    assert [t.number for t in runs[0].trials] == [0, 1, 2]
    other = search(target, space, sampler, 1, seed=6, pool=InlineExecutor(), workers=1)
    assert other.trials[0].params != runs[0].trials[0].params
    if sampler == "cmaes":  # the flat space: every parameter in every trial
        assert set(runs[0].trials[0].params) == set(space.distributions())


def test_search_rejects_bad_arguments() -> None:
    target = Target("kr5", episode_duration_s=1.0)
    space = SearchSpace.for_target(target)
    for kwargs, name in (({"budget": 0}, "budget"), ({"sampler": "grid"}, "sampler"),
                         ({"workers": 0}, "workers"), ({"batch_size": -1}, "batch_size")):
        args = {"sampler": "random", "budget": 1, "workers": 1} | kwargs
        with pytest.raises(ValueError, match=name):
            search(target, space, args.pop("sampler"), seed=0, pool=InlineExecutor(), **args)
    lwr4 = Target("lwr4", episode_duration_s=1.0)
    with pytest.raises(ValueError, match="space"):
        search(lwr4, space, "random", 1, 0, InlineExecutor(), 1)


# -- the command line ----------------------------------------------------------------------------


@pytest.mark.parametrize("argv, name", [
    (["--objective", "chaos"], "--objective"),
    (["--robot", "ur5"], "--robot"),
    (["--controller", "magic"], "--controller"),
    (["--sampler", "grid"], "--sampler"),
    (["--budget", "0"], "--budget"),
    (["--workers", "0"], "--workers"),
    (["--robot", "lwr4", "--objective", "missed_detection"], "--objective"),
    (["--backend", "spark"], "--backend"),
    (["--address", "127.0.0.1:9", "--budget", "1"], "--address"),
    (["--address", "ray://127.0.0.1:9", "--budget", "1"], "--address"),
    (["--address", "not-an-address", "--budget", "1"], "--address"),
    (["--runtime-env", "{bad"], "--runtime-env"),
])
def test_bad_input_exits_2_with_one_line_naming_the_argument(
        argv: list[str], name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        cli.main([*argv, "--out", str(tmp_path), "--no-progress"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("phri-redteam: error: " + name), err
    assert "Traceback" not in err[0]


def test_the_command_writes_results_table_and_replayable_findings(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    code = cli.main(["--backend", "local", "--workers", "1", "--budget", "2", "--sampler",
                     "random", "--episode-duration-s", "1.2", "--rescore-seeds", "1",
                     "--top", "2", "--no-gif", "--no-progress", "--out", str(out)])
    assert code == 0
    data = json.loads((out / "results.json").read_text())
    assert data["backend"] == "local" and data["objective"] == "missed_detection"
    assert len(data["trials"]) == 2 and data["top"] and set(data["rescored"]) == {
        str(n) for n in data["top"]}
    for trial in data["trials"]:
        assert isinstance(trial["score"], float) and isinstance(trial["seed"], int)
        scenario = Scenario.from_dict(trial["scenario"])
        again = score_episode(Target.from_dict({k: data[k] for k in (
            "robot", "objective", "controller", "episode_duration_s", "distance_sensing")}),
            scenario, trial["seed"])
        assert again.score == trial["score"]
    assert (out / "top.md").read_text().count("\n| ") >= 3
    assert Scenario.load_json(out / "top_1.json") == Scenario.from_dict(
        next(t for t in data["trials"] if t["number"] == data["top"][0])["scenario"])
    assert len((out / "trials.jsonl").read_text().splitlines()) == 2
    assert "phri-redteam: 2 trials" in capsys.readouterr().out


# -- the comparison ------------------------------------------------------------------------------


def test_curves_count_best_and_top_k_at_equal_env_steps() -> None:
    from phri_envs.redteam.compare import Method

    m = Method("m", (0.0, 2.0, 0.0, 1.0, 3.0), (10, 10, 10, 10, 10))
    c = m.curve(k=2)
    assert list(c["env_steps"]) == [10, 20, 30, 40, 50]
    assert list(c["best"]) == [0.0, 2.0, 2.0, 2.0, 3.0]
    assert list(c["top"]) == [0.0, 1.0, 1.0, 1.5, 2.5]
    s = m.summary(k=2)
    assert (s["episodes"], s["env_steps"], s["best"], s["top"], s["scoring"]) == (5, 50, 3.0,
                                                                                  2.5, 3)
    assert s["mean"] == pytest.approx(1.2)
    assert m.first_above(1.2, k=2) == {"best": 2, "top": 4}
    assert m.first_above(5.0, k=2) == {"best": None, "top": None}
    # Fewer than k: the missing ones count 0 (the running mean never falls).
    assert Method("one", (3.0,), (5,)).summary(k=10)["top"] == pytest.approx(0.3)
    with pytest.raises(ValueError, match="env_steps"):
        Method("bad", (1.0,), ())


def test_phri_bench_backend_ray_with_an_unreachable_address_exits_2(
        capsys: pytest.CaptureFixture[str]) -> None:
    from phri_envs.bench import cli as bench_cli

    for argv, message in ((["--backend", "ray", "--address", "127.0.0.1:9"], "--address: cannot"),
                          (["--address", "auto"], "--address: only with --backend ray")):
        with pytest.raises(SystemExit) as exit_info:
            bench_cli.main([*argv, "--suite", "paper"])
        assert exit_info.value.code == 2
        assert message in capsys.readouterr().err
