"""Robot-human distance, ground truth: the simulator's nearest pair of collision geoms.

:class:`NearestDistance` gives the smallest signed distance between a set of robot collision
geoms and the human collision geoms, with the two closest points, from MuJoCo's narrow phase
(``mj_geomDistance`` and its ``fromto`` segment). A broad phase prunes the pairs first: for
geoms of bounding radii r_a, r_b whose centres are c apart, the surface distance is at least
``c - r_a - r_b``; pairs are tried in increasing order of that bound and the search stops
when the bound exceeds the best distance found, so a typical query calls the narrow phase on
a handful of the few hundred pairs.

This is what the metrics (``human_distance_m``, eq. (7)'s point C) and the oracle distance of
``LWR4Energy-v0`` read. The sensed distance a controller gets, the LWR4 energy paper's depth
pipeline, is :mod:`phri_envs.sensors.depth`. It reads ``MjModel``/``MjData`` only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import NDArray
from scipy.spatial.distance import cdist

from phri_envs.core.spatial import unit_or_none

__all__ = ["NearestDistance", "NearestPoints"]

FloatArray = NDArray[np.float64]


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


