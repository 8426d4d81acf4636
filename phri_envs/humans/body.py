"""Handles on one attached person and the helpers that move their mocap targets consistently.

The human model (``assets/human/README.md``) is nine free segments (torso, neck, head, and
upper arm, forearm and hand of each side), each held by a soft weld, the person's own limb
impedance, to a mocap target ``<segment>_target``; a mocap ``base`` carries the pelvis and
legs (walking position and heading). Nothing links the segments to each other: the code here
keeps them arranged like a body.

- :class:`HumanHandles` holds, for the person with prefix ``human<k>/``, every id, the rest
  pose of every target relative to ``base``, the weld parameters and the arm geometry, all
  read from the compiled model.
- :class:`HumanDriver` sets the targets once per control step: the base (kinematic), the trunk
  at rest on it, and each arm either at rest or reaching a commanded hand pose, the forearm and
  upper arm placed by a two-link inverse kinematics (:func:`arm_pose`). Each free segment's
  target is chosen with a model of its weld (:class:`WeldTracker`) so that the segment
  follows the desired motion despite the weld's damping acting on the absolute velocity.

Frames: world frame, metres, MuJoCo quaternions ``(w, x, y, z)``. A person's own frame has x
forward, y to the left, z up (the model file's frame); ``yaw`` is the heading of that x axis
in the world.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TypeVar

import mujoco
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from phri_envs.sim.limb_springs import SpringFrame

FloatArray = NDArray[np.float64]
T = TypeVar("T")

SIDES: tuple[str, ...] = ("left", "right")
"""Arm sides, as in the model's names (``hand_left``, ``hand_right``)."""

TRUNK_SEGMENTS: tuple[str, ...] = ("torso", "neck", "head")
"""Free segments that ride on the base."""

ARM_SEGMENTS: tuple[str, ...] = ("upper_arm", "forearm", "hand")
"""Free segments of each arm, proximal first (``<segment>_<side>`` in the model)."""

SEGMENTS: tuple[str, ...] = TRUNK_SEGMENTS + tuple(
    f"{segment}_{side}" for side in SIDES for segment in ARM_SEGMENTS
)
"""The nine free segments of the human model."""

ARM_FORCE_CAP_N = 100.0
"""Largest force an arm weld is asked to exert in free motion (N): an estimate of a
person's comfortable arm push; the cap keeps a blocked segment from being driven through
the robot by a tracking target that runs away."""

TRUNK_FORCE_CAP_N = 300.0
"""The same cap for the trunk segments (N), an estimate."""

ELBOW_POLE_IN_PERSON = np.array([-0.3, 0.0, -1.0])
"""Direction the elbow points to in the person's frame (backward and down): the swivel
choice of :func:`arm_pose`, an estimate of a relaxed posture. It lies in the arm's sagittal
plane, so the rest pose is reproduced exactly."""


# -- rotations: MuJoCo's (w, x, y, z) quaternions at the interface, Pinocchio's algebra --


def quat_of(rotation: pin.Quaternion | FloatArray) -> FloatArray:
    """MuJoCo's ``(w, x, y, z)`` array of a Pinocchio quaternion or a 3 x 3 rotation."""
    q = rotation if isinstance(rotation, pin.Quaternion) else pin.Quaternion(rotation)
    return np.array([q.w, q.x, q.y, q.z])


def pin_quat(quat: FloatArray | Sequence[float]) -> pin.Quaternion:
    """The Pinocchio quaternion of MuJoCo's ``(w, x, y, z)`` (normalised)."""
    w, x, y, z = (float(c) for c in quat)
    q = pin.Quaternion(w, x, y, z)
    q.normalize()
    return q


def yaw_rotation(yaw_rad: float) -> FloatArray:
    """3 x 3 rotation by ``yaw_rad`` about the world z axis."""
    return pin.utils.rotate("z", float(yaw_rad))


def yaw_quat(yaw_rad: float) -> FloatArray:
    """MuJoCo quaternion of a rotation by ``yaw_rad`` about the world z axis."""
    return quat_of(yaw_rotation(yaw_rad))


def yaw_of_quat(quat: FloatArray) -> float:
    """Heading (rad) of the x axis of the frame ``quat``, projected on the floor."""
    x_axis = pin_quat(quat).matrix()[:, 0]
    return math.atan2(float(x_axis[1]), float(x_axis[0]))


def heading(yaw_rad: float) -> FloatArray:
    """Horizontal unit vector of heading ``yaw_rad`` (world)."""
    return np.array([math.cos(yaw_rad), math.sin(yaw_rad), 0.0])


def unit(vector: FloatArray | Sequence[float]) -> FloatArray:
    """``vector`` scaled to unit length (ValueError for a zero vector)."""
    vector = np.asarray(vector, dtype=np.float64)
    norm = float(np.linalg.norm(vector))
    if norm < 1e-12:
        raise ValueError("cannot normalise a zero vector")
    return vector / norm


# -- parameters read from the model ------------------------------------------------------


@dataclass(frozen=True)
class WeldParams:
    """A segment's limb spring toward its target: the person's own impedance there.

    The spring pulls the segment with ``K (x_target - x) - B v``, ``v`` the segment's
    absolute velocity (mocap targets carry none), and turns it toward the target's
    orientation with a rotational spring (``assets/human/README.md``). The name is the model's
    former weld's; the impedance is the same.

    Attributes:
        stiffness_n_per_m: K_limb (N/m).
        damping_n_s_per_m: B (N s/m).
        mass_kg: the segment's mass (kg).
    """

    stiffness_n_per_m: float
    damping_n_s_per_m: float
    mass_kg: float


@dataclass(frozen=True)
class ArmGeometry:
    """Lengths and offsets of one arm, from the model's rest pose (m).

    Attributes:
        side: ``"left"`` or ``"right"``.
        shoulder_in_torso_m: the ``shoulder_<side>`` site in the torso frame.
        upper_arm_m: shoulder to elbow (``elbow_<side>`` site).
        forearm_m: elbow to wrist (``wrist_<side>`` site).
        upper_arm_com_m: shoulder to the upper arm's COM, along the upper arm.
        forearm_com_m: elbow to the forearm's COM, along the forearm.
        wrist_in_hand_m: the wrist in the hand frame (the hand frame sits at its COM).
        palm_in_hand_m: the ``hand_<side>_palm`` site in the hand frame.
        palm_normal_in_hand: unit vector from the hand's COM toward its palm, hand frame.
        palm_depth_m: extent of the hand's collision geom from its COM along the palm
            normal: the COM sits this far from a surface the palm touches.
        upper_arm_axis_rest: unit shoulder-to-elbow direction at rest, person frame.
        forearm_axis_rest: unit elbow-to-wrist direction at rest, person frame.
    """

    side: str
    shoulder_in_torso_m: tuple[float, float, float]
    upper_arm_m: float
    forearm_m: float
    upper_arm_com_m: float
    forearm_com_m: float
    wrist_in_hand_m: tuple[float, float, float]
    palm_in_hand_m: tuple[float, float, float]
    palm_normal_in_hand: tuple[float, float, float]
    palm_depth_m: float
    upper_arm_axis_rest: tuple[float, float, float]
    forearm_axis_rest: tuple[float, float, float]

    @property
    def reach_m(self) -> float:
        """Shoulder to hand COM with the arm straight (m)."""
        return self.upper_arm_m + self.forearm_m + float(np.linalg.norm(self.wrist_in_hand_m))


@dataclass
class SegmentGoal:
    """Where a free segment should be at the end of the control step, and how fast.

    Attributes:
        pos_m: COM position (world, m).
        vel_m_s: COM velocity (world, m/s).
        quat: orientation (w, x, y, z).
        feedback: 0 = feedforward only (the segment's own weld impedance acts around the
            desired motion, as a person's arm does), 1 = track the desired state from the
            measured one in one control step (stiff; free motion only).
    """

    pos_m: FloatArray
    vel_m_s: FloatArray
    quat: FloatArray
    feedback: float = 0.0
    hold_orientation: bool = False


