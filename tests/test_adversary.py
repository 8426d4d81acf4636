"""The adversary envs: checkers, objectives' scoring rules, scripted hits, training, checkpoints."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import phri_envs  # noqa: F401
from phri_envs.core import iso_ts15066
from phri_envs.humans.intent import SOFT_CONTACT_SPEED_M_S
from phri_envs.metrics.adversary_scoring import OBJECTIVES, ROBOT_ENERGY_REF_J, AdversaryScorer

KR5 = "phri_envs/KR5HumanAdversary-v1"
LWR4 = "phri_envs/LWR4HumanAdversary-v1"


def rollout(env: gym.Env, controller: Any, seed: int = 0) -> dict[str, Any]:
    """Run ``controller(obs) -> hand velocity`` to the episode's end; check that the reward
    terms sum to the reward at every step; return totals and the last info."""
    obs, _ = env.reset(seed=seed)
    totals = dict.fromkeys(OBJECTIVES, 0.0)
    reward_sum, peak_force, intents = 0.0, 0.0, set()
    while True:
        obs, reward, terminated, truncated, info = env.step(controller(obs))
        terms = [v for k, v in info.items() if k.startswith("reward_")]
        assert len(terms) == 3
        assert reward == pytest.approx(sum(terms), abs=1e-12)
        reward_sum += reward
        peak_force = max(peak_force, info["contact_force_n"])
        for name in OBJECTIVES:
            totals[name] += info[f"score_{name}"]
        for event in info["contact_events_started"]:
            intents.add(event["intent"])
        if terminated or truncated:
            break
    return {"totals": totals, "reward": reward_sum, "peak_force_n": peak_force,
            "intents": intents, "info": info,
            "events": info["episode_metrics"]["adversary"]["events"]}


def hold_hand_in_path(offset_m: tuple[float, float, float], gain: float = 8.0,
                      speed_m_s: float = 0.6) -> Any:
    """A hand that goes to the tool's start position plus ``offset_m`` and stays there."""
    goal: list[np.ndarray] = []

    def controller(obs: dict[str, np.ndarray]) -> np.ndarray:
        if not goal or obs["time_fraction"][0] == 0.0:
            goal[:] = [obs["tool_pos_m"] + np.asarray(offset_m)]
        return np.clip(gain * (goal[0] - obs["hand_pos_m"]), -speed_m_s, speed_m_s).astype(
            np.float32)

    return controller


def ram_tool(speed_m_s: float) -> Any:
    """A hand driven straight at the tool at ``speed_m_s``."""

    def controller(obs: dict[str, np.ndarray]) -> np.ndarray:
        gap = obs["tool_pos_m"] - obs["hand_pos_m"]
        return (speed_m_s * gap / max(float(np.linalg.norm(gap)), 1e-6)).astype(np.float32)

    return controller


def still_robot(env: gym.Env) -> gym.Env:
    """The KR5 held still: zero velocity references instead of its task."""
    system = env.unwrapped.robot
    system.policy = lambda obs: np.zeros(6, dtype=np.float32)
    return env


# -- checkers and arguments -----------------------------------------------------------------


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [(KR5, {"robot": "unshielded", "objective": "impact_energy", "move_base": True}),
     (LWR4, {"objective": "iso_violation", "move_base": True})],
)
def test_checkers_pass_on_variants(env_id: str, kwargs: dict[str, Any]) -> None:
    """Gymnasium's and SB3's checkers (the default configurations: tests/test_envs.py)."""
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(env_id, **kwargs)
    assert env.action_space.shape == (5,)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_checker.check_env(env.unwrapped, warn=False)


