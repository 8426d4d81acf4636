"""RobotCapsules (control/robot_capsules.py): C, n and the distance of eq. (2) on each shape.

The distances against MuJoCo's own geometry are checked through the QP in
tests/test_energy_qp.py; here, the cases of each shape (beside, beyond an end, inside, on
the axis) and that a call over pairs of every shape gives each pair what it gets alone.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from phri_envs.control.robot_capsules import RobotCapsules
from phri_envs.robots.model import RobotModel

PIN = RobotModel.for_robot("lwr4")
CAPSULES = RobotCapsules(PIN)


def axes_at(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    data = PIN.model.createData()
    pin.forwardKinematics(PIN.model, data, q)
    return CAPSULES.axes_world(data)


def frame(start: np.ndarray, end: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The unit axis of a segment and a unit vector across it."""
    axis = (end - start) / np.linalg.norm(end - start)
    across = np.cross(axis, [1.0, 0.0, 0.0])
    if np.linalg.norm(across) < 0.1:
        across = np.cross(axis, [0.0, 1.0, 0.0])
    return axis, across / np.linalg.norm(across)


def index(segment: str) -> int:
    return CAPSULES.capsules_of_segment[segment][0]


def test_the_lwr4_has_capsules_a_sphere_and_cylinders() -> None:
    """links 1 to 5 capsules, link 6 a sphere, link 7 and the tool cylinders (lwr4.xml)."""
    flat = {c.segment: bool(f) for c, f in zip(CAPSULES.capsules, CAPSULES.flat_ends,
                                                strict=True)}
    assert flat == {"link1": False, "link2": False, "link3": False, "link4": False,
                    "link5": False, "link6": False, "link7": True, "tool": True}


def test_each_shape_beside_beyond_and_inside() -> None:
    starts, ends = axes_at(np.array([0.3, -0.5, 0.2, 1.1, -0.4, 0.7, 0.1]))
    cases = []  # (capsule, point, C, n, distance)
    for segment in ("link3", "tool"):
        k = index(segment)
        a, b = starts[k], ends[k]
        r = CAPSULES.radius_m[k]
        axis, across = frame(a, b)
        mid = 0.5 * (a + b)
        # Beside the middle, 5 cm off the surface: C on the mantle, n across.
        cases.append((k, mid + (r + 0.05) * across, mid + r * across, across, 0.05))
        if CAPSULES.flat_ends[k]:
            # Beyond the end within the radius: C on the end disc, n along the axis.
            p = b + 0.5 * r * across + 0.03 * axis
            cases.append((k, p, b + 0.5 * r * across, axis, 0.03))
            # Beyond the end and the radius: C on the rim.
            p = b + 2 * r * across + 0.03 * axis
            gap = np.hypot(r, 0.03)
            cases.append((k, p, b + r * across, (p - (b + r * across)) / gap, gap))
            # Inside near the mantle: C is P, n radially out, the distance to the mantle.
            p = mid + 0.8 * r * across
            cases.append((k, p, p, across, -0.2 * r))
            # Inside near the end face: n along the axis, the distance to the face.
            p = b - 0.002 * axis + 0.1 * r * across
            cases.append((k, p, p, axis, -0.002))
            # On the axis beyond the end: C the end disc's centre.
            p = a - 0.02 * axis
            cases.append((k, p, a, -axis, 0.02))
        else:
            # Beyond the end: C on the hemisphere, n along the axis.
            p = b + (r + 0.04) * axis
            cases.append((k, p, b + r * axis, axis, 0.04))
            # Inside: C is P, the distance to the surface (negative).
            p = mid + 0.25 * r * across
            cases.append((k, p, p, across, -0.75 * r))
    capsule = np.array([c[0] for c in cases])
    points = np.array([c[1] for c in cases])
    near = CAPSULES.nearest(starts, ends, points, (capsule, np.arange(len(cases))))
    np.testing.assert_array_equal(near.capsule, capsule)
    for i, (_, _, point_c, n, distance) in enumerate(cases):
        np.testing.assert_allclose(near.point_c_m[i], point_c, atol=1e-12)
        np.testing.assert_allclose(near.direction[i], n, atol=1e-9)
        assert near.distance_m[i] == pytest.approx(distance, abs=1e-12)


def test_a_point_on_an_axis_has_no_direction_and_is_dropped() -> None:
    """On a capsule's or the sphere's axis, or on a cylinder's axis between its ends."""
    starts, ends = axes_at(np.zeros(7))
    k3, k6, k7 = index("link3"), index("link6"), index("link7")
    mid = 0.5 * (starts[k3] + ends[k3])
    above = mid + np.array([0.0, 0.0, 0.3])
    points = np.array([mid, starts[k6], above, 0.5 * (starts[k7] + ends[k7])])
    near = CAPSULES.nearest(starts, ends, points,
                            (np.array([k3, k6, k3, k7]), np.arange(4)))
    np.testing.assert_array_equal(near.capsule, [k3])
    np.testing.assert_array_equal(near.point, [2])


def test_every_pair_gets_what_it_gets_alone_in_any_mix_of_shapes() -> None:
    """Rows in the order given, capsules, the sphere and cylinders mixed, every point with
    every capsule (pairs=None) and a selection with repeats."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        starts, ends = axes_at(rng.uniform(-2.0, 2.0, 7))
        centre = 0.5 * (starts + ends)
        points = centre[rng.integers(len(centre), size=10)] + rng.normal(0.0, 0.08, (10, 3))
        selection = (rng.integers(len(CAPSULES.capsules), size=30), rng.integers(10, size=30))
        for pairs in (None, selection):
            near = CAPSULES.nearest(starts, ends, points, pairs)
            assert near.capsule.size > 0
            for i in range(near.capsule.size):
                alone = CAPSULES.nearest(starts, ends, points,
                                         (near.capsule[i : i + 1], near.point[i : i + 1]))
                np.testing.assert_array_equal(alone.point_c_m[0], near.point_c_m[i])
                np.testing.assert_array_equal(alone.direction[0], near.direction[i])
                assert alone.distance_m[0] == near.distance_m[i]
        every = CAPSULES.nearest(starts, ends, points)
        assert every.capsule.size == len(CAPSULES.capsules) * 10  # none on an axis


def test_the_result_does_not_alias_the_given_pairs() -> None:
    starts, ends = axes_at(np.zeros(7))
    capsule, point = np.array([0, 7]), np.array([0, 0])
    near = CAPSULES.nearest(starts, ends, np.array([[0.5, 0.5, 0.5]]), (capsule, point))
    near.capsule[:] = -1
    np.testing.assert_array_equal(capsule, [0, 7])
