"""Bad input for every registered id: a ValueError that names the env and the bad entries,
clipping that is reported, unknown names listing the valid ones, impossible parameters
failing at ``gymnasium.make``; and simulator trouble truncating instead of raising."""

from __future__ import annotations

import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import phri_envs
from phri_envs.control import EnergyQPParams
from phri_envs.humans import SCENARIOS, Approach, Hit, Scenario, SoftPush
from phri_envs.robots.kr5 import KR5InterfaceParams
from phri_envs.robots.lwr4 import LWR4InterfaceParams
from phri_envs.shields import DetectorShield, EnergyShield

ROBOT_IDS = ("phri_envs/KR5Collab-v1", "phri_envs/LWR4Energy-v1")
_BAD_VALUES = [np.nan, np.inf, -np.inf]


@pytest.fixture(params=phri_envs.ENV_IDS)
def env(request: pytest.FixtureRequest) -> gym.Env:
    made = gym.make(str(request.param))
    made.reset(seed=0)
    yield made
    made.close()


@pytest.mark.parametrize("bad", _BAD_VALUES)
def test_non_finite_action_names_env_and_entries(env: gym.Env, bad: float) -> None:
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    action[1] = bad
    with pytest.raises(ValueError) as error:
        env.step(action)
    message = str(error.value)
    assert env.spec.id in message
    assert "[1]" in message and str(float(bad)) in message


@pytest.mark.parametrize("shape_change", [-1, +1])
def test_wrong_shape_action_names_env_and_shapes(env: gym.Env, shape_change: int) -> None:
    n = env.action_space.shape[0] + shape_change
    with pytest.raises(ValueError) as error:
        env.step(np.zeros(n, dtype=np.float32))
    message = str(error.value)
    assert env.spec.id in message and f"({n},)" in message
    assert str(env.action_space.shape) in message
    with pytest.raises(ValueError, match=re.escape(env.spec.id)):
        env.step(np.zeros((*env.action_space.shape, 1), dtype=np.float32))


@pytest.mark.parametrize("dtype", [np.complex128, np.bool_, np.str_, object])
def test_wrong_dtype_action_names_env_and_dtype(env: gym.Env, dtype: type) -> None:
    action = np.zeros(env.action_space.shape).astype(dtype)
    with pytest.raises(ValueError) as error:
        env.step(action)
    message = str(error.value)
    assert env.spec.id in message and "dtype" in message


def test_integer_and_float64_actions_are_taken(env: gym.Env) -> None:
    """Any real dtype of the right shape is a valid action (converted, not rejected)."""
    env.step(np.zeros(env.action_space.shape, dtype=np.int64))
    env.step(np.zeros(env.action_space.shape, dtype=np.float64))
    env.step(list(np.zeros(env.action_space.shape)))


@pytest.mark.parametrize("env_id", ROBOT_IDS)
def test_out_of_range_actions_are_clipped_and_flagged(env_id: str) -> None:
    """Three times the limit on joint 3 does exactly what the limit does (bit for bit), and
    ``info`` flags that joint."""
    def run(scale: float) -> tuple[list[np.ndarray], list[dict]]:
        env = gym.make(env_id, scenario=None)
        obs, _ = env.reset(seed=1)
        limit = env.action_space.high
        action = np.zeros_like(limit)
        action[2] = scale * limit[2]
        action[0] = -0.5 * limit[0]
        out, infos = [], []
        for _ in range(10):
            obs, _, _, _, info = env.step(action)
            out.append(np.concatenate([np.ravel(v) for v in obs.values()]))
            infos.append(info)
        return out, infos

    at_limit, infos_at = run(1.0)
    beyond, infos_beyond = run(3.0)
    for a, b in zip(at_limit, beyond, strict=True):
        np.testing.assert_array_equal(a, b)
    # At the float32 bound itself (which rounds up on some KR5 joints) nothing is flagged.
    assert not any(info["command_clipped"] for info in infos_at)
    for info in infos_beyond:
        assert info["command_clipped"] is True
        np.testing.assert_array_equal(info["command_clipped_joints"],
                                      np.arange(len(info["command_clipped_joints"])) == 2)
    assert sum(info["command_clipped"] for info in infos_beyond) == 10