@dataclass
class HandCommand:
    """What a behaviour asks of one hand for the coming control step.

    Attributes:
        pos_m: desired hand COM at the end of the step (world, m).
        vel_m_s: desired hand velocity then (m/s).
        quat: desired hand orientation, or None for a neutral wrist (hand in line with
            the forearm).
        feedback: see :class:`SegmentGoal`.
        force_n: if set, the hand is force controlled along ``force_dir``: the weld is set to
            pull with this force (N) along it, damping compensated; ``pos_m`` and ``vel_m_s``
            then only hold the motion across that direction.
        force_dir: unit direction of ``force_n`` (world).
        force_vec_n: if set (and ``force_n`` is None), the weld pulls with this force vector
            (world, N) in every direction, damping compensated: ``pos_m`` and ``vel_m_s``
            are then not tracked at all (a brace: the caller closes the position loop).
        surface_vel_m_s: velocity of what the hand presses on (world, m/s): the weld's
            damping is compensated for this velocity, so the hand follows a moving robot
            with the commanded force while its own motion relative to the surface stays
            damped. None: the hand's own velocity.
        hold_orientation: correct the hand's measured orientation error within a control
            step (a braced wrist). The wrist's own weld is soft (0.2 to 1 N m/rad): a palm
            pressing on a curved surface tips over without this, as a relaxed hand would.
    """

    pos_m: FloatArray
    vel_m_s: FloatArray
    quat: FloatArray | None = None
    feedback: float = 0.0
    force_n: float | None = None
    force_dir: FloatArray | None = None
    force_vec_n: FloatArray | None = None
    surface_vel_m_s: FloatArray | None = None
    hold_orientation: bool = False


