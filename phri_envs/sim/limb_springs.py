"""Limb springs: joint springs whose rest pose follows a mocap target, kept in step with it.

The human model (``assets/human/README.md``) holds each free segment ``B`` (a child of the
world) on three slide joints and a ball joint, every one a spring-damper (MJCF
``stiffness`` and ``damping``), and gives it a mocap body ``B_target`` that the behaviours
move. MuJoCo's joint springs pull toward ``qpos_spring``, a model field: :class:`LimbSprings`
writes there the target's pose in the segment's joint coordinates, once per control step,
before the physics. The springs are passive forces (no constraint rows), so a segment at rest
can sleep through MuJoCo's own mechanism and costs nothing until it is woken: by MuJoCo, when
an awake body touches it; by :meth:`LimbSprings.sync`, when its target moved (its ``qvel``
nudged by ``mujoco.mjMINVAL``, MuJoCo's wake-on-perturbation). Between two syncs the targets
do not move, so nothing of this runs per physics substep.

Joint coordinates of a segment with reference position ``c`` and orientation ``q0`` (its
``body_pos`` and ``body_quat``, in the world): slide ``i`` moves the COM along its axis
``a_i`` (world), ``x = c + sum_i s_i a_i``; the ball joint's quaternion ``q_b`` is relative
to ``q0``, ``q = q0 q_b``. :class:`SpringFrame` converts both ways.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

TARGET_SUFFIX = "_target"
"""A segment ``B``'s target is the mocap body ``B + TARGET_SUFFIX``."""


@dataclass(frozen=True)
class SpringFrame:
    """Joint coordinates of one spring-held segment (module docstring).

    Attributes:
        body: the segment's body id.
        qpos_adr: qpos address of its first slide (then the other two, then the ball's 4).
        dof_adr: dof address of its first slide (3 slides, then the ball's 3).
        ref_pos_m: ``c``, the body's reference position (world, m).
        ref_quat: ``q0``, its reference orientation (w, x, y, z).
        axes: the slides' axes ``a_i`` as rows (world).
    """

    body: int
    qpos_adr: int
    dof_adr: int
    ref_pos_m: FloatArray
    ref_quat: FloatArray
    axes: FloatArray

    @classmethod
    def of(cls, model: mujoco.MjModel, body: int) -> SpringFrame:
        """The frame of ``body``, which must hang on 3 slides and a ball joint from the world.

        Raises:
            ValueError: the body has another joint layout or a parent other than the world.
        """
        name = model.body(body).name
        adr, num = int(model.body_jntadr[body]), int(model.body_jntnum[body])
        kinds = [int(model.jnt_type[j]) for j in range(adr, adr + num)]
        slide, ball = int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_BALL)
        if kinds != [slide, slide, slide, ball] or int(model.body_parentid[body]) != 0:
            raise ValueError(f"body {name!r}: expected 3 slide joints and a ball joint on a "
                             f"child of the world, got joint types {kinds}")
        rotation = np.empty(9)
        mujoco.mju_quat2Mat(rotation, model.body_quat[body])
        axes = model.jnt_axis[adr:adr + 3] @ rotation.reshape(3, 3).T
        return cls(body=body, qpos_adr=int(model.jnt_qposadr[adr]),
                   dof_adr=int(model.jnt_dofadr[adr]),
                   ref_pos_m=model.body_pos[body].copy(),
                   ref_quat=model.body_quat[body].copy(), axes=axes)

    def joint_position(self, pos_m: FloatArray) -> FloatArray:
        """Slide coordinates (m) that put the COM at ``pos_m`` (world)."""
        return self.axes @ (np.asarray(pos_m, dtype=np.float64) - self.ref_pos_m)

    def joint_quat(self, quat: FloatArray) -> FloatArray:
        """Ball quaternion that gives the segment the orientation ``quat`` (world)."""
        inverse, out = np.empty(4), np.empty(4)
        mujoco.mju_negQuat(inverse, self.ref_quat)
        mujoco.mju_mulQuat(out, inverse, np.asarray(quat, dtype=np.float64))
        return out

    def world_position(self, qpos: FloatArray) -> FloatArray:
        """COM position (world, m) of the joint coordinates in ``qpos`` (the whole vector)."""
        return self.ref_pos_m + qpos[self.qpos_adr:self.qpos_adr + 3] @ self.axes

    def world_quat(self, qpos: FloatArray) -> FloatArray:
        """Orientation (world, w x y z) of the joint coordinates in ``qpos``."""
        out = np.empty(4)
        mujoco.mju_mulQuat(out, self.ref_quat, qpos[self.qpos_adr + 3:self.qpos_adr + 7])
        return out

    def world_velocity(self, qvel: FloatArray) -> FloatArray:
        """COM velocity (world, m/s) of the joint velocities in ``qvel``."""
        return qvel[self.dof_adr:self.dof_adr + 3] @ self.axes

    def set_pose(self, data: mujoco.MjData, pos_m: FloatArray, quat: FloatArray) -> None:
        """Put the segment at ``pos_m`` with orientation ``quat`` (world), at rest."""
        data.qpos[self.qpos_adr:self.qpos_adr + 3] = self.joint_position(pos_m)
        data.qpos[self.qpos_adr + 3:self.qpos_adr + 7] = self.joint_quat(quat)
        data.qvel[self.dof_adr:self.dof_adr + 6] = 0.0


