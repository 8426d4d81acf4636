"""A third robot, defined here, gets an env with humans, metrics and scenarios from its files
(``tests/robots/planar3/``) and its :class:`RobotSpec` alone (``docs/extending.md``).

The arm has three joints, a tool, the sites ``flange`` and ``ft_sensor``, a ``home``
keyframe, torque actuators and joint torque sensors, and its scene holds the project's two
humans. Nothing in ``phri_envs`` names it: the LWR4's FRI-style torque interface and task env
serve it through the registry.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import phri_envs  # noqa: F401
from phri_envs.control import paper_policy
from phri_envs.core import iso_ts15066
from phri_envs.envs.lwr4_energy import LWR4EnergyEnv
from phri_envs.humans.scenarios import SCENARIOS, make_scenario
from phri_envs.robots import registry
from phri_envs.robots.lwr4 import LWR4InterfaceParams
from phri_envs.robots.registry import RobotSpec, TaskSpec
from phri_envs.shields import DetectorShield, EnergyShield
from phri_envs.sim.contact_model import contact_solref
from phri_envs.wrappers.faults import DistanceDropout, FaultInjection, FTDropout

FILES = Path(__file__).resolve().parent / "robots" / "planar3"

PLANAR3 = RobotSpec(
    name="planar3",
    title="three-joint test arm",
    scene_path=FILES / "scene.xml",
    robot_path=FILES / "planar3.xml",
    n_joints=3,
    interface="phri_envs.robots.lwr4:LWR4Interface",
    interface_params="phri_envs.robots.lwr4:LWR4InterfaceParams",
    control_period_s=0.01,
    end_effector_bodies=("tool",),
    payload_bodies=("tool",),
    env="phri_envs.envs.lwr4_energy:LWR4EnergyEnv",
    task=TaskSpec(points_from_home_m=((0.0, -0.1, 0.0), (0.0, 0.1, 0.0)), speed_m_s=0.3,
                  accel_m_s2=1.0, dwell_s=0.2, lead_in_accel_fraction=0.5),
    ft_sensor_site="ft_sensor",
    random_targets={0: ("tool", "link3"), 1: ("tool", "link2")},
    d_max_m=7.0,
)


@pytest.fixture
def planar3(monkeypatch: pytest.MonkeyPatch) -> RobotSpec:
    """The test robot, registered for one test."""
    monkeypatch.setitem(registry.ROBOT_REGISTRY, PLANAR3.name, PLANAR3)
    return PLANAR3


def _run(env: gym.Env) -> tuple[dict, list[dict], float]:
    """Zero torques (the interface compensates gravity) to the end; last info, the contact
    events, the peak contact force."""
    env.reset(seed=0)
    events, peak = [], 0.0
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    while True:
        obs, _, _, truncated, info = env.step(zero)
        assert env.observation_space.contains(obs)
        events += info["contact_events_started"]
        peak = max(peak, info["contact_force_n"])
        if truncated:
            return info, events, peak


@pytest.mark.parametrize("sensing", ["oracle", "depth"])
def test_the_third_robot_gets_an_env_with_humans_metrics_and_scenarios(
        planar3: RobotSpec, sensing: str) -> None:
    env = LWR4EnergyEnv(robot=planar3.name, scenario="ee_hit", distance_sensing=sensing,
                        interface=LWR4InterfaceParams(gravity_compensation=True))
    assert env.action_space.shape == (3,) and env.dt == pytest.approx(0.01)
    assert env.world.payload_bodies == ("tool",)
    assert env.world.masses.moving_mass_kg == pytest.approx(5.0)  # planar3.xml's links
    # Its human contacts are ISO/TS 15066 springs against this robot's effective mass.
    m_r = iso_ts15066.robot_effective_mass_kg(5.0, 0.2)
    hand = env.model.geom("human0/hands_fingers__hand_right").id
    region = iso_ts15066.BODY_REGIONS["hands_fingers"]
    np.testing.assert_allclose(env.model.geom_solref[hand], contact_solref(
        region, iso_ts15066.reduced_mass_kg(region.effective_mass_kg, m_r)))
    info, events, peak = _run(env)
    # A physical hit on the tool, seen by the contact ground truth, labelled by the scenario
    # and summarised at the end.
    assert [(e["robot_body"], e["region"], e["intent"]) for e in events] == [
        ("tool", "hands_fingers", "accidental")]
    assert 50.0 < peak < 280.0  # a hand at 1 m/s on a light arm: the ISO transient range
    assert env.runner.labels()[0].contact_class == "ee_collision"
    metrics = info["episode_metrics"]
    assert metrics["n_contact_events"] == 1
    assert metrics["min_human_distance_m"] < 0.0  # in contact, the geoms interpenetrate


def test_the_third_robots_random_scenarios_strike_its_own_targets(planar3: RobotSpec) -> None:
    rng = np.random.default_rng(4)
    targets = {e.target for _ in range(20) for e in SCENARIOS["random"](planar3.name, rng).events
               if e.kind == "hit"}
    assert targets and targets <= {"tool", "link2", "link3"}
    env = LWR4EnergyEnv(robot=planar3, scenario="random")
    env.reset(seed=3)
    assert {e.target for e in env.scenario.events if e.kind == "hit"} <= {"tool", "link2",
                                                                           "link3"}
    env.step(np.zeros(3, dtype=np.float32))


def test_what_the_third_robot_lacks_is_refused_by_name(planar3: RobotSpec) -> None:
    env = LWR4EnergyEnv(robot=planar3, scenario=None, distance_sensing="oracle")
    with pytest.raises(ValueError, match="no paper policy"):
        paper_policy(env)
    with pytest.raises(ValueError, match="scenario 'paper' is for"):
        make_scenario("paper", planar3.name)
    with pytest.raises(ValueError, match="EnergyShield needs an env of a robot"):
        EnergyShield(env)
    with pytest.raises(ValueError, match="DetectorShield needs an env of a robot"):
        DetectorShield(env)
    with pytest.raises(ValueError, match="ft_dropout applies to envs that observe"):
        FaultInjection(env, faults=(FTDropout(),))
    FaultInjection(env, faults=(DistanceDropout(),)).reset(seed=0)  # what it has, it gets