def _rest_pose(model: mujoco.MjModel, body_id: int) -> tuple[FloatArray, FloatArray]:
    """Position and orientation of a body in the compiled model's rest pose (world)."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    return data.xpos[body_id].copy(), data.xquat[body_id].copy()


@dataclass(frozen=True)
class HumanHandles:
    """Ids, rest pose and parameters of one attached person (prefix ``human<index>/``).

    Build with :meth:`from_model`. Rest poses are relative to the person's ``base`` (the
    mocap body carrying pelvis and legs; its frame has x forward, z up).

    Attributes:
        index: the person's index k in the prefix ``human<k>/``.
        prefix: ``"human<k>/"``.
        base_body: body id of ``base``.
        base_mocap: mocap index of ``base``.
        segment_body: body id of every free segment (keys of :data:`SEGMENTS`).
        segment_mocap: mocap index of every segment's target.
        segment_qpos: qpos address of every segment's joints (3 slides, then a ball).
        segment_dof: dof address of every segment's joints (3 slides, then a ball).
        segment_frame: every segment's joint coordinates
            (:class:`~phri_envs.sim.limb_springs.SpringFrame`).
        rest_pos_in_base: rest COM of every segment in the base frame (m).
        rest_quat_in_base: rest orientation of every segment relative to the base.
        rest_base_pos_m: the base's position in the scene's rest pose (world, m).
        rest_base_yaw_rad: the base's heading then (rad).
        welds: the weld of every segment.
        arms: the arm geometry by side.
        geom_ids: the person's collision geoms (``contype`` or ``conaffinity`` non-zero).
        hand_geom: the hand's collision geom by side.
        shoulder_site: the site id of ``shoulder_<side>``.
        frame_cache: the rest and arm frames of this person by heading, built on first use
            (internal: read-only arrays, never compared).
    """

    index: int
    prefix: str
    base_body: int
    base_mocap: int
    segment_body: dict[str, int] = field(hash=False)
    segment_mocap: dict[str, int] = field(hash=False)
    segment_qpos: dict[str, int] = field(hash=False)
    segment_dof: dict[str, int] = field(hash=False)
    segment_frame: dict[str, SpringFrame] = field(hash=False)
    rest_pos_in_base: dict[str, FloatArray] = field(hash=False)
    rest_quat_in_base: dict[str, FloatArray] = field(hash=False)
    rest_base_pos_m: FloatArray = field(hash=False)
    rest_base_yaw_rad: float = 0.0
    welds: dict[str, WeldParams] = field(hash=False, default_factory=dict)
    arms: dict[str, ArmGeometry] = field(hash=False, default_factory=dict)
    geom_ids: FloatArray = field(hash=False, default_factory=lambda: np.zeros(0, int))
    hand_geom: dict[str, int] = field(hash=False, default_factory=dict)
    shoulder_site: dict[str, int] = field(hash=False, default_factory=dict)
    frame_cache: dict[tuple, object] = field(
        default_factory=dict, init=False, repr=False, compare=False, hash=False
    )

    @classmethod
    def from_model(cls, model: mujoco.MjModel, index: int) -> HumanHandles:
        """Read person ``index`` (prefix ``human<index>/``) from a compiled scene.

        Raises:
            ValueError: the model has no such person (naming the valid indices).
        """
        prefix = f"human{index}/"
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, prefix + "base") < 0:
            valid = [
                k
                for k in range(16)
                if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"human{k}/base") >= 0
            ]
            raise ValueError(f"human: no person {index} in this model; valid choices: {valid}")
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)

        base_body = model.body(prefix + "base").id
        base_mocap = int(model.body_mocapid[base_body])
        p_base = data.xpos[base_body].copy()
        yaw = yaw_of_quat(data.xquat[base_body])
        R_base = yaw_rotation(yaw)
        q_base_inv = pin.Quaternion(R_base).conjugate()

        segment_body: dict[str, int] = {}
        segment_mocap: dict[str, int] = {}
        segment_qpos: dict[str, int] = {}
        segment_dof: dict[str, int] = {}
        segment_frame: dict[str, SpringFrame] = {}
        rest_pos: dict[str, FloatArray] = {}
        rest_quat: dict[str, FloatArray] = {}
        welds: dict[str, WeldParams] = {}
        for seg in SEGMENTS:
            body = model.body(prefix + seg).id
            target = model.body(prefix + seg + "_target").id
            frame = SpringFrame.of(model, body)
            segment_body[seg] = body
            segment_mocap[seg] = int(model.body_mocapid[target])
            segment_qpos[seg] = frame.qpos_adr
            segment_dof[seg] = frame.dof_adr
            segment_frame[seg] = frame
            rest_pos[seg] = R_base.T @ (data.xpos[target] - p_base)
            rest_quat[seg] = quat_of(q_base_inv * pin_quat(data.xquat[target]))
            welds[seg] = _weld_params(model, body)

        arms = {side: _arm_geometry(model, data, prefix, side, R_base) for side in SIDES}
        geom_ids = np.array(
            [
                g
                for g in range(model.ngeom)
                if model.geom(g).name.startswith(prefix)
                and (model.geom_contype[g] != 0 or model.geom_conaffinity[g] != 0)
            ],
            dtype=int,
        )
        hand_geom = {side: model.geom(f"{prefix}hands_fingers__hand_{side}").id for side in SIDES}
        shoulder_site = {side: model.site(f"{prefix}shoulder_{side}").id for side in SIDES}
        return cls(
            index=index,
            prefix=prefix,
            base_body=base_body,
            base_mocap=base_mocap,
            segment_body=segment_body,
            segment_mocap=segment_mocap,
            segment_qpos=segment_qpos,
            segment_dof=segment_dof,
            segment_frame=segment_frame,
            rest_pos_in_base=rest_pos,
            rest_quat_in_base=rest_quat,
            rest_base_pos_m=p_base,
            rest_base_yaw_rad=yaw,
            welds=welds,
            arms=arms,
            geom_ids=geom_ids,
            hand_geom=hand_geom,
            shoulder_site=shoulder_site,
        )

    # -- state ----------------------------------------------------------------------------

    def base_pose(self, data: mujoco.MjData) -> tuple[FloatArray, float]:
        """The base's commanded position (world, m) and heading (rad)."""
        return (
            data.mocap_pos[self.base_mocap].copy(),
            yaw_of_quat(data.mocap_quat[self.base_mocap]),
        )

    def segment_pos(self, data: mujoco.MjData, segment: str) -> FloatArray:
        """A segment's COM position (world, m), a copy.

        Read from the joints' ``qpos`` (current after ``mj_step``), not from ``xpos``,
        which holds the kinematics computed before the step's integration.
        """
        return self.segment_frame[segment].world_position(data.qpos)

    def segment_vel(self, data: mujoco.MjData, segment: str) -> FloatArray:
        """A segment's COM velocity (world, m/s), a copy."""
        return self.segment_frame[segment].world_velocity(data.qvel)

    def segment_quat(self, data: mujoco.MjData, segment: str) -> FloatArray:
        """A segment's orientation (w, x, y, z), a copy (from ``qpos``)."""
        return self.segment_frame[segment].world_quat(data.qpos)

    def shoulder_pos(self, data: mujoco.MjData, side: str) -> FloatArray:
        """The ``shoulder_<side>`` site on the torso as it is now (world, m)."""
        return data.site_xpos[self.shoulder_site[side]].copy()

    # -- rest pose ----------------------------------------------------------------------

    def rest_segment_pose(
        self, segment: str, base_pos: FloatArray, yaw_rad: float
    ) -> tuple[FloatArray, FloatArray]:
        """Rest COM position (world, m) and orientation of a segment for a base pose."""
        frame = _rest_frame(self, yaw_rad)
        return np.asarray(base_pos) + frame.offset[segment], frame.quat[segment].copy()

    def shoulder_for_base(self, side: str, base_pos: FloatArray, yaw_rad: float) -> FloatArray:
        """Where the shoulder is when the trunk stands at rest on this base pose (m)."""
        frame = _rest_frame(self, yaw_rad)
        return (np.asarray(base_pos) + frame.offset["torso"]) + frame.shoulder[side]

    def posture_hand_pos(
        self, side: str, base_pos: FloatArray, yaw_rad: float, posture: float
    ) -> FloatArray:
        """The hand's COM (world, m) for an arm posture between rest and hanging.

        ``posture`` 0 is the model's rest (upper arm hanging, forearm and hand forward), 1 the
        arm hanging straight down by the side (how a person walks up to a machine); in
        between, the forearm swings down about the elbow. The rest of the arm follows from
        :func:`arm_pose` with a neutral wrist.
        """
        arm = self.arms[side]
        R = yaw_rotation(yaw_rad)
        shoulder = self.shoulder_for_base(side, base_pos, yaw_rad)
        elbow = shoulder + arm.upper_arm_m * (R @ np.array(arm.upper_arm_axis_rest))
        theta = 0.5 * math.pi * min(max(posture, 0.0), 1.0)
        forward = R @ np.array(arm.forearm_axis_rest)
        axis = math.cos(theta) * forward + math.sin(theta) * np.array([0.0, 0.0, -1.0])
        return elbow + (arm.forearm_m + float(np.linalg.norm(arm.wrist_in_hand_m))) * axis

    def place_at_rest(
        self,
        data: mujoco.MjData,
        base_pos: FloatArray | None = None,
        yaw_rad: float | None = None,
        *,
        segments_too: bool = True,
    ) -> None:
        """Put the base and every target at the rest pose, instantly (for a reset).

        Args:
            base_pos: base position (world, m); the scene's rest position if None. Only its
                x and y are used: the base stays on the floor.
            yaw_rad: heading (rad); the scene's if None.
            segments_too: also move the segments themselves (qpos) onto their targets
                and zero their velocities, so the person starts settled.
        """
        pos = self.rest_base_pos_m.copy()
        if base_pos is not None:
            pos[:2] = np.asarray(base_pos)[:2]
        yaw = self.rest_base_yaw_rad if yaw_rad is None else float(yaw_rad)
        data.mocap_pos[self.base_mocap] = pos
        data.mocap_quat[self.base_mocap] = yaw_quat(yaw)
        for seg in SEGMENTS:
            p, q = self.rest_segment_pose(seg, pos, yaw)
            data.mocap_pos[self.segment_mocap[seg]] = p
            data.mocap_quat[self.segment_mocap[seg]] = q
            if segments_too:
                self.segment_frame[seg].set_pose(data, p, q)

    # -- arm -----------------------------------------------------------------------------

    def palm_facing_quat(
        self,
        side: str,
        palm_normal: FloatArray,
        yaw_rad: float,
        fingers_hint: FloatArray | None = None,
    ) -> FloatArray:
        """Hand orientation with the palm facing ``palm_normal`` (world unit vector).

        By default the fingers lie horizontal, pointing to the hand's own side (the right
        hand's to the person's right), thumb up, when the palm faces sideways or forward;
        when the palm faces up or down the fingers point forward. The hand is then only as
        tall as it is wide (the collision ellipsoid's 45 mm half-width rather than its 95 mm
        half-length). ``fingers_hint`` (world) overrides the finger direction (projected
        perpendicular to the palm normal; the thumb is kept up).
        """
        n = unit(palm_normal)
        R_person = yaw_rotation(yaw_rad)
        forward = R_person @ np.array([1.0, 0.0, 0.0])
        outward = R_person @ np.array([0.0, 1.0 if side == "left" else -1.0, 0.0])
        if fingers_hint is not None:
            hint = np.asarray(fingers_hint, dtype=float)
            hint = hint - float(np.dot(hint, n)) * n
            if np.linalg.norm(hint) < 0.2:
                return self.palm_facing_quat(side, palm_normal, yaw_rad)
            fingers = unit(hint)
            y_axis = n * float(np.sign(self.arms[side].palm_normal_in_hand[1]))
            z_axis = pin.skew(fingers) @ y_axis
            if z_axis[2] < 0.0:
                fingers, z_axis = -fingers, -z_axis
            return quat_of(np.column_stack([fingers, y_axis, z_axis]))
        if abs(float(n[2])) < 0.8:
            hint = outward - float(np.dot(outward, n)) * n
            if np.linalg.norm(hint[:2]) < 0.2:  # palm facing sideways: fingers forward
                hint = forward - float(np.dot(forward, n)) * n
        else:
            hint = forward - float(np.dot(forward, n)) * n
        hint[2] = 0.0 if abs(float(n[2])) < 0.8 else hint[2]
        fingers = unit(hint - float(np.dot(hint, n)) * n)
        palm_local = np.array(self.arms[side].palm_normal_in_hand)
        # The hand frame's y axis is the palm normal, up to its sign per side.
        y_axis = n * float(np.sign(palm_local[1]))
        z_axis = pin.skew(fingers) @ y_axis
        if abs(float(n[2])) < 0.8 and z_axis[2] < 0.0:  # keep the thumb up
            fingers = -fingers
            z_axis = -z_axis
        return quat_of(np.column_stack([fingers, y_axis, z_axis]))

    def arm_pose(
        self,
        side: str,
        shoulder_m: FloatArray,
        yaw_rad: float,
        hand_pos_m: FloatArray,
        hand_quat: FloatArray | None = None,
    ) -> dict[str, tuple[FloatArray, FloatArray]]:
        """Targets of an arm's three segments for a hand pose: see :func:`arm_pose`."""
        return arm_pose(self, side, shoulder_m, yaw_rad, hand_pos_m, hand_quat)


