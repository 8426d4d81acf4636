"""Robot-human distance, ground truth: the simulator's nearest pair of collision geoms.

:class:`NearestDistance` gives the smallest signed distance between a set of robot collision
geoms and the human collision geoms, with the two closest points, from MuJoCo's narrow phase
(``mj_geomDistance`` and its ``fromto`` segment). A broad phase prunes the pairs first: for
geoms of bounding radii r_a, r_b whose centres are c apart, the surface distance is at least
``c - r_a - r_b``; pairs are tried in increasing order of that bound and the search stops
when the bound exceeds the best distance found, so a typical query calls the narrow phase on
a handful of the few hundred pairs.

:meth:`NearestDistance.nearby_pairs` gives, per robot geom, the nearest points of its k
nearest human geoms (the pairs of the LWR4 energy paper's eq. (7) per segment), and
:meth:`NearestDistance.segment_points` the same merged per robot segment (the oracle's
per-segment points). This is what the metrics (``human_distance_m``, eq. (7)'s pairs) and
the oracle distance and points of ``LWR4Energy-v1`` read. The sensed distance a controller
gets, the LWR4 energy paper's depth pipeline, is :mod:`phri_envs.sensors.depth`. It reads
``MjModel``/``MjData`` only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import NDArray
from scipy.spatial.distance import cdist

from phri_envs.core.spatial import unit_or_none

__all__ = ["NearbyPairs", "NearestDistance", "NearestPoints"]

FloatArray = NDArray[np.float64]

_GEOM_SPHERE = int(mujoco.mjtGeom.mjGEOM_SPHERE)
_GEOM_CAPSULE = int(mujoco.mjtGeom.mjGEOM_CAPSULE)
_GEOM_CYLINDER = int(mujoco.mjtGeom.mjGEOM_CYLINDER)


@dataclass(frozen=True)
class NearestPoints:
    """Nearest robot-human pair of collision geoms.

    Attributes:
        distance_m: Signed surface distance (negative in penetration), m; ``distmax_m``
            when every pair is farther (or there is no human), with no points then.
        robot_point_m, human_point_m: Closest points in the world frame, m (None if none).
        robot_geom, human_geom: Geom ids (-1 if none).
        robot_body: Body id of the robot geom (-1 if none).
        human: Index k of ``human<k>/`` (-1 if none).
    """

    distance_m: float
    robot_point_m: FloatArray | None = field(default=None, compare=False)
    human_point_m: FloatArray | None = field(default=None, compare=False)
    robot_geom: int = -1
    human_geom: int = -1
    robot_body: int = -1
    human: int = -1

    @property
    def found(self) -> bool:
        """Whether a pair closer than ``distmax_m`` was found."""
        return self.robot_geom >= 0

    @property
    def direction(self) -> FloatArray | None:
        """Unit vector from the robot point toward the human point (None if undefined).

        In penetration the narrow phase's segment runs the other way; the direction is then
        flipped so that it still points from the robot into the human.
        """
        if self.robot_point_m is None or self.human_point_m is None:
            return None
        unit = unit_or_none(self.human_point_m - self.robot_point_m, 1e-12)
        if unit is None:
            return None
        return unit if self.distance_m >= 0.0 else -unit


@dataclass(frozen=True, eq=False)
class NearbyPairs:
    """Robot-human geom pairs near each other, one row per pair (:meth:`NearestDistance.
    nearby_pairs`).

    Attributes:
        robot_geom, human_geom: geom ids (k,).
        distance_m: signed surface distance (k,), m (negative in penetration).
        robot_point_m, human_point_m: (k, 3) the two closest points, world frame, m.
    """

    robot_geom: NDArray[np.int64]
    human_geom: NDArray[np.int64]
    distance_m: FloatArray
    robot_point_m: FloatArray
    human_point_m: FloatArray

    def __len__(self) -> int:
        return int(self.robot_geom.size)

    def directions(self) -> FloatArray:
        """(k, 3) unit vectors from each robot point toward its human point; in penetration
        the narrow phase's segment runs the other way and is flipped (as
        :attr:`NearestPoints.direction`); zero where the points coincide."""
        delta = self.human_point_m - self.robot_point_m
        norm = np.sqrt(np.einsum("ij,ij->i", delta, delta))
        sign = np.where(self.distance_m >= 0.0, 1.0, -1.0)
        scale = np.divide(sign, norm, out=np.zeros_like(norm), where=norm > 1e-12)
        return delta * scale[:, None]


#: The empty result of :meth:`NearestDistance.nearby_pairs`.
_NO_PAIRS = NearbyPairs(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0),
                        np.zeros((0, 3)), np.zeros((0, 3)))


class NearestDistance:
    """Ground-truth nearest distance between robot geoms and human geoms (module docstring).

    Args:
        model: The compiled scene.
        robot_geoms: Robot collision geom ids to measure from (e.g. the end effector's).
        human_geoms: Human collision geom ids.
        human_of_geom: Human index per geom id (length ``model.ngeom``), for the result.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        robot_geoms: Sequence[int],
        human_geoms: Sequence[int],
        human_of_geom: Sequence[int] | NDArray[np.int64],
    ) -> None:
        self.robot_geoms = np.asarray(robot_geoms, dtype=np.int64)
        self.human_geoms = np.asarray(human_geoms, dtype=np.int64)
        self._r_robot = model.geom_rbound[self.robot_geoms].copy()
        self._r_human = model.geom_rbound[self.human_geoms].copy()
        self._radius_sum = self._r_robot[:, None] + self._r_human[None, :]
        self._human_of_geom = np.asarray(human_of_geom, dtype=np.int64)
        self._all_rows = np.arange(self.robot_geoms.size)
        self._human_list: list[int] = self.human_geoms.tolist()
        self._fromto = np.zeros(6)
        # Robot geoms as axis segments for nearby_pairs' bounds: half-length along the local
        # z axis, and the radius about it (capsules, cylinders, spheres; other shapes keep
        # their bounding sphere: half-length 0, radius rbound).
        types = model.geom_type[self.robot_geoms]
        size = model.geom_size[self.robot_geoms]
        axial = (types == _GEOM_CAPSULE) | (types == _GEOM_CYLINDER)
        self._half_length = np.where(axial, size[:, 1], 0.0)
        self._axis_radius = np.where(axial | (types == _GEOM_SPHERE), size[:, 0], self._r_robot)
        # Upper bound slack: a cylinder's surface may lie up to its radius beyond the
        # capsule of the same axis (at its ends).
        self._upper_slack = np.where(types == _GEOM_CYLINDER, size[:, 0], 0.0)

    def compute(
        self, model: mujoco.MjModel, data: mujoco.MjData, distmax_m: float = 10.0
    ) -> NearestPoints:
        """The nearest pair at the current geom poses (``data.geom_xpos``)."""
        return self.compute_many(model, data, (None,), distmax_m)[0]

    def compute_many(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        robot_subsets: Sequence[Sequence[int] | None],
        distmax_m: float = 10.0,
    ) -> list[NearestPoints]:
        """The nearest pair for each subset of the robot geoms, sharing one broad phase.

        Args:
            robot_subsets: Each an index list into ``robot_geoms`` (None: all of them).

        The broad phase: with centre distance c and bounding radii r_a, r_b, the surface
        distance of a pair lies in ``[c - r_a - r_b, c]`` (each primitive contains its
        centre). Only pairs whose lower bound is under the smallest upper bound can be
        nearest; they are tried in increasing order of the lower bound.
        """
        if self.robot_geoms.size == 0 or self.human_geoms.size == 0:
            return [NearestPoints(distance_m=distmax_m) for _ in robot_subsets]
        xpos = data.geom_xpos
        centre_dist = cdist(xpos[self.robot_geoms], xpos[self.human_geoms])
        lower = centre_dist - self._radius_sum
        results: list[NearestPoints] = []
        for subset in robot_subsets:
            if subset is None:
                rows = self._all_rows
                sub_lower, sub_upper = lower, centre_dist
            else:
                rows = np.asarray(subset, dtype=np.int64)
                # The nearest pair over all the geoms (a first subset None) is also this
                # subset's when its robot geom belongs to the subset.
                overall = results[0] if results and robot_subsets[0] is None else None
                if overall is not None and overall.found and bool(
                    np.any(self.robot_geoms[rows] == overall.robot_geom)
                ):
                    results.append(overall)
                    continue
                sub_lower, sub_upper = lower[rows], centre_dist[rows]
            bound = min(float(sub_upper.min()), float(distmax_m))
            candidates = np.flatnonzero(sub_lower.ravel() < bound)
            order = candidates[np.argsort(sub_lower.ravel()[candidates])]
            results.append(self._narrow(model, data, rows, sub_lower.ravel(), order, distmax_m))
        return results

    def nearby_pairs(
        self, model: mujoco.MjModel, data: mujoco.MjData, nearby_m: float,
        per_robot_geom: int, distmax_m: float = 10.0,
        robot_rows: Sequence[int] | None = None,
    ) -> NearbyPairs:
        """For each robot geom, its ``per_robot_geom`` nearest human geoms closer than
        ``nearby_m``, and always its nearest one (closer than ``distmax_m``).

        The nearest point of each nearby human geom, per robot geom: the points that eq.
        (7) of the LWR4 energy paper is evaluated toward (``metrics.energy``). One broad
        phase for all pairs (:meth:`_axis_bounds`): per robot geom, the k nearest lie under
        the k-th smallest upper bound (or ``nearby_m``) and the nearest under the smallest.
        The narrow phase (``mj_geomDistance``, with its ``fromto`` points) then runs in two
        rounds: first on each row's k pairs of smallest lower bound, whose distances
        tighten the row's bound (the k-th of them, or ``nearby_m`` past the nearest), then
        on the pairs whose lower bound is still under it; the k nearest of each row are
        kept.

        Args:
            robot_rows: indices into ``robot_geoms`` to search from (None: all).
        """
        if self.robot_geoms.size == 0 or self.human_geoms.size == 0 or per_robot_geom < 1:
            return _NO_PAIRS
        rows = self._all_rows if robot_rows is None else np.asarray(robot_rows, np.int64)
        lower, upper = self._axis_bounds(data, rows)
        n_rows, n_human = lower.shape
        nearby_m = float(nearby_m)
        k_eff = min(per_robot_geom, n_human)
        kth_upper = np.partition(upper, k_eff - 1, axis=1)[:, k_eff - 1]
        bound = np.minimum(np.maximum(np.minimum(kth_upper, nearby_m), upper.min(axis=1)),
                           float(distmax_m))
        robot_geoms = self.robot_geoms[rows]
        # Round 1: each row's k pairs of smallest lower bound (under the row's bound).
        row_1 = np.repeat(np.arange(n_rows), k_eff)
        human_1 = np.argpartition(lower, k_eff - 1, axis=1)[:, :k_eff].ravel()
        under = lower[row_1, human_1] < bound[row_1]
        row_1, human_1 = row_1[under], human_1[under]
        cap_1 = bound[row_1]
        dist_1, fromto_1 = self._distances(model, data, robot_geoms[row_1],
                                           self.human_geoms[human_1], cap_1)
        # The row's bound tightened: its k-th distance when k were found under the bound,
        # and past the nearest only nearby_m counts.
        found = dist_1 < cap_1
        kth = np.full(n_rows, -math.inf)
        np.maximum.at(kth, row_1[found], dist_1[found])
        kth[np.bincount(row_1[found], minlength=n_rows) < per_robot_geom] = math.inf
        nearest = np.full(n_rows, math.inf)
        np.minimum.at(nearest, row_1, dist_1)
        tight = np.minimum(np.minimum(bound, kth), np.maximum(nearby_m, nearest))
        # Round 2: the pairs whose lower bound is still under it.
        second = lower < tight[:, None]
        second[row_1, human_1] = False
        row_2, human_2 = np.nonzero(second)
        cap_2 = tight[row_2]
        dist_2, fromto_2 = self._distances(model, data, robot_geoms[row_2],
                                           self.human_geoms[human_2], cap_2)
        # The pairs found (a distance at its cap is the narrow phase's "farther") ...
        found_2 = dist_2 < cap_2
        cand_row = np.concatenate([row_1[found], row_2[found_2]])
        cand_human = np.concatenate([human_1[found], human_2[found_2]])
        dist = np.concatenate([dist_1[found], dist_2[found_2]])
        fromto = np.concatenate([fromto_1[found], fromto_2[found_2]])
        # ... per row nearest first: the first kept, the next per_robot_geom - 1 only
        # within nearby_m.
        order = np.lexsort((cand_human, dist, cand_row))
        row_sorted, dist_sorted = cand_row[order], dist[order]
        rank = np.arange(order.size) - np.searchsorted(row_sorted, row_sorted)
        keep = order[(rank < per_robot_geom) & ((rank == 0) | (dist_sorted < nearby_m))]
        return NearbyPairs(
            robot_geom=robot_geoms[cand_row[keep]],
            human_geom=self.human_geoms[cand_human[keep]],
            distance_m=dist[keep],
            robot_point_m=fromto[keep, :3],
            human_point_m=fromto[keep, 3:],
        )

    @staticmethod
    def _distances(model: mujoco.MjModel, data: mujoco.MjData, robot_geoms: NDArray[np.int64],
                   human_geoms: NDArray[np.int64], cap_m: FloatArray
                   ) -> tuple[FloatArray, FloatArray]:
        """``mj_geomDistance`` of each pair (capped: ``cap_m`` where farther) and its
        ``fromto`` points (k, 6)."""
        dist = np.empty(robot_geoms.size)
        fromto = np.empty((robot_geoms.size, 6))
        geom_distance = mujoco.mj_geomDistance
        for c, (g_robot, g_human, cap) in enumerate(zip(
                robot_geoms.tolist(), human_geoms.tolist(), cap_m.tolist(), strict=True)):
            dist[c] = geom_distance(model, data, g_robot, g_human, cap, fromto[c])
        return dist, fromto

    def _axis_bounds(self, data: mujoco.MjData, rows: NDArray[np.int64]
                     ) -> tuple[FloatArray, FloatArray]:
        """(rows, human geoms) lower and upper bounds of the surface distance: from each
        human geom's centre c to the robot geom's axis segment, a = |c - axis| - r_robot,
        lower a - rbound_human, upper a (+ a cylinder's radius): every primitive contains
        its centre and lies within its bounding sphere."""
        geoms = self.robot_geoms[rows]
        centre = data.geom_xpos[geoms]
        axis = data.geom_xmat[geoms].reshape(-1, 3, 3)[:, :, 2] * self._half_length[rows, None]
        human = data.geom_xpos[self.human_geoms]
        rel = human[None, :, :] - centre[:, None, :]  # (rows, H, 3)
        along = np.einsum("rhk,rk->rh", rel, axis)
        length2 = np.einsum("rk,rk->r", axis, axis)[:, None]
        s = np.clip(np.divide(along, length2, out=np.zeros_like(along),
                              where=length2 > 0.0), -1.0, 1.0)
        gap = rel - s[:, :, None] * axis[:, None, :]
        to_axis = np.sqrt(np.einsum("rhk,rhk->rh", gap, gap)) - self._axis_radius[rows, None]
        return to_axis - self._r_human[None, :], to_axis + self._upper_slack[rows, None]

    def segment_points(
        self, model: mujoco.MjModel, data: mujoco.MjData,
        segment_rows: Sequence[Sequence[int]], per_segment: int, within_m: float,
        distmax_m: float = 10.0,
    ) -> tuple[FloatArray, NDArray[np.bool_], FloatArray]:
        """Per segment (its robot geoms, rows into ``robot_geoms``), the nearest points of
        its ``per_segment`` nearest human geoms within ``within_m``, and always of its
        nearest one: (S, K, 3) points (world, m; zeros where invalid), (S, K) validity and
        (S, K) distances (m; inf where invalid), nearest first (:meth:`nearby_pairs` per
        geom, merged per segment)."""
        count = len(segment_rows)
        points = np.zeros((count, per_segment, 3))
        valid = np.zeros((count, per_segment), dtype=bool)
        dists = np.full((count, per_segment), math.inf)
        rows = [r for segment in segment_rows for r in segment]
        pairs = self.nearby_pairs(model, data, within_m, per_segment, distmax_m, rows)
        if not len(pairs):
            return points, valid, dists
        segment_of_geom = np.full(model.ngeom, -1, dtype=np.int64)
        for k, segment in enumerate(segment_rows):
            segment_of_geom[self.robot_geoms[np.asarray(segment, dtype=np.int64)]] = k
        segment = segment_of_geom[pairs.robot_geom]
        # Per (segment, human geom), the pair of the segment's geoms nearest to it ...
        order = np.lexsort((pairs.distance_m, pairs.human_geom, segment))
        key = segment[order] * model.ngeom + pairs.human_geom[order]
        order = order[np.concatenate(([True], key[1:] != key[:-1]))]
        # ... then per segment nearest first: the first kept, the others within within_m.
        order = order[np.lexsort((pairs.distance_m[order], segment[order]))]
        seg, dist = segment[order], pairs.distance_m[order]
        rank = np.arange(order.size) - np.searchsorted(seg, seg)
        keep = (rank < per_segment) & ((rank == 0) | (dist < within_m))
        seg, slot, pick = seg[keep], rank[keep], order[keep]
        points[seg, slot] = pairs.human_point_m[pick]
        valid[seg, slot] = True
        dists[seg, slot] = pairs.distance_m[pick]
        return points, valid, dists

    def _narrow(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        rows: NDArray[np.int64],
        lower_flat: FloatArray,
        order: NDArray[np.int64],
        distmax_m: float,
    ) -> NearestPoints:
        """Narrow phase over the candidate pairs, in increasing lower-bound order."""
        n_human = self.human_geoms.size
        best = float(distmax_m)
        best_pair = (-1, -1)
        best_fromto = np.zeros(6)
        robot_geoms = self.robot_geoms[rows].tolist()
        human_geoms = self._human_list
        for flat, bound in zip(order.tolist(), lower_flat[order].tolist(), strict=True):
            if bound >= best:
                break
            g_robot = robot_geoms[flat // n_human]
            g_human = human_geoms[flat % n_human]
            dist = mujoco.mj_geomDistance(model, data, g_robot, g_human, best, self._fromto)
            if dist < best:
                best = float(dist)
                best_pair = (g_robot, g_human)
                best_fromto[:] = self._fromto
        if best_pair[0] < 0:
            return NearestPoints(distance_m=best)
        return NearestPoints(
            distance_m=best,
            robot_point_m=best_fromto[:3].copy(),
            human_point_m=best_fromto[3:].copy(),
            robot_geom=best_pair[0],
            human_geom=best_pair[1],
            robot_body=int(model.geom_bodyid[best_pair[0]]),
            human=int(self._human_of_geom[best_pair[1]]),
        )


