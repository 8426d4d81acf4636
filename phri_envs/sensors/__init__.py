"""Sensors a real cell adds to a robot's own interface, simulated from the MuJoCo world.

- :mod:`~phri_envs.sensors.depth`: the LWR4 energy paper's distance sensing, three depth
  cameras and the human cluster (:class:`DepthSensingPipeline`): what ``EnergyShield`` and
  the LWR4 controllers get as the distance to the human.

A sensor reads the world and adds the noise, latency and gaps of the real device; it never
steers the world. Ground truth for comparison is :mod:`phri_envs.metrics`.
"""

from phri_envs.sensors.depth import (
    DEFAULT_LWR4_SENSORS,
    DepthNoise,
    DepthSensingConfig,
    DepthSensingPipeline,
    DepthSensor,
    DistanceReading,
)

__all__ = [
    "DEFAULT_LWR4_SENSORS",
    "DepthNoise",
    "DepthSensingConfig",
    "DepthSensingPipeline",
    "DepthSensor",
    "DistanceReading",
]
