"""The learned body-collision detector: data pipeline, checkpoint, and the shipped detector.

Fast checks on synthetic streams (features, labels, recordings on disk, the checkpoint's
load and refusal paths, streaming equal to batch scoring), then the shipped checkpoint in the
simulator: it detects fixed strikes within a delay, stays quiet on a contact-free run, and
its replay on a recording gives the closed loop's first detection (``DetectorShield``).
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

torch = pytest.importorskip("torch")

import phri_envs  # noqa: E402, F401
from baselines import detection_trials as dt  # noqa: E402
from baselines import train_detector as td  # noqa: E402
from phri_envs.shields import DetectorShield, LearnedDetector  # noqa: E402
from phri_envs.shields.body_detector import RSI_SIGNALS  # noqa: E402
from phri_envs.shields.learned_detector import (  # noqa: E402
    build_network,
    feature_rows,
    write_checkpoint,
)

WINDOW = 16


def synthetic_stream(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {k: rng.normal(size=(n, 6)).astype(np.float32) for k in RSI_SIGNALS}


def synthetic_recording(onset_s: float | None, body: str = "link4", kind: str = "strike",
                        n: int = 200, intent: str = "accidental") -> dt.Recording:
    contacts = [] if onset_s is None else [{"onset_s": onset_s, "robot_body": body, "human": 1,
                                            "segment": "human1/hand_right", "intent": intent}]
    return dt.Recording(synthetic_stream(n), np.zeros((n, 6), np.float32), 0.012, contacts,
                        {"kind": kind})


def test_feature_rows_are_each_signal_and_its_change() -> None:
    s = synthetic_stream(5)
    rows = feature_rows(s)
    assert rows.shape == (5, 48) and rows.dtype == np.float32
    for j, key in enumerate(RSI_SIGNALS):
        np.testing.assert_allclose(rows[:, 12 * j:12 * j + 6], s[key], rtol=1e-6)
        np.testing.assert_allclose(rows[1:, 12 * j + 6:12 * j + 12], np.diff(s[key], axis=0),
                                   rtol=1e-5, atol=1e-6)
        np.testing.assert_array_equal(rows[0, 12 * j + 6:12 * j + 12], 0.0)


def test_labels_mark_the_first_cycles_after_a_body_collision() -> None:
    # Onset at 1.000 s: the first reading latched after it is cycle ceil(1.0 / 0.012) = 84.
    y, mask = td.labels(synthetic_recording(1.0))
    assert np.flatnonzero(y).tolist() == list(range(84, 84 + td.POSITIVE_CYCLES))
    assert mask[:84].all() and mask[84:88].all() and not mask[88:].any()
    # On the tool: negative through the scoring window, floor(1.5 / 0.012) = 125 cycles (a
    # body verdict there names the wrong class), the rest left out.
    y, mask = td.labels(synthetic_recording(1.0, body="tool"))
    assert not y.any() and mask[:125].all() and not mask[125:].any()
    # Contact-free and soft pushes: all negative; a push's accidental contact ends it.
    y, mask = td.labels(synthetic_recording(None, kind="free"))
    assert not y.any() and mask.all()
    y, mask = td.labels(synthetic_recording(1.0, body="tool", kind="push",
                                            intent="intentional"))
    assert not y.any() and mask.all()
    y, mask = td.labels(synthetic_recording(1.0, body="link5", kind="push"))
    assert not y.any() and mask[:84].all() and not mask[84:].any()


def test_the_thresholds_negative_cycles_include_end_effector_contacts() -> None:
    """Where a body-collision verdict is a false alarm (the threshold's validation span):
    before a link strike's 50 ms lead; a tool strike's scoring window (0.5 s) after its
    onset; a soft push to its end; a contact-free run throughout; cut by a later accidental
    contact on a link."""
    assert td._negative_end(synthetic_recording(1.0)) == 79  # floor(0.95 / 0.012)
    assert td._negative_end(synthetic_recording(1.0, body="tool")) == 125  # floor(1.5 / 0.012)
    assert td._negative_end(synthetic_recording(1.0, body="tool", kind="push",
                                                intent="intentional")) == 200
    assert td._negative_end(synthetic_recording(None, kind="free")) == 200
    rec = synthetic_recording(1.0, body="tool", kind="push", intent="intentional")
    rec.contacts.append({"onset_s": 1.6, "robot_body": "link5", "human": 0,
                         "segment": "human0/forearm_right", "intent": "accidental"})
    assert td._negative_end(rec) == 129  # floor(1.55 / 0.012)


def test_recordings_round_trip_on_disk(tmp_path: Path) -> None:
    recs = [synthetic_recording(1.0), synthetic_recording(None, kind="free", n=50)]
    td.save_recordings(tmp_path / "x.npz", recs)
    back = td.load_recordings(tmp_path / "x.npz")
    assert [r.n_cycles for r in back] == [200, 50]
    for a, b in zip(recs, back, strict=True):
        for key in RSI_SIGNALS:
            np.testing.assert_array_equal(a.signals[key], b.signals[key])
        assert a.contacts == b.contacts and a.spec == b.spec
        assert b.contact_torque_peak_nm is None and b.actuator_torque_nm is None
    # With the ground truth's torques: kept, recording by recording.
    rng = np.random.default_rng(1)
    for r in recs:
        for name in ("contact_torque_peak_nm", "contact_torque_mean_nm", "actuator_torque_nm"):
            setattr(r, name, rng.normal(size=(r.n_cycles, 6)).astype(np.float32))
    td.save_recordings(tmp_path / "y.npz", recs)
    for a, b in zip(recs, td.load_recordings(tmp_path / "y.npz"), strict=True):
        for name in ("contact_torque_peak_nm", "contact_torque_mean_nm", "actuator_torque_nm"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_a_strike_the_planner_refuses_is_left_out_of_the_data(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Link 6 struck from the front: no stance, aim point or hand turn makes it (the map's
    # refusals); run_spec says so with None instead of ending the data generation.
    refused = dt.StrikeTrial("link6", "front", 1.0, "stopped", seed=0)
    assert td.run_spec(refused) is None
    kept = dt.StrikeTrial("link4", "side", 1.0, "stopped", seed=0)
    ran: list[dt.StrikeTrial] = []

    def fake(spec: dt.StrikeTrial) -> dt.Recording | None:
        ran.append(spec)
        if spec.target == "link6":
            return None
        rec = synthetic_recording(1.0)
        rec.spec = {"kind": "strike", **spec.as_dict()}
        return rec

    monkeypatch.setattr(td, "run_spec", fake)
    first = td.generate("strikes", [refused, kept], tmp_path, workers=1)
    assert len(first) == 1 and first[0].spec["target"] == "link4" and len(ran) == 2
    assert json.loads((tmp_path / "strikes.refused.json").read_text())[0]["target"] == "link6"
    again = td.generate("strikes", [refused, kept], tmp_path, workers=1)
    assert len(again) == 1 and len(ran) == 2  # from the cache: nothing simulated again
    # A larger run of the split simulates only its new trial, in the specs' order.
    extra = dt.StrikeTrial("link3", "side", 0.6, "task", seed=1)
    larger = td.generate("strikes", [extra, refused, kept], tmp_path, workers=1)
    assert [r.spec["target"] for r in larger] == ["link3", "link4"] and ran[2:] == [extra]
    # A smaller one reads its subset without simulating, and keeps the rest on disk.
    assert [r.spec["target"] for r in td.generate("strikes", [kept], tmp_path, 1)] == ["link4"]
    assert len(td.generate("strikes", [extra, kept], tmp_path, 1)) == 2 and len(ran) == 3


def test_dataset_windows_start_with_the_first_reading() -> None:
    rec = synthetic_recording(1.0)
    data = td.build_dataset([rec, rec], WINDOW)
    rows = feature_rows(rec.signals)
    w = data.windows(np.array([0, 5, 200 + 30]), WINDOW)
    np.testing.assert_array_equal(w[0], np.repeat(rows[:1], WINDOW, axis=0))
    np.testing.assert_array_equal(w[1, -6:], rows[:6])
    np.testing.assert_array_equal(w[1, :-6], np.repeat(rows[:1], WINDOW - 6, axis=0))
    np.testing.assert_array_equal(w[2], rows[30 - WINDOW + 1:31])


def tiny_checkpoint(folder: Path, threshold: float = 0.5) -> Path:
    torch.manual_seed(0)
    net = build_network(48, WINDOW, channels=4, hidden=4)
    write_checkpoint(folder, net, WINDOW, threshold, {"note": "untrained, for the test"},
                     channels=4, hidden=4)
    return folder


def test_streaming_steps_equal_batch_probabilities(tmp_path: Path) -> None:
    detector = LearnedDetector.load(tiny_checkpoint(tmp_path))
    stream = synthetic_stream(60, seed=3)
    batch = detector.probabilities(stream)
    detector.reset({k: v[0] for k, v in stream.items()})
    streamed = []
    for i in range(60):
        detector.step({k: v[i] for k, v in stream.items()})
        streamed.append(detector.last_probability)
    np.testing.assert_allclose(streamed, batch, rtol=1e-5, atol=1e-6)
    assert np.ptp(batch) > 1e-4  # the untrained network still depends on its input


def test_checkpoint_refusals_name_what_differs(tmp_path: Path) -> None:
    folder = tiny_checkpoint(tmp_path / "ok")
    LearnedDetector.load(folder)
    LearnedDetector.load(folder / "model.pt")
    with pytest.raises(ValueError, match=r"window 16 cycles \(expected 24\)"):
        LearnedDetector.load(folder, window=24)
    with pytest.raises(ValueError, match="cycle_s"):
        LearnedDetector.load(folder, cycle_s=0.004)
    with pytest.raises(ValueError, match="signals"):
        LearnedDetector.load(folder, signals=("q_rad", "motor_current_abs_a"))
    sidecar = json.loads((folder / "model.json").read_text())
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "model.pt").write_bytes((folder / "model.pt").read_bytes())
    (bad / "model.json").write_text(json.dumps({**sidecar, "signals": sidecar["signals"][::-1]}))
    with pytest.raises(ValueError, match="signals"):
        LearnedDetector.load(bad)
    (bad / "model.json").write_text(json.dumps({**sidecar, "architecture": {
        **sidecar["architecture"], "channels": 8}}))
    with pytest.raises(ValueError, match="does not fit the architecture"):
        LearnedDetector.load(bad)
    (bad / "model.json").write_text(json.dumps({k: v for k, v in sidecar.items()
                                                if k != "threshold"}))
    with pytest.raises(ValueError, match="threshold"):
        LearnedDetector.load(bad)
    missing = tmp_path / "nowhere"
    with pytest.raises(FileNotFoundError, match=re.escape(str(missing / "model.pt"))):
        LearnedDetector.load(missing)
    (bad / "model.json").unlink()
    with pytest.raises(FileNotFoundError, match=r"model\.json"):
        LearnedDetector.load(bad)


def test_the_package_imports_without_torch_and_says_which_extra() -> None:
    code = (
        "import sys; sys.modules['torch'] = None\n"
        "import phri_envs, phri_envs.shields\n"
        "from phri_envs.shields import DetectorShield, LearnedDetector\n"
        "try:\n"
        "    LearnedDetector.pretrained()\n"
        "except ImportError as e:\n"
        "    print('ImportError:', e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert "ImportError:" in out.stdout and "phri_envs[rl]" in out.stdout, out.stdout


# -- the shipped detector in the simulator ----------------------------------------------------


@pytest.fixture(scope="module")
def shipped() -> LearnedDetector:
    return LearnedDetector.pretrained()


def test_the_shipped_checkpoint_records_what_it_expects(shipped: LearnedDetector) -> None:
    s = shipped.sidecar
    assert tuple(s["signals"]) == RSI_SIGNALS and s["cycle_s"] == 0.012
    assert 0.0 < s["threshold"] < 1.0
    assert {"train", "val", "held_out"} <= set(s["training"])
    size = Path(shipped.path).stat().st_size
    assert size < 200 * 1024  # small: tens of kilobytes


#: Strikes the shipped detector must catch (landing where aimed, checked below) and the
#: largest delay allowed (s): within three RSI cycles of the onset.
FIXED_STRIKES = [
    dt.StrikeTrial("link4", "side", 1.0, "task", 910_001),
    dt.StrikeTrial("link2", "side", 1.5, "task", 910_002),
    dt.StrikeTrial("link5", "front", 0.8, "stopped", 910_003),
]
MAX_DELAY_S = 0.036


@pytest.mark.parametrize("trial", FIXED_STRIKES, ids=lambda t: f"{t.target}-{t.direction}")
def test_the_shipped_detector_catches_fixed_strikes(shipped: LearnedDetector,
                                                    trial: dt.StrikeTrial) -> None:
    rec = dt.run_strike(trial)
    first = rec.first_contact()
    assert first is not None and dt.body_group(first["robot_body"]) == trial.target
    detections = dt.replay(rec, shipped.verdicts(rec.signals), "replace")
    outcome = dt.first_event_outcome(rec, detections)
    assert outcome["outcome"] == "detected", (outcome, detections)
    assert 0.0 <= outcome["delay_s"] <= MAX_DELAY_S


def test_the_shipped_detector_is_quiet_without_contact(shipped: LearnedDetector) -> None:
    rec = dt.run_contact_free(dt.ContactFreeRun("random_task", 30.0, 910_100))
    p = shipped.probabilities(rec.signals)
    assert not (p > shipped.threshold).any(), float(p.max())
    assert p.max() < shipped.threshold  # and not by luck at one cycle: the margin
    assert math.isfinite(float(np.log(shipped.threshold / (1 - shipped.threshold))))


def test_replay_gives_the_closed_loops_first_detection(shipped: LearnedDetector) -> None:
    """``detection_trials.replay`` on a recording and ``DetectorShield`` in the loop: the
    same first detection, at the same cycle."""
    trial = FIXED_STRIKES[0]
    rec = dt.run_strike(trial)
    replayed = dt.replay(rec, shipped.verdicts(rec.signals), "or")
    scenario, policy, _ = dt.strike_setup(trial)
    env = DetectorShield(gym.make("phri_envs/KR5Collab-v1", scenario=scenario),
                         detector=LearnedDetector.pretrained())
    policy = policy(env)
    obs, _ = env.reset(seed=trial.seed)
    closed = None
    for k in range(rec.n_cycles):
        obs, _, _, _, info = env.step(policy(obs))
        if info["detection"] != "none":
            closed = (k * env.unwrapped.dt, info["detection"])
            break
    assert closed is not None and replayed
    assert closed[1] == replayed[0][1] and closed[0] == pytest.approx(replayed[0][0], abs=1e-9)


def _stepped_recording(onset_s: float | None, seed: int, n: int = 150,
                       kind: str = "strike") -> dt.Recording:
    """A synthetic stream whose currents of joints 1-3 jump by 2 A at a body collision."""
    rec = synthetic_recording(onset_s, kind=kind, n=n)
    rng = np.random.default_rng(seed)
    rec.signals = {k: (0.01 * rng.normal(size=(n, 6))).astype(np.float32) for k in RSI_SIGNALS}
    if onset_s is not None:
        k0 = math.ceil(onset_s / rec.dt_s)
        rec.signals["motor_current_abs_a"][k0:, :3] += 2.0
    rec.spec = {"kind": kind, "target": "link4", "direction": "side", "speed_m_s": 0.6,
                "activity": "task", "seed": seed}
    return rec


def test_the_training_command_runs_end_to_end(tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """``python -m baselines.train_detector`` (its ``main``) on synthetic recordings in place
    of the simulated ones: it trains, picks a threshold, tests, and writes a checkpoint that
    loads, with its report and README."""
    def fake_generate(name: str, specs, data_dir, workers):
        if name.endswith(("free", "stopgo")):
            return [_stepped_recording(None, 1000 + i, n=400, kind="free") for i in range(2)]
        if name.endswith("pushes") or name.endswith("clamps"):
            return []
        return [_stepped_recording(0.6 + 0.05 * i, sum(map(ord, name)) + i) for i in range(6)]

    monkeypatch.setattr(td, "generate", fake_generate)
    out = tmp_path / "run"
    assert td.main(["--out", str(out), "--epochs", "8", "--negatives-per-epoch", "2000",
                    "--lr", "0.01", "--batch", "64", "--channels", "8", "--hidden", "8",
                    "--workers", "1", "--threads", "1"]) == 0
    detector = LearnedDetector.load(out)
    training = detector.sidecar["training"]
    # Contact-free: the fake's two runs of 400 cycles (0.16 min) for the free runs and two
    # for the stop-and-go runs.
    assert training["train"]["strikes"] == 6 and training["val"]["contact_free_minutes"] == 0.32
    history = training["history"]
    assert len(history) == 8 and history[-1]["train_loss"] < 0.5 * history[0]["train_loss"]
    assert 0.0 < detector.threshold < 1.0
    report = json.loads((out / "report.json").read_text())
    assert set(report["test_summary"]) == set(dt.VARIANTS)
    for summary in report["test_summary"].values():
        assert summary["all"]["body_strikes"] == 6  # speed 0.6 m/s: in the distribution
        assert summary["in_distribution"]["body_strikes"] == 6
    # The paper's supervisor sees the 2 A steps on joints 1-3 within the next cycles.
    assert report["test_summary"]["supervisor"]["all"]["recall"] >= 5 / 6
    assert report["us_per_cycle"] > 0.0
    readme = (out / "README.md").read_text()
    assert "## Test" in readme and "python -m baselines.train_detector --out" in readme
    assert (out / "training_curve.png").stat().st_size > 1000


def test_a_detector_that_never_fires_leaves_the_paper_supervisor_unchanged() -> None:
    """``detector=None`` is the paper's supervisor; a detector that never fires, OR-ed with
    it, changes nothing: the same detections, modes and commands on a strike, cycle by cycle
    (the supervisor alone detects it)."""
    class Never:
        name = "never"

        def reset(self, signals) -> None:
            pass

        def step(self, signals) -> bool:
            return False

    trial = dt.StrikeTrial("link2", "side", 1.5, "task", 910_002)
    runs = []
    for detector in (None, Never()):
        scenario, make_policy, _ = dt.strike_setup(trial)
        env = DetectorShield(gym.make("phri_envs/KR5Collab-v1", scenario=scenario),
                             detector=detector)
        policy = make_policy(env)
        obs, _ = env.reset(seed=trial.seed)
        trace = []
        for _ in range(540):
            obs, _, _, _, info = env.step(policy(obs))
            trace.append((info["detection"], info["supervisor_mode"],
                          obs["q_ref_dot_rad_s"].tobytes()))
        runs.append(trace)
    assert runs[0] == runs[1]
    assert any(d == "body_collision" for d, _, _ in runs[0])


def test_stop_and_go_stops_and_resumes_as_the_shield_does() -> None:
    """``StopAndGo``: zero commands for 1-4 s every 2-8 s, the policy asked every cycle
    (its task goes on), its own command otherwise."""
    calls: list[int] = []

    def policy(obs: int) -> np.ndarray:
        calls.append(obs)
        return np.full(6, 0.1)

    dt_s = 0.012
    wrapped = dt.StopAndGo(policy, dt_s, np.random.default_rng(0))
    stopped = np.array([not wrapped(k).any() for k in range(5000)])  # 60 s
    assert calls == list(range(5000))
    edges = np.flatnonzero(np.diff(stopped.astype(int)))
    starts, ends = edges[::2] + 1, edges[1::2] + 1
    assert len(starts) >= 6 and not stopped[0]
    lengths_s = (ends - starts[:len(ends)]) * dt_s
    gaps_s = (starts[1:] - ends[:len(starts) - 1]) * dt_s
    assert ((lengths_s >= 1.0 - dt_s) & (lengths_s <= 4.0 + dt_s)).all(), lengths_s
    assert ((gaps_s >= 2.0 - dt_s) & (gaps_s <= 8.0 + dt_s)).all(), gaps_s
