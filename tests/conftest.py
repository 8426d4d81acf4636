"""Shared fixtures: the shipped robots' model files and compiled models."""

from __future__ import annotations

from pathlib import Path

import mujoco
import pytest

from phri_envs.robots.registry import KR5, LWR4, get_robot

#: The shipped robots (the registry also holds any a test registers).
ROBOTS = tuple(sorted((KR5.name, LWR4.name)))


@pytest.fixture(params=ROBOTS)
def robot(request: pytest.FixtureRequest) -> str:
    """Each shipped robot's name."""
    return str(request.param)


def robot_file(robot: str) -> Path:
    """The robot-only MJCF file of ``robot``."""
    return get_robot(robot).robot_path


def scene_file(robot: str) -> Path:
    """The scene file of ``robot``."""
    return get_robot(robot).scene_path


def load(path: Path) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """Compile a file and make its data."""
    model = mujoco.MjModel.from_xml_path(str(path))
    return model, mujoco.MjData(model)
