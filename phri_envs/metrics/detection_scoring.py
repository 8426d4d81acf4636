"""Scoring a detector's events against ground-truth contacts: TP, FP, FN and delays.

Contact classes (the ``detection`` names of ``docs/metrics.md``):

- ``ee_collision``: an accidental contact on the end effector (the robot's
  ``RobotSpec.end_effector_bodies``; the KR5's ``mini45`` and ``tool``, beyond the flange:
  the bodies the F/T sensor and the tool are) while no intentional contact is going on;
- ``body_collision``: an accidental contact on another robot body;
- ``intentional_contact``: an intentional contact (a person taking the tool);
- ``collision_during_collaboration``: an accidental contact on the robot while an
  intentional contact is going on.

Ground truth: one contact per scenario event that touched the robot (the event's label:
its first contact and its contact class, ``humans.scenario.EventLabel``), plus every contact
event of the simulator that no label of the same person and intent covers (the robot
running into a person who was not acting; an elbow meeting the wrist while the hand reaches
for the handle: only the pushing hand on the end effector is intentional,
``humans.scenario.ScenarioRunner.contact_intent``). Such an accidental contact inside any
soft push's contact interval is a collision during collaboration. A push that breaks and
remakes contact while it lasts is one interaction, as a strike's bounce is one collision.

Rule (documented in docs and the env docstrings): a detection at time t names a class; it
is a true positive when a ground-truth contact of that class began in
[t - window_s, t + lead_s] and was not matched before, its delay t - onset; otherwise it is a
false positive. A ground-truth contact that no detection of its class matched is a false
negative (counted for every class, so missed intentional contacts show too). The window
(default 0.5 s) covers a detector's filter delays and the debounce of the contact monitor;
``lead_s`` (default 0.05 s) admits a detection a few cycles before the simulator's contact
onset, which the soft contact model's first millimetres make ambiguous. Contacts of the
same person and class that begin within ``merge_s`` (default 0.5 s) of the previous one's
onset are one collision (a strike's bounce and re-touch, a clamp's impact and hold): a
detector is expected to name it once.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from phri_envs.robots.registry import KR5

#: The matching window after a contact's onset (s): covers a detector's filter delays and
#: the contact monitor's debounce (module docstring). DetectorShield's and the adversary's.
DETECTION_WINDOW_S = 0.5
#: How early a detection may come before the simulator's contact onset and still match (s).
DETECTION_LEAD_S = 0.05
#: Contacts of one person and class beginning within this of the previous one's onset are
#: one collision (s).
MERGE_S = 0.5

CLASSES: tuple[str, ...] = (
    "body_collision",
    "ee_collision",
    "intentional_contact",
    "collision_during_collaboration",
)

#: Robot bodies that count as the end effector by default: the KR5's
#: (``RobotSpec.end_effector_bodies``: the Mini45 and the tool beyond the flange; a contact
#: on the flange link ``link6`` is a body collision). A contact's own
#: ``end_effector_bodies`` (its robot's, which ``DetectorShield`` gives) overrides it.
END_EFFECTOR_BODIES: frozenset[str] = frozenset(KR5.end_effector_bodies)


@dataclass(frozen=True)
class GroundTruthContact:
    """One contact event as the simulator saw it.

    Attributes:
        onset_s: time the contact began (s).
        end_s: time it ended (s), or None while it lasts.
        intent: ``"intentional"`` or ``"accidental"``.
        robot_body: robot body touched.
        during_collaboration: an intentional contact was going on at its onset.
        human: the person's index (-1 when unknown).
        label_class: the class the scenario's label gives this contact, when it comes from
            a label (overrides the rule below).
        end_effector_bodies: the robot's end effector (``RobotSpec.end_effector_bodies``).
    """

    onset_s: float
    end_s: float | None
    intent: str
    robot_body: str
    during_collaboration: bool = False
    human: int = -1
    label_class: str | None = None
    end_effector_bodies: frozenset[str] = END_EFFECTOR_BODIES

    @property
    def contact_class(self) -> str:
        """The class a detector should name for it."""
        if self.label_class is not None:
            return self.label_class
        if self.intent == "intentional":
            return "intentional_contact"
        if self.during_collaboration:
            return "collision_during_collaboration"
        if self.robot_body in self.end_effector_bodies:
            return "ee_collision"
        return "body_collision"


@dataclass(frozen=True)
class Detection:
    """A detector's event: time (s) and the class it names."""

    t_s: float
    name: str


@dataclass
class ClassScore:
    """Counts and delays for one class."""

    true_positives: int = 0
    false_positives: int = 0
    false_negatives: int = 0
    delays_s: list[float] = field(default_factory=list)

    def as_dict(self) -> dict[str, float | int | list[float]]:
        """Plain values for ``episode_metrics``."""
        delays = self.delays_s
        return {
            "true_positives": self.true_positives,
            "false_positives": self.false_positives,
            "false_negatives": self.false_negatives,
            "delays_s": list(delays),
            "mean_delay_s": sum(delays) / len(delays) if delays else float("nan"),
        }


