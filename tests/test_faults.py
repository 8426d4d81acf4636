"""Injected faults (``phri_envs.wrappers.faults``): each corrupts what it says, exactly when its
schedule says, leaves the rest of the rollout untouched, and the shields survive it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import phri_envs  # noqa: F401  (registers the ids)
from phri_envs.humans import Scenario, SoftPush
from phri_envs.shields import DetectorShield, EnergyShield
from phri_envs.wrappers.faults import (
    NOBODY_DISTANCE_M,
    CurrentNoise,
    CurrentSpike,
    DistanceDropout,
    FaultInjection,
    FTBiasDrift,
    FTDropout,
    MissedCycle,
    QPSolverFailure,
)

KR5, LWR4 = "phri_envs/KR5Collab-v1", "phri_envs/LWR4Energy-v1"


def _pair(env_id: str, faults: tuple, n_steps: int, seed: int = 4, **kwargs: object
          ) -> tuple[list[dict], list[dict], list[dict]]:
    """Observations of a clean and a faulted env (same seed, zero actions), and the
    faulted env's infos."""
    clean = gym.make(env_id, scenario=None, **kwargs)
    faulty = FaultInjection(gym.make(env_id, scenario=None, **kwargs), faults=faults)
    obs_c, _ = clean.reset(seed=seed)
    obs_f, _ = faulty.reset(seed=seed)
    zero = np.zeros(clean.action_space.shape, dtype=np.float32)
    clean_obs, faulty_obs, infos = [obs_c], [obs_f], [{}]
    for _ in range(n_steps):
        clean_obs.append(clean.step(zero)[0])
        obs, _, _, _, info = faulty.step(zero)
        faulty_obs.append(obs)
        infos.append(info)
    return clean_obs, faulty_obs, infos


def test_specs_validate_their_parameters() -> None:
    with pytest.raises(ValueError, match="probability"):
        FTDropout(probability=1.5)
    with pytest.raises(ValueError, match="mode"):
        FTDropout(mode="zeros")
    with pytest.raises(ValueError, match="burst_cycles"):
        MissedCycle(burst_cycles=0)
    with pytest.raises(ValueError, match="scale"):
        CurrentNoise(scale=0.5)
    with pytest.raises(ValueError, match="joints"):
        CurrentSpike(joints=(6,))
    with pytest.raises(ValueError, match="applies to"):
        FaultInjection(gym.make(LWR4, scenario=None), faults=(FTDropout(),))
    with pytest.raises(ValueError, match="distinct"):
        FaultInjection(gym.make(KR5, scenario=None), faults=(MissedCycle(), MissedCycle()))
    with pytest.raises(ValueError, match="Fault specs"):
        FaultInjection(gym.make(KR5, scenario=None), faults=("ft_dropout",))
    with pytest.raises(ValueError, match="robot env"):
        FaultInjection(gym.make("phri_envs/KR5HumanAdversary-v1"), faults=())


def test_inactive_faults_leave_the_rollout_bit_for_bit() -> None:
    """Faults that never act (probability 0) draw nothing from the env's stream."""
    faults = (FTDropout(probability=0.0), CurrentNoise(probability=0.0),
              MissedCycle(probability=0.0))
    clean, faulty, infos = _pair(KR5, faults, 30)
    for a, b in zip(clean, faulty, strict=True):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
    assert not any(info.get("fault_missed_cycle_active", False) for info in infos)
    assert set(infos[-1]) >= {"fault_ft_dropout_active", "fault_current_noise_active",
                              "fault_missed_cycle_active"}


