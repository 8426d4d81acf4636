"""Detection scoring (metrics.detection_scoring): the rule of its docstring, case by case,
and the ground truth built from scenario labels and the simulator's contact events."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from phri_envs.metrics.detection_scoring import (
    Detection,
    GroundTruthContact,
    ground_truth_from_labels,
    score_detections,
)


def _counts(scores: dict, name: str) -> tuple[int, int, int]:
    s = scores[name]
    return s.true_positives, s.false_positives, s.false_negatives


def test_detection_within_window_is_a_true_positive_with_its_delay() -> None:
    hit = GroundTruthContact(onset_s=2.0, end_s=2.01, intent="accidental", robot_body="link4")
    scores = score_detections([hit], [Detection(2.036, "body_collision")], window_s=0.5)
    assert _counts(scores, "body_collision") == (1, 0, 0)
    assert scores["body_collision"].delays_s == [pytest.approx(0.036)]


def test_late_wrong_class_and_early_detections() -> None:
    hit = GroundTruthContact(onset_s=2.0, end_s=2.01, intent="accidental", robot_body="tool")
    # Too late (0.6 s > window), wrong class, and 0.1 s early (> lead 0.05 s): all false.
    dets = [Detection(2.6, "ee_collision"), Detection(2.1, "body_collision"),
            Detection(1.9, "ee_collision")]
    scores = score_detections([hit], dets, window_s=0.5, lead_s=0.05)
    assert _counts(scores, "ee_collision") == (0, 2, 1)
    assert _counts(scores, "body_collision") == (0, 1, 0)


def test_bounces_within_merge_window_are_one_collision() -> None:
    first = GroundTruthContact(onset_s=3.0, end_s=3.01, intent="accidental", robot_body="link3",
                               human=1)
    bounce = GroundTruthContact(onset_s=3.3, end_s=3.31, intent="accidental",
                                robot_body="link3", human=1)
    later = GroundTruthContact(onset_s=3.9, end_s=3.91, intent="accidental", robot_body="link3",
                               human=1)
    scores = score_detections([first, bounce, later], [Detection(3.02, "body_collision")])
    # The bounce merges into the first hit; the contact 0.9 s later is a miss.
    assert _counts(scores, "body_collision") == (1, 0, 1)


def _push_label(start_s: float, end_s: float) -> SimpleNamespace:
    return SimpleNamespace(human=0, intent="intentional", contact_class="intentional_contact",
                           contact_start_s=start_s, contact_end_s=end_s, robot_bodies=("tool",))


def test_accidental_contact_inside_a_push_is_a_collision_of_its_own() -> None:
    """An elbow meeting link 5 while the same person's hand pushes the tool is not the push:
    it stays in the ground truth, as a collision during collaboration."""
    label = _push_label(4.85, 8.9)
    events = [
        # The hand's own contact events: the label covers them.
        GroundTruthContact(onset_s=4.85, end_s=None, intent="intentional", robot_body="tool",
                           human=0),
        GroundTruthContact(onset_s=6.2, end_s=None, intent="intentional", robot_body="tool",
                           human=0),
        # The same person's forearm on link 6 during the push.
        GroundTruthContact(onset_s=5.78, end_s=None, intent="accidental", robot_body="link6",
                           human=0),
        # Before the push began: an ordinary body collision.
        GroundTruthContact(onset_s=2.81, end_s=None, intent="accidental", robot_body="link5",
                           human=0),
    ]
    truth = ground_truth_from_labels([label], events)
    classes = sorted((round(c.onset_s, 2), c.contact_class) for c in truth)
    assert classes == [
        (2.81, "body_collision"),
        (4.85, "intentional_contact"),
        (5.78, "collision_during_collaboration"),
    ]


def test_strike_bounces_are_covered_by_the_strike_label() -> None:
    label = SimpleNamespace(human=1, intent="accidental", contact_class="body_collision",
                            contact_start_s=7.0, contact_end_s=7.01, robot_bodies=("link4",))
    bounce = GroundTruthContact(onset_s=7.2, end_s=None, intent="accidental",
                                robot_body="link4", human=1)
    truth = ground_truth_from_labels([label], [bounce])
    assert [c.contact_class for c in truth] == ["body_collision"]
    assert truth[0].onset_s == 7.0
