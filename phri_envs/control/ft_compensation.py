"""F/T sensor processing an integrator does: remove the tool's weight and the sensor's bias.

The Mini45 reads the wrench the outside world applies to the tool side, tool weight included
(``phri_envs.robots.kr5``). Knowing the tool's mass m and centre of mass c (sensor frame) and
the sensor's orientation R (world <- sensor) from the kinematics, the weight reads
w = (R^T m g, c x R^T m g); the human's wrench is the reading minus w minus the bias found
when the sensor was zeroed with no contact. Results in world axes, moments about the sensor
origin, ready for eqs. (11), (13), (18), (19) of Mariotti et al.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from phri_envs.robots.model import RobotModel

FloatArray = NDArray[np.float64]

#: Standard gravity in the world frame (m/s^2), z up.
GRAVITY_WORLD = np.array([0.0, 0.0, -9.81])


class ToolCompensation:
    """Gravity and bias compensation of the F/T wrench.

    Args:
        model: the robot's kinematics (frame ``sensor_frame`` must exist).
        tool_mass_kg: mass of everything behind the sensor's measuring face.
        tool_com_sensor_m: its centre of mass in the sensor frame (m).
        sensor_frame: the F/T sensor frame.
    """

    def __init__(self, model: RobotModel, tool_mass_kg: float, tool_com_sensor_m: FloatArray,
                 sensor_frame: str = "ft_sensor") -> None:
        if tool_mass_kg < 0:
            raise ValueError(f"tool_mass_kg: must be >= 0, got {tool_mass_kg}")
        self.model = model
        self.tool_mass_kg = float(tool_mass_kg)
        self.tool_com_sensor_m = np.asarray(tool_com_sensor_m, dtype=float)
        self._force_to_wrench = np.vstack([np.eye(3), pin.skew(self.tool_com_sensor_m)])
        self.sensor_frame = sensor_frame
        self.bias = np.zeros(6)

    def weight_in_sensor(self, q_rad: FloatArray) -> FloatArray:
        """The tool's weight as the sensor reads it at ``q_rad`` (N, N m; sensor frame)."""
        _, R = self.model.frame_pose(q_rad, self.sensor_frame)
        return self._weight(R)

    def _weight(self, R_world_sensor: FloatArray) -> FloatArray:
        # (f, c x f) with f the weight in the sensor frame: [I; [c]x] f.
        return self._force_to_wrench @ (R_world_sensor.T @ (self.tool_mass_kg * GRAVITY_WORLD))

    def zero(self, q_rad: FloatArray, wrench_sensor: FloatArray) -> None:
        """Zero the sensor with no contact: what is left besides the weight is bias."""
        self.bias = np.asarray(wrench_sensor, dtype=float) - self.weight_in_sensor(q_rad)

    def external(self, q_rad: FloatArray, wrench_sensor: FloatArray
                 ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The human's wrench in the sensor frame and in world axes (moment about the sensor
        origin; N, N m), and the sensor's orientation R (world <- sensor), from one
        forward-kinematics pass."""
        _, R = self.model.frame_pose(q_rad, self.sensor_frame)
        local = np.asarray(wrench_sensor, dtype=float) - self._weight(R) - self.bias
        return local, np.concatenate([R @ local[:3], R @ local[3:]]), R

    def external_in_sensor(self, q_rad: FloatArray, wrench_sensor: FloatArray) -> FloatArray:
        """The human's wrench in the sensor frame (N, N m)."""
        return self.external(q_rad, wrench_sensor)[0]

    def external_in_world(self, q_rad: FloatArray, wrench_sensor: FloatArray) -> FloatArray:
        """The human's wrench in world axes, moment about the sensor origin (N, N m)."""
        return self.external(q_rad, wrench_sensor)[1]