def test_ft_dropout_nan_and_stale_in_their_window_only() -> None:
    """NaN frames exactly in [0.12, 0.24) s; stale frames repeat the last one delivered."""
    _, faulty, infos = _pair(KR5, (FTDropout(mode="nan", start_s=0.12, duration_s=0.12),), 30)
    active = [bool(i.get("fault_ft_dropout_active", False)) for i in infos]
    assert sum(active) == 10 and active[11] and active[20] and not active[10]
    for obs, on in zip(faulty, active, strict=True):
        assert np.isnan(obs["wrench_sensor"]).all() == on
        assert np.isfinite(obs["motor_current_abs_a"]).all()
    _, stale, infos = _pair(KR5, (FTDropout(mode="stale", start_s=0.12, duration_s=0.12),), 30)
    frozen = stale[10]["wrench_sensor"]
    for k in range(11, 21):
        np.testing.assert_array_equal(stale[k]["wrench_sensor"], frozen)
    assert not np.array_equal(stale[21]["wrench_sensor"], frozen)


def test_ft_bias_drift_grows_at_its_rate() -> None:
    """At 2 N/s for 0.6 s the force part moves 1.2 N along a fixed direction (noise and
    quantisation identical in both envs: the difference is the drift alone)."""
    clean, faulty, _ = _pair(KR5, (FTBiasDrift(force_rate_n_s=2.0, torque_rate_nm_s=0.0),), 50)
    diff = np.array([f["wrench_sensor"] - c["wrench_sensor"] for c, f in zip(clean, faulty,
                                                                              strict=True)])
    assert np.linalg.norm(diff[50, :3]) == pytest.approx(2.0 * 50 * 0.012, rel=1e-3)
    assert np.linalg.norm(diff[25, :3]) == pytest.approx(2.0 * 25 * 0.012, rel=1e-3)
    np.testing.assert_allclose(diff[:, 3:], 0.0, atol=1e-6)


def test_current_noise_is_scaled_up() -> None:
    """scale 5 on A2 (0.01 A nominal, |i| far from 0 at home): the extra noise has std
    sqrt(24) x 0.01 A = 0.049 A."""
    clean, faulty, _ = _pair(KR5, (CurrentNoise(scale=5.0),), 400)
    diff = np.array([f["motor_current_abs_a"][1] - c["motor_current_abs_a"][1]
                     for c, f in zip(clean[1:], faulty[1:], strict=True)])
    assert np.std(diff) == pytest.approx(np.sqrt(24) * 0.01, rel=0.15)


def test_current_spike_hits_one_listed_joint() -> None:
    clean, faulty, infos = _pair(KR5, (CurrentSpike(probability=1.0, amplitude_a=2.0,
                                                    joints=(1,)),), 20)
    for c, f in zip(clean[1:], faulty[1:], strict=True):
        diff = np.abs(f["motor_current_abs_a"] - c["motor_current_abs_a"])
        assert diff[1] > 0.9  # | |i| +- 2 | - |i| with |i| about 0.5 A
        np.testing.assert_array_equal(np.delete(diff, 1), 0.0)
    assert all(info["fault_current_spike_active"] for info in infos[1:])


def test_missed_cycles_keep_the_previous_command_and_a_stale_observation() -> None:
    """Joint 1 at 0.2 rad/s for 20 cycles, then zero; cycles 20-29 are missed: the robot
    keeps 0.2 rad/s ten cycles longer (0.024 rad more) and the controller sees the frame of
    cycle 20 until the window ends."""
    def run(faults: tuple) -> list[np.ndarray]:
        env = FaultInjection(gym.make(KR5, scenario=None), faults=faults)
        obs, _ = env.reset(seed=0)
        q = [obs["q_rad"]]
        for k in range(60):
            action = np.zeros(6, dtype=np.float32)
            action[0] = 0.2 if k < 20 else 0.0
            q.append(env.step(action)[0]["q_rad"])
        return q

    clean = run(())
    missed = run((MissedCycle(start_s=0.24 - 1e-6, duration_s=0.12, probability=1.0),))
    for k in range(21, 31):
        np.testing.assert_array_equal(missed[k], missed[20])
    extra = (missed[60][0] - missed[0][0]) - (clean[60][0] - clean[0][0])
    assert extra == pytest.approx(10 * 0.012 * 0.2, abs=2e-3)


