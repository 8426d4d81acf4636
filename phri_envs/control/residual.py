"""Residual for a body collision during collaboration, Mariotti et al. eq. (18).

r_k,j = | k_m,j (i_k,j - i_off,j) | - | J_j^T(q_k) F_k |                              (18)

i the motor currents RSI gives (absolute values), i_off the last currents before the
collaboration started (the paper's choice, "canceling this from the actually measured motor
currents"), k_m,j the current-to-torque gain of drive j, J_j the j-th column of the 6 x 6
geometric Jacobian at the F/T sensor and F the wrench the human applies there (tool weight
removed, world axes, moment about the sensor point). With only the guiding hand on the tool,
r stays near zero; a collision on the body adds torque that the wrench does not explain.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from phri_envs.robots.model import RobotModel

FloatArray = NDArray[np.float64]


class CollaborationResidual:
    """Eq. (18).

    Args:
        model: the robot's kinematics.
        drive_gain_nm_per_a: k_m per joint (N m/A), the integrator's nominal drive data.
        sensor_frame: frame of the F/T sensor (``ft_sensor``).
    """

    def __init__(self, model: RobotModel, drive_gain_nm_per_a: tuple[float, ...],
                 sensor_frame: str = "ft_sensor") -> None:
        self.model = model
        self.k_m = np.asarray(drive_gain_nm_per_a, dtype=float)
        if self.k_m.shape != (model.nq,) or np.any(self.k_m <= 0):
            raise ValueError(f"drive_gain_nm_per_a: need {model.nq} positive values")
        self.sensor_frame = sensor_frame
        self.i_off: FloatArray | None = None

    def start(self, current_abs_a: FloatArray) -> None:
        """Store i_off: the last currents before the collaboration."""
        self.i_off = np.array(current_abs_a, dtype=float)

    def wrench_torque_nm(self, q_rad: FloatArray, wrench_world: FloatArray) -> FloatArray:
        """J^T(q) F per joint (N m): the joint torques the sensed wrench explains (signed)."""
        J = self.model.frame_jacobian(q_rad, self.sensor_frame)
        return J.T @ np.asarray(wrench_world)

    def __call__(self, q_rad: FloatArray, current_abs_a: FloatArray,
                 wrench_world: FloatArray, wrench_torque_nm: FloatArray | None = None
                 ) -> FloatArray:
        """r per joint (N m) for the currents and the human wrench (N, N m; world axes).

        ``wrench_torque_nm``: J^T F when the caller has it already (``wrench_torque_nm``).
        """
        if self.i_off is None:
            self.start(current_abs_a)
        assert self.i_off is not None
        if wrench_torque_nm is None:
            wrench_torque_nm = self.wrench_torque_nm(q_rad, wrench_world)
        explained = np.abs(wrench_torque_nm)
        return np.abs(self.k_m * (np.asarray(current_abs_a) - self.i_off)) - explained
