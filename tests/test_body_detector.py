"""An external body-collision detector in the KR5 supervisor and in DetectorShield.

The supervisor on synthetic RSI signals (no simulator) for the combination rules; the shield
in the simulator with a scripted detector for the plumbing (the protocol, every cycle, the
robot stopping on the detector's verdict).
"""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import phri_envs  # noqa: F401
from phri_envs.control.paper_policies import paper_policy
from phri_envs.control.supervisor import SupervisorParams
from phri_envs.shields import DetectorShield
from phri_envs.shields.body_detector import RSI_SIGNALS, BodyCollisionDetector
from tests.test_supervisor_logic import PARAMS, Rig

SPIKE = np.array([0.8, 0.0, 0.0, 0.0, 0.0, 0.0])


def rig(rule: str) -> Rig:
    r = Rig()
    r.sup.params = dataclasses.replace(PARAMS, external_body_rule=rule)
    return r


def step(r: Rig, verdict: bool | None, extra: np.ndarray | None = None,
         force: np.ndarray | None = None):
    """One cycle of the rig with an external verdict (the rig's own ``step`` has none)."""
    from tests.test_supervisor_logic import CURRENTS, HOME, K_M, KR5

    f = np.zeros(3) if force is None else force
    J = KR5.frame_jacobian(HOME, "ft_sensor")
    loaded = CURRENTS + np.abs(J.T @ np.concatenate([f, np.zeros(3)])) / K_M
    loaded = loaded + (np.zeros(6) if extra is None else extra)
    return r.sup.step(HOME, loaded, r.wrench(f), r.nominal, body_collision=verdict)


@pytest.mark.parametrize("rule", ["or", "replace"])
def test_an_external_verdict_alone_stops_the_robot_as_a_body_collision(rule: str) -> None:
    r = rig(rule)
    for _ in range(5):
        assert step(r, False).detection == "none"
    out = step(r, True)
    assert out.detection == "body_collision" and out.mode == "body_collision_stop"
    np.testing.assert_array_equal(out.command_rad_s, 0.0)


def test_or_keeps_the_currents_test_and_replace_drops_it() -> None:
    r = rig("or")
    step(r, False)
    assert step(r, False, extra=SPIKE).detection == "body_collision"
    r = rig("replace")
    step(r, False)
    out = step(r, False, extra=SPIKE)
    assert out.detection == "none" and out.mode == "task"
    # Without a verdict (None) the supervisor is the paper's whatever the rule.
    r = rig("replace")
    step(r, None)
    assert step(r, None, extra=SPIKE).detection == "body_collision"


def test_an_external_verdict_with_an_impact_on_the_sensor_is_an_end_effector_collision() -> None:
    """The localisation stays the supervisor's: a verdict while the F/T high-pass sees an
    impact (a 15 N step: a high-pass of 7 N, above half eps_fHPF and below eps_fHPF)
    names the end effector."""
    r = rig("replace")
    step(r, False)
    out = step(r, True, force=np.array([15.0, 0.0, 0.0]))
    assert 5.0 < out.signals.force_hpf_norm_n < 10.0
    assert out.detection == "ee_collision"


def test_a_verdict_is_ignored_during_a_collaboration() -> None:
    r = rig("replace")
    for k in range(100):
        out = step(r, False, force=np.array([0.0, -12.0 * min(1.0, k / 100), 0.0]))
    assert r.sup.mode == "collaboration"
    for _ in range(10):
        out = step(r, True, force=np.array([0.0, -12.0, 0.0]))
        assert out.detection == "none" and out.mode == "collaboration"


def test_the_rule_is_validated() -> None:
    with pytest.raises(ValueError, match="external_body_rule"):
        SupervisorParams(external_body_rule="and")


class ScriptedDetector:
    """Says "collision" from cycle ``at`` on; records what it was given."""

    name = "scripted"

    def __init__(self, at: int) -> None:
        self.at = at
        self.cycle = -1
        self.seen: list[dict[str, np.ndarray]] = []

    def reset(self, signals) -> None:
        self.cycle = -1
        self.seen = [dict(signals)]

    def step(self, signals) -> bool:
        self.cycle += 1
        self.seen.append(dict(signals))
        return self.cycle >= self.at


def test_the_shield_steps_a_detector_every_cycle_and_stops_on_its_verdict() -> None:
    detector = ScriptedDetector(at=100)
    assert isinstance(detector, BodyCollisionDetector)
    env = DetectorShield(gym.make("phri_envs/KR5Collab-v1", scenario=None), detector=detector)
    policy = paper_policy(env)
    obs, _ = env.reset(seed=0)
    infos, actions = [], []
    for _ in range(130):
        actions.append(policy(obs))
        obs, _, _, _, info = env.step(actions[-1])
        infos.append(info)
    first = next(k for k, i in enumerate(infos) if i["detection"] != "none")
    assert first == 100 and infos[first]["detection"] == "body_collision"
    assert all(i["supervisor_mode"] == "body_collision_stop" for i in infos[first:])
    # The robot was moving and stands still 0.2 s after the stop.
    assert np.abs(env.unwrapped.world.q_dot_rad_s).max() < 0.05
    assert len(detector.seen) == 131  # reset + every cycle, whatever the mode
    assert set(detector.seen[0]) == set(RSI_SIGNALS)
    # Cycle k reads the command the robot received at k - 1: the policy's before the stop
    # (seen[k + 1] is cycle k's), zero after it.
    for k in (30, 60, 99):
        np.testing.assert_array_equal(detector.seen[k + 1]["q_ref_dot_rad_s"],
                                      actions[k - 1].astype(float))
    assert np.abs(actions[60]).max() > 1e-3
    np.testing.assert_array_equal(detector.seen[-1]["q_ref_dot_rad_s"], 0.0)


def test_the_shield_refuses_what_is_not_a_detector() -> None:
    with pytest.raises(ValueError, match="detector"):
        DetectorShield(gym.make("phri_envs/KR5Collab-v1", scenario=None), detector=object())