def test_distance_dropout_occlusion_and_stale() -> None:
    _, faulty, infos = _pair(LWR4, (DistanceDropout(start_s=0.15, duration_s=0.15),), 30,
                             distance_sensing="oracle")
    assert faulty[5]["human_distance_m"][0] < NOBODY_DISTANCE_M - 1
    assert infos[5]["sensed_human_point_m"] is not None
    assert faulty[5]["human_point_valid"][0] == 1.0
    np.testing.assert_allclose(faulty[5]["human_point_m"], infos[5]["sensed_human_point_m"],
                               atol=1e-6)
    for k in range(11, 21):
        assert faulty[k]["human_distance_m"][0] == pytest.approx(NOBODY_DISTANCE_M)
        np.testing.assert_array_equal(faulty[k]["human_direction"], 0.0)
        # The point the shield reads goes with the distance.
        assert faulty[k]["human_point_valid"][0] == 0.0
        np.testing.assert_array_equal(faulty[k]["human_point_m"], 0.0)
        assert infos[k]["sensed_human_point_m"] is None
    _, stale, infos = _pair(
        LWR4, (DistanceDropout(mode="stale", start_s=0.15, duration_s=0.15),), 30,
        distance_sensing="oracle")
    for k in range(11, 21):
        np.testing.assert_array_equal(stale[k]["human_distance_m"], stale[10]["human_distance_m"])
        np.testing.assert_array_equal(infos[k]["sensed_human_point_m"],
                                      infos[10]["sensed_human_point_m"])
        np.testing.assert_array_equal(stale[k]["human_point_m"], stale[10]["human_point_m"])
        assert stale[k]["human_point_valid"][0] == stale[10]["human_point_valid"][0] == 1.0


def test_detector_shield_survives_nan_frames_and_still_detects_a_push() -> None:
    """Half a second of NaN F/T frames before a push: the shield holds the last finite frame,
    so the supervisor's recursive force filters are not poisoned and the push at 4 s is
    still detected as an intentional contact."""
    push = SoftPush.touching_at(4.0, duration_s=2.0, force_n=15.0, direction=(-1.0, 0.0, 0.0))
    scenario = Scenario(events=[push], duration_s=push.nominal_end_s, name="push")
    env = DetectorShield(FaultInjection(
        gym.make(KR5, scenario=scenario),
        faults=(FTDropout(mode="nan", start_s=2.0, duration_s=0.5),)))
    from phri_envs.control import paper_policy

    policy = paper_policy(env)
    obs, _ = env.reset(seed=2)
    held, detections = 0, []
    for _ in range(round(5.0 / 0.012)):  # to 1 s after the touch
        obs, _, _, truncated, info = env.step(policy(obs))
        held += info["sensor_frame_held"]
        if info["detection"] != "none":
            detections.append(info["detection"])
        assert np.isfinite(obs["q_rad"]).all() and not truncated
    assert held == round(0.5 / 0.012)
    assert detections == ["intentional_contact"]


def test_qp_solver_failure_brakes_without_raising() -> None:
    injection = FaultInjection(gym.make(LWR4, scenario=None),
                               faults=(QPSolverFailure(start_s=0.15, duration_s=0.15),))
    shield = EnergyShield(injection)
    with pytest.raises(RuntimeError, match="attach"):
        shield.reset(seed=0)
    injection.attach(shield)
    from phri_envs.control import paper_policy

    policy = paper_policy(shield)
    obs, _ = shield.reset(seed=0)
    statuses = []
    for _ in range(30):
        obs, _, _, _, info = shield.step(policy(obs))
        statuses.append((info["fault_qp_solver_failure_active"], info["shield_qp_status"]))
    assert [s for on, s in statuses if on] == ["solver_error_braking"] * 10
    assert all(s == "optimal" for on, s in statuses if not on)