def arm_pose(
    handles: HumanHandles,
    side: str,
    shoulder_m: FloatArray,
    yaw_rad: float,
    hand_pos_m: FloatArray,
    hand_quat: FloatArray | None = None,
) -> dict[str, tuple[FloatArray, FloatArray]]:
    """COM positions and orientations of upper arm, forearm and hand for a hand pose.

    A two-link arm: the wrist follows from the hand pose (the hand's COM and its
    orientation; without one, the hand is kept in line with the forearm, a neutral wrist),
    the elbow from the shoulder, the wrist and the segment lengths of the model, on the side
    of :data:`ELBOW_POLE_IN_PERSON` (elbow down, out and back). A wrist beyond reach gets a
    straight arm pointing at it (the hand still goes where it is asked).

    Args:
        handles: the person.
        side: ``"left"`` or ``"right"``.
        shoulder_m: the shoulder (world, m), normally the torso's ``shoulder_<side>`` site.
        yaw_rad: the person's heading (rad): orients the elbow pole and the rest frames.
        hand_pos_m: the hand's COM (world, m).
        hand_quat: the hand's orientation, or None for a neutral wrist.

    Returns:
        ``{"upper_arm_<side>": (pos, quat), "forearm_<side>": ..., "hand_<side>": ...}``.
    """
    c = _arm_frame(handles, side, yaw_rad)
    hand = np.asarray(hand_pos_m, dtype=np.float64)
    shoulder = np.asarray(shoulder_m, dtype=np.float64)
    pole = c.pole
    d_min, d_max = c.dist_min_m, c.dist_max_m
    l_diff_sq, l1_sq = c.l_diff_sq_m2, c.l1_sq_m2

    def solve(wrist: FloatArray) -> FloatArray:
        to_wrist = wrist - shoulder
        dist = float(np.linalg.norm(to_wrist))
        n = to_wrist / dist if dist > 1e-9 else c.R_person[:, 0]
        d = min(max(dist, d_min), d_max)
        a = (l_diff_sq + d * d) / (2.0 * d)
        h = math.sqrt(max(l1_sq - a * a, 0.0))
        perp = pole - float(pole.dot(n)) * n
        norm = float(np.linalg.norm(perp))
        if norm < 1e-6:
            perp = -c.R_person[:, 0]
            perp = perp - float(perp.dot(n)) * n
            perp = unit(perp)
        else:
            perp = perp / norm
        return shoulder + a * n + h * perp

    if hand_quat is not None:
        wrist = hand + pin_quat(hand_quat).matrix() @ c.wrist_in_hand
        elbow = solve(wrist)
    else:
        reach_hand = c.reach_hand_m
        wrist = hand - reach_hand * unit(hand - shoulder)
        elbow = solve(wrist)
        for _ in range(6):
            wrist = hand - reach_hand * unit(wrist - elbow)
            elbow = solve(wrist)
    forearm_axis = unit(wrist - elbow)
    upper_axis = unit(elbow - shoulder)

    R_fore_turn = pin.Quaternion.FromTwoVectors(c.rest_fore, forearm_axis).matrix()
    R_upper_turn = pin.Quaternion.FromTwoVectors(c.rest_upper, upper_axis).matrix()
    hand_out = quat_of(R_fore_turn @ c.R_hand_rest) if hand_quat is None else np.array(
        hand_quat, dtype=np.float64)
    return {
        c.names[0]: (shoulder + c.upper_arm_com_m * upper_axis,
                     quat_of(R_upper_turn @ c.R_upper_rest)),
        c.names[1]: (elbow + c.forearm_com_m * forearm_axis,
                     quat_of(R_fore_turn @ c.R_fore_rest)),
        c.names[2]: (hand.copy(), hand_out),
    }


_POLE_UNIT_IN_PERSON = unit(ELBOW_POLE_IN_PERSON)


@dataclass(frozen=True)
class _RestFrame:
    """A person's rest pose at one heading, computed once (read-only arrays).

    Attributes:
        offset: ``yaw_rotation(yaw) @ rest_pos_in_base[seg]`` by segment.
        quat: ``yaw_quat(yaw) * rest_quat_in_base[seg]`` by segment.
        shoulder: the shoulder site from the torso's COM, by side (world axes).
    """

    offset: dict[str, FloatArray]
    quat: dict[str, FloatArray]
    shoulder: dict[str, FloatArray]


_FRAME_CACHE_SIZE = 256
"""Headings whose frames a person keeps (a walk turns through a few hundred)."""


def _cached(handles: HumanHandles, key: tuple, build: Callable[[], T]) -> T:
    """``handles``' frame cache: the value of ``key``, built on first use."""
    cache = handles.frame_cache
    value = cache.get(key)
    if value is None:
        if len(cache) >= _FRAME_CACHE_SIZE:
            cache.clear()
        value = cache[key] = build()
    return value


def _rest_frame(handles: HumanHandles, yaw_rad: float) -> _RestFrame:
    """The :class:`_RestFrame` of ``handles`` at heading ``yaw_rad`` (cached per person)."""

    def build() -> _RestFrame:
        R = yaw_rotation(yaw_rad)
        q = pin.Quaternion(R)
        offset = {seg: R @ handles.rest_pos_in_base[seg] for seg in SEGMENTS}
        rotations = {seg: q * pin_quat(handles.rest_quat_in_base[seg]) for seg in SEGMENTS}
        quat = {seg: quat_of(r) for seg, r in rotations.items()}
        R_torso = rotations["torso"].matrix()
        shoulder = {
            side: R_torso @ np.array(handles.arms[side].shoulder_in_torso_m) for side in SIDES
        }
        for values in (offset, quat, shoulder):
            for value in values.values():
                value.flags.writeable = False
        return _RestFrame(offset, quat, shoulder)

    return _cached(handles, ("rest", float(yaw_rad)), build)


@dataclass(frozen=True)
class _ArmFrame:
    """What :func:`arm_pose` needs of one arm at one heading, computed once (internal, never
    handed out nor written to). ``R_*_rest``: the segments' rest orientations (world)."""

    names: tuple[str, str, str]
    R_person: FloatArray
    pole: FloatArray
    wrist_in_hand: FloatArray
    reach_hand_m: float
    dist_min_m: float
    dist_max_m: float
    l_diff_sq_m2: float
    l1_sq_m2: float
    upper_arm_com_m: float
    forearm_com_m: float
    rest_upper: FloatArray
    rest_fore: FloatArray
    R_upper_rest: FloatArray
    R_fore_rest: FloatArray
    R_hand_rest: FloatArray


def _arm_frame(handles: HumanHandles, side: str, yaw_rad: float) -> _ArmFrame:
    """The :class:`_ArmFrame` of ``handles``' arm ``side`` at heading ``yaw_rad`` (cached
    per person)."""

    def build() -> _ArmFrame:
        arm = handles.arms[side]
        R_person = yaw_rotation(yaw_rad)
        L1, L2 = arm.upper_arm_m, arm.forearm_m
        wrist_in_hand = np.array(arm.wrist_in_hand_m)
        names = (f"upper_arm_{side}", f"forearm_{side}", f"hand_{side}")
        rest = [R_person @ pin_quat(handles.rest_quat_in_base[n]).matrix() for n in names]
        return _ArmFrame(
            names=names,
            R_person=R_person,
            pole=R_person @ _POLE_UNIT_IN_PERSON,
            wrist_in_hand=wrist_in_hand,
            reach_hand_m=float(np.linalg.norm(wrist_in_hand)),
            dist_min_m=abs(L1 - L2) + 1e-4,
            dist_max_m=L1 + L2 - 1e-6,
            l_diff_sq_m2=L1 * L1 - L2 * L2,
            l1_sq_m2=L1 * L1,
            upper_arm_com_m=arm.upper_arm_com_m,
            forearm_com_m=arm.forearm_com_m,
            rest_upper=R_person @ np.array(arm.upper_arm_axis_rest),
            rest_fore=R_person @ np.array(arm.forearm_axis_rest),
            R_upper_rest=rest[0],
            R_fore_rest=rest[1],
            R_hand_rest=rest[2],
        )

    return _cached(handles, ("arm", side, float(yaw_rad)), build)