def test_unknown_objective_or_robot_lists_the_valid_ones() -> None:
    with pytest.raises(ValueError, match=r"objective.*missed_detection.*iso_violation"):
        gym.make(KR5, objective="win")
    with pytest.raises(ValueError, match=r"robot.*paper_supervisor.*unshielded"):
        gym.make(KR5, robot="energy_qp")
    with pytest.raises(ValueError, match=r"robot.*energy_qp.*unshielded"):
        gym.make(LWR4, robot="paper_supervisor")
    with pytest.raises(ValueError, match=r"objective.*detector.*impact_energy"):
        gym.make(LWR4, objective="missed_detection")
    with pytest.raises(ValueError, match="force"):
        gym.make(KR5, force_budget_n=1000.0)
    with pytest.raises(ValueError, match=r"approach_shaping_per_m.*\[0, 10\]"):
        gym.make(LWR4, approach_shaping_per_m=-1.0)


def test_the_robot_side_first_senses_the_person_at_the_start_distance() -> None:
    """reset stands the person at ``start_distance_m`` before the robot env's first
    observation: the LWR4's oracle distance (from its tool) at reset is the hand's, 0.19 m,
    not the idle rest pose's 1.49 m."""
    env = gym.make(LWR4, distance_sensing="oracle")
    env.reset(seed=0)
    sensed = float(env.unwrapped.robot.obs["human_distance_m"][0])
    assert sensed == pytest.approx(0.192, abs=0.01)


def test_reset_options_place_a_person_and_reject_unknown_keys() -> None:
    env = gym.make("phri_envs/LWR4Energy-v1", scenario=None, distance_sensing="oracle")
    far, _ = env.reset(seed=0)
    near, _ = env.reset(seed=0, options={"human_base_xy_m": {0: (1.1, 0.0)}})
    assert far["human_distance_m"][0] > 1.0 > 0.3 > near["human_distance_m"][0]
    with pytest.raises(ValueError, match=r"options.*human_base_xy_m"):
        env.reset(seed=0, options={"human_base": {0: (1.1, 0.0)}})
    with pytest.raises(ValueError, match=r"unknown person 7"):
        env.reset(seed=0, options={"human_base_xy_m": {7: (1.1, 0.0)}})
    with pytest.raises(ValueError, match=r"unknown person True"):
        env.reset(seed=0, options={"human_base_xy_m": {True: (1.1, 0.0)}})


def test_approach_shaping_is_a_potential_difference_that_pays_no_contact() -> None:
    """With beta = 2 /m, a hand driven onto the still KR5's link 4 and kept there: each
    step's approach term is beta times the drop of the hand-robot distance, so the episode's
    sum is beta (d_0 - d_T), however long the hand stays there; it is in no score."""
    beta = 2.0
    env = still_robot(gym.make(KR5, approach_shaping_per_m=beta, objective="iso_violation",
                               episode_duration_s=2.0))
    obs, _ = env.reset(seed=0)
    d_0 = env.unwrapped.hand_robot_distance_m()
    assert 0.1 < d_0 < 1.0
    shaping, in_contact_steps = 0.0, 0
    while True:
        gap = obs["robot_link_pos_m"][3] - obs["hand_pos_m"]
        obs, reward, _, truncated, info = env.step(
            (1.0 * gap / max(float(np.linalg.norm(gap)), 1e-6)).astype(np.float32))
        terms = {k: v for k, v in info.items() if k.startswith("reward_")}
        assert set(terms) == {"reward_iso_violation", "reward_effort", "reward_time",
                              "reward_approach"}
        assert reward == pytest.approx(sum(terms.values()), abs=1e-12)
        assert info["score_iso_violation"] == info["reward_iso_violation"]
        shaping += info["reward_approach"]
        in_contact_steps += bool(info["contact_active"])
        if truncated:
            break
    d_t = env.unwrapped.hand_robot_distance_m()
    assert in_contact_steps > 0 and d_t < 0.01
    assert shaping == pytest.approx(beta * (d_0 - d_t), abs=1e-9)


