"""HumanPointTracker (control/human_points.py): the sensed points at the end of the step."""

from __future__ import annotations

import numpy as np
import pytest

from phri_envs.control.human_points import HumanPointTracker, TrackerParams


def test_a_point_moving_at_constant_velocity_is_extrapolated_to_the_horizon() -> None:
    """Captured every 33 ms at 0.8 m/s, 67 ms old when used: predicted 67 + 15 ms ahead."""
    tracker = HumanPointTracker()
    velocity = np.array([0.8, -0.2, 0.1])
    start = np.array([0.5, 0.2, 0.4])
    for k in range(4):
        capture = k / 30.0
        now = capture + 0.067
        points = (start + velocity * capture)[None]
        predicted = tracker.predict(points, ("link5",), now, 0.067, 0.015)
        expected = points + (0.0 if k == 0 else 1.0) * velocity * (0.067 + 0.015)
        np.testing.assert_allclose(predicted, expected, atol=1e-12)


def test_a_repeated_publication_is_not_a_new_capture() -> None:
    """The same reading held over two control steps keeps its velocity and its age grows."""
    tracker = HumanPointTracker()
    tracker.predict(np.array([[0.0, 0.0, 0.0]]), ("tool",), 0.1, 0.05, 0.015)
    p1 = np.array([[0.03, 0.0, 0.0]])  # 0.9 m/s over the 33.3 ms between captures
    first = tracker.predict(p1, ("tool",), 0.1 + 1 / 30, 0.05, 0.015)
    held = tracker.predict(p1, ("tool",), 0.1 + 1 / 30 + 0.015, 0.065, 0.015)
    np.testing.assert_allclose(first, p1 + np.array([[0.9 * 0.065, 0.0, 0.0]]), atol=1e-12)
    np.testing.assert_allclose(held, p1 + np.array([[0.9 * 0.080, 0.0, 0.0]]), atol=1e-12)


def test_points_match_within_their_segment_and_the_match_distance_only() -> None:
    tracker = HumanPointTracker(TrackerParams(match_distance_m=0.05))
    before = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    tracker.predict(before, ("link5", "tool"), 0.0, 0.0, 0.015)
    # The link 5 point moved 1 cm; the tool's 20 cm (no match: a new part); a new point
    # for link 4 has no past.
    after = np.array([[0.01, 0.0, 0.0], [1.2, 0.0, 0.0], [0.0, 0.0, 0.0]])
    predicted = tracker.predict(after, ("link5", "tool", "link4"), 0.01, 0.0, 0.01)
    np.testing.assert_allclose(predicted[0], [0.02, 0.0, 0.0], atol=1e-12)  # 1 m/s
    np.testing.assert_allclose(predicted[1:], after[1:], atol=1e-12)


def test_points_match_by_segment_name_when_the_publication_changes() -> None:
    """Segments reordered, one gone and one new between captures: each point matches the
    previous points of its own segment only, by name."""
    tracker = HumanPointTracker(TrackerParams(match_distance_m=0.05))
    tracker.predict(np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]),
                    ("link5", "tool", "link3"), 0.0, 0.0, 0.01)
    after = np.array([[1.01, 0.0, 0.0], [0.0, 0.02, 0.0], [2.0, 0.0, 0.0]])
    predicted = tracker.predict(after, ("tool", "link5", "link4"), 0.01, 0.0, 0.01)
    np.testing.assert_allclose(predicted[0], [1.02, 0.0, 0.0], atol=1e-12)  # 1 m/s
    np.testing.assert_allclose(predicted[1], [0.0, 0.04, 0.0], atol=1e-12)  # 2 m/s
    np.testing.assert_allclose(predicted[2], after[2], atol=1e-12)  # link 3's is not link 4's
    # The next capture, with the same names, keeps matching by name.
    step = np.array([[0.01, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.01, 0.0]])
    predicted = tracker.predict(after + step, ("tool", "link5", "link4"), 0.02, 0.0, 0.01)
    np.testing.assert_allclose(predicted, after + 2 * step, atol=1e-12)


def test_the_speed_is_capped_at_the_iso_13855_hand_speed() -> None:
    tracker = HumanPointTracker(TrackerParams(match_distance_m=0.5))
    tracker.predict(np.zeros((1, 3)), ("tool",), 0.0, 0.0, 0.1)
    predicted = tracker.predict(np.array([[0.3, 0.0, 0.0]]), ("tool",), 0.03, 0.0, 0.1)
    np.testing.assert_allclose(predicted, [[0.3 + 2.0 * 0.1, 0.0, 0.0]], atol=1e-12)


def test_without_extrapolation_the_points_are_returned_as_sensed() -> None:
    tracker = HumanPointTracker(TrackerParams(extrapolate=False))
    tracker.predict(np.zeros((1, 3)), ("tool",), 0.0, 0.0, 0.1)
    points = np.array([[0.05, 0.0, 0.0]])
    np.testing.assert_array_equal(tracker.predict(points, ("tool",), 0.1, 0.0, 0.1), points)


@pytest.mark.parametrize("field", ["match_distance_m", "max_speed_m_s"])
def test_bad_parameters_name_the_argument(field: str) -> None:
    for bad in (-0.1, float("nan"), float("inf")):
        with pytest.raises(ValueError, match=field):
            TrackerParams(**{field: bad})  # type: ignore[arg-type]
