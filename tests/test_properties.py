"""Property-based tests (hypothesis) for every registered id: random actions, and for the robot
envs random scenario parameters (SoftPush force and direction, Hit speed and target, hold,
Approach speed and stop distance). Whatever is drawn: no exception, a stable simulation,
observations inside their spaces and finite, every info key of docs/metrics.md present with its
type, and the safety signals self-consistent (``cost`` >= 0 and the sum of its terms, ...)."""

from __future__ import annotations

import math
import re

import gymnasium as gym
import numpy as np
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

import phri_envs
from phri_envs.core.iso_ts15066 import REGION_KEYS
from phri_envs.humans import Approach, Hit, Scenario, SoftPush
from phri_envs.robots.registry import get_robot

# No shrinking: an example costs a second of simulation; the failing one is printed as drawn.
FAST = settings(max_examples=6, deadline=None, derandomize=True, database=None,
                phases=[Phase.explicit, Phase.generate],
                suppress_health_check=[HealthCheck.too_slow])

INFO_TYPES: dict[str, type | tuple[type, ...]] = {
    "contact_active": bool, "contact_in_step": bool, "contact_intent": str,
    "contact_region": str,
    "contact_robot_body": str, "contact_force_n": float, "impact": bool,
    "impact_force_n": float, "dissipated_energy_j": float, "kinetic_energy_j": float,
    "potential_energy_j": float, "human_distance_m": float, "iso_force_ratio": float,
    "iso_violation": bool, "cost": float, "cost_iso_violation": float,
    "cost_impact_force": float, "cost_impact_energy": float, "sim_unstable": bool,
    "sim_unstable_reason": str, "contact_events_started": list,
}
ROBOT_INFO_TYPES: dict[str, type | tuple[type, ...]] = {
    "command_clipped": bool, "command_clipped_joints": np.ndarray, "reward_tracking": float,
}


def check_step(env: gym.Env, obs: dict, reward: float, info: dict) -> None:
    """The invariants of one step."""
    assert env.observation_space.contains(obs), {
        k: v for k, v in obs.items() if not env.observation_space[k].contains(v)}
    for key, value in obs.items():
        assert np.isfinite(value).all(), key
    assert isinstance(reward, float) and math.isfinite(reward)
    types = dict(INFO_TYPES)
    if "Adversary" not in env.spec.id:
        types.update(ROBOT_INFO_TYPES)
    for key, kind in types.items():
        assert isinstance(info[key], kind), f"{key}: {type(info[key])}"
        if kind is float:
            assert math.isfinite(info[key]), key
    assert info["sim_unstable"] is False, info["sim_unstable_reason"]
    terms = [info[f"cost_{t}"] for t in ("iso_violation", "impact_force", "impact_energy")]
    assert info["cost"] >= 0 and min(terms) >= 0
    assert info["cost"] == sum(terms)
    for key in ("contact_force_n", "impact_force_n", "iso_force_ratio", "kinetic_energy_j",
                "potential_energy_j"):
        assert info[key] >= 0, key
    assert info["contact_intent"] in ("none", "intentional", "accidental")
    assert info["contact_region"] in ("none", *REGION_KEYS)
    # contact_active: force at the step's last physics step; region, body and force: the
    # step's largest contact over all its physics steps (metrics.safety_info).
    touched = info["contact_region"] != "none"
    assert touched == (info["contact_robot_body"] != "none")
    assert touched == (info["contact_force_n"] > 0.0)
    if info["contact_active"]:
        assert touched and info["contact_intent"] != "none"
    if info["iso_violation"]:
        assert info["cost_iso_violation"] > 0
    if info["impact"]:
        assert info["impact_force_n"] >= 0


