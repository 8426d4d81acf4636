"""The detection map's scoring and tables (``baselines/suite_detection_map.py``,
``baselines/detection_trials.py``) on synthetic recordings and rows; one real strike."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from baselines import detection_trials as dt
from baselines import suite_detection_map as sm
from phri_envs.bench.suite import SuiteOptions
from phri_envs.shields.body_detector import RSI_SIGNALS


def recording(onset_s: float | None, body: str = "link4") -> dt.Recording:
    n = 100
    contacts = [] if onset_s is None else [{"onset_s": onset_s, "robot_body": body, "human": 1,
                                            "segment": "human1/hand_right",
                                            "intent": "accidental"}]
    return dt.Recording({k: np.zeros((n, 6), np.float32) for k in RSI_SIGNALS},
                        np.zeros((n, 6), np.float32), 0.012, contacts, {"kind": "strike"})


@pytest.mark.parametrize(("detections", "outcome", "delay_s"), [
    ([(0.512, "body_collision")], "detected", 0.012),
    ([(0.47, "body_collision")], "detected", -0.03),  # within the 50 ms lead
    ([(0.40, "body_collision")], "early_alarm", math.nan),
    ([(0.52, "ee_collision"), (0.53, "body_collision")], "wrong_class", math.nan),
    ([(1.2, "body_collision")], "missed", math.nan),
    ([], "missed", math.nan),
])
def test_a_strike_is_scored_by_the_first_event(detections, outcome, delay_s) -> None:
    got = dt.first_event_outcome(recording(0.5), detections)
    assert got["outcome"] == outcome and got["expected_class"] == "body_collision"
    if math.isnan(delay_s):
        assert math.isnan(got["delay_s"])
    else:
        assert got["delay_s"] == pytest.approx(delay_s)


def test_the_tool_and_the_sensor_body_are_the_end_effector() -> None:
    assert dt.expected_class(recording(0.5, "mini45")) == "ee_collision"
    assert dt.body_group("mini45") == dt.body_group("tool") == "tool"
    assert dt.body_group("link6") == "link6"
    assert dt.first_event_outcome(recording(None), [])["outcome"] == "no_contact"


def test_false_alarms_are_detections_before_the_first_contact() -> None:
    assert dt.false_alarms(recording(0.5), [(0.2, "body_collision"), (0.5, "ee_collision")]) == 1
    assert dt.false_alarms(recording(None), [(0.2, "body_collision"), (0.9, "x")]) == 2


def test_the_grids() -> None:
    quick = sm.grid(SuiteOptions(True, (0, 1, 2, 3), 2, Path(".")))
    assert len(quick) == 7 * 2 and {t.activity for t in quick} == {"task"}
    full = sm.grid(SuiteOptions(False, tuple(range(20)), 2, Path(".")))
    assert len(full) == 7 * 6 * 3 * 3 * 3
    seeds = [t.seed for t in full]
    assert len(set(seeds)) == len(seeds) and min(seeds) >= sm.SEED_BASE


def rows_for(target: str, landed: str, outcome: str, detector: str = "supervisor",
             speed: float = 1.0, observable: bool | None = True) -> dict[str, object]:
    snr = math.nan if observable is None else 10.0 if observable else 1.0
    return {"target": target, "direction": "side", "speed_m_s": speed, "activity": "task",
            "seed": 1, "landed_on": landed, "missed_target": landed != target,
            "detector": detector, "outcome": outcome,
            "delay_s": 0.012 if outcome == "detected" else math.nan, "false_alarms": 0,
            "observable": observable, "current_snr_peak": snr, "current_snr_cycle": snr}


def test_strikes_are_binned_where_they_landed_and_misses_are_reported(tmp_path: Path) -> None:
    rows = [rows_for("link1", "link4", "detected"), rows_for("link1", "link1", "missed"),
            rows_for("link4", "link4", "detected"), rows_for("link2", "none", "no_contact"),
            rows_for("link4", "link4", "missed", speed=0.3)]
    free = [{"detector": "supervisor", "duration_s": 1800.0, "false_alarms": 1}]
    totals = sm.aggregate(rows, free)["supervisor"]
    by_speed = totals["by"]["speed_m_s"]
    assert by_speed["link4|1.0"]["detected"] == 2 and by_speed["link4|1.0"]["n"] == 2
    assert by_speed["link1|1.0"]["detected"] == 0 and by_speed["link1|1.0"]["n"] == 1
    assert by_speed["link4|0.3"]["n"] == 1
    assert totals["all"]["n"] == 4  # the strike that touched nothing is not in the recall
    assert totals["fast"]["recall"] == pytest.approx(2 / 3)
    assert totals["false_alarms_per_hour"] == pytest.approx(2.0)
    options = SuiteOptions(True, (0,), 1, tmp_path)
    figure = sm.heatmap(sm.aggregate(rows, free), "supervisor", tmp_path)
    assert figure.stat().st_size > 1000
    md = sm.summary(rows, free, sm.aggregate(rows, free), [figure], options)
    assert "- link1: link1 1, link4 1" in md and "- link2: none 1" in md
    assert "| link4 | 2/2 |" in md and "| link1 | 0/1 |" in md


def test_recall_over_observable_strikes_leaves_out_what_the_currents_cannot_show(
        tmp_path: Path) -> None:
    rows = [rows_for("link1", "link1", "missed", observable=False),
            rows_for("link1", "link1", "missed", observable=False),
            rows_for("link1", "link1", "detected"), rows_for("link4", "link4", "detected"),
            rows_for("link4", "link4", "missed"),
            rows_for("link6", "none", "infeasible", observable=None)]
    free = [{"detector": "supervisor", "duration_s": 3600.0, "false_alarms": 0}]
    totals = sm.aggregate(rows, free)
    t = totals["supervisor"]
    assert t["fast_body"]["n"] == 5 and t["fast_body"]["recall"] == pytest.approx(2 / 5)
    assert t["fast_body_observable"]["n"] == 3
    assert t["fast_body_observable"]["recall"] == pytest.approx(2 / 3)
    assert t["by_observable"]["direction"]["link1|side"]["recall"] == 1.0
    assert t["by"]["direction"]["link1|side"]["recall"] == pytest.approx(1 / 3)
    verdicts = sm.targets(totals, rows, [], "supervisor")
    assert "lowest 0.33 (link1 from the side" in verdicts[0][1]
    assert "lowest 0.50 (link4 from the side" in verdicts[1][1]
    md = sm.summary(rows, free, totals, [], SuiteOptions(True, (0,), 1, tmp_path))
    assert "| link1 | 1/3: 1 |" in md and "| link4 | 2/2: 1 |" in md
    assert "- supervisor: 3 missed, 2 of them not observable" in md
    assert "1 strikes were refused by the humans' planner" in md
    assert sm.heatmap(totals, "supervisor", tmp_path).stat().st_size > 1000


def test_one_real_strike_is_recorded_with_its_ground_truth() -> None:
    trial = dt.StrikeTrial("link4", "side", 1.0, "stopped", 910_200)
    rec = dt.run_strike(trial)
    first = rec.first_contact()
    assert first is not None and first["robot_body"] == "link4" and first["human"] == 1
    # Recorded to POST_CONTACT_S after the onset, every signal every cycle.
    assert rec.n_cycles * rec.dt_s == pytest.approx(first["onset_s"] + dt.POST_CONTACT_S,
                                                   abs=rec.dt_s + 1e-9)
    assert all(rec.signals[k].shape == (rec.n_cycles, 6) for k in RSI_SIGNALS)
    # The robot held still (zero command) until the strike.
    k0 = int(first["onset_s"] / rec.dt_s)
    np.testing.assert_array_equal(rec.actions, 0.0)
    assert np.ptp(rec.signals["q_rad"][:k0], axis=0).max() < 1e-4
    # The strike moves the arm: its encoders change by more after the onset than before.
    after = np.ptp(rec.signals["q_rad"][k0:k0 + 10], axis=0).max()
    assert after > 5e-5
    outcome = dt.first_event_outcome(rec, dt.replay(rec))
    assert outcome["outcome"] in ("detected", "missed")
