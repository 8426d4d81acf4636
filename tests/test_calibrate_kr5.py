"""``python -m baselines.calibrate_kr5`` leaves the checkout clean unless told ``--write``.

A run with a tiny budget (half a second of nominal motion, one collaboration: about 5 s of
CPU) writes a complete calibration module where ``--out`` says, and neither the shipped
``phri_envs/control/kr5_calibration.py`` nor anything else git tracks changes.
"""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from baselines import calibrate_kr5
from phri_envs.control.thresholds import VariableThreshold

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--seconds", "0.5", "--seeds", "1", "--pushes", "1"]


def _git_status() -> str | None:
    """``git status --porcelain`` of the checkout, or None outside one."""
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        return None
    done = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain"],
                          capture_output=True, text=True, timeout=30)
    return done.stdout if done.returncode == 0 else None


def test_a_run_writes_to_out_and_leaves_the_shipped_calibration(tmp_path: Path,
                                                                  monkeypatch: pytest.MonkeyPatch
                                                                  ) -> None:
    shipped = calibrate_kr5.SHIPPED.read_bytes()
    before = _git_status()
    monkeypatch.chdir(tmp_path)  # the default --out is relative to the working folder
    calibrate_kr5.main(TINY)
    written = tmp_path / calibrate_kr5.DEFAULT_OUT
    assert written.is_file()
    assert calibrate_kr5.SHIPPED.read_bytes() == shipped
    assert _git_status() == before
    spec = importlib.util.spec_from_file_location("calibration_under_test", written)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for name in ("CURRENT_HPF_THRESHOLD", "CURRENT_LPF_THRESHOLD"):
        threshold = getattr(module, name)
        assert isinstance(threshold, VariableThreshold)
        assert np.all(np.asarray(threshold.tau_min_a) > 0), name
    # One soft push of 10 N: the residual peaks at some N m, eps_r is 1.25 times it.
    assert 1.0 < module.RESIDUAL_THRESHOLD_NM < 100.0
    assert "--pushes 1 --write" in module.__doc__  # how the shipped file would be made


@pytest.mark.parametrize("argv, message", [
    (["--pushes", "0"], "--pushes"),
    (["--seconds", "0"], "--seconds"),
    (["--write", "--out", "x.py"], "--write"),
])
def test_bad_arguments_exit_2(argv: list[str], message: str,
                              capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        calibrate_kr5.main(argv)
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err