def _lists_all(message: str, valid: list[str] | tuple[str, ...]) -> bool:
    return all(repr(name) in message or name in message for name in valid)


@pytest.mark.parametrize("env_id", ROBOT_IDS)
def test_unknown_scenario_lists_the_valid_ones(env_id: str) -> None:
    with pytest.raises(ValueError, match="scenario") as error:
        gym.make(env_id, scenario="stampede")
    assert _lists_all(str(error.value), sorted(SCENARIOS))


def test_unknown_sensing_backend_objective_robot_render_mode_list_valid_ones() -> None:
    with pytest.raises(ValueError, match="distance_sensing") as error:
        gym.make("phri_envs/LWR4Energy-v1", distance_sensing="lidar")
    assert _lists_all(str(error.value), ("depth", "oracle"))
    with pytest.raises(ValueError, match="solver") as error:
        EnergyQPParams(solver="gurobi")
    assert _lists_all(str(error.value), ("daqp", "osqp"))
    with pytest.raises(ValueError, match="objective") as error:
        gym.make("phri_envs/KR5HumanAdversary-v1", objective="win")
    assert "missed_detection" in str(error.value)
    with pytest.raises(ValueError, match="render_mode") as error:
        gym.make("phri_envs/KR5Collab-v1", render_mode="ascii")
    assert "rgb_array" in str(error.value)
    with pytest.raises(ValueError, match="command_mode") as error:
        KR5InterfaceParams(command_mode="torque")
    assert _lists_all(str(error.value), ("velocity", "position"))
    with pytest.raises(ValueError, match="ft_sampling") as error:
        KR5InterfaceParams(ft_sampling="median")
    assert _lists_all(str(error.value), ("mean", "last"))
    with pytest.raises(ValueError, match="target") as error:
        Hit(t_start_s=1.0, target="elbow", speed_m_s=1.0)
    assert "tool" in str(error.value) and "link1" in str(error.value)


def test_shields_refuse_the_other_robot() -> None:
    with pytest.raises(ValueError, match="KR5"):
        DetectorShield(gym.make("phri_envs/LWR4Energy-v1", scenario=None))
    with pytest.raises(ValueError, match="LWR4"):
        EnergyShield(gym.make("phri_envs/KR5Collab-v1", scenario=None))