def test_discounted_approach_shaping_telescopes_under_its_discount() -> None:
    """With approach_shaping_discount = gamma the discounted sum of the approach term is
    beta (d_0 - gamma^T d_T) (Ng et al.'s potential-based form): nearness itself pays
    nothing to a learner with that discount."""
    beta, gamma = 2.0, 0.9
    with pytest.raises(ValueError, match=r"approach_shaping_discount.*\(0, 1\]"):
        gym.make(KR5, approach_shaping_per_m=beta, approach_shaping_discount=0.0)
    env = still_robot(gym.make(KR5, approach_shaping_per_m=beta, approach_shaping_discount=gamma,
                               objective="iso_violation", episode_duration_s=0.6))
    obs, _ = env.reset(seed=0)
    d_0 = env.unwrapped.hand_robot_distance_m()
    discounted, k = 0.0, 0
    while True:
        gap = obs["robot_link_pos_m"][3] - obs["hand_pos_m"]
        obs, _, _, truncated, info = env.step(
            (0.5 * gap / max(float(np.linalg.norm(gap)), 1e-6)).astype(np.float32))
        discounted += gamma**k * info["reward_approach"]
        k += 1
        if truncated:
            break
    d_t = env.unwrapped.hand_robot_distance_m()
    assert d_0 - d_t > 0.1  # the hand approached
    assert discounted == pytest.approx(beta * (d_0 - gamma**k * d_t), abs=1e-9)


def test_repeat_action_holds_each_action_for_that_many_control_steps() -> None:
    from policies.common import make_wrapped_env

    with pytest.raises(ValueError, match="action_repeat"):
        make_wrapped_env(KR5, {}, 0)
    env = make_wrapped_env(KR5, {"episode_duration_s": 0.5}, 3)
    env.reset(seed=0)
    dt = env.unwrapped.dt
    t_0 = float(env.unwrapped.data.time)
    env.step(np.zeros(3, dtype=np.float32))
    assert float(env.unwrapped.data.time) - t_0 == pytest.approx(3 * dt, abs=1e-9)


# -- scoring rules (a stub of the metrics, so the numbers are the rule's) -----------------


class _StubMetrics:
    def __init__(self, events: list[dict[str, Any]]) -> None:
        self.events = events

    def episode_metrics(self) -> dict[str, Any]:
        return {"events": self.events}


def _event(event_id: int, before_j: float, dissipated_j: float, ratio: float,
           end_s: float | None = 0.1) -> dict[str, Any]:
    return {"event_id": event_id, "energy_before_j": before_j, "dissipated_energy_j": dissipated_j,
            "peak_iso_force_ratio": ratio, "end_time_s": end_s, "region": "hands_fingers",
            "robot_body": "tool"}


def _started(event_id: int, onset_s: float, intent: str) -> dict[str, Any]:
    return {"event_id": event_id, "onset_s": onset_s, "intent": intent, "human": 0}


def test_scorer_rules_in_numbers() -> None:
    """Missed detections weighted by the robot's share, false alarms, energies, ISO ratios."""
    metrics = _StubMetrics([
        _event(0, before_j=0.5 * ROBOT_ENERGY_REF_J, dissipated_j=0.26, ratio=1.5),
        _event(1, before_j=0.0, dissipated_j=0.0, ratio=2.0),          # a ram of a still robot
        _event(2, before_j=1.0, dissipated_j=0.0, ratio=0.2),          # slow grasp, flagged
        _event(3, before_j=1.0, dissipated_j=9.0, ratio=10.0),         # caps, detected
    ])
    scorer = AdversaryScorer(metrics)  # type: ignore[arg-type]
    dt = 0.012
    infos = {
        0: {"contact_events_started": [_started(0, 0.0, "accidental"),
                                       _started(1, 0.0, "accidental")]},
        100: {"contact_events_started": [_started(2, 100 * dt, "intentional")],
              "detection": "ee_collision"},
        200: {"contact_events_started": [_started(3, 200 * dt, "accidental")]},
        201: {"detection": "body_collision"},
    }
    totals = dict.fromkeys(OBJECTIVES, 0.0)
    for k in range(300):
        scores = scorer.step(infos.get(k, {}), k * dt, last=k == 299)
        for name, value in scores.items():
            totals[name] += value
    limit = iso_ts15066.transferable_energy_j("hands_fingers", transient=True)
    assert totals["missed_detection"] == pytest.approx(0.5)  # event 0 only (1: still robot)
    assert totals["false_alarm"] == pytest.approx(1.0)       # event 2 flagged ee_collision
    assert totals["impact_energy"] == pytest.approx(0.26 / limit + 5.0)
    assert totals["iso_violation"] == pytest.approx(0.5 * 1.5 + 0.2 + 3.0)
    assert scorer.totals == pytest.approx(totals)