def test_same_seed_same_faults() -> None:
    faults = (FTDropout(probability=0.1, burst_cycles=2), CurrentSpike(probability=0.2),
              MissedCycle(probability=0.1))

    def run() -> list[np.ndarray]:
        env = FaultInjection(gym.make(KR5, scenario="random"), faults=faults)
        env.action_space.seed(1)
        obs, _ = env.reset(seed=9)
        out = []
        for _ in range(60):
            obs, _, _, _, info = env.step(env.action_space.sample())
            out.append(np.concatenate([np.ravel(v) for v in obs.values()]
                                      + [[info[f"fault_{f.name}_active"] for f in faults]]))
        return out

    for a, b in zip(run(), run(), strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("robot", ["kr5", "lwr4"])
def test_faulted_shielded_env_pickles_mid_episode(robot: str) -> None:
    """A shielded, faulted env (fault schedules, drift, the QP failure hook) pickled
    mid-episode continues exactly as the original."""
    import pickle

    from phri_envs.control import paper_policy

    if robot == "kr5":
        faults = (FTDropout(mode="nan", probability=0.2, burst_cycles=2),
                  FTBiasDrift(), CurrentSpike(probability=0.2), MissedCycle(probability=0.1))
        env = DetectorShield(FaultInjection(gym.make(KR5, scenario="random"), faults=faults))
    else:
        faults = (DistanceDropout(probability=0.2, burst_cycles=3),
                  QPSolverFailure(probability=0.2), MissedCycle(probability=0.1))
        injection = FaultInjection(gym.make(LWR4, scenario="random"), faults=faults)
        env = injection.attach(EnergyShield(injection))
    policy = paper_policy(env)
    obs, _ = env.reset(seed=3)
    for _ in range(20):
        obs = env.step(policy(obs))[0]
    twin = pickle.loads(pickle.dumps((env, policy)))
    for copy_env, copy_policy in ((env, policy), twin):
        rollout = []
        o = obs
        for _ in range(25):
            o, reward, _, _, info = copy_env.step(copy_policy(o))
            rollout.append(np.concatenate([np.ravel(v) for v in o.values()] + [[reward]] + [
                [info[f"fault_{f.name}_active"] for f in faults]]))
        if copy_env is env:
            reference = rollout
    for a, b in zip(reference, rollout, strict=True):
        np.testing.assert_array_equal(a, b)


def test_faults_suite_runs_end_to_end(monkeypatch: pytest.MonkeyPatch, tmp_path) -> None:
    """The phri-bench "faults" suite on short episodes: one row per condition, same keys,
    its tables and figure; every cycle of a QP failure is a braking step."""
    from baselines import suite_faults
    from phri_envs.bench.suite import SuiteOptions

    monkeypatch.setattr(suite_faults, "QUICK_SCENARIOS",
                        {"kr5": (("ee_hit", 0.2),), "lwr4": (("paper", 1.0),)})
    result = suite_faults.run(SuiteOptions(quick=True, seeds=(0, 1), workers=1,
                                           out_dir=tmp_path))
    n = sum(len(c) for c in suite_faults.CONDITIONS.values())
    assert result.name == "faults" and len(result.rows) == n
    assert len({tuple(r) for r in result.rows}) == 1
    by = {(r["robot"], r["condition"]): r for r in result.rows}
    assert by[("kr5", "none")]["fault_active_fraction"] == 0.0
    assert by[("kr5", "current_noise_x5")]["fault_active_fraction"] == 1.0
    qp = by[("lwr4", "qp_solver_failure")]
    failing_steps = round(qp["fault_active_fraction"] * qp["duration_s"] / 0.015)
    assert failing_steps > 0 and qp["qp_braking_steps"] >= failing_steps
    assert "| ft_dropout_nan |" in result.summary_md and result.figures[0].exists()
