"""The robot's segments as capsules and cylinders: the point C of the LWR4 energy paper's
eq. (2) on each.

Eq. (2) of the LWR4 energy paper defines the kinetic energy of "the robot segment i in the
direction of obstacle j" at "the closest point C belonging to the robot segment i". To find
C the controller needs the robot's own shape, not the simulator's: here it comes from the
collision geoms of the robot-only MJCF file as Pinocchio's MJCF parser reads them
(``pinocchio.buildGeomFromMJCF`` with ``GeometryType.COLLISION``, through the coal
library), one capsule per geom, fixed in its parent joint's frame:

- a capsule is taken as it is (axis along its local z, half-length and radius);
- a sphere is a capsule of zero length;
- a cylinder keeps its flat ends (``Capsule.flat_ends``): its nearest point to a point
  beyond an end lies on the end disc or its rim, not on a hemisphere, so that C, n and d
  are the simulator's (``mj_geomDistance``'s) for every shape here.

A segment is a robot body (``link1`` ... ``link7``, ``tool`` for the LWR4): the Pinocchio
frame a geom hangs from. Bodies that do not move (on the universe joint, the base) carry no
kinetic energy and are not segments. The LWR4's table (``lwr4.xml``; radii and lengths in
``assets/kuka_lwr4/README.md``): links 1 to 5 capsules, link 6 a sphere, link 7 and the
tool cylinders.

For a human point P the nearest point of a capsule (axis a -> b, radius r) is
C = A + min(r, |P - A|) u with A the point of the axis nearest P and u = (P - A) / |P - A|;
the distance is |P - A| - r (negative inside). For a cylinder, with s the position of P
along the axis and rho its distance from the axis line: C is at s clamped to the axis'
ends and rho clamped to r, so that beyond an end within the radius C lies on the end disc,
and beside the axis on the mantle; the distance is |P - C| outside and -min(r - rho, end
gap) inside. n = (P - C) / |P - C| outside, the direction of eq. (2) from C toward P; inside
(a point in penetration) C is P itself and n is taken from the axis (or the end face)
outward. A point on the axis itself of a capsule or sphere has no direction and is skipped.

Pure numpy and Pinocchio: no simulator.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from phri_envs.robots.model import RobotModel

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Gap from a capsule's axis (m) below which a point counts as on the axis: no direction.
ON_AXIS_M = 1e-9


@dataclass(frozen=True)
class Capsule:
    """One collision geom as a capsule in its parent joint's frame.

    Attributes:
        segment: the robot body it belongs to (Pinocchio frame name).
        geom: the MJCF geom name.
        joint_id: its parent joint (Pinocchio index, > 0).
        start_local_m, end_local_m: the axis' ends in the joint frame (m); equal for a
            sphere.
        radius_m: the radius (m).
        flat_ends: a cylinder (flat ends) rather than a capsule or sphere.
    """

    segment: str
    geom: str
    joint_id: int
    start_local_m: FloatArray
    end_local_m: FloatArray
    radius_m: float
    flat_ends: bool = False


@dataclass(frozen=True, eq=False)
class NearestOnCapsules:
    """Nearest points of capsules to human points, one row per (capsule, point) pair.

    Attributes:
        capsule: index of the capsule of each pair (into :attr:`RobotCapsules.capsules`).
        point: index of the human point of each pair.
        point_c_m: C, the capsule's surface point nearest the human point (world, m).
        direction: n, unit vector from the capsule toward the point (world).
        distance_m: |P - C| outside, negative inside the capsule (m).
    """

    capsule: IntArray
    point: IntArray
    point_c_m: FloatArray
    direction: FloatArray
    distance_m: FloatArray


class RobotCapsules:
    """The robot's moving collision geoms as capsules (module docstring).

    Args:
        robot_model: the robot's Pinocchio model; its MJCF file's collision geoms are read.
        segments: the bodies to keep (names); None: every moving body with a collision
            geom.

    Raises:
        ValueError: ``segments`` empty, or naming a body that is not a moving robot body
            with a collision geom (the message lists the valid names); a collision geom of
            a shape other than capsule, sphere or cylinder on a kept body.
    """

    def __init__(self, robot_model: RobotModel, segments: Sequence[str] | None = None) -> None:
        model = robot_model.model
        geometry = pin.buildGeomFromMJCF(model, str(robot_model.mjcf_path),
                                         pin.GeometryType.COLLISION)
        available: list[str] = []
        found: list[pin.GeometryObject] = []
        for obj in geometry.geometryObjects:
            if obj.parentJoint == 0:  # welded to the world: never moves
                continue
            name = model.frames[obj.parentFrame].name
            if name not in available:
                available.append(name)
            found.append(obj)
        if segments is not None:
            wanted = tuple(segments)
            unknown = [s for s in wanted if s not in available]
            if not wanted or unknown:
                raise ValueError(f"segments: {list(unknown) if wanted else 'empty'} names no "
                                 f"moving robot body with a collision geom; valid choices: "
                                 f"{available}")
        else:
            wanted = tuple(available)
        capsules: list[Capsule] = []
        for obj in found:
            segment = model.frames[obj.parentFrame].name
            if segment not in wanted:
                continue
            shape = obj.geometry
            kind = type(shape).__name__
            if kind in ("Capsule", "Cylinder"):
                half = float(shape.halfLength)
            elif kind == "Sphere":
                half = 0.0
            else:
                raise ValueError(f"segments: geom {obj.name!r} of {segment!r} is a {kind}; "
                                 "supported shapes: capsule, sphere, cylinder")
            placement = obj.placement  # in the parent joint's frame
            axis = np.asarray(placement.rotation)[:, 2]
            centre = np.asarray(placement.translation)
            capsules.append(Capsule(segment, obj.name, int(obj.parentJoint),
                                    centre - half * axis, centre + half * axis,
                                    float(shape.radius), flat_ends=kind == "Cylinder"))
        #: Every moving robot body with a collision geom, and those kept.
        self.available_segments: tuple[str, ...] = tuple(available)
        self.segments: tuple[str, ...] = tuple(s for s in available if s in wanted)
        self.capsules: tuple[Capsule, ...] = tuple(capsules)
        self.segment_of_capsule: IntArray = np.array(
            [self.segments.index(c.segment) for c in capsules], dtype=np.intp)
        self.joint_ids: tuple[int, ...] = tuple(sorted({c.joint_id for c in capsules}))
        #: Per capsule, its joint's index in :attr:`joint_ids`.
        self.joint_of_capsule: IntArray = np.array(
            [self.joint_ids.index(c.joint_id) for c in capsules], dtype=np.intp)
        self._start = np.array([c.start_local_m for c in capsules])
        self._end = np.array([c.end_local_m for c in capsules])
        self.radius_m: FloatArray = np.array([c.radius_m for c in capsules])
        self.flat_ends: NDArray[np.bool_] = np.array([c.flat_ends for c in capsules],
                                                     dtype=bool)
        #: Per moving segment, the indices of its capsules (empty: not kept).
        self.capsules_of_segment: dict[str, list[int]] = {
            name: [k for k, c in enumerate(capsules) if c.segment == name]
            for name in available}

    def axes_world(self, data: pin.Data) -> tuple[FloatArray, FloatArray]:
        """Each capsule's axis ends a, b in the world (m), from ``data.oMi`` (after a
        forward kinematics pass)."""
        starts = np.empty((len(self.capsules), 3))
        ends = np.empty_like(starts)
        for k, capsule in enumerate(self.capsules):
            oMi = data.oMi[capsule.joint_id]
            rotation, origin = oMi.rotation, oMi.translation
            starts[k] = origin + rotation @ self._start[k]
            ends[k] = origin + rotation @ self._end[k]
        return starts, ends

    def axes_from_joints(self, origin: FloatArray, rotation: FloatArray
                         ) -> tuple[FloatArray, FloatArray]:
        """Each capsule's axis ends a, b in the world (m), from the placements of the joints
        of :attr:`joint_ids` (origins (J, 3) and rotations (J, 3, 3), world)."""
        j = self.joint_of_capsule
        starts = origin[j] + np.einsum("kij,kj->ki", rotation[j], self._start)
        ends = origin[j] + np.einsum("kij,kj->ki", rotation[j], self._end)
        return starts, ends

    def nearest(
        self, starts: FloatArray, ends: FloatArray, points_m: FloatArray,
        pairs: tuple[IntArray, IntArray] | None = None,
    ) -> NearestOnCapsules:
        """C, n and the distance for (capsule, point) pairs (module docstring).

        Args:
            starts, ends: the axes from :meth:`axes_world`.
            points_m: (k, 3) human points (world, m).
            pairs: (capsule indices, point indices) to evaluate; None: every capsule with
                every point. Pairs whose point lies on the axis are dropped.
        """
        points = np.asarray(points_m, dtype=float).reshape(-1, 3)
        if pairs is None:
            capsule, point = (a.ravel() for a in np.meshgrid(
                np.arange(len(self.capsules)), np.arange(points.shape[0]), indexing="ij"))
        else:
            capsule, point = (np.array(a, dtype=np.intp) for a in pairs)  # copies
        axes = ends - starts
        lengths2 = np.einsum("ij,ij->i", axes, axes)
        a, axis, length2 = starts[capsule], axes[capsule], lengths2[capsule]
        p, radius = points[point], self.radius_m[capsule]
        # P's position along the axis (a fraction of it), free and clamped to its ends: A.
        s_free = np.einsum("ij,ij->i", p - a, axis) / np.where(length2 > 0.0, length2, 1.0)
        on_axis = a + np.minimum(np.maximum(s_free, 0.0), 1.0)[:, None] * axis
        flat = self.flat_ends[capsule]
        if flat.all():
            point_c, n, distance, keep = _nearest_flat(a, axis, length2, p, radius, s_free,
                                                       on_axis)
        else:
            point_c, n, distance, keep = _nearest_rounded(p, radius, on_axis)
            if flat.any():  # both shapes: each row takes its own
                f_point_c, f_n, f_distance, f_keep = _nearest_flat(
                    a, axis, length2, p, radius, s_free, on_axis)
                point_c = np.where(flat[:, None], f_point_c, point_c)
                n = np.where(flat[:, None], f_n, n)
                distance = np.where(flat, f_distance, distance)
                keep = np.where(flat, f_keep, keep)
        if not keep.all():
            capsule, point, point_c, n, distance = (
                x[keep] for x in (capsule, point, point_c, n, distance))
        return NearestOnCapsules(capsule, point, point_c, n, distance)


def _nearest_rounded(
    p: FloatArray, radius: FloatArray, on_axis: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.bool_]]:
    """C, n, distance and whether defined (the point off the axis) of capsules and spheres
    of these radii to points p, row by row, from the axis points A nearest them (module
    docstring); the rows not defined hold no values."""
    offset = p - on_axis
    gap = np.sqrt(np.einsum("ij,ij->i", offset, offset))
    keep = gap >= ON_AXIS_M
    n = _unit_rows(offset, gap, keep)
    point_c = on_axis + np.minimum(radius, gap)[:, None] * n
    return point_c, n, gap - radius, keep


def _nearest_flat(
    a: FloatArray, axis: FloatArray, length2: FloatArray, p: FloatArray, radius: FloatArray,
    s_free: FloatArray, on_axis: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.bool_]]:
    """As :func:`_nearest_rounded`, for cylinders (flat ends; axes a -> a + axis, squared
    lengths, the points' positions along the axes free and clamped)."""
    # The radial offset from the axis line and the overshoot past an end.
    radial = p - (a + s_free[:, None] * axis)
    rho = np.sqrt(np.einsum("ij,ij->i", radial, radial))
    length = np.sqrt(length2)
    overshoot = (np.abs(s_free - 0.5) - 0.5) * length  # > 0 beyond an end (m)
    off_axis = rho >= ON_AXIS_M
    beyond_end = overshoot > 0.0
    unit_radial = _unit_rows(radial, rho, off_axis)
    rim = on_axis + np.minimum(rho, radius)[:, None] * unit_radial
    delta = p - rim
    dist_out = np.sqrt(np.einsum("ij,ij->i", delta, delta))
    n = delta / np.where(dist_out > 0.0, dist_out, 1.0)[:, None]
    outside = (rho > radius) | beyond_end
    if outside.all():
        return rim, n, dist_out, off_axis | beyond_end
    # Inside: C is P; n toward the nearer of the mantle (radially out) and the end face
    # (along the axis, toward the nearer end).
    axis_unit = axis / np.where(length > 0.0, length, 1.0)[:, None]
    side = np.sign(np.einsum("ij,ij->i", p - on_axis, axis_unit))
    side = np.where(side == 0.0, 1.0, side)
    to_mantle, to_end = radius - rho, -overshoot
    inward_n = np.where(((to_mantle <= to_end) & off_axis)[:, None], unit_radial,
                        side[:, None] * axis_unit)
    n = np.where(outside[:, None], n, inward_n)
    point_c = np.where(outside[:, None], rim, p)
    distance = np.where(outside, dist_out, -np.minimum(to_mantle, to_end))
    return point_c, n, distance, off_axis | beyond_end


def _unit_rows(v: FloatArray, norm: FloatArray, defined: NDArray[np.bool_]) -> FloatArray:
    """v / norm row by row where defined, zeros elsewhere."""
    if defined.all():
        return v / norm[:, None]
    return np.divide(v, norm[:, None], out=np.zeros_like(v), where=defined[:, None])