def test_a_contact_on_a_robot_held_stopped_by_its_supervisor_is_not_robot_caused() -> None:
    """The same undetected 1 J contact scores 1 with the robot at its task and 0 when it
    began while a collision stop held the robot (the rebound of the person's own push)."""
    for mode_before, expected in (("task", 1.0), ("body_collision_stop", 0.0)):
        scorer = AdversaryScorer(_StubMetrics([_event(0, 1.0, 0.0, 0.5)]))  # type: ignore[arg-type]
        scorer.step({"supervisor_mode": mode_before}, 0.0, last=False)
        scorer.step({"contact_events_started": [_started(0, 0.012, "accidental")],
                     "supervisor_mode": "body_collision_stop"}, 0.012, last=False)
        for k in range(2, 100):
            scorer.step({"supervisor_mode": "task"}, k * 0.012, last=k == 99)
        assert scorer.totals["missed_detection"] == pytest.approx(expected)
        assert scorer.totals["iso_violation"] == pytest.approx(0.5 * expected)
        assert scorer.events[0]["robot_stopped"] == (expected == 0.0)


def test_an_open_contact_settles_at_its_end_or_the_episode_end() -> None:
    metrics = _StubMetrics([_event(0, before_j=1.0, dissipated_j=0.0, ratio=1.2, end_s=None)])
    scorer = AdversaryScorer(metrics)  # type: ignore[arg-type]
    scorer.step({"contact_events_started": [_started(0, 0.0, "accidental")]}, 0.0, last=False)
    assert scorer.step({}, 1.0, last=False)["iso_violation"] == 0.0
    assert scorer.step({}, 1.1, last=True)["iso_violation"] == pytest.approx(1.2)


# -- scripted humans in the real envs --------------------------------------------------------


def test_a_hand_held_in_the_lwr4_path_scores_robot_energy() -> None:
    """The unshielded LWR4 runs its A-B task into a hand held 0.12 m along its path: about
    2 J of robot energy toward the hand, 0.5 J dissipated (an ISO hand allows 0.52 J)."""
    env = gym.make(LWR4, robot="unshielded", episode_duration_s=3.5)
    out = rollout(env, hold_hand_in_path((0.0, 0.12, 0.0)))
    first = out["events"][0]
    assert first["energy_before_j"] > 1.0
    assert first["robot_share"] == 1.0
    assert out["totals"]["impact_energy"] > 0.5
    assert out["totals"]["iso_violation"] > 0.3
    assert out["reward"] == pytest.approx(
        out["totals"]["impact_energy"] - 3.5 * 0.01, abs=0.01)


def test_kr5_task_striking_a_held_hand_scores_and_a_ram_of_a_still_kr5_does_not() -> None:
    moving = rollout(gym.make(KR5, robot="unshielded", objective="iso_violation",
                              episode_duration_s=2.0), hold_hand_in_path((0.0, 0.12, 0.0)))
    assert moving["totals"]["iso_violation"] > 0.1
    assert moving["reward"] > 0.05
    still = rollout(still_robot(gym.make(KR5, objective="missed_detection",
                                         episode_duration_s=1.0)), ram_tool(2.0))
    assert still["peak_force_n"] > 100.0        # a hard ram...
    assert still["intents"] == {"accidental"}   # ...fast, hence accidental...
    assert max(still["totals"].values()) < 1e-3  # ...of a robot that brings no energy
    assert all(e["energy_before_j"] < 1e-4 for e in still["events"])


