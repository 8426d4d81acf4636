"""What each robot is and exposes: the registry, the real interfaces, the Pinocchio model.

- :mod:`~phri_envs.robots.registry`: :class:`RobotSpec`, one per robot (``KR5``, ``LWR4``),
  and :func:`register_robot` for yours; every other module reads a robot's facts from it.
- :mod:`~phri_envs.robots.kr5`: the KR5's RSI interface (Mariotti et al. Sec. II).
- :mod:`~phri_envs.robots.lwr4`: the LWR4's FRI torque interface (any torque-controlled arm
  of the registry).
- :mod:`~phri_envs.robots.model`: the Pinocchio model read from the robot-only MJCF file.

Importing this package imports the registry only (no MuJoCo, no Pinocchio).
"""

from phri_envs.robots.registry import (
    KR5,
    LWR4,
    ROBOT_REGISTRY,
    RobotSpec,
    TaskSpec,
    get_robot,
    make_world,
    register_robot,
    robot_names,
)

__all__ = [
    "KR5",
    "LWR4",
    "ROBOT_REGISTRY",
    "RobotSpec",
    "TaskSpec",
    "get_robot",
    "make_world",
    "register_robot",
    "robot_names",
]