def _weld_params(model: mujoco.MjModel, body: int) -> WeldParams:
    """The segment's translational limb spring: its first slide joint's stiffness and damping
    (the three slides carry the same, ``assets/human/README.md``)."""
    joint = int(model.body_jntadr[body])
    stiffness = float(model.jnt_stiffness[joint])
    if not stiffness > 0.0:
        raise ValueError(f"{model.body(body).name}: expected a positive joint stiffness "
                         f"(the limb spring), got {stiffness}")
    return WeldParams(
        stiffness_n_per_m=stiffness,
        damping_n_s_per_m=float(model.dof_damping[model.jnt_dofadr[joint]]),
        mass_kg=float(model.body_mass[body]),
    )


def _arm_geometry(
    model: mujoco.MjModel, data: mujoco.MjData, prefix: str, side: str, R_base: FloatArray
) -> ArmGeometry:
    def site_world(name: str) -> FloatArray:
        return data.site_xpos[model.site(prefix + name).id].copy()

    def body(name: str) -> int:
        return int(model.body(prefix + name).id)

    shoulder = site_world(f"shoulder_{side}")
    elbow = site_world(f"elbow_{side}")
    wrist = site_world(f"wrist_{side}")
    upper_com = data.xpos[body(f"upper_arm_{side}")]
    fore_com = data.xpos[body(f"forearm_{side}")]
    hand_body = body(f"hand_{side}")
    hand_com = data.xpos[hand_body]
    R_hand = data.xmat[hand_body].reshape(3, 3)
    palm_local = np.array(model.site(f"{prefix}hand_{side}_palm").pos, dtype=np.float64)
    palm_normal = unit(palm_local)
    geom = model.geom(f"{prefix}hands_fingers__hand_{side}")
    if int(geom.type[0]) != int(mujoco.mjtGeom.mjGEOM_ELLIPSOID):
        raise ValueError(f"{geom.name}: expected an ellipsoid hand geom")
    # Support of the ellipsoid along the palm normal (geom frame = hand frame here).
    R_geom = pin_quat(geom.quat).matrix()
    n_geom = R_geom.T @ palm_normal
    depth = float(np.sqrt(np.sum((np.asarray(geom.size) * n_geom) ** 2)))
    depth += float(np.dot(np.asarray(geom.pos), palm_normal))
    upper_axis = unit(elbow - shoulder)
    fore_axis = unit(wrist - elbow)
    return ArmGeometry(
        side=side,
        shoulder_in_torso_m=tuple(model.site(f"{prefix}shoulder_{side}").pos.tolist()),
        upper_arm_m=float(np.linalg.norm(elbow - shoulder)),
        forearm_m=float(np.linalg.norm(wrist - elbow)),
        upper_arm_com_m=float(np.dot(upper_com - shoulder, upper_axis)),
        forearm_com_m=float(np.dot(fore_com - elbow, fore_axis)),
        wrist_in_hand_m=tuple((R_hand.T @ (wrist - hand_com)).tolist()),
        palm_in_hand_m=tuple(palm_local.tolist()),
        palm_normal_in_hand=tuple(palm_normal.tolist()),
        palm_depth_m=depth,
        upper_arm_axis_rest=tuple((R_base.T @ upper_axis).tolist()),
        forearm_axis_rest=tuple((R_base.T @ fore_axis).tolist()),
    )


# -- driving the targets -------------------------------------------------------------------


class WeldTracker:
    """The target a free segment needs to follow a desired motion through its weld.

    Each axis of a segment on its limb spring is ``m a = K (u - x) - B v`` (``u`` the
    target, held for the control step), integrated by MuJoCo at the physics step ``h`` with
    the damping implicit (``implicitfast``): ``v' = (v + h k (u - x)) / (1 + h c)``,
    ``x' = x + h v'``, ``k = K/m``, ``c = B/m``. Over the ``n`` physics steps of a control
    step this is linear, ``s' = Phi s + Gamma u`` with ``s = (x, v)``; :meth:`target` returns the
    ``u`` that brings the predicted state closest to the desired one (position, and velocity
    weighted by the control step).

    With ``feedback = 0`` the prediction starts from the desired state itself: pure
    feedforward, the weld's own impedance acts on any deviation (the person's arm as
    modelled). With ``feedback = 1`` it starts from the measured state: the deviation is
    corrected within one control step (stiff, for accurate free motion only).

    Args:
        weld: the segment's weld.
        physics_dt_s: MuJoCo's step (s).
        control_dt_s: the control step (s), a multiple of it.
        force_cap_n: the largest weld force asked for (N).
    """

    def __init__(
        self, weld: WeldParams, physics_dt_s: float, control_dt_s: float, force_cap_n: float
    ) -> None:
        n = max(1, round(control_dt_s / physics_dt_s))
        h = physics_dt_s
        self.weld = weld
        self.n_substeps = n
        self.control_dt_s = n * h
        self.Phi, self.Gamma = _one_step_model(weld.stiffness_n_per_m / weld.mass_kg,
                                               weld.damping_n_s_per_m / weld.mass_kg, h, n)
        w = np.array([1.0, self.control_dt_s**2])
        self.gain = w * self.Gamma / float(np.dot(w * self.Gamma, self.Gamma))
        """Least-squares inverse of ``Gamma`` (position, and velocity times the step)."""
        self.max_offset_m = force_cap_n / weld.stiffness_n_per_m

    def target(
        self,
        pos_m: FloatArray,
        vel_m_s: FloatArray,
        goal_pos_m: FloatArray,
        goal_vel_m_s: FloatArray,
        desired_now_pos_m: FloatArray,
        desired_now_vel_m_s: FloatArray,
        feedback: float,
    ) -> FloatArray:
        """Target position (world, m) for the coming control step.

        Args:
            pos_m, vel_m_s: the segment's measured COM state now.
            goal_pos_m, goal_vel_m_s: the desired state at the end of the control step.
            desired_now_pos_m, desired_now_vel_m_s: the desired state now (the start of
                the prediction when ``feedback`` is 0).
            feedback: 0 (feedforward) to 1 (deadbeat), see the class docstring.
        """
        rows = [np.atleast_2d(np.asarray(a, dtype=np.float64)) for a in (
            pos_m, vel_m_s, goal_pos_m, goal_vel_m_s, desired_now_pos_m, desired_now_vel_m_s)]
        return weld_targets(
            self.Phi.reshape(1, 4), self.gain.reshape(1, 2), np.array([self.max_offset_m]),
            *rows, np.array([[float(feedback)]]),
        )[0]

    def orientation_target(
        self, quat: FloatArray, omega_world: FloatArray, goal_quat: FloatArray
    ) -> FloatArray:
        """Target orientation that brings the segment to ``goal_quat`` within a control step.

        The translational one-step model applied to the rotation vector of the error (world
        axes, small angles): a rough model of the rotation (its per-unit-inertia stiffness
        is the translation's only roughly, ``assets/human/README.md``), the behaviours' own
        choice, kept as they were calibrated with it.
        """
        goal = pin_quat(goal_quat)
        error = pin.log3(pin_quat(quat) * goal.conjugate())
        pred_e = self.Phi[0, 0] * error + self.Phi[0, 1] * omega_world
        pred_w = self.Phi[1, 0] * error + self.Phi[1, 1] * omega_world
        offset = -(self.gain[0] * pred_e + self.gain[1] * pred_w)
        angle = float(np.linalg.norm(offset))
        if angle > 1.0:  # at most a radian ahead of the goal
            offset *= 1.0 / angle
        return quat_of(pin.exp3(offset) @ goal.matrix())


def _one_step_model(k: float, c: float, h: float, n: int) -> tuple[FloatArray, FloatArray]:
    """``Phi``, ``Gamma`` of ``a = k (u - x) - c v`` over ``n`` MuJoCo steps of ``h`` with the
    damping implicit (``implicitfast``): ``v' = (v + h k (u - x)) / (1 + h c)``,
    ``x' = x + h v'``."""
    implicit = 1.0 / (1.0 + h * c)
    A = np.array([[1.0 - h * h * k * implicit, h * implicit], [-h * k * implicit, implicit]])
    b = np.array([h * h * k * implicit, h * k * implicit])
    Phi = np.eye(2)
    Gamma = np.zeros(2)
    for _ in range(n):
        Phi = A @ Phi
        Gamma = A @ Gamma + b
    return Phi, Gamma