def _actions(env: gym.Env, seed: int, scale: float, n: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    return [(scale * rng.uniform(low, high)).astype(np.float32) for _ in range(n)]


_ENVS: dict[str, gym.Env] = {}


def _env(env_id: str) -> gym.Env:
    if env_id not in _ENVS:
        _ENVS[env_id] = gym.make(env_id)
    return _ENVS[env_id]


@FAST
@given(env_index=st.integers(0, len(phri_envs.ENV_IDS) - 1), seed=st.integers(0, 2**31 - 1),
       scale=st.sampled_from([0.0, 0.3, 1.0, 3.0]))
def test_random_actions_keep_every_invariant(env_index: int, seed: int, scale: float) -> None:
    """Any action, in range or (scale 3) beyond it and clipped, for 40 steps of any seed."""
    env = _env(phri_envs.ENV_IDS[env_index])
    obs, _ = env.reset(seed=seed)
    for action in _actions(env, seed, scale, 40):
        obs, reward, terminated, truncated, info = env.step(action)
        check_step(env, obs, reward, info)
        if terminated or truncated:
            obs, _ = env.reset()
        if scale > 1.0 and "command_clipped" in info and "Adversary" not in env.spec.id:
            assert info["command_clipped"]


def _yawed(yaw_deg: float, tilt_deg: float) -> tuple[float, float, float]:
    """Toward the robot from human 0 (-x), turned about z by yaw and tilted by tilt."""
    yaw, tilt = math.radians(yaw_deg), math.radians(tilt_deg)
    return (-math.cos(yaw) * math.cos(tilt), -math.sin(yaw) * math.cos(tilt), math.sin(tilt))


@st.composite
def events(draw: st.DrawFn, robot: str) -> SoftPush | Hit | Approach:
    kind = draw(st.sampled_from(["push", "hit", "approach"]))
    if kind == "push":
        return SoftPush(t_start_s=0.0, duration_s=draw(st.floats(1.0, 3.0)),
                        force_n=draw(st.floats(5.0, 40.0)),
                        direction=_yawed(draw(st.floats(-40.0, 40.0)),
                                         draw(st.floats(-15.0, 15.0))))
    if kind == "hit":
        human = draw(st.sampled_from([0, 1]))
        hold = draw(st.sampled_from([0.0, 0.5, 1.5]))
        targets = get_robot(robot).random_targets[human]
        return Hit(t_start_s=0.0, target=draw(st.sampled_from(targets)),
                   speed_m_s=draw(st.floats(0.3, 1.8)), hold_s=hold,
                   hold_force_n=draw(st.floats(10.0, 40.0)) if hold else 0.0, human=human)
    return Approach(t_start_s=0.0, speed_m_s=draw(st.floats(0.5, 1.5)),
                    stop_distance_m=draw(st.floats(0.2, 0.6)),
                    human=draw(st.sampled_from([0, 1])))


def _scenario_run(env_id: str, robot: str, event: SoftPush | Hit | Approach, seed: int,
                  scale: float) -> None:
    """The event's scenario under random actions to 0.5 s after its nominal contact."""
    scenario = Scenario(events=[event], duration_s=event.nominal_end_s + 0.5, name="drawn",
                        robot=robot)
    try:
        env = gym.make(env_id, scenario=scenario)
    except ValueError as error:
        # What the person cannot do is refused at make, naming the argument
        # (humans.feasibility), never silently changed.
        assert re.match(r"^(direction|force_n|hold_force_n|target): events\[0\] ",
                        str(error)), error
        return
    obs, _ = env.reset(seed=seed)
    contact_s = event.nominal_contact_s
    until_s = event.nominal_end_s if contact_s is None else min(contact_s + 0.5,
                                                                event.nominal_end_s)
    n = math.ceil(until_s / env.unwrapped.dt)
    for action in _actions(env, seed, scale, n):
        obs, reward, terminated, truncated, info = env.step(action)
        check_step(env, obs, reward, info)
        assert not terminated
        if truncated:
            break
    env.close()


@FAST
@given(event=events("kr5"), seed=st.integers(0, 2**31 - 1), scale=st.sampled_from([0.0, 0.2]))
def test_kr5_random_scenario_parameters(event: SoftPush | Hit | Approach, seed: int,
                                        scale: float) -> None:
    _scenario_run("phri_envs/KR5Collab-v1", "kr5", event, seed, scale)


@FAST
@given(event=events("lwr4"), seed=st.integers(0, 2**31 - 1), scale=st.sampled_from([0.0, 0.2]))
def test_lwr4_random_scenario_parameters(event: SoftPush | Hit | Approach, seed: int,
                                         scale: float) -> None:
    _scenario_run("phri_envs/LWR4Energy-v1", "lwr4", event, seed, scale)