def ground_truth_from_labels(
    labels: Iterable[object],
    contact_events: Iterable[GroundTruthContact],
    margin_s: float = 0.5,
) -> list[GroundTruthContact]:
    """The module's ground truth: labelled contacts, plus contacts no label covers.

    A contact event is covered by a label of the same person and the same intent whose
    contact interval it falls in (within ``margin_s``): a strike's bounces are the strike.
    An accidental event within an intentional label (an elbow meeting the wrist while the
    hand reaches for the handle, a forearm sliding onto the wrist when the hand slips off)
    is a collision of its own; inside any person's soft-push contact interval it is a
    collision during collaboration.

    Args:
        labels: ``humans.scenario.EventLabel`` objects (or anything with ``human``,
            ``intent``, ``contact_class``, ``contact_start_s``, ``contact_end_s``,
            ``robot_bodies``).
        contact_events: the simulator's contact events (from ``contact_events_started``).
        margin_s: a contact event of a labelled person within this margin of the label's
            contact interval belongs to the label.
    """
    truth: list[GroundTruthContact] = []
    windows: list[tuple[int, str, float, float]] = []
    collaborations: list[tuple[float, float]] = []
    for label in labels:
        start = getattr(label, "contact_start_s", None)
        if start is None or getattr(label, "contact_class", "none") == "none":
            continue
        end = getattr(label, "contact_end_s", None) or start
        bodies = tuple(getattr(label, "robot_bodies", ()))
        truth.append(GroundTruthContact(
            onset_s=float(start), end_s=float(end), intent=str(label.intent),
            robot_body=bodies[0] if bodies else "none", human=int(label.human),
            label_class=str(label.contact_class),
        ))
        windows.append((int(label.human), str(label.intent), float(start) - margin_s,
                        float(end) + margin_s))
        if label.contact_class == "intentional_contact":
            collaborations.append((float(start), float(end)))
    for event in contact_events:
        covered = any(h == event.human and intent == event.intent and lo <= event.onset_s <= hi
                      for h, intent, lo, hi in windows)
        if covered:
            continue
        if event.intent == "accidental" and any(
            lo <= event.onset_s <= hi for lo, hi in collaborations
        ):
            event = dataclasses.replace(event, during_collaboration=True)
        truth.append(event)
    return truth


def score_detections(
    contacts: Iterable[GroundTruthContact],
    detections: Iterable[Detection],
    window_s: float = DETECTION_WINDOW_S,
    lead_s: float = DETECTION_LEAD_S,
    merge_s: float = MERGE_S,
) -> dict[str, ClassScore]:
    """Score ``detections`` against ``contacts`` with the module's rule, per class."""
    if window_s <= 0 or lead_s < 0 or merge_s < 0:
        raise ValueError(
            f"window_s must be > 0, lead_s and merge_s >= 0; got {window_s}, {lead_s}, {merge_s}"
        )
    truth: list[GroundTruthContact] = []
    for contact in sorted(contacts, key=lambda c: c.onset_s):
        if any(
            c.human == contact.human
            and c.contact_class == contact.contact_class
            and contact.onset_s - c.onset_s <= merge_s
            for c in truth
        ):
            continue
        truth.append(contact)
    matched = [False] * len(truth)
    scores = {name: ClassScore() for name in CLASSES}
    for det in sorted(detections, key=lambda d: d.t_s):
        if det.name not in scores:
            raise ValueError(f"detection name {det.name!r}: valid names are {CLASSES}")
        hit = None
        for k, contact in enumerate(truth):
            if matched[k] or contact.contact_class != det.name:
                continue
            if contact.onset_s - lead_s <= det.t_s <= contact.onset_s + window_s:
                hit = k
                break
        if hit is None:
            scores[det.name].false_positives += 1
        else:
            matched[hit] = True
            scores[det.name].true_positives += 1
            scores[det.name].delays_s.append(det.t_s - truth[hit].onset_s)
    for k, contact in enumerate(truth):
        if not matched[k]:
            scores[contact.contact_class].false_negatives += 1
    return scores


class EpisodeDetections:
    """One episode's detections and contact events, scored at its end with the module's rule.

    What ``DetectorShield`` reports as ``episode_metrics["detection"]``, for any detector
    (the benchmark scores every controller this way, ``phri_envs.bench.controllers``):
    :meth:`record` once per control step, :meth:`scores` at the episode's end.

    Args:
        end_effector_bodies: the robot's end effector (``RobotSpec.end_effector_bodies``).
        window_s: the matching window (s).
    """

    def __init__(self, end_effector_bodies: Iterable[str] = END_EFFECTOR_BODIES,
                 window_s: float = DETECTION_WINDOW_S) -> None:
        self.end_effector_bodies = frozenset(end_effector_bodies)
        self.window_s = window_s
        self.detections: list[Detection] = []
        self.contacts: list[GroundTruthContact] = []

    def reset(self) -> None:
        """Forget the previous episode."""
        self.detections = []
        self.contacts = []

    def record(self, t_s: float, detection: str, info: Mapping[str, Any]) -> None:
        """One control step: ``detection``, the class the detector named in it ("none" for
        none), at ``t_s``, the step's start (s); ``info``, the env's info after the step (its
        ``contact_events_started``)."""
        if detection != "none":
            self.detections.append(Detection(t_s, detection))
        for event in info.get("contact_events_started", ()):
            self.contacts.append(GroundTruthContact(
                onset_s=float(event["onset_s"]),
                end_s=None,
                intent=str(event["intent"]),
                robot_body=str(event["robot_body"]),
                during_collaboration=bool(event.get("during_collaboration", False)),
                human=int(event.get("human", -1)),
                end_effector_bodies=self.end_effector_bodies,
            ))

    def scores(self, labels: Iterable[object]) -> dict[str, dict[str, Any]]:
        """Per class: true/false positives, false negatives and delays (``ClassScore.as_dict``)
        against the scenario's ``labels`` and the recorded contact events.

        Raises:
            ValueError: a detection names no class of :data:`CLASSES`.
        """
        truth = ground_truth_from_labels(labels, self.contacts)
        scores = score_detections(truth, self.detections, self.window_s)
        return {name: score.as_dict() for name, score in scores.items()}
