"""The robot registry (``phri_envs.robots.registry``): each spec agrees with its files, one
source per robot constant, and bad names are refused by name."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from phri_envs.control.supervisor import SupervisorParams
from phri_envs.humans.robot_view import RobotView
from phri_envs.robots import registry
from phri_envs.robots.kr5 import KR5InterfaceParams
from phri_envs.robots.registry import KR5, LWR4, get_robot, make_world, register_robot
from phri_envs.sim.world import bodies_beyond_site, robot_body_ids
from tests.conftest import ROBOTS


@pytest.mark.parametrize("name", ROBOTS)
def test_each_spec_agrees_with_its_files(name: str) -> None:
    spec = get_robot(name)
    world = make_world(name)
    model = world.model
    # One end effector: the bodies beyond the flange, which are also the ISO payload.
    assert spec.end_effector_bodies == bodies_beyond_site(model, spec.flange_site)
    assert spec.payload_bodies == world.payload_bodies == spec.end_effector_bodies
    assert world.joint_names == spec.joint_names
    assert tuple(model.body(b).name for b in robot_body_ids(model)) == spec.body_names
    # The home posture the controllers use is the file's keyframe.
    world.reset()
    np.testing.assert_allclose(world.q_rad, spec.home_q_rad)
    for site in (spec.flange_site, spec.tool_site, spec.grasp_site, spec.ft_sensor_site):
        if site is not None:
            assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site) >= 0, site
    view = RobotView(model, spec)
    for targets in spec.random_targets.values():
        for target in targets:
            view.validate_target(target)
    assert spec.interface_class.__name__.startswith(name.upper())
    assert spec.env_class.__module__.startswith("phri_envs.envs.")


def test_robot_constants_have_one_source() -> None:
    """The KR5's drive gains and RSI cycle, the LWR4's period and d_max: every default that
    uses them is the spec's."""
    from phri_envs.control.energy_qp import EnergyQPParams
    from phri_envs.control.filters import RSI_PERIOD_S
    from phri_envs.robots.kr5 import RSI_CYCLE_S
    from phri_envs.robots.lwr4 import FRI_CYCLE_S, LWR4InterfaceParams
    from phri_envs.sensors.depth import DepthSensingConfig

    assert KR5InterfaceParams().drive_gain_nm_per_a == KR5.drive_gain_nm_per_a
    assert SupervisorParams().drive_gain_nm_per_a == KR5.drive_gain_nm_per_a
    assert RSI_CYCLE_S == RSI_PERIOD_S == SupervisorParams().cycle_s == KR5.control_period_s
    assert FRI_CYCLE_S == LWR4InterfaceParams().cycle_s == EnergyQPParams().delta_t_s
    assert LWR4.control_period_s == FRI_CYCLE_S
    assert EnergyQPParams().d_max_m == DepthSensingConfig().max_distance_m == LWR4.d_max_m
    assert EnergyQPParams().posture_rad == LWR4.home_q_rad


def test_the_detector_shield_takes_the_interfaces_drive_gains() -> None:
    import dataclasses

    import gymnasium as gym

    import phri_envs  # noqa: F401
    from phri_envs.shields import DetectorShield

    gains = (20.0, 30.0, 12.0, 6.0, 9.0, 4.0)
    env = gym.make("phri_envs/KR5Collab-v1", scenario=None,
                   interface=dataclasses.replace(KR5InterfaceParams(),
                                                 drive_gain_nm_per_a=gains))
    shield = DetectorShield(env)
    assert shield.supervisor.params.drive_gain_nm_per_a == gains
    np.testing.assert_allclose(shield.supervisor.residual.k_m, gains)


def test_bad_names_are_refused_by_name(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ValueError, match=r"robot: unknown 'ur5'; valid choices: \['kr5', "):
        get_robot("ur5")
    with pytest.raises(ValueError, match="registered already"):
        register_robot(KR5)
    monkeypatch.setitem(registry.ROBOT_REGISTRY, "kr5", KR5)
    assert register_robot(KR5, replace=True) is KR5
    with pytest.raises(ValueError, match="module:attribute"):
        registry.load_entry_point("phri_envs.robots.kr5")
    with pytest.raises(ValueError, match="drive_gain_nm_per_a"):
        import dataclasses

        dataclasses.replace(KR5, drive_gain_nm_per_a=(1.0, 2.0))