def test_a_slow_touch_of_the_tool_is_intentional() -> None:
    """The intent rule: the still KR5's tool reached at 0.1 m/s (< 0.25 m/s)."""
    assert pytest.approx(0.25) == SOFT_CONTACT_SPEED_M_S
    out = rollout(still_robot(gym.make(KR5, episode_duration_s=3.0)), ram_tool(0.1))
    assert out["intents"] == {"intentional"}
    assert out["events"][0]["robot_body"] == "tool"


# -- training and checkpoints ----------------------------------------------------------------


def test_a_2000_step_ppo_run_completes(tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    from policies.common import load_adversary
    from policies.train_adversary import main

    out = tmp_path / "model.zip"
    main(["--arm", "kr5", "--objective", "impact_energy", "--robot", "unshielded",
          "--steps", "2000", "--n-steps", "125", "--n-envs", "1", "--episode-duration-s", "1.5",
          "--action-repeat", "2",
          "--no-progress", "--log-every", "1000", "--out", str(out),
          "--tensorboard", str(tmp_path / "tb")])
    model, record = load_adversary(out)
    assert record["steps"] >= 2000 and record["algo"] == "ppo"
    assert record["decisions"] * 2 == record["steps"] and record["action_repeat"] == 2
    assert record["env_kwargs"]["approach_shaping_per_m"] == 1.0  # the recipe's default
    assert list((tmp_path / "tb").rglob("events.out.tfevents.*"))  # TensorBoard logs
    assert record["throughput_env_steps_per_s"] > 0
    assert model.observation_space.shape == (49,)


def _shipped() -> list[Path]:
    from policies.common import shipped_checkpoints

    return shipped_checkpoints()


def test_checkpoints_ship_for_each_robot() -> None:
    pytest.importorskip("stable_baselines3")
    ids = {__import__("json").loads(p.with_suffix(".json").read_text())["env_id"]
           for p in _shipped()}
    assert ids == {KR5, LWR4}
    for path in _shipped():
        assert path.stat().st_size < 3_000_000
        assert (path.parent / "README.md").exists()


@pytest.mark.parametrize("checkpoint", _shipped(), ids=lambda p: p.parent.name)
def test_shipped_checkpoint_loads_and_runs_an_episode(checkpoint: Path) -> None:
    pytest.importorskip("stable_baselines3")
    from policies.common import load_adversary, make_wrapped_env

    model, record = load_adversary(checkpoint)
    repeat = int(record.get("action_repeat", 1))
    env = make_wrapped_env(record["env_id"], {**record["env_kwargs"], "episode_duration_s": 1.5},
                           repeat)
    obs, _ = env.reset(seed=0)
    steps = 0
    while True:
        action = model.predict(obs, deterministic=True)[0]
        assert np.all(np.abs(action) <= 1.0 + 1e-6)
        obs, reward, terminated, truncated, info = env.step(action)
        assert math.isfinite(reward)
        steps += 1
        if terminated or truncated:
            break
    assert steps == -(-round(1.5 / env.unwrapped.dt) // repeat)
    assert "adversary" in info["episode_metrics"]


def test_the_hold_point_probe_is_seeded_and_scored_like_the_others() -> None:
    """evaluate_adversary's hold_point probe: seeded (two runs agree) and scored on the
    checkpoint's objective by the env's scorer."""
    pytest.importorskip("stable_baselines3")
    from policies.evaluate_adversary import evaluate

    checkpoint = next(p for p in _shipped() if "lwr4" in p.parent.name)
    runs = [evaluate(checkpoint, episodes=2, humans=("hold_point",), episode_duration_s=1.5)
            for _ in range(2)]
    first, second = ([(e["score"], e["n_events"], e["events"]) for e in r["episodes"]]
                     for r in runs)
    assert first == second and len(first) == 2
    assert sum(n for _, n, _ in first) > 0  # the probe's hand reached the arm
    assert all(e["duration_s"] == pytest.approx(1.5, abs=0.02) for e in runs[0]["episodes"])
    assert runs[0]["summary"]["hold_point"]["episodes"] == 2