class LimbSprings:
    """Every spring-held segment of a model and its target (module docstring).

    A segment is a body ``B`` on 3 slides and a ball joint, child of the world, with a
    mocap body ``B_target``; other bodies (without such a target, or held otherwise, by a
    weld) are not limb springs.

    Args:
        model: the compiled model.

    Attributes:
        frames: one :class:`SpringFrame` per segment.
        target_mocap: the mocap index of each segment's target.
    """

    def __init__(self, model: mujoco.MjModel) -> None:
        frames: list[SpringFrame] = []
        mocap: list[int] = []
        for body in range(1, model.nbody):
            target = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY,
                                       model.body(body).name + TARGET_SUFFIX)
            if target < 0 or model.body_mocapid[target] < 0 or not _spring_held(model, body):
                continue
            frames.append(SpringFrame.of(model, body))
            mocap.append(int(model.body_mocapid[target]))
        self.frames = tuple(frames)
        self.target_mocap = np.array(mocap, dtype=np.int64)
        n = len(frames)
        self._ref_pos = np.array([f.ref_pos_m for f in frames]).reshape(n, 3)
        self._axes = np.array([f.axes for f in frames]).reshape(n, 3, 3)
        # Conjugate of each reference orientation, as the 4 x 4 matrix of its left product.
        self._left_inverse = np.array([_left_product(_conjugate(f.ref_quat)) for f in frames]
                                      ).reshape(n, 4, 4)
        qpos = np.array([f.qpos_adr for f in frames], dtype=np.int64).reshape(n, 1)
        self._spring_qpos = (qpos + np.arange(7)).ravel()  # 3 slides, then the ball's 4
        self._dof = np.array([f.dof_adr for f in frames], dtype=np.int64)
        self._tree = np.array([model.body_treeid[f.body] for f in frames], dtype=np.int64)
        self._pos = np.full((n, 3), np.nan)
        self._quat = np.full((n, 4), np.nan)

    def __len__(self) -> int:
        return len(self.frames)

    def sync(self, model: mujoco.MjModel, data: mujoco.MjData, wake: bool = True) -> None:
        """Set the springs' rest pose on the targets; wake the sleeping segments whose target
        moved (``wake``). Cheap when no target moved since the last call."""
        if not self.frames:
            return
        pos = data.mocap_pos[self.target_mocap]
        quat = data.mocap_quat[self.target_mocap]
        if np.array_equal(pos, self._pos) and np.array_equal(quat, self._quat):
            return  # no target moved (people at rest, steady phases)
        spring = np.empty((len(self.frames), 7))
        spring[:, :3] = np.einsum("nij,nj->ni", self._axes, pos - self._ref_pos)
        spring[:, 3:] = np.einsum("nij,nj->ni", self._left_inverse, quat)
        model.qpos_spring[self._spring_qpos] = spring.ravel()
        if wake:
            moved = np.any(pos != self._pos, axis=1) | np.any(quat != self._quat, axis=1)
            asleep = moved & (data.tree_asleep[self._tree] >= 0)
            if asleep.any():
                # MuJoCo wakes a sleeping tree whose velocity is not exactly zero.
                data.qvel[self._dof[asleep]] = mujoco.mjMINVAL
        self._pos[:] = pos
        self._quat[:] = quat

    def forget(self) -> None:
        """Make the next :meth:`sync` rewrite every rest pose (after a reset)."""
        self._pos[:] = np.nan
        self._quat[:] = np.nan


def _spring_held(model: mujoco.MjModel, body: int) -> bool:
    """The body hangs from the world on 3 slides and a ball joint (other bodies with a
    target, e.g. welded ones, are not limb springs)."""
    adr, num = int(model.body_jntadr[body]), int(model.body_jntnum[body])
    slide, ball = int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_BALL)
    kinds = [int(model.jnt_type[j]) for j in range(adr, adr + num)]
    return kinds == [slide, slide, slide, ball] and int(model.body_parentid[body]) == 0


def _conjugate(quat: FloatArray) -> FloatArray:
    return np.array([quat[0], -quat[1], -quat[2], -quat[3]])


def _left_product(q: FloatArray) -> FloatArray:
    """The matrix L(q) with ``q p = L(q) p`` for quaternions (w, x, y, z)."""
    w, x, y, z = q
    return np.array([[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])