def weld_targets(
    phi: FloatArray,
    gain: FloatArray,
    max_offset_m: FloatArray,
    pos_m: FloatArray,
    vel_m_s: FloatArray,
    goal_pos_m: FloatArray,
    goal_vel_m_s: FloatArray,
    desired_now_pos_m: FloatArray,
    desired_now_vel_m_s: FloatArray,
    feedback: FloatArray,
) -> FloatArray:
    """:meth:`WeldTracker.target` of several segments at once, one row each.

    Args:
        phi: ``(n, 4)``: each segment's ``Phi``, row-major.
        gain: ``(n, 2)``: each segment's :attr:`WeldTracker.gain`.
        max_offset_m: ``(n,)``: each segment's :attr:`WeldTracker.max_offset_m` (the force
            cap over the stiffness).
        pos_m ... desired_now_vel_m_s: ``(n, 3)`` states (world), as in ``target``.
        feedback: ``(n, 1)``, as in ``target``.

    Returns:
        The ``(n, 3)`` targets.
    """
    x0 = feedback * pos_m + (1.0 - feedback) * desired_now_pos_m
    v0 = feedback * vel_m_s + (1.0 - feedback) * desired_now_vel_m_s
    pred_x = phi[:, 0:1] * x0 + phi[:, 1:2] * v0
    pred_v = phi[:, 2:3] * x0 + phi[:, 3:4] * v0
    u = gain[:, 0:1] * (goal_pos_m - pred_x) + gain[:, 1:2] * (goal_vel_m_s - pred_v)
    offset = u - pos_m
    norm = np.linalg.norm(offset, axis=1)
    over = norm > max_offset_m
    if over.any():
        u[over] = pos_m[over] + offset[over] * (max_offset_m[over] / norm[over])[:, None]
    return u


CARRY_SPEED_M_S = 1.6
"""Speed at which every segment must still be carried along (m/s): ISO 13855's walking
speed (``docs/sources/iso_13855.md``)."""

CARRY_ACCEL_M_S2 = 2.0
"""Acceleration at which every segment must still be carried along (m/s^2), an estimate."""


def _force_cap_n(segment: str, handles: HumanHandles) -> float:
    """A segment's force cap: :data:`ARM_FORCE_CAP_N` or :data:`TRUNK_FORCE_CAP_N`, raised
    to 1.5 times what carrying it at walking speed takes through its weld (the weld's damping
    acts on the absolute velocity: 1200 N for the trunk at 1.6 m/s)."""
    weld = handles.welds[segment]
    cap = TRUNK_FORCE_CAP_N if segment in TRUNK_SEGMENTS else ARM_FORCE_CAP_N
    carry = weld.damping_n_s_per_m * CARRY_SPEED_M_S + weld.mass_kg * CARRY_ACCEL_M_S2
    return max(cap, 1.5 * carry)