def test_impossible_behaviour_parameters_fail_before_make() -> None:
    """A negative force or speed cannot even be written into a scenario."""
    with pytest.raises(ValueError, match="force_n"):
        SoftPush(t_start_s=1.0, duration_s=1.0, force_n=-5.0, direction=(1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="direction"):
        SoftPush(t_start_s=1.0, duration_s=1.0, force_n=5.0, direction=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="speed_m_s"):
        Hit(t_start_s=1.0, target="tool", speed_m_s=-1.0)
    with pytest.raises(ValueError, match=r"hold_force_n|hold_s"):
        Hit(t_start_s=1.0, target="tool", speed_m_s=1.0, hold_s=-1.0)
    with pytest.raises(ValueError, match="stop_distance_m"):
        Approach(t_start_s=1.0, speed_m_s=1.0, stop_distance_m=-0.3)
    with pytest.raises(ValueError, match="t_start_s"):
        Approach(t_start_s=-1.0, speed_m_s=1.0, stop_distance_m=0.3)


@pytest.mark.parametrize(("env_id", "kwargs", "argument"), [
    ("phri_envs/KR5Collab-v1", {"control_dt_s": 0.0125}, "control_dt_s"),
    ("phri_envs/KR5Collab-v1", {"control_dt_s": -0.012}, "control_dt_s"),
    ("phri_envs/LWR4Energy-v1", {"control_dt_s": 0.0155}, "control_dt_s"),
    ("phri_envs/LWR4Energy-v1", {"control_dt_s": 0.0}, "control_dt_s"),
    ("phri_envs/KR5Collab-v1", {"task_wait_tolerance_m": -0.01}, "task_wait_tolerance_m"),
    ("phri_envs/KR5Collab-v1", {"interface": LWR4InterfaceParams()}, "interface"),
    ("phri_envs/LWR4Energy-v1", {"interface": KR5InterfaceParams()}, "interface"),
    ("phri_envs/KR5Collab-v1", {"scenario": 3}, "scenario"),
    # A target the KR5 does not have, a person the scene does not have: caught at make, not
    # at the first reset.
    ("phri_envs/KR5Collab-v1",
     {"scenario": Scenario(events=[Hit(t_start_s=1.0, target="link7", speed_m_s=1.0)],
                           duration_s=10.0)}, "target"),
    ("phri_envs/KR5Collab-v1",
     {"scenario": Scenario(events=[Hit(t_start_s=1.0, target="tool", speed_m_s=1.0, human=5)],
                           duration_s=10.0)}, "human"),
    ("phri_envs/LWR4Energy-v1",
     {"scenario": Scenario(events=[Hit(t_start_s=1.0, target="tool", speed_m_s=1.0)],
                           duration_s=10.0, robot="kr5")}, "scenario"),
])
def test_impossible_parameters_fail_at_make(env_id: str, kwargs: dict, argument: str) -> None:
    with pytest.raises(ValueError, match=argument):
        gym.make(env_id, **kwargs)


def test_interface_parameters_fail_at_construction() -> None:
    with pytest.raises(ValueError, match="latency_cycles"):
        KR5InterfaceParams(latency_cycles=-1)
    with pytest.raises(ValueError, match="drive_gain_nm_per_a"):
        KR5InterfaceParams(drive_gain_nm_per_a=(25.0, 25.0, 16.0, 8.0, 8.0, 0.0))
    with pytest.raises(ValueError, match="torque_noise_std_nm"):
        LWR4InterfaceParams(torque_noise_std_nm=-1.0)


# -- simulator trouble ----------------------------------------------------------------------

@pytest.mark.parametrize("env_id", ROBOT_IDS)
@pytest.mark.parametrize("corruption", ["nan_qvel", "huge_qvel", "nan_qpos"])
def test_instability_truncates_with_sim_unstable(env_id: str, corruption: str,
                                                 tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """A non-finite or absurd state ends the episode with ``sim_unstable``, never an
    exception, behind the paper's shield too; the next reset starts a clean episode."""
    monkeypatch.chdir(tmp_path)  # MuJoCo logs its warnings to ./MUJOCO_LOG.TXT
    base = gym.make(env_id, scenario="random")
    env = DetectorShield(base) if "KR5" in env_id else EnergyShield(base)
    policy = phri_envs.control.paper_policy(env)
    obs, _ = env.reset(seed=5)
    for _ in range(5):
        obs, _, _, truncated, info = env.step(policy(obs))
        assert not truncated and info["sim_unstable"] is False
    data = env.unwrapped.data
    if corruption == "nan_qvel":
        data.qvel[2] = np.nan
    elif corruption == "huge_qvel":
        data.qvel[:] = 1e12
    else:
        data.qpos[1] = np.nan
    obs, _, terminated, truncated, info = env.step(policy(obs))
    assert truncated and not terminated
    assert info["sim_unstable"] is True and info["sim_unstable_reason"]
    assert "episode_metrics" in info
    obs, _ = env.reset(seed=6)
    for value in obs.values():
        assert np.isfinite(value).all()
    obs, _, _, truncated, info = env.step(policy(obs))
    assert not truncated and info["sim_unstable"] is False


@pytest.mark.parametrize("env_id", ("phri_envs/KR5HumanAdversary-v1",
                                    "phri_envs/LWR4HumanAdversary-v1"))
def test_adversary_out_of_range_hand_speed_is_flagged(env_id: str) -> None:
    env = gym.make(env_id)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    action[0] = 0.5
    assert env.step(action)[4]["hand_command_clipped"] is False
    action[0] = 10.0 * env.action_space.high[0]
    info = env.step(action)[4]
    assert info["hand_command_clipped"] is True
    assert info["hand_speed_m_s"] <= float(env.action_space.high[0]) + 1e-9


@pytest.mark.parametrize("env_id", phri_envs.ENV_IDS)
def test_the_former_version_is_refused_naming_the_current_one(env_id: str) -> None:
    """The v0 ids behaved otherwise (the env docstrings' version history): Gymnasium refuses
    them as deprecated and names the current version, rather than making the new env."""
    old = env_id.replace("-v1", "-v0")
    with pytest.raises(gym.error.DeprecatedEnv, match=re.escape(env_id.split("/")[1])):
        gym.make(old)
