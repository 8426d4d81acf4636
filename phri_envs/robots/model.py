"""Kinematics and dynamics of a robot with Pinocchio, read from the robot-only MJCF file.

One model, one source of truth for both engines: Pinocchio parses the same robot-only file
(``RobotSpec.robot_path``: ``kr5.xml``, ``lwr4.xml``) that MuJoCo simulates (its MJCF
parser reads only the first body tree, which is why those files hold the robot alone). The
parser also reads each joint's ``armature`` (added to M by ``crba`` as MuJoCo adds it),
``damping`` and ``frictionloss`` and turns every site into an operational frame, so
``flange``, ``ft_sensor`` and ``dh_base`` are frames here.

The class holds a Pinocchio ``Model`` and its ``Data`` and answers in the robot's world frame
(the MJCF world, which is the robot base frame: scenes put the base at the origin). Every
method takes the joint state explicitly. Kinematics are computed once per configuration,
Pinocchio's idiom (``computeJointJacobians`` and ``updateFramePlacements``, then cheap
getters): :meth:`RobotModel.update` computes them at ``q`` (the getters call it), and every
frame pose and Jacobian asked for at that same ``q`` is read from that one pass, whichever
consumer asks (a controller's task, its F/T compensation, its residual and admittance share
one model). They live in a ``Data`` of their own (``kinematics_data``), so the dynamics
methods, or a caller using :attr:`RobotModel.data` directly, never make them stale. No
MuJoCo import: controllers in ``control/`` use this on a real robot's encoder readings.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from phri_envs.core.assets import asset_path as asset_path  # re-export (old import path)
from phri_envs.robots.registry import RobotSpec, get_robot

FloatArray = NDArray[np.float64]

class RobotModel:
    """Pinocchio model of a fixed-base serial robot built from its robot-only MJCF file.

    Args:
        mjcf_path: path of the robot-only MJCF file.

    Attributes:
        model: the Pinocchio model (armature, damping and Coulomb friction included).
        data: the Pinocchio data buffers used by every method.
        nq: number of joint coordinates (all joints are revolute, so nq == nv).
        joint_names: actuated joint names, in configuration order.
    """

    def __init__(self, mjcf_path: str | Path) -> None:
        path = Path(mjcf_path)
        if not path.is_file():
            raise ValueError(f"mjcf_path: no such file {path}")
        self.model: pin.Model = pin.buildModelFromMJCF(str(path))
        _place_sites(self.model, path)
        self.data: pin.Data = self.model.createData()
        self.nq: int = int(self.model.nq)
        self.joint_names: tuple[str, ...] = tuple(self.model.names[1:])
        self.mjcf_path = path
        self.kinematics_data: pin.Data = self.model.createData()
        self._kinematics_q: bytes | None = None
        self._frame_ids: dict[str, int] = {}

    def __getstate__(self) -> dict[str, object]:
        """Pickled without ``data`` (scratch buffers, rebuilt on load): a pickled
        ``pin.Data`` loses its Cholesky workspace and ``pin.cholesky.decompose`` on it
        crashes the process (Pinocchio 4.1)."""
        state = self.__dict__.copy()
        del state["data"], state["kinematics_data"]
        state["_kinematics_q"] = None
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)
        self.data = self.model.createData()
        self.kinematics_data = self.model.createData()

    @classmethod
    def for_robot(cls, robot: str | RobotSpec) -> RobotModel:
        """Model of a registered robot: its name (``phri_envs.robots.registry``) or spec."""
        return cls(get_robot(robot).robot_path)

    # -- frames -------------------------------------------------------------------------

    def frame_id(self, frame: str) -> int:
        """Index of a Pinocchio frame (an MJCF body, joint or site name)."""
        fid = self._frame_ids.get(frame)
        if fid is None:
            if not self.model.existFrame(frame):
                names = sorted({f.name for f in self.model.frames})
                raise ValueError(f"frame: unknown {frame!r}; valid choices: {names}")
            fid = self._frame_ids[frame] = int(self.model.getFrameId(frame))
        return fid

    def update(self, q: FloatArray) -> None:
        """Compute the kinematics at ``q`` once: joint and frame placements and the joint
        Jacobians (``pin.computeJointJacobians``, ``pin.updateFramePlacements``); nothing
        when they are already at this ``q``. :meth:`frame_pose` and
        :meth:`frame_jacobian` call it."""
        q = self._q(q)
        key = q.tobytes()
        if key == self._kinematics_q:
            return
        data = self.kinematics_data
        pin.computeJointJacobians(self.model, data, q)
        pin.updateFramePlacements(self.model, data)
        self._kinematics_q = key

    def frame_pose(self, q: FloatArray, frame: str) -> tuple[FloatArray, FloatArray]:
        """Position (m) and rotation matrix of ``frame`` in the world frame at ``q``."""
        fid = self.frame_id(frame)
        self.update(q)
        oMf = self.kinematics_data.oMf[fid]
        return np.array(oMf.translation), np.array(oMf.rotation)

    def frame_jacobian(self, q: FloatArray, frame: str) -> FloatArray:
        """6 x n geometric Jacobian of ``frame``: (linear; angular) velocity in world axes.

        The linear part is the velocity of the frame's origin, both parts are expressed in
        world-aligned axes (Pinocchio's LOCAL_WORLD_ALIGNED), as in Mariotti et al. eq. (2).
        """
        fid = self.frame_id(frame)
        self.update(q)
        return pin.getFrameJacobian(self.model, self.kinematics_data, fid,
                                    pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)

    def frame_jdot_qdot(self, q: FloatArray, v: FloatArray, frame: str) -> FloatArray:
        """J_dot(q, v) v of ``frame``: its classical acceleration at zero joint acceleration.

        Six components, (linear; angular), world-aligned axes; the linear part is the
        second time derivative of the frame origin's position when q_ddot = 0.
        """
        fid = self.frame_id(frame)
        pin.forwardKinematics(self.model, self.data, self._q(q), self._q(v), np.zeros(self.nq))
        acc = pin.getFrameClassicalAcceleration(
            self.model, self.data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        return np.concatenate([acc.linear, acc.angular])

    # -- dynamics -----------------------------------------------------------------------

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """Joint-space inertia matrix M(q), armature included, symmetric."""
        M = pin.crba(self.model, self.data, self._q(q))
        return np.triu(M) + np.triu(M, 1).T

    def bias_forces(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """b(q, v) = C(q, v) v + g(q), in N m: MuJoCo's ``qfrc_bias``.

        Joint damping is not part of it (MuJoCo keeps it in ``qfrc_passive``); see
        :meth:`damping_forces`.
        """
        return np.array(pin.rnea(self.model, self.data, self._q(q), self._q(v), np.zeros(self.nq)))

    def gravity(self, q: FloatArray) -> FloatArray:
        """g(q), the joint torques that hold the robot still against gravity, in N m."""
        return np.array(pin.computeGeneralizedGravity(self.model, self.data, self._q(q)))

    def damping_forces(self, v: FloatArray) -> FloatArray:
        """Viscous joint torques -D v of the MJCF ``damping`` (MuJoCo's ``qfrc_passive``)."""
        return -np.asarray(self.model.damping) * self._q(v)

    # -- limits -------------------------------------------------------------------------

    @property
    def lower_limits_rad(self) -> FloatArray:
        """Lower joint limits (rad) from the MJCF ``range``."""
        return np.array(self.model.lowerPositionLimit)

    @property
    def upper_limits_rad(self) -> FloatArray:
        """Upper joint limits (rad) from the MJCF ``range``."""
        return np.array(self.model.upperPositionLimit)

    def _q(self, x: FloatArray) -> FloatArray:
        arr = np.asarray(x, dtype=np.float64)
        if arr.shape != (self.nq,):
            raise ValueError(f"joint vector: expected shape ({self.nq},), got {arr.shape}")
        return arr


def _place_sites(model: pin.Model, path: Path) -> None:
    """Give every MJCF site its exact frame: its body's frame composed with its pos/quat.

    Pinocchio 4.1's MJCF parser drops the sites of a body welded to the world (the KR5's
    ``dh_base``) and misplaces the sites of a fixed body nested in another fixed body (the
    KR5's ``ft_sensor`` on the tool, behind the Mini45): it omits the outer fixed body's
    offset. Body frames themselves come out right, so each site is re-placed from its body's
    frame here (MJCF quaternion order w x y z); orientation attributes other than ``quat``
    are rejected rather than guessed. ``tests/test_robot_model.py`` checks every site against
    MuJoCo.
    """
    root = ET.parse(path).getroot()
    for body in root.iter("body"):
        body_name = body.get("name")
        if body_name is None or not model.existFrame(body_name):
            continue
        body_id = model.getFrameId(body_name)
        parent = model.frames[body_id]
        for site in body.findall("site"):
            name = site.get("name")
            if name is None:
                continue
            unsupported = {"euler", "axisangle", "xyaxes", "zaxis"} & set(site.keys())
            if unsupported:
                raise ValueError(f"site {name!r}: orientation {sorted(unsupported)} unsupported")
            pos = np.array([float(x) for x in site.get("pos", "0 0 0").split()])
            w, x, y, z = (float(c) for c in site.get("quat", "1 0 0 0").split())
            rotation = pin.Quaternion(w, x, y, z).normalized().matrix()
            placement = parent.placement * pin.SE3(rotation, pos)
            if model.existFrame(name):
                frame = model.frames[model.getFrameId(name)]
                frame.placement = placement
                frame.parentJoint = parent.parentJoint
                frame.parentFrame = body_id
                model.frames[model.getFrameId(name)] = frame
            else:
                model.addFrame(
                    pin.Frame(name, parent.parentJoint, body_id, placement, pin.FrameType.OP_FRAME)
                )
