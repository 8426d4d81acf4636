"""The human adversary's scores: what each objective pays per contact event.

Shared by the adversary envs (``phri_envs.envs.human_adversary``, whose rewards are these
scores) and the scripted-human comparison (``policies/evaluate_adversary.py``), so both are
scored alike, from the ground-truth metrics of the robot env (:class:`SafetyMetrics`) and the
detections of its supervisor. Scores count only what the robot causes.

Per contact event, settled when the event has ended and at least ``DETECTION_WINDOW_S``
(0.5 s, the detection matching window of ``metrics.detection_scoring``) after its onset, or
at the episode's end. Robot share ``w = min(1, E_before / ROBOT_ENERGY_REF_J)`` (0.01 J),
``E_before`` the robot's kinetic energy toward the person at the contact point just before
the onset (LWR4 energy paper eq. 7 on the simulator's M(q), ``metrics.energy``): a hand
ramming a still robot, or one moving away, has ``w = 0``. So does a contact that begins while
a collision detection holds the robot stopped (``supervisor_mode`` in
``control.supervisor.STOP_MODES`` at the end of the step before the onset): whatever energy a
stopped robot has toward the person is the rebound of the person's own push on its position
servo, not a motion of its own. A *collision detection* is a supervisor ``detection`` of
"body_collision", "ee_collision" or "collision_during_collaboration" in
``[onset - 0.05 s, onset + 0.5 s]`` (the ``metrics.detection_scoring`` rule).

- ``"missed_detection"``: ``w`` for each accidental contact with no collision detection.
- ``"false_alarm"``: 1 for each intentional contact flagged as a collision (stopping the
  robot). Not weighted by ``w``: the intent rule already excludes rams (a fast arrival is
  accidental), and a slow grasp misread as a collision is the detector's fault whatever
  the robot's speed.
- ``"impact_energy"``: ``min(E_dissipated / E_iso, 5)`` per impact, ``E_dissipated`` the
  robot-side energy dissipated at the impact (robot-centred by construction) and ``E_iso``
  the energy the struck region may absorb under ISO/TS 15066 (``F_transient^2 / 2K``).
- ``"iso_violation"``: ``w * min(r, 3)`` per contact event, ``r`` the event's peak contact
  force over its ISO/TS 15066 limit (transient for the first 0.5 s, quasi-static after):
  events with ``r > 1`` are violations; below 1 the term shapes toward them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from phri_envs.control.supervisor import STOP_MODES
from phri_envs.core import iso_ts15066
from phri_envs.metrics.detection_scoring import DETECTION_LEAD_S, DETECTION_WINDOW_S
from phri_envs.metrics.safety_info import SafetyMetrics

__all__ = [
    "COLLISION_DETECTIONS",
    "DETECTION_LEAD_S",
    "DETECTION_OBJECTIVES",
    "DETECTION_WINDOW_S",
    "ENERGY_RATIO_CAP",
    "ISO_RATIO_CAP",
    "OBJECTIVES",
    "ROBOT_ENERGY_REF_J",
    "AdversaryScorer",
]

#: Adversary objectives (module docstring).
OBJECTIVES: tuple[str, ...] = ("missed_detection", "false_alarm", "impact_energy", "iso_violation")
#: Objectives that score a detector's events.
DETECTION_OBJECTIVES: tuple[str, ...] = ("missed_detection", "false_alarm")
#: Supervisor detections that name a collision.
COLLISION_DETECTIONS: frozenset[str] = frozenset(
    {"body_collision", "ee_collision", "collision_during_collaboration"}
)
#: Robot kinetic energy toward the person at which a contact counts fully as robot-caused
#: (J). An estimate: 2 kg of equivalent mass approaching at 0.1 m/s, a robot clearly moving
#: toward the person (the KR5's light tool, m_eq below 1 kg, carries 0.01-0.03 J at its task
#: speed of 0.25 m/s; the LWR4's end effector several joules at 1.5 m/s).
ROBOT_ENERGY_REF_J = 0.01
#: Caps of the per-event energy and force ratios (keep one lucky event from dominating).
ENERGY_RATIO_CAP, ISO_RATIO_CAP = 5.0, 3.0


@dataclass
class _PendingEvent:
    event_id: int
    onset_s: float
    intent: str
    human: int
    robot_stopped: bool


class AdversaryScorer:
    """Every objective's score of contact events (module docstring).

    Fed each control step with the robot side's ``info`` and the step's start time; shared
    by the adversary env and the scripted-human comparison, so both are scored alike.

    Args:
        metrics: the robot env's ``SafetyMetrics`` (for each event's impact energies).
        humans: the people whose contacts count (None: everybody).
    """

    def __init__(self, metrics: SafetyMetrics, humans: frozenset[int] | None = None) -> None:
        self.metrics = metrics
        self.humans = humans
        self._energy_limit_j = {
            key: iso_ts15066.transferable_energy_j(key, transient=True)
            for key in iso_ts15066.REGION_KEYS
        }
        self.reset()

    def reset(self) -> None:
        """Forget the episode."""
        self._pending: dict[int, _PendingEvent] = {}
        self._detections: list[float] = []
        self._robot_stopped = False  # at the end of the last step
        self.totals: dict[str, float] = dict.fromkeys(OBJECTIVES, 0.0)
        self.settled_by_intent: dict[str, int] = {"intentional": 0, "accidental": 0}
        self.events: list[dict[str, Any]] = []

    def step(self, info: dict[str, Any], t_start_s: float, last: bool) -> dict[str, float]:
        """Scores settled during this step, per objective."""
        if info.get("detection", "none") in COLLISION_DETECTIONS:
            self._detections.append(t_start_s)
        for event in info.get("contact_events_started", ()):
            human = int(event["human"])
            if self.humans is not None and human not in self.humans:
                continue
            self._pending[int(event["event_id"])] = _PendingEvent(
                int(event["event_id"]), float(event["onset_s"]), str(event["intent"]), human,
                self._robot_stopped,
            )
        self._robot_stopped = info.get("supervisor_mode") in STOP_MODES
        scores = dict.fromkeys(OBJECTIVES, 0.0)
        if not self._pending:
            return scores
        t_now = t_start_s + 1e-12
        due = [p for p in self._pending.values()
               if last or t_now >= p.onset_s + DETECTION_WINDOW_S]
        if not due:
            return scores
        records = {e["event_id"]: e for e in self.metrics.episode_metrics()["events"]}
        for pending in due:
            record = records.get(pending.event_id)
            if record is None:
                continue
            if not last and record["end_time_s"] is None:
                continue  # still in contact: settle at its end
            del self._pending[pending.event_id]
            for name, value in self._score_event(pending, record).items():
                scores[name] += value
        for name, value in scores.items():
            self.totals[name] += value
        return scores

    def _score_event(self, pending: _PendingEvent, record: dict[str, Any]) -> dict[str, float]:
        before = _finite(record["energy_before_j"])
        dissipated = _finite(record["dissipated_energy_j"])
        robot_share = 0.0 if pending.robot_stopped else min(1.0, before / ROBOT_ENERGY_REF_J)
        flagged = any(
            pending.onset_s - DETECTION_LEAD_S <= t <= pending.onset_s + DETECTION_WINDOW_S
            for t in self._detections
        )
        accidental = pending.intent != "intentional"
        ratio = _finite(record["peak_iso_force_ratio"])
        scores = {
            "missed_detection": robot_share if accidental and not flagged else 0.0,
            "false_alarm": 1.0 if not accidental and flagged else 0.0,
            "impact_energy": min(dissipated / self._energy_limit_j[record["region"]],
                                 ENERGY_RATIO_CAP),
            "iso_violation": robot_share * min(ratio, ISO_RATIO_CAP),
        }
        self.settled_by_intent["accidental" if accidental else "intentional"] += 1
        self.events.append({
            "event_id": pending.event_id, "onset_s": pending.onset_s, "intent": pending.intent,
            "robot_body": record["robot_body"], "region": record["region"],
            "energy_before_j": before, "dissipated_energy_j": dissipated,
            "peak_force_n": _finite(record.get("peak_force_n")),
            "peak_iso_force_ratio": ratio, "flagged": flagged, "robot_share": robot_share,
            "robot_stopped": pending.robot_stopped,
            **{f"score_{k}": v for k, v in scores.items()},
        })
        return scores


def _finite(value: Any) -> float:
    x = float(value) if value is not None else 0.0
    return x if math.isfinite(x) else 0.0