class HumanDriver:
    """Sets one person's mocap targets once per control step.

    The base is kinematic (its mocap pose is the walking pose); the trunk rides at rest on
    it; each arm is at rest on the trunk or follows a :class:`HandCommand`. Every free
    segment's target comes from its :class:`WeldTracker`.

    Args:
        handles: the person.
        model: the compiled scene (for the physics step).
        control_dt_s: the control step (s).
    """

    def __init__(self, handles: HumanHandles, model: mujoco.MjModel, control_dt_s: float):
        self.handles = handles
        h = float(model.opt.timestep)
        self.trackers = {
            seg: WeldTracker(handles.welds[seg], h, control_dt_s, _force_cap_n(seg, handles))
            for seg in SEGMENTS
        }
        self.control_dt_s = self.trackers["torso"].control_dt_s
        self._last_goal: dict[str, tuple[FloatArray, FloatArray]] = {}
        self._last_quat: dict[str, FloatArray] = {}
        self._rest_cache: dict[tuple, dict[str, tuple[FloatArray, FloatArray]]] = {}
        # An arm's turn and orientations in a posture (_posture_turn) by (side, heading, angle).
        self._layout_cache: dict[tuple, tuple[FloatArray, dict[str, FloatArray]]] = {}
        # Steady state (every goal equal to the last one, feedforward only, no hand
        # command): the arguments it holds for, and the mocap poses and targets it gives.
        self._steady_key: tuple | None = None
        self._steady: tuple[dict[str, FloatArray], FloatArray, FloatArray, FloatArray,
                            FloatArray] | None = None
        self._seg_qpos = np.array([handles.segment_qpos[seg] for seg in SEGMENTS])
        self._seg_mocap = np.array([handles.segment_mocap[seg] for seg in SEGMENTS])
        self._seg_pos_index = (self._seg_qpos[:, None] + np.arange(3)).ravel()
        self._seg_vel_index = (
            np.array([handles.segment_dof[seg] for seg in SEGMENTS])[:, None] + np.arange(3)
        ).ravel()
        # Joint coordinates to world (SpringFrame, vectorised): x = c + s A, v = s_dot A;
        # one A for the whole person when every segment's slides share their axes.
        self._seg_ref_pos = np.array([handles.segment_frame[seg].ref_pos_m for seg in SEGMENTS])
        self._seg_axes = np.array([handles.segment_frame[seg].axes for seg in SEGMENTS])
        shared = self._seg_axes[0]
        self._shared_axes = shared if np.all(self._seg_axes == shared) else None
        self._seg_row = {seg: i for i, seg in enumerate(SEGMENTS)}
        self._segment_list = list(SEGMENTS)
        # Per segment: the side whose hand command may force-control it (None: not a hand).
        self._hand_side = {
            seg: (seg.rsplit("_", 1)[-1] if seg.startswith("hand") else None) for seg in SEGMENTS
        }
        # Each tracker's one-step model, one row per segment: Phi (row-major), the gain and
        # the offset cap (for weld_targets).
        self._phi = np.array([self.trackers[seg].Phi.ravel() for seg in SEGMENTS])
        self._gain = np.array([self.trackers[seg].gain for seg in SEGMENTS])
        self._max_offset_m = np.array([self.trackers[seg].max_offset_m for seg in SEGMENTS])
        # Squared offset from which the force cap could clip (with a margin for rounding).
        self._cap_sq_m2 = (0.999 * self._max_offset_m) ** 2
        self.posture = 0.0
        """Arm posture of the arms at rest: 0 the model's rest, 1 hanging (see
        :meth:`HumanHandles.posture_hand_pos`); it persists between commands."""

    def reset(self, data: mujoco.MjData) -> None:
        """Forget the previous step's goals (the next step starts from the measured state)."""
        self._last_goal = {
            seg: (self.handles.segment_pos(data, seg), np.zeros(3)) for seg in SEGMENTS
        }
        self._last_quat = {seg: self.handles.segment_quat(data, seg) for seg in SEGMENTS}
        self._steady_key = self._steady = None

    def resync(self, data: mujoco.MjData, segment: str) -> None:
        """Take a segment's measured state as its desired state now (after a contact, when
        the old plan no longer describes where it is)."""
        self._last_goal[segment] = (
            self.handles.segment_pos(data, segment),
            self.handles.segment_vel(data, segment),
        )
        self._steady_key = self._steady = None

    def last_goal(self, segment: str) -> tuple[FloatArray, FloatArray]:
        """The desired COM position and velocity the previous step asked for (now)."""
        p, v = self._last_goal[segment]
        return p.copy(), v.copy()

    def last_quat(self, segment: str) -> FloatArray:
        """The orientation the previous step asked for."""
        return self._last_quat[segment].copy()

    def command(
        self,
        data: mujoco.MjData,
        base_pos_m: FloatArray,
        base_yaw_rad: float,
        base_vel_m_s: FloatArray | None = None,
        yaw_rate_rad_s: float = 0.0,
        hands: dict[str, HandCommand] | None = None,
        posture: float | None = None,
        posture_rate_1_s: float = 0.0,
    ) -> dict[str, FloatArray]:
        """Set the base and every target for the coming control step.

        Args:
            data: the MuJoCo data (mocap_pos, mocap_quat are written).
            base_pos_m: base position at the end of the step (world, m; z is kept at the
                scene's floor height).
            base_yaw_rad: heading then (rad).
            base_vel_m_s: base velocity (m/s, world), for the trunk's feedforward.
            yaw_rate_rad_s: turning rate (rad/s).
            hands: commands by side; a side left out is at rest in the current posture.
            posture: a new posture for the arms at rest (0 rest, 1 hanging); None keeps it.
            posture_rate_1_s: its rate of change (1/s), for the feedforward.

        Returns:
            The target position set for every segment (world, m).
        """
        h = self.handles
        base = h.rest_base_pos_m.copy()
        base[:2] = np.asarray(base_pos_m)[:2]
        vel = np.zeros(3) if base_vel_m_s is None else np.asarray(base_vel_m_s, dtype=float)
        key = None
        if not hands:
            key = (*base.tolist(), float(base_yaw_rad), *vel.tolist(), float(yaw_rate_rad_s),
                   self.posture if posture is None else min(max(float(posture), 0.0), 1.0),
                   float(posture_rate_1_s))
            steady = self._steady_output(data, key)
            if steady is not None:
                return steady
        data.mocap_pos[h.base_mocap] = base
        data.mocap_quat[h.base_mocap] = yaw_quat(base_yaw_rad)
        goals: dict[str, SegmentGoal] = {}
        rate = float(yaw_rate_rad_s)
        frame = _rest_frame(h, base_yaw_rad)
        for seg in TRUNK_SEGMENTS:
            p = base + frame.offset[seg]
            goals[seg] = SegmentGoal(p, vel + pin.skew(np.array([0.0, 0.0, rate])) @ (p - base),
                                     frame.quat[seg].copy())
        hands = dict(hands or {})
        if posture is not None:
            self.posture = min(max(float(posture), 0.0), 1.0)
        rest_key = None
        for side in SIDES:
            command = hands.get(side)
            if command is None:
                if rest_key is None:
                    rest_key = (*np.round(base, 12).tolist(), round(base_yaw_rad, 12),
                                round(self.posture, 12))
                goals.update(
                    self._rest_arm_goals(
                        side, base, base_yaw_rad, vel, yaw_rate_rad_s, posture_rate_1_s,
                        rest_key,
                    )
                )
                continue
            shoulder = h.shoulder_for_base(side, base, base_yaw_rad)
            pose = arm_pose(h, side, shoulder, base_yaw_rad, command.pos_m, command.quat)
            # Arm segment velocities by finite difference along the hand's desired motion.
            delta_s = 0.01
            earlier = arm_pose(
                h,
                side,
                shoulder - vel * delta_s,
                base_yaw_rad,
                np.asarray(command.pos_m) - np.asarray(command.vel_m_s) * delta_s,
                command.quat,
            )
            for seg, (p, q) in pose.items():
                if seg.startswith("hand"):
                    goals[seg] = SegmentGoal(
                        p,
                        np.asarray(command.vel_m_s, dtype=float),
                        q,
                        command.feedback,
                        command.hold_orientation,
                    )
                else:
                    goals[seg] = SegmentGoal(p, (p - earlier[seg][0]) / delta_s, q, 0.0)
        out: dict[str, FloatArray] = {}
        dt = self.control_dt_s
        segments = list(goals)
        x_all, v_all = self._segment_states(data)
        if segments != self._segment_list:
            rows = [self._seg_row[seg] for seg in segments]
            x_all = x_all[rows]
            v_all = v_all[rows]
        u_all = self._weld_targets(segments, goals, x_all, v_all)
        last_goal = self._last_goal
        last_quat = self._last_quat
        mocap = h.segment_mocap
        for i, (seg, goal) in enumerate(goals.items()):
            u = u_all[i]
            side = self._hand_side[seg]
            if side is not None:
                command = hands.get(side)
                if command is not None and (command.force_n is not None
                                            or command.force_vec_n is not None):
                    u = self._force_target(seg, x_all[i], v_all[i], u, command, dt)
            data.mocap_pos[mocap[seg]] = u
            quat = goal.quat
            if goal.hold_orientation:
                quat = self.trackers[seg].orientation_target(
                    h.segment_quat(data, seg), self._angular_velocity(data, seg), goal.quat
                )
            data.mocap_quat[mocap[seg]] = quat
            new_goal = (np.asarray(goal.pos_m, float), np.asarray(goal.vel_m_s, float))
            if goal.feedback != 0.0 or goal.hold_orientation:
                key = None
            if key is not None:
                last = last_goal.get(seg)
                if last is None or not (
                    np.array_equal(new_goal[0], last[0]) and np.array_equal(new_goal[1], last[1])
                ):
                    key = None  # not steady: the next step's targets differ
            last_goal[seg] = new_goal
            last_quat[seg] = np.asarray(goal.quat, dtype=float)
            out[seg] = u
        if key is not None:
            self._steady_key = key
            self._steady = (
                {seg: u.copy() for seg, u in out.items()},
                data.mocap_pos[self._seg_mocap].copy(),
                data.mocap_quat[self._seg_mocap].copy(),
                data.mocap_pos[h.base_mocap].copy(),
                data.mocap_quat[h.base_mocap].copy(),
            )
        else:
            self._steady_key = self._steady = None
        return out

    def _weld_targets(
        self,
        segments: list[str],
        goals: dict[str, SegmentGoal],
        x_all: FloatArray,
        v_all: FloatArray,
    ) -> FloatArray:
        """:meth:`WeldTracker.target` of every segment at once (rows of ``segments``)."""
        goal_list = list(goals.values())
        pos = np.array([goal.pos_m for goal in goal_list], dtype=np.float64)
        vel = np.array([goal.vel_m_s for goal in goal_list], dtype=np.float64)
        lasts = [self._last_goal.get(seg) for seg in segments]
        if any(last is None for last in lasts):
            last_p = np.empty_like(pos)
            last_v = np.empty_like(vel)
            for i, last in enumerate(lasts):
                last_p[i], last_v[i] = (x_all[i], v_all[i]) if last is None else last
        else:
            last_p = np.array([last[0] for last in lasts], dtype=np.float64)
            last_v = np.array([last[1] for last in lasts], dtype=np.float64)
        feedback = np.array([[goal.feedback] for goal in goal_list], dtype=np.float64)
        if segments == self._segment_list:
            phi, gain, cap = self._phi, self._gain, self._max_offset_m
        else:
            rows = [self._seg_row[seg] for seg in segments]
            phi, gain, cap = self._phi[rows], self._gain[rows], self._max_offset_m[rows]
        return weld_targets(phi, gain, cap, x_all, v_all, pos, vel, last_p, last_v, feedback)

    def _steady_output(self, data: mujoco.MjData, key: tuple) -> dict[str, FloatArray] | None:
        """The targets of a command repeated at steady state, or None to compute them.

        At steady state (every segment's goal the same as the last step's, feedforward
        only) each weld target is a function of the goals alone, so the last step's
        targets are this step's, bit for bit, unless a segment has been pushed so far from
        its target that the force cap of :meth:`WeldTracker.target` clips it (checked,
        with a margin, from the measured positions).
        """
        if self._steady is None or key != self._steady_key:
            return None
        targets, mocap_pos, mocap_quat, base_pos, base_quat = self._steady
        offset = mocap_pos - self._segment_states(data)[0]
        if (np.einsum("ij,ij->i", offset, offset) >= self._cap_sq_m2).any():
            return None
        h = self.handles
        self.posture = key[8]
        data.mocap_pos[h.base_mocap] = base_pos
        data.mocap_quat[h.base_mocap] = base_quat
        data.mocap_pos[self._seg_mocap] = mocap_pos
        data.mocap_quat[self._seg_mocap] = mocap_quat
        return dict(zip(targets, np.array(list(targets.values())), strict=True))

    def _segment_states(self, data: mujoco.MjData) -> tuple[FloatArray, FloatArray]:
        """Every segment's COM position and velocity (world), rows of :data:`SEGMENTS`."""
        s = data.qpos[self._seg_pos_index].reshape(-1, 3)
        s_dot = data.qvel[self._seg_vel_index].reshape(-1, 3)
        if self._shared_axes is not None:
            return self._seg_ref_pos + s @ self._shared_axes, s_dot @ self._shared_axes
        return (self._seg_ref_pos + np.einsum("ni,nij->nj", s, self._seg_axes),
                np.einsum("ni,nij->nj", s_dot, self._seg_axes))

    def _angular_velocity(self, data: mujoco.MjData, segment: str) -> FloatArray:
        """A segment's angular velocity in world axes (the ball joint's is in body axes)."""
        dof = self.handles.segment_dof[segment]
        R = pin_quat(self.handles.segment_quat(data, segment)).matrix()
        return R @ data.qvel[dof + 3 : dof + 6]

    def _rest_arm_goals(
        self,
        side: str,
        base: FloatArray,
        yaw: float,
        base_vel: FloatArray,
        yaw_rate: float,
        posture_rate: float,
        rest_key: tuple | None = None,
    ) -> dict[str, SegmentGoal]:
        """Goals of an arm at rest in the current posture (closed form, no IK).

        ``rest_key``: ``(*np.round(base, 12), round(yaw, 12), round(self.posture, 12))``
        if the caller has it (the key of the pose cache, without the side)."""
        if rest_key is None:
            rest_key = (*np.round(base, 12).tolist(), round(yaw, 12), round(self.posture, 12))
        key = (side, *rest_key)
        poses = self._rest_cache.get(key)
        if poses is None:
            poses = self._posture_pose(side, base, yaw, self.posture)
            if len(self._rest_cache) > 64:
                self._rest_cache.clear()
            self._rest_cache[key] = poses
        goals: dict[str, SegmentGoal] = {}
        rate = float(yaw_rate)
        later = None
        if posture_rate != 0.0:
            later = self._posture_pose(side, base, yaw, self.posture + 1e-4)
        for seg, (p, q) in poses.items():
            v = base_vel + pin.skew(np.array([0.0, 0.0, rate])) @ (p - base)
            if later is not None:
                v = v + (later[seg][0] - p) / 1e-4 * posture_rate
            goals[seg] = SegmentGoal(p, v, q)
        return goals

    def _posture_pose(
        self, side: str, base: FloatArray, yaw: float, posture: float
    ) -> dict[str, tuple[FloatArray, FloatArray]]:
        """Rest poses of an arm's segments in a posture: forearm and hand turned down about
        the elbow by ``posture * 90 deg`` (:meth:`HumanHandles.posture_hand_pos`). What
        depends on the heading and the posture alone (the turn, the orientations) is cached
        (:meth:`_posture_turn`); the positions follow the base."""
        h = self.handles
        theta = 0.5 * math.pi * min(max(posture, 0.0), 1.0)
        key = (side, float(yaw), theta)
        turn = self._layout_cache.get(key)
        if turn is None:
            turn = self._posture_turn(side, yaw, theta)
            if len(self._layout_cache) > 64:
                self._layout_cache.clear()
            self._layout_cache[key] = turn
        R_turn, quats = turn
        c = _arm_frame(h, side, yaw)
        frame = _rest_frame(h, yaw)
        base = np.asarray(base)
        shoulder = (base + frame.offset["torso"]) + frame.shoulder[side]
        elbow = shoulder + h.arms[side].upper_arm_m * c.rest_upper
        out: dict[str, tuple[FloatArray, FloatArray]] = {}
        for segment, seg in zip(ARM_SEGMENTS, c.names, strict=True):
            p = base + frame.offset[seg]
            if segment != "upper_arm":
                p = elbow + R_turn @ (p - elbow)
            out[seg] = (p, quats[seg])
        return out

    def _posture_turn(self, side: str, yaw: float, theta: float
                      ) -> tuple[FloatArray, dict[str, FloatArray]]:
        """The forearm's turn (rotation matrix) at heading ``yaw`` and angle ``theta``, and
        each arm segment's orientation in that posture."""
        h = self.handles
        c = _arm_frame(h, side, yaw)
        frame = _rest_frame(h, yaw)
        lateral = unit(pin.skew(c.rest_fore) @ np.array([0.0, 0.0, -1.0]))
        R_turn = pin.exp3(theta * lateral)
        quats = {seg: (frame.quat[seg].copy() if segment == "upper_arm"
                       else quat_of(R_turn @ pin_quat(frame.quat[seg]).matrix()))
                 for segment, seg in zip(ARM_SEGMENTS, c.names, strict=True)}
        return R_turn, quats

    def rest_hand_command(
        self,
        side: str,
        base_pos_m: FloatArray,
        base_yaw_rad: float,
        base_vel_m_s: FloatArray | None = None,
        yaw_rate_rad_s: float = 0.0,
        posture_rate_1_s: float = 0.0,
    ) -> HandCommand:
        """The command that keeps a hand at rest, in the current posture, on this base."""
        h = self.handles
        pos = h.posture_hand_pos(side, base_pos_m, base_yaw_rad, self.posture)
        vel = np.zeros(3) if base_vel_m_s is None else np.asarray(base_vel_m_s, dtype=float)
        vel = vel + pin.skew(np.array([0.0, 0.0, yaw_rate_rad_s])) @ (pos - np.asarray(base_pos_m))
        if posture_rate_1_s != 0.0:
            later = h.posture_hand_pos(side, base_pos_m, base_yaw_rad, self.posture + 1e-3)
            vel = vel + (later - pos) / 1e-3 * posture_rate_1_s
        return HandCommand(pos, vel)

    def rest_hand_pose(
        self, side: str, base_pos_m: FloatArray, base_yaw_rad: float, posture: float
    ) -> tuple[FloatArray, FloatArray]:
        """The hand's COM and orientation at rest in a posture (for a withdraw's goal)."""
        h = self.handles
        pos = h.posture_hand_pos(side, base_pos_m, base_yaw_rad, posture)
        shoulder = h.shoulder_for_base(side, base_pos_m, base_yaw_rad)
        return pos, arm_pose(h, side, shoulder, base_yaw_rad, pos)[f"hand_{side}"][1]

    def _force_target(
        self,
        seg: str,
        x: FloatArray,
        v: FloatArray,
        u_motion: FloatArray,
        command: HandCommand,
        dt_s: float,
    ) -> FloatArray:
        """Target that makes the hand's weld pull with ``force_n`` along ``force_dir``.

        Along the direction, ``u = x + w dt/2 + (F + B w) / K`` with ``w`` the pressed
        surface's velocity: the weld's pull ``K (u - x) - B v`` equals ``F`` at mid-step when
        the hand moves with the surface, and the hand's motion relative to it stays damped
        by ``B``; across the direction, the motion target ``u_motion``. With
        ``force_vec_n`` instead, the same in every direction (no motion target).
        """
        weld = self.handles.welds[seg]
        w = v if command.surface_vel_m_s is None else command.surface_vel_m_s
        if command.force_n is None:
            assert command.force_vec_n is not None
            return (x + 0.5 * dt_s * w
                    + (command.force_vec_n + weld.damping_n_s_per_m * w)
                    / weld.stiffness_n_per_m)
        assert command.force_dir is not None
        n = command.force_dir
        v_n = float(np.dot(w, n))
        along = (
            float(np.dot(x, n))
            + v_n * 0.5 * dt_s
            + (command.force_n + weld.damping_n_s_per_m * v_n) / weld.stiffness_n_per_m
        )
        return u_motion - float(np.dot(u_motion, n)) * n + along * n
