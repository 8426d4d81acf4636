"""Every info dict has every key: ``reset``'s info carries the keys of a step's, with the same
types (``docs/metrics.md``'s rule), in every registered env and under both shields; and
``contact_in_step`` sees a strike that begins and ends within one control step, which
``contact_active`` (the state at the step's end) does not."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import phri_envs
from phri_envs.humans import Hit, Scenario
from phri_envs.metrics.safety_info import EXTRA_INFO_KEYS, INFO_KEYS
from phri_envs.shields import DetectorShield, EnergyShield

EPISODE_ONLY = {"episode_metrics"}


def _same_keys_and_types(reset_info: dict, step_info: dict) -> None:
    assert set(reset_info) == set(step_info) - EPISODE_ONLY, (
        set(step_info) ^ set(reset_info))
    for key, value in step_info.items():
        if key in EPISODE_ONLY:
            continue
        # An optional array (a sensed point) is None when nothing is sensed.
        if value is None or reset_info[key] is None:
            continue
        assert type(reset_info[key]) is type(value), (key, reset_info[key], value)
        if isinstance(value, np.ndarray):
            assert reset_info[key].shape == value.shape and reset_info[key].dtype == value.dtype


def _reset_and_step(env: gym.Env) -> tuple[dict, dict]:
    _, reset_info = env.reset(seed=3)
    _, _, _, _, step_info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    return reset_info, step_info


@pytest.mark.parametrize("env_id", phri_envs.ENV_IDS)
def test_reset_info_has_every_key_of_a_step(env_id: str) -> None:
    env = gym.make(env_id)
    reset_info, step_info = _reset_and_step(env)
    assert set(INFO_KEYS) | set(EXTRA_INFO_KEYS) <= set(reset_info)
    _same_keys_and_types(reset_info, step_info)
    # No contact yet: zeros and "none"; the distance is the state's.
    assert reset_info["contact_active"] is False and reset_info["contact_in_step"] is False
    assert reset_info["contact_intent"] == reset_info["contact_region"] == "none"
    assert reset_info["contact_force_n"] == 0.0 and reset_info["cost"] == 0.0
    assert reset_info["contact_events_started"] == []
    assert 0.0 < reset_info["human_distance_m"] < 10.0
    assert reset_info["human_distance_m"] == pytest.approx(step_info["human_distance_m"],
                                                         abs=0.05)


@pytest.mark.parametrize(("env_id", "shield"), [
    ("phri_envs/KR5Collab-v1", DetectorShield),
    ("phri_envs/LWR4Energy-v1", EnergyShield),
])
def test_shields_reset_info_has_every_key_of_a_step(env_id: str, shield: type) -> None:
    env = shield(gym.make(env_id, scenario="approach").unwrapped)
    reset_info, step_info = _reset_and_step(env)
    _same_keys_and_types(reset_info, step_info)
    if shield is EnergyShield:
        limit = reset_info["kinetic_energy_limit_j"]
        assert math.isnan(limit) or limit > 0.0
        assert reset_info["shield_qp_status"] == "none"


def test_contact_in_step_sees_a_strike_contact_active_misses() -> None:
    """Strikes at 1.6-1.9 m/s of a 0.6 kg hand on the KR5's tool last 6-8 ms: in some step
    a contact begins and ends (``contact_in_step`` and ``contact_force_n`` > 0, not
    ``contact_active``); every step with ``contact_active`` has ``contact_in_step``."""
    rows = []
    for speed_m_s in (1.6, 1.7, 1.8, 1.9):  # where the 12 ms steps cut the strike varies
        hit = Hit(t_start_s=0.0, target="tool", speed_m_s=speed_m_s, walk_s=1.0, reach_s=0.8)
        env = gym.make("phri_envs/KR5Collab-v1",
                       scenario=Scenario([hit], duration_s=hit.nominal_end_s + 0.5))
        env.reset(seed=0)
        done = False
        while not done:
            _, _, term, trunc, info = env.step(np.zeros(6, dtype=np.float32))
            rows.append((info["contact_active"], info["contact_in_step"],
                         info["contact_force_n"]))
            done = term or trunc
        env.close()
    active = np.array([r[0] for r in rows])
    in_step = np.array([r[1] for r in rows])
    force = np.array([r[2] for r in rows])
    assert np.all(in_step[active])
    assert np.all(in_step == (force > 0.0))
    brief = in_step & ~active
    assert brief.any()
    assert force[brief].max() > 100.0  # the impact itself, missed by contact_active
