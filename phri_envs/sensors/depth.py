"""The LWR4 energy paper's distance sensing: three depth cameras, the human cluster, d.

Sensing (:class:`DepthSensingPipeline`), after the energy paper, Sec. 4.1
Sensing (:class:`DepthSensingPipeline`), after the energy paper, Sec. 4.1
    "The distance between the robot and the human operator is computed using data from a
    set of 3 Kinects strategically placed around the workspace of the robot to avoid
    occlusions [...]. The robot and background are removed from the depth images then the
    related pointclouds are down sampled and combined together. Finally the cluster of the
    human operator is extracted from the resulting pointcloud and the minimum distance
    between the robot end-effector and the human operator is computed."

    Here each sensor is a pinhole depth camera (:class:`DepthSensor`) whose pixels are cast
    as rays with ``mujoco.mj_multiRay`` (no OpenGL) against the collision geoms and the
    static scene (floor, table: they occlude). The ray grid is a subsampled pixel grid: it
    stands for the paper's down-sampled cloud (one ray every 20 native pixels: 32 x 24
    rays, about 3 to 8 cm apart on a person 1.5 to 4 m away). Then:

    1. depth noise along the optical axis, sigma_z(z) of :class:`DepthNoise` (Kinect v1,
       averaged over a down-sampled point's pixels); depths outside the sensor's range
       return nothing;
    2. background removal: points on anything but a human geom are dropped (the static
       scene is known, as for the paper's background subtraction), and so are the points on
       robot geoms (the paper's robot removal);
    3. robot self-filter padding: human points closer than ``robot_filter_padding_m`` to a
       robot geom are dropped too, as a model-based self filter does with its padded robot
       model; so the sensed distance saturates near that padding in contact;
    4. the human cluster: the remaining points, each tagged with the human it hit (the
       simulator's semantic label replaces the paper's Euclidean clustering, which would
       find the same cluster for a person standing apart from the robot);
    5. the minimum distance from those points to the end-effector geoms (exact point to
       sphere / capsule / cylinder / box distances);
    6. per robot segment (``DepthSensingConfig.segment_bodies``, the energy paper's eq. (7)
       written per segment i), the distance from every point to that segment's geoms, and
       the segment's nearest points of the cloud: its nearest point, then the nearest one
       at least ``segment_point_separation_m`` (10 cm) from those taken, and so on, up to
       ``points_per_segment`` (8) within ``segment_points_within_m`` (7 m): the nearest
       points of the nearby parts of a person (a hand, the forearm, the chest), among
       which the nearest point jumps when a limb moves in.

    A refinement pass casts a second, dense ray patch (7 x 7 rays, 3 native pixels apart)
    around the coarse point nearest to the end effector in each sensor that sees the
    human, and one around its coarse point nearest to any segment when that is another:
    it recovers the dense cloud's minimum where it matters, at a fraction of the
    cost of a dense cast. Only rays that can meet a person are cast (exactly: the others
    could not return a human point); ``tests/test_metrics_distance.py`` checks that the
    culled and the full grid give the same points.

    Timing: the sensors capture together at ``rate_hz``; a capture's result is published
    ``latency_s`` later and held until the next publication (:meth:`update`). Without a
    human point the reading says so (status ``"no_human_points"``) and reports
    ``max_distance_m`` (the paper's d_max = 7 m: to the pipeline nobody is there) or, with
    ``on_no_human="hold"``, the last sensed distance. With ground-truth diagnostics on, a
    reading whose true nearest human point is seen by no sensor (hidden by the robot,
    another person or an object, or out of every field of view) has status
    ``"partially_occluded"``, and every reading carries the true distance and the error.

Ground truth, for the diagnostics only, is :class:`~phri_envs.metrics.distance.NearestDistance`
(the metrics' own); a controller never sees it. All of it reads ``MjModel``/``MjData`` only;
the noise comes from a NumPy ``Generator`` handed in (the env's sensing stream), so a seeded
episode senses the same distances.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import NDArray

from phri_envs.metrics.distance import NearestDistance
from phri_envs.robots.registry import LWR4
from phri_envs.sim.world import FLANGE_SITE, bodies_beyond_site, robot_body_ids

__all__ = [
    "DEFAULT_LWR4_SENSORS",
    "DepthNoise",
    "DepthSensingConfig",
    "DepthSensingPipeline",
    "DepthSensor",
    "DistanceReading",
    "moving_segments",
    "points_to_geoms_distance_m",
]

FloatArray = NDArray[np.float64]

_GEOM_SPHERE = int(mujoco.mjtGeom.mjGEOM_SPHERE)
_GEOM_CAPSULE = int(mujoco.mjtGeom.mjGEOM_CAPSULE)
_GEOM_CYLINDER = int(mujoco.mjtGeom.mjGEOM_CYLINDER)
_GEOM_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)


def points_to_geoms_distance_m(
    points_m: FloatArray,
    geom_types: Sequence[int],
    geom_sizes: FloatArray,
    geom_pos_m: FloatArray,
    geom_mat: FloatArray,
) -> FloatArray:
    """Signed distance of each point to the nearest of a few geoms (analytic), m.

    Supported geom types: sphere, capsule, cylinder, box (the robots' collision geoms).
    Negative inside a geom.

    Args:
        points_m: (n, 3) points, world frame.
        geom_types: MuJoCo ``mjtGeom`` of each geom.
        geom_sizes: (g, 3) MuJoCo ``geom_size`` rows.
        geom_pos_m: (g, 3) geom centres (``data.geom_xpos``).
        geom_mat: (g, 9) geom orientations (``data.geom_xmat``).
    """
    points = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
    best = np.full(points.shape[0], np.inf)
    for k, geom_type in enumerate(geom_types):
        rotation = np.asarray(geom_mat[k]).reshape(3, 3)
        local = (points - geom_pos_m[k]) @ rotation  # = R^T (p - c) row-wise
        size = geom_sizes[k]
        if geom_type == _GEOM_SPHERE:
            dist = np.linalg.norm(local, axis=1) - size[0]
        elif geom_type == _GEOM_CAPSULE:
            z = np.clip(local[:, 2], -size[1], size[1])
            dist = np.sqrt(local[:, 0] ** 2 + local[:, 1] ** 2 + (local[:, 2] - z) ** 2) - size[0]
        elif geom_type == _GEOM_CYLINDER:
            radial = np.sqrt(local[:, 0] ** 2 + local[:, 1] ** 2) - size[0]
            axial = np.abs(local[:, 2]) - size[1]
            outside = np.sqrt(np.maximum(radial, 0.0) ** 2 + np.maximum(axial, 0.0) ** 2)
            dist = outside + np.minimum(np.maximum(radial, axial), 0.0)
        elif geom_type == _GEOM_BOX:
            q = np.abs(local) - size
            outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
            dist = outside + np.minimum(q.max(axis=1), 0.0)
        else:
            raise ValueError(
                f"geom_types: type {geom_type} unsupported; valid choices: sphere, capsule, "
                "cylinder, box"
            )
        np.minimum(best, dist, out=best)
    return best


# ----------------------------------------------------------------------------- sensing


@dataclass(frozen=True)
class DepthNoise:
    """Axial depth noise of a Kinect v1 (structured light), an empirical model.

    ``sigma_z(z) = a + b (z - z0)^2`` (m) with z the depth along the optical axis: Nguyen,
    Izadi and Lovell, "Modeling Kinect Sensor Noise for Improved 3D Reconstruction and
    Tracking", 3DIMPVT 2012 (their fit for surfaces seen at 10 to 60 degrees: a = 1.2 mm,
    b = 1.9 mm/m^2, z0 = 0.4 m; about 4 mm at 1.5 m, 1 cm at 2.6 m). Khoshelham and Elberink
    (Sensors 2012) report the same quadratic growth, "a few millimetres at close range to
    about 4 cm at the maximum range". Lateral noise (0.8 px, under 3 mm at 2 m in the same
    study) and the disparity quantisation are neglected: both are below the ray grid's
    spacing. An estimate of the paper's sensors: the paper does not say which Kinect it
    used; the v1 was the one available then.

    Down-sampling: the paper down-samples each cloud, and a voxel-grid filter (PCL's, which
    the paper's cluster extraction [10] comes with) keeps each voxel's centroid, so a
    down-sampled point averages several pixels' depths. Its noise is
    ``sigma_z / sqrt(samples_per_point)``. A 1 to 2 cm voxel seen at 1.5 to 2.5 m holds
    some 10 to 40 native pixels, but the Kinect computes depth by correlating 9 x 9 pixel
    windows of its speckle pattern, so neighbouring pixels' errors are strongly correlated:
    4 independent samples per point is an estimate, not a measurement.

    Attributes:
        sigma_offset_m: a, m.
        sigma_quadratic_per_m: b, 1/m.
        reference_depth_m: z0, m.
        samples_per_point: Independent depth samples averaged into one down-sampled point.
    """

    sigma_offset_m: float = 0.0012
    sigma_quadratic_per_m: float = 0.0019
    reference_depth_m: float = 0.4
    samples_per_point: float = 4.0

    def sigma_m(self, depth_m: FloatArray) -> FloatArray:
        """Standard deviation of one pixel's depth at depth ``depth_m``, m."""
        return self.sigma_offset_m + self.sigma_quadratic_per_m * (
            np.asarray(depth_m) - self.reference_depth_m
        ) ** 2

    def point_sigma_m(self, depth_m: FloatArray) -> FloatArray:
        """Standard deviation of a down-sampled point's depth, m."""
        return self.sigma_m(depth_m) / math.sqrt(self.samples_per_point)


@dataclass(frozen=True)
class DepthSensor:
    """One depth camera fixed in the world, as a pinhole ray grid.

    Kinect v1 defaults: 640 x 480 depth pixels, 57 x 43 degree field of view, 0.8 to 4 m
    range in its default mode (Microsoft's Kinect for Windows specifications; Khoshelham and
    Elberink 2012). ``stride_px`` subsamples the pixel grid: one ray every ``stride_px``
    pixels in each direction (20 -> 32 x 24 rays), the paper's down-sampling.

    Attributes:
        name: Sensor name.
        pos_m: Optical centre, world frame, m.
        look_at_m: A point on the optical axis, world frame, m.
        width_px, height_px: Native resolution, pixels.
        fov_horizontal_deg, fov_vertical_deg: Field of view, degrees.
        min_range_m, max_range_m: Depths outside this range return nothing, m.
        stride_px: Pixel stride of the ray grid.
    """

    name: str
    pos_m: tuple[float, float, float]
    look_at_m: tuple[float, float, float]
    width_px: int = 640
    height_px: int = 480
    fov_horizontal_deg: float = 57.0
    fov_vertical_deg: float = 43.0
    min_range_m: float = 0.8
    max_range_m: float = 4.0
    stride_px: int = 20

    def rotation(self) -> FloatArray:
        """Camera-to-world rotation; camera axes x right, y down, z along the optical axis."""
        forward = np.asarray(self.look_at_m, float) - np.asarray(self.pos_m, float)
        norm = float(np.linalg.norm(forward))
        if norm < 1e-9:
            raise ValueError(f"sensor {self.name!r}: look_at_m must differ from pos_m")
        z_axis = forward / norm
        up = np.array([0.0, 0.0, 1.0])
        x_axis = np.cross(z_axis, up)
        if np.linalg.norm(x_axis) < 1e-6:  # looking straight up or down
            x_axis = np.array([1.0, 0.0, 0.0])
        x_axis /= np.linalg.norm(x_axis)
        y_axis = np.cross(z_axis, x_axis)
        return np.column_stack([x_axis, y_axis, z_axis])

    def focal_px(self) -> float:
        """Horizontal focal length, pixels."""
        return 0.5 * self.width_px / math.tan(math.radians(0.5 * self.fov_horizontal_deg))

    def pixel_rays(self, u_px: FloatArray, v_px: FloatArray) -> FloatArray:
        """Camera-frame ray directions (not normalised, z = 1) through pixels (u, v)."""
        f_u = self.focal_px()
        f_v = 0.5 * self.height_px / math.tan(math.radians(0.5 * self.fov_vertical_deg))
        u = np.asarray(u_px, float)
        v = np.asarray(v_px, float)
        return np.stack(
            [(u - 0.5 * self.width_px) / f_u, (v - 0.5 * self.height_px) / f_v, np.ones_like(u)],
            axis=-1,
        )

    def grid_pixels(self) -> tuple[FloatArray, FloatArray]:
        """Pixel centres (u, v) of the subsampled ray grid, flattened."""
        u = np.arange(self.stride_px / 2.0, self.width_px, self.stride_px)
        v = np.arange(self.stride_px / 2.0, self.height_px, self.stride_px)
        uu, vv = np.meshgrid(u, v)
        return uu.ravel(), vv.ravel()


#: Three Kinects around the LWR4 cell (scene.xml: base at the origin, humans enter from +x
#: and +y, floor at z = -0.75 m), about 2 m from the workspace and 1.9 m above the floor,
#: aimed at the region the end effector sweeps: two on the sides of the approach path and
#: one behind the robot, the paper's "strategically placed around the workspace of the
#: robot to avoid occlusions" (its Fig. 1 shows the set-up; the poses are estimates).
DEFAULT_LWR4_SENSORS: tuple[DepthSensor, ...] = (
    DepthSensor("kinect_right", pos_m=(1.2, -1.8, 1.15), look_at_m=(0.9, 0.0, 0.2)),
    DepthSensor("kinect_left", pos_m=(1.2, 1.8, 1.15), look_at_m=(0.9, 0.0, 0.2)),
    DepthSensor("kinect_back", pos_m=(-1.2, -0.4, 1.15), look_at_m=(1.0, 0.0, 0.2)),
)


@dataclass(frozen=True)
class DepthSensingConfig:
    """Parameters of :class:`DepthSensingPipeline` (module docstring).

    Attributes:
        sensors: The depth cameras.
        noise: Depth noise model (None: noise-free).
        rate_hz: Capture rate of the sensors (Kinect v1: 30 Hz).
        latency_s: Capture-to-publication delay, s: an estimate of two frame periods for
            acquisition and USB transfer plus the point-cloud processing (Digital Foundry's
            measurements of Kinect games put the best case at about 100 ms end to end,
            display included).
        end_effector_bodies: Robot bodies whose collision geoms are the end effector; None:
            the bodies beyond the flange (``RobotSpec.end_effector_bodies`` of the shipped
            robots; the env passes its robot's).
        robot_filter_padding_m: Padding of the robot self filter, m (an estimate, of the
            order used by model-based self filters).
        refine_stride_px: Pixel stride of the refinement patch (0: no refinement).
        refine_half_width_px: Half width of the refinement patch, pixels.
        max_distance_m: Distance reported when no human point is seen, m (the paper's
            d_max = 7 m, ``RobotSpec.d_max_m`` of the LWR4).
        on_no_human: "max_distance" or "hold" (keep the last sensed distance).
        diagnostics: Compare with the ground truth (true distance, error, occlusion status).
        visibility_tolerance_m: A sensor sees the true nearest point when its ray toward it
            hits the same human geom within this distance of the point, m.
        segment_bodies: Robot bodies (segments) the pipeline also reports the nearest
            human points for (``DistanceReading.segment_points_m``: the LWR4 energy paper's
            eq. (7) per segment); None: every robot body that moves and carries a collision
            geom (the LWR4: ``link1`` ... ``link7``, ``tool``); () for none.
        points_per_segment: Human points reported per segment, at most: its nearest one,
            then the nearest at least ``segment_point_separation_m`` from those already
            taken, and so on (the nearest points of the nearby parts of the cloud: a hand,
            a forearm, the chest ...). Twice the metrics' ``nearby_points_per_segment``
            (4): a point must be known before it is among the nearest.
        segment_points_within_m: Beyond the first, only points closer than this to the
            segment are reported, m; the paper's d_max, beyond which its limit (9)-(10)
            no longer changes.
        segment_point_separation_m: Least distance between two points reported for one
            segment, m: about a hand's width (an estimate), so that the points are those
            of different parts of a person.
    """

    sensors: tuple[DepthSensor, ...] = DEFAULT_LWR4_SENSORS
    noise: DepthNoise | None = DepthNoise()
    rate_hz: float = 30.0
    latency_s: float = 0.067
    end_effector_bodies: tuple[str, ...] | None = None
    robot_filter_padding_m: float = 0.01
    refine_stride_px: int = 3
    refine_half_width_px: int = 9
    max_distance_m: float = LWR4.d_max_m or math.inf
    on_no_human: str = "max_distance"
    diagnostics: bool = True
    visibility_tolerance_m: float = 0.01
    segment_bodies: tuple[str, ...] | None = None
    points_per_segment: int = 8
    segment_points_within_m: float = LWR4.d_max_m or math.inf
    segment_point_separation_m: float = 0.1

    def __post_init__(self) -> None:
        if not self.sensors:
            raise ValueError("sensors must hold at least one DepthSensor")
        if not (self.rate_hz > 0.0 and math.isfinite(self.rate_hz)):
            raise ValueError(f"rate_hz must be a positive finite number, got {self.rate_hz!r}")
        if not (0.0 <= self.latency_s < math.inf):
            raise ValueError(f"latency_s must be a finite number >= 0, got {self.latency_s!r}")
        if self.on_no_human not in ("max_distance", "hold"):
            raise ValueError(
                f"on_no_human must be one of 'max_distance', 'hold'; got {self.on_no_human!r}"
            )
        if self.refine_stride_px < 0 or self.refine_half_width_px < 0:
            raise ValueError("refine_stride_px and refine_half_width_px must be >= 0")
        if isinstance(self.points_per_segment, bool) or not isinstance(
                self.points_per_segment, int) or self.points_per_segment < 1:
            raise ValueError(f"points_per_segment: must be an integer >= 1, got "
                             f"{self.points_per_segment!r}")
        for name in ("segment_points_within_m", "segment_point_separation_m"):
            value = getattr(self, name)
            if not (0.0 <= value < math.inf):
                raise ValueError(f"{name}: must be >= 0 and finite, got {value!r}")


@dataclass(frozen=True)
class DistanceReading:
    """One published output of the sensing pipeline.

    Attributes:
        distance_m: Sensed minimum distance from the end effector to the human cluster, m.
        status: "ok"; "partially_occluded" (human points seen, but not the true nearest
            point: diagnostics only); "no_human_points"; "no_measurement_yet" (before the
            first publication).
        capture_time_s: Simulation time of the capture, s (nan before the first).
        publish_time_s: ``capture_time_s + latency_s``, s.
        n_human_points: Human points kept over all sensors.
        n_human_points_per_sensor: The same per sensor, in ``config.sensors`` order.
        nearest_human_point_m: The human point at ``distance_m`` (None without one).
        human: Index of the human that point belongs to (-1 without one).
        true_distance_m: Ground-truth distance end effector - human at capture (nan
            without diagnostics).
        error_m: ``distance_m - true_distance_m`` (nan without diagnostics).
        nearest_point_visible: Whether some sensor sees the true nearest human point
            (diagnostics; False without them).
        segment_points_m: (S, K) x 3 human points per segment of the pipeline's
            ``segment_names`` (world, m; zeros where invalid): each segment's nearest points
            of the cloud (``DepthSensingConfig.points_per_segment``), nearest first, at
            capture.
        segment_points_valid: (S, K) which of those are points.
        segment_distances_m: (S, K) their distances to the segment's geoms at capture (m;
            ``inf`` where invalid).
    """

    distance_m: float
    status: str
    capture_time_s: float
    publish_time_s: float
    n_human_points: int
    n_human_points_per_sensor: tuple[int, ...]
    nearest_human_point_m: FloatArray | None = field(default=None, compare=False)
    human: int = -1
    true_distance_m: float = math.nan
    error_m: float = math.nan
    nearest_point_visible: bool = False
    segment_points_m: FloatArray | None = field(default=None, compare=False)
    segment_points_valid: NDArray[np.bool_] | None = field(default=None, compare=False)
    segment_distances_m: FloatArray | None = field(default=None, compare=False)

    @property
    def ok(self) -> bool:
        """Whether the status is "ok"."""
        return self.status == "ok"


class _SceneGeoms:
    """Poses and shapes of the geoms one capture needs, read once per capture.

    ``robot_near`` lists the robot geoms (indices into the robot list) that some human geom
    may come within ``padding_m`` of (bounding spheres): the only ones the self filter
    needs to test; usually none.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        human_geoms: NDArray[np.int64],
        robot_geoms: NDArray[np.int64],
        ee_geoms: NDArray[np.int64],
        padding_m: float,
        segment_geoms: Sequence[NDArray[np.int64]] = (),
    ) -> None:
        #: Per segment: geom types, sizes, positions, orientations.
        self.segments = [
            (model.geom_type[g].tolist(), model.geom_size[g], data.geom_xpos[g],
             data.geom_xmat[g]) for g in segment_geoms
        ]
        self.human_pos = data.geom_xpos[human_geoms]
        self.human_rbound = model.geom_rbound[human_geoms]
        self.ee_types = model.geom_type[ee_geoms].tolist()
        self.ee_size = model.geom_size[ee_geoms]
        self.ee_pos = data.geom_xpos[ee_geoms]
        self.ee_mat = data.geom_xmat[ee_geoms]
        robot_pos = data.geom_xpos[robot_geoms]
        gap = robot_pos[:, None, :] - self.human_pos[None, :, :]
        lower = np.sqrt(np.einsum("ijk,ijk->ij", gap, gap)) - (
            model.geom_rbound[robot_geoms][:, None] + self.human_rbound[None, :]
        )
        near = np.flatnonzero((lower <= padding_m).any(axis=1)) if padding_m > 0.0 else []
        near_geoms = robot_geoms[near]
        self.robot_near = len(near) > 0
        self.robot_types = model.geom_type[near_geoms].tolist()
        self.robot_size = model.geom_size[near_geoms]
        self.robot_pos = data.geom_xpos[near_geoms]
        self.robot_mat = data.geom_xmat[near_geoms]


def moving_segments(model: mujoco.MjModel) -> tuple[str, ...]:
    """The robot's segments for eq. (7) per segment: its bodies that move (not welded to
    the world) and carry a collision geom, base to tip (the LWR4: ``link1`` ... ``link7``,
    ``tool``)."""
    collides = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    with_geom = {int(model.geom_bodyid[g]) for g in np.flatnonzero(collides)}
    return tuple(model.body(b).name for b in robot_body_ids(model)
                 if b in with_geom and int(model.body_weldid[b]) != 0)


class DepthSensingPipeline:
    """The LWR4 energy paper's distance sensing from three depth cameras (module docstring).

    Args:
        model: The compiled scene.
        config: Sensors and pipeline parameters.
        rng: Noise source (the env's ``np_random``); a fixed seed if None.

    Call :meth:`reset` at the episode's start and :meth:`update` every control step (or
    physics step); :meth:`capture` runs the pipeline once, now, without the timing.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        config: DepthSensingConfig | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.config = config if config is not None else DepthSensingConfig()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        cfg = self.config
        names = [model.body(i).name for i in range(model.nbody)]
        ee_names = (bodies_beyond_site(model, FLANGE_SITE) if cfg.end_effector_bodies is None
                    else cfg.end_effector_bodies)
        unknown = [b for b in ee_names if b not in names]
        if unknown or not ee_names:
            raise ValueError(f"end_effector_bodies: no such bodies {unknown or ee_names} "
                             "(e.g. 'tool')")
        ee_bodies = {names.index(b) for b in ee_names}
        robot_bodies = set(robot_body_ids(model))
        ngeom = model.ngeom
        collides = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
        self._geom_human = np.full(ngeom, -1, dtype=np.int64)
        is_robot = np.zeros(ngeom, dtype=bool)
        for g in range(ngeom):
            if not collides[g]:
                continue
            prefix, slash, _ = model.geom(g).name.partition("/")
            if slash and prefix.startswith("human") and prefix[5:].isdigit():
                self._geom_human[g] = int(prefix[5:])
            elif int(model.geom_bodyid[g]) in robot_bodies:
                is_robot[g] = True
        self._robot_geoms = np.flatnonzero(is_robot)
        self._ee_geoms = np.array(
            [g for g in self._robot_geoms if int(model.geom_bodyid[g]) in ee_bodies],
            dtype=np.int64,
        )
        if self._ee_geoms.size == 0:
            raise ValueError("end_effector_bodies: those bodies carry no collision geom")
        segment_names = (moving_segments(model) if cfg.segment_bodies is None
                         else tuple(cfg.segment_bodies))
        unknown = [b for b in segment_names if b not in names]
        if unknown:
            raise ValueError(f"segment_bodies: no such bodies {unknown}")
        #: The robot segments of ``DistanceReading.segment_points_m``, in its row order.
        self.segment_names: tuple[str, ...] = segment_names
        self._segment_geoms = [
            np.array([g for g in self._robot_geoms if names[int(model.geom_bodyid[g])] == b],
                     dtype=np.int64) for b in segment_names
        ]
        bare = [b for b, g in zip(segment_names, self._segment_geoms, strict=True)
                if g.size == 0]
        if bare:
            raise ValueError(f"segment_bodies: {bare} carry no collision geom")
        self._human_geoms = np.flatnonzero(self._geom_human >= 0)
        self._geom_human_or_none = np.append(self._geom_human, -1)
        # Rays see the geom groups of the collision geoms (3 in phri_envs) and of the static
        # scene (floor, table: 0), not the visual geoms (2): the collision geoms are the
        # shapes the physics knows, and a visual geom in the way would read as background.
        self._geomgroup = np.zeros(6, dtype=np.uint8)
        for g in range(ngeom):
            if (collides[g] or model.geom_bodyid[g] == 0) and 0 <= model.geom_group[g] < 6:
                self._geomgroup[model.geom_group[g]] = 1

        sensors = cfg.sensors
        self._rotations = np.stack([s.rotation() for s in sensors])  # camera to world
        self._origins = np.stack([np.asarray(s.pos_m, float) for s in sensors])
        self._cam_origin = np.einsum("sk,skj->sj", self._origins, self._rotations)[:, None, :]
        self._focal = np.array(
            [
                (s.focal_px(), 0.5 * s.height_px / math.tan(math.radians(0.5 * s.fov_vertical_deg)))
                for s in sensors
            ]
        )
        self._centre_px = np.array([(0.5 * s.width_px, 0.5 * s.height_px) for s in sensors])
        self._size_px = np.array([(s.width_px, s.height_px) for s in sensors], dtype=float)
        self._min_range = np.array([s.min_range_m for s in sensors])
        self._max_range = np.array([s.max_range_m for s in sensors])
        uniform = np.all(self._min_range == self._min_range[0]) and np.all(
            self._max_range == self._max_range[0]
        )
        self._uniform_range = (
            (float(self._min_range[0]), float(self._max_range[0])) if uniform else None
        )
        self._grid_shape: list[tuple[int, int]] = []  # (rows, columns) of each ray grid
        self._grid_rays: list[FloatArray] = []  # world directions, unit, (n, 3)
        self._grid_depth_per_dist: list[FloatArray] = []  # z / ray length, (n,)
        for k, sensor in enumerate(sensors):
            u, v = sensor.grid_pixels()
            self._grid_shape.append((len(np.unique(v)), len(np.unique(u))))
            cam = sensor.pixel_rays(u, v)
            unit = cam / np.linalg.norm(cam, axis=1, keepdims=True)
            self._grid_rays.append(np.ascontiguousarray(unit @ self._rotations[k].T))
            self._grid_depth_per_dist.append(unit[:, 2].copy())
        # Grid bounds for _grid_candidates: index = a + b * ratio, rows 0 (columns, x / z)
        # and 1 (rows, y / z), per sensor; index ranges padded to the largest grid.
        strides = np.array([s.stride_px for s in sensors], dtype=float)
        self._grid_b = (self._focal / strides[:, None]).T[:, :, None]  # (2, sensors, 1)
        self._grid_a = (self._centre_px / strides[:, None] - 0.5).T[:, :, None]
        self._grid_n = np.array(
            [[c for _, c in self._grid_shape], [r for r, _ in self._grid_shape]], dtype=float
        )[:, :, None]
        self._grid_rows = np.arange(max(r for r, _ in self._grid_shape), dtype=float)
        self._grid_cols = np.arange(max(c for _, c in self._grid_shape), dtype=float)
        # Longest ray worth tracing: the far end of the depth range at the image corner.
        self._ray_cutoff_m = [
            s.max_range_m / float(depths.min())
            for s, depths in zip(sensors, self._grid_depth_per_dist, strict=True)
        ]
        offsets = np.arange(
            -cfg.refine_half_width_px, cfg.refine_half_width_px + 1,
            max(cfg.refine_stride_px, 1), dtype=float,
        )
        du, dv = np.meshgrid(offsets, offsets)
        self._patch_du, self._patch_dv = du.ravel(), dv.ravel()
        self._truth = NearestDistance(model, self._ee_geoms, self._human_geoms, self._geom_human)
        self.reset()

    # -- lifecycle ----------------------------------------------------------------------

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Clear the queue and the held reading (and take a new noise source if given)."""
        if rng is not None:
            self.rng = rng
        self._next_capture_s = -math.inf
        self._queue: deque[DistanceReading] = deque()
        self._last_sensed_m = self.config.max_distance_m
        self.reading = DistanceReading(
            distance_m=self.config.max_distance_m,
            status="no_measurement_yet",
            capture_time_s=math.nan,
            publish_time_s=math.nan,
            n_human_points=0,
            n_human_points_per_sensor=(0,) * len(self.config.sensors),
            **self._no_segment_points(),
        )

    def update(self, model: mujoco.MjModel, data: mujoco.MjData) -> DistanceReading:
        """Capture when a frame is due, publish what is past its latency; the held reading.

        Frames are due every ``1 / rate_hz`` s of ``data.time`` from the first call; a frame
        due between two calls is captured at the next call (with a 15 ms control period
        and 30 Hz frames, up to one control period late; frames that fall between two
        calls are skipped, not captured twice).
        """
        t = float(data.time)
        if t >= self._next_capture_s - 1e-9:
            period = 1.0 / self.config.rate_hz
            if math.isinf(self._next_capture_s):
                self._next_capture_s = t
            self._queue.append(self.capture(model, data))
            missed = math.floor((t - self._next_capture_s) / period + 1e-9)
            self._next_capture_s += period * (missed + 1)
        while self._queue and self._queue[0].publish_time_s <= t + 1e-9:
            self.reading = self._queue.popleft()
        return self.reading

    # -- the pipeline -------------------------------------------------------------------

    def capture(self, model: mujoco.MjModel, data: mujoco.MjData) -> DistanceReading:
        """Run the pipeline on the current state (no latency); see the module docstring."""
        cfg = self.config
        t = float(data.time)
        scene = _SceneGeoms(
            model, data, self._human_geoms, self._robot_geoms, self._ee_geoms,
            cfg.robot_filter_padding_m, self._segment_geoms,
        )
        candidates = self._grid_candidates(scene)
        points, humans, sensors = self._cast(
            model, data,
            [self._grid_rays[k][c] for k, c in enumerate(candidates)],
            [self._grid_depth_per_dist[k][c] for k, c in enumerate(candidates)],
        )
        points, humans, sensors, dists = self._filter(scene, points, humans, sensors)
        segment_dists = self._segment_distances(scene, points)
        if cfg.refine_stride_px > 0 and points.shape[0]:
            near = [dists] + ([segment_dists.min(axis=0)] if segment_dists.shape[0] else [])
            rays, depth_per_dist = self._refine_rays(points, sensors, near)
            p2, h2, s2 = self._cast(model, data, rays, depth_per_dist)
            p2, h2, s2, d2 = self._filter(scene, p2, h2, s2)
            points = np.concatenate([points, p2])
            humans = np.concatenate([humans, h2])
            sensors = np.concatenate([sensors, s2])
            dists = np.concatenate([dists, d2])
            segment_dists = np.concatenate(
                [segment_dists, self._segment_distances(scene, p2)], axis=1)
        segment_points, segment_valid, segment_d = self._segment_points(points, segment_dists)
        per_sensor = np.bincount(sensors, minlength=len(cfg.sensors))
        n_points = int(points.shape[0])
        if n_points:
            best = int(np.argmin(dists))
            distance = float(dists[best])
            nearest_point, human_idx = points[best].copy(), int(humans[best])
            self._last_sensed_m = distance
            status = "ok"
        else:
            distance = (
                cfg.max_distance_m if cfg.on_no_human == "max_distance" else self._last_sensed_m
            )
            nearest_point, human_idx, status = None, -1, "no_human_points"
        true_distance, error, visible = math.nan, math.nan, False
        if cfg.diagnostics:
            truth = self._truth.compute(model, data, distmax_m=cfg.max_distance_m)
            true_distance = truth.distance_m
            error = distance - true_distance
            if truth.found and truth.human_point_m is not None:
                visible = self._visible(model, data, truth.human_point_m)
            if status == "ok" and not visible:
                status = "partially_occluded"
        return DistanceReading(
            distance_m=distance,
            status=status,
            capture_time_s=t,
            publish_time_s=t + cfg.latency_s,
            n_human_points=n_points,
            n_human_points_per_sensor=tuple(int(n) for n in per_sensor),
            nearest_human_point_m=nearest_point,
            human=human_idx,
            true_distance_m=true_distance,
            error_m=error,
            nearest_point_visible=visible,
            segment_points_m=segment_points,
            segment_points_valid=segment_valid,
            segment_distances_m=segment_d,
        )

    def _no_segment_points(self) -> dict[str, FloatArray | NDArray[np.bool_]]:
        """The segment fields of a reading without human points."""
        shape = (len(self._segment_geoms), self.config.points_per_segment)
        return {"segment_points_m": np.zeros((*shape, 3)),
                "segment_points_valid": np.zeros(shape, dtype=bool),
                "segment_distances_m": np.full(shape, math.inf)}

    def _segment_distances(self, scene: _SceneGeoms, points: FloatArray) -> FloatArray:
        """(S, n) distance of each human point to each segment's geoms (m)."""
        out = np.empty((len(scene.segments), points.shape[0]))
        for k, (types, size, pos, mat) in enumerate(scene.segments):
            out[k] = points_to_geoms_distance_m(points, types, size, pos, mat)
        return out

    def _segment_points(
        self, points: FloatArray, segment_dists: FloatArray
    ) -> tuple[FloatArray, NDArray[np.bool_], FloatArray]:
        """Each segment's reported points (module docstring, step 6): its nearest human
        point, then the nearest one at least ``segment_point_separation_m`` from those
        taken, ..., up to ``points_per_segment``, beyond the first only within
        ``segment_points_within_m``."""
        cfg = self.config
        empty = self._no_segment_points()
        out, valid, dist = (empty["segment_points_m"], empty["segment_points_valid"],
                            empty["segment_distances_m"])
        if points.shape[0] == 0:
            return out, valid, dist
        separation2 = cfg.segment_point_separation_m ** 2
        d = segment_dists.copy()
        rows = np.arange(d.shape[0])
        active = np.ones(d.shape[0], dtype=bool)  # segments still taking points
        for slot in range(cfg.points_per_segment):
            i = np.argmin(d, axis=1)
            nearest = d[rows, i]
            active &= np.isfinite(nearest)
            if slot:
                active &= nearest < cfg.segment_points_within_m
            if not active.any():
                break
            k, i = rows[active], i[active]
            out[k, slot], valid[k, slot], dist[k, slot] = points[i], True, nearest[active]
            # The points within the separation of the one taken are out for that segment.
            gap = points[None, :, :] - points[i][:, None, :]
            d[k] = np.where(np.einsum("kij,kij->ki", gap, gap) < separation2, math.inf, d[k])
        return out, valid, dist

    def _cast(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        rays: Sequence[FloatArray],
        depth_per_dist: Sequence[FloatArray],
    ) -> tuple[FloatArray, NDArray[np.int64], NDArray[np.int64]]:
        """Cast each sensor's rays; the (noisy) human points, their human and sensor.

        Steps 1 and 2 of the module docstring: rays that meet nothing, or meet something
        outside the depth range, or anything but a human geom return no point; the depth
        of the others gets the noise of :class:`DepthNoise`. One ``mj_multiRay`` per sensor
        (one origin each), then one vectorised pass over all sensors' rays.
        """
        counts = [r.shape[0] for r in rays]
        total = sum(counts)
        if total == 0:
            return np.zeros((0, 3)), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        directions = np.concatenate(rays) if len(rays) > 1 else np.asarray(rays[0])
        directions = np.ascontiguousarray(directions)
        per_length = np.concatenate(depth_per_dist)
        geom_id = np.empty(total, dtype=np.int32)
        dist = np.empty(total)
        start = 0
        for k, n in enumerate(counts):
            if n:
                mujoco.mj_multiRay(
                    model, data, self._origins[k], directions[start:start + n].ravel(),
                    self._geomgroup, 1, -1, geom_id[start:start + n], dist[start:start + n],
                    None, n, self._ray_cutoff_m[k],
                )
            start += n
        # geom id -1 (no hit) reads the table's extra last entry, -1 (no human).
        human = self._geom_human_or_none[geom_id]
        depth = dist * per_length
        if self._uniform_range is not None:
            lo, hi = self._uniform_range
            keep = np.flatnonzero((human >= 0) & (depth >= lo) & (depth <= hi))
        else:
            sensor_of_ray = np.repeat(np.arange(len(counts)), counts)
            keep = np.flatnonzero(
                (human >= 0)
                & (depth >= self._min_range[sensor_of_ray])
                & (depth <= self._max_range[sensor_of_ray])
            )
        if keep.size == 0:
            return np.zeros((0, 3)), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        z = depth[keep]
        noise = self.config.noise
        if noise is not None:
            z = z + self.rng.standard_normal(z.size) * noise.point_sigma_m(z)
        sensor = np.searchsorted(self._offsets_of(counts), keep, side="right") - 1
        points = self._origins[sensor] + directions[keep] * (z / per_length[keep])[:, None]
        return points, human[keep], sensor

    @staticmethod
    def _offsets_of(counts: Sequence[int]) -> NDArray[np.int64]:
        """Start index of each sensor's rays in the concatenated arrays."""
        return np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)

    def _filter(
        self,
        scene: _SceneGeoms,
        points: FloatArray,
        humans: NDArray[np.int64],
        sensors: NDArray[np.int64],
    ) -> tuple[FloatArray, NDArray[np.int64], NDArray[np.int64], FloatArray]:
        """Steps 3 and 5: the self filter's padding, then the distance to the end effector."""
        if points.shape[0] and scene.robot_near:
            to_robot = points_to_geoms_distance_m(
                points, scene.robot_types, scene.robot_size, scene.robot_pos, scene.robot_mat
            )
            kept = to_robot > self.config.robot_filter_padding_m
            points, humans, sensors = points[kept], humans[kept], sensors[kept]
        dists = points_to_geoms_distance_m(
            points, scene.ee_types, scene.ee_size, scene.ee_pos, scene.ee_mat
        )
        return points, humans, sensors, dists

    def _grid_candidates(self, scene: _SceneGeoms) -> list[NDArray[np.int64]]:
        """Per sensor, the indices of the coarse-grid rays that can meet a human geom.

        Each human geom's bounding sphere (centre c, radius r, camera coordinates) lies in
        the box [c - r, c + r]; only its part at depths z within the sensor's range can
        return points, and the image of that part lies within the pixel rectangle spanned
        by the extreme ratios x/z and y/z over the clipped box: a conservative bound (z
        stays positive, so there is no wrap-around). A ray outside every rectangle cannot
        return a human point, so skipping it changes nothing but the cost: ``mj_multiRay``
        costs about 0.3 to 0.5 us a ray in these scenes, the three 32 x 24 grids 1 ms. All
        sensors are bounded in one vectorised pass.
        """
        # (sensors, geoms, 3) camera coordinates of the bounding-sphere centres.
        cam = np.matmul(scene.human_pos[None, :, :], self._rotations) - self._cam_origin
        r = scene.human_rbound[None, :]
        # Only depths within the sensor's range return points: clip each sphere's box to
        # z in [min range, max range]; a geom wholly outside it cannot give a point.
        z_lo = np.maximum(cam[..., 2] - r, self._min_range[:, None])
        z_hi = np.minimum(cam[..., 2] + r, self._max_range[:, None])
        in_range = z_hi >= z_lo
        z_hi = np.maximum(z_hi, z_lo)
        # Rows 0, 1: x and y. Extreme ratios over the box: lows over z_lo or z_hi, highs too.
        xy = np.moveaxis(cam[..., :2], -1, 0)  # (2, sensors, geoms)
        low, high = xy - r, xy + r
        ratio_low = np.minimum(low / z_lo, low / z_hi)
        ratio_high = np.maximum(high / z_lo, high / z_hi)
        # Grid index i of pixel u: u = (i + 1/2) stride, u = c + f * ratio.
        first = np.maximum(np.ceil(self._grid_a + self._grid_b * ratio_low), 0.0)
        last = np.minimum(np.floor(self._grid_a + self._grid_b * ratio_high) + 1.0, self._grid_n)
        valid = in_range & (last[0] > first[0]) & (last[1] > first[1])
        # Union of rectangles as a product: cell (j, i) is covered when some geom g has row j
        # and column i in range: (R^T C)[j, i] > 0 with R[g, j], C[g, i]; all sensors at once.
        rows = self._grid_rows[None, :, None]
        cols = self._grid_cols[None, None, :]
        row_in = (  # (sensors, rows, geoms)
            (rows >= first[1][:, None, :]) & (rows < last[1][:, None, :]) & valid[:, None, :]
        ).astype(np.float32)
        col_in = (  # (sensors, geoms, columns)
            (cols >= first[0][..., None]) & (cols < last[0][..., None])
        ).astype(np.float32)
        covered = np.matmul(row_in, col_in) > 0.5
        return [
            np.flatnonzero(covered[k, :n_rows, :n_cols].ravel())
            for k, (n_rows, n_cols) in enumerate(self._grid_shape)
        ]

    def _refine_rays(
        self, points: FloatArray, sensors: NDArray[np.int64], dists: Sequence[FloatArray]
    ) -> tuple[list[FloatArray], list[FloatArray]]:
        """Per sensor, a dense ray patch around the pixel of its point nearest to the EE
        (the first distances of ``dists``) and one around its point nearest to the robot
        (the others', when a different point).

        Returns world directions and z per unit length, empty for sensors without points
        or whose patch falls outside the image.
        """
        n_sensors = len(self.config.sensors)
        # Each sensor's nearest point: the minimum of its run (points come grouped by
        # sensor, in sensor order).
        present = np.unique(sensors)
        starts = np.searchsorted(sensors, present)
        ends = [*starts[1:].tolist(), sensors.size]
        chosen: list[tuple[int, int]] = []
        for values in dists:
            for k, start, end in zip(present.tolist(), starts.tolist(), ends, strict=True):
                pick = (k, start + int(np.argmin(values[start:end])))
                if pick not in chosen:
                    chosen.append(pick)
        which = np.array([k for k, _ in chosen], dtype=np.int64)
        nearest = np.array([i for _, i in chosen], dtype=np.int64)
        cam = np.einsum("sk,skj->sj", points[nearest] - self._origins[which],
                        self._rotations[which])
        focal = self._focal[which]
        centre = self._centre_px[which]
        u = centre[:, 0:1] + focal[:, 0:1] * (cam[:, 0:1] / cam[:, 2:3]) + self._patch_du
        v = centre[:, 1:2] + focal[:, 1:2] * (cam[:, 1:2] / cam[:, 2:3]) + self._patch_dv
        size = self._size_px[which]
        inside = (u >= 0) & (u < size[:, 0:1]) & (v >= 0) & (v < size[:, 1:2])
        inside &= cam[:, 2:3] > 0.0
        # Camera-frame rays (z = 1), normalised, then to the world.
        x = (u - centre[:, 0:1]) / focal[:, 0:1]
        y = (v - centre[:, 1:2]) / focal[:, 1:2]
        norm = np.sqrt(x * x + y * y + 1.0)
        unit = np.stack([x / norm, y / norm, 1.0 / norm], axis=-1)  # (s, p, 3)
        world = np.einsum("spk,sjk->spj", unit, self._rotations[which])
        ray_parts: list[list[FloatArray]] = [[] for _ in range(n_sensors)]
        depth_parts: list[list[FloatArray]] = [[] for _ in range(n_sensors)]
        for row, k in enumerate(which.tolist()):
            mask = inside[row]
            ray_parts[k].append(world[row][mask])
            depth_parts[k].append(unit[row, :, 2][mask])
        rays = [np.concatenate(r) if r else np.zeros((0, 3)) for r in ray_parts]
        depth_per_dist = [np.concatenate(z) if z else np.zeros(0) for z in depth_parts]
        return rays, depth_per_dist

    def _visible(self, model: mujoco.MjModel, data: mujoco.MjData, point_m: FloatArray) -> bool:
        """Whether some sensor sees the human surface point ``point_m`` inside its view.

        Seen: inside the sensor's image and depth range, and the ray toward it first meets
        a human geom within ``visibility_tolerance_m`` of it.
        """
        tol = self.config.visibility_tolerance_m
        geom_id = np.zeros(1, dtype=np.int32)
        for k, sensor in enumerate(self.config.sensors):
            origin = self._origins[k]
            delta = point_m - origin
            length = float(np.linalg.norm(delta))
            cam = self._rotations[k].T @ delta
            if length < 1e-9 or cam[2] <= 0.0:
                continue
            u = self._centre_px[k, 0] + self._focal[k, 0] * cam[0] / cam[2]
            v = self._centre_px[k, 1] + self._focal[k, 1] * cam[1] / cam[2]
            if not (0.0 <= u < sensor.width_px and 0.0 <= v < sensor.height_px):
                continue
            if not (sensor.min_range_m <= cam[2] <= sensor.max_range_m):
                continue
            hit = mujoco.mj_ray(model, data, origin, delta / length, self._geomgroup, 1, -1,
                                geom_id)
            if hit >= 0.0 and self._geom_human[int(geom_id[0])] >= 0 and abs(hit - length) <= tol:
                return True
        return False
