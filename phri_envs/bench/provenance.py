"""What made a benchmark result: the versions that shape its numbers, the platform, the commit.

Same seed, same rollout, bit for bit, holds on the same versions only: a MuJoCo release
changes the contact solver's numerics (the quick energy and faults figures moved by more
than 20 % between MuJoCo 4.0.1 and 4.1.0), and so can numpy, Pinocchio, the QP backend or,
for the learned adversaries, torch and stable-baselines3. ``phri-bench`` writes
:func:`record` into every suite's JSON file (key ``provenance``) and its summary, and the
reference check (``phri_envs.bench.reference``, ``tests/test_reference_results.py``) compares
a fresh run with the shipped reference only when :func:`numerics_key` of both agree.

The exact versions the shipped reference is made with are pinned in ``constraints.txt`` at
the repository root (``make lock`` writes it from the current virtualenv; ``make install``
installs with it).

The same versions are not enough on another CPU: numpy's OpenBLAS picks its matrix kernels
for the CPU it runs on (Haswell's AVX2 kernels, SkylakeX's or Zen's AVX-512 ones, ...), whose
products differ in the last bits, and contact dynamics amplify those bits into figures that
differ in their third digit. ``OPENBLAS_CORETYPE`` fixes the kernels: the Makefile sets it
to :data:`REFERENCE_BLAS_CORETYPE` (AVX2, on every x86-64 CPU of the last decade) for every
target, the reference is made with it, and :func:`record` notes it (``blas_coretype``:
"auto" when unset, the CPU's own choice).
"""

from __future__ import annotations

import importlib.metadata
import os
import platform
import subprocess
from pathlib import Path
from typing import Any

#: Distributions whose version shapes the numbers of a suite (the simulator, the maths, the
#: QP backends of the energy shield, the env API, the learned adversaries' stack).
NUMERICS_DISTRIBUTIONS: tuple[str, ...] = (
    "mujoco", "numpy", "pin", "daqp", "qpsolvers", "scipy", "gymnasium", "torch",
    "stable-baselines3",
)
#: The environment variable that fixes OpenBLAS's kernels (module docstring), and the
#: kernels the shipped reference is made with (``make`` sets it).
BLAS_CORETYPE_VARIABLE = "OPENBLAS_CORETYPE"
REFERENCE_BLAS_CORETYPE = "Haswell"
#: This package's distribution name.
PACKAGE = "phri_envs"
#: The value recorded for a distribution that is not installed.
NOT_INSTALLED = "not installed"


def distribution_version(name: str) -> str:
    """The installed version of distribution ``name``, or ``NOT_INSTALLED``."""
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return NOT_INSTALLED


def versions() -> dict[str, str]:
    """``{"python": ..., "phri_envs": ..., <each of NUMERICS_DISTRIBUTIONS>: ...}``."""
    out = {"python": platform.python_version(), PACKAGE: distribution_version(PACKAGE)}
    out.update({name: distribution_version(name) for name in NUMERICS_DISTRIBUTIONS})
    return out


def cpu_runs_blas_coretype(coretype: str, cpuinfo: str | None = None) -> bool:
    """Whether this CPU can run OpenBLAS's ``coretype`` kernels: "auto" always; Haswell's
    (AVX2) where Linux lists the ``avx2`` flag (a forced kernel the CPU lacks would stop the
    process on an illegal instruction); any other name is not checked (True). ``cpuinfo``:
    the text of ``/proc/cpuinfo`` (None: read it; unreadable: False)."""
    if coretype != REFERENCE_BLAS_CORETYPE:
        return True
    if cpuinfo is None:
        try:
            cpuinfo = Path("/proc/cpuinfo").read_text()
        except OSError:
            return False
    return any(line.startswith("flags") and "avx2" in line.split()
               for line in cpuinfo.splitlines())


def blas_coretype() -> str:
    """The OpenBLAS kernels this process was started with (``OPENBLAS_CORETYPE``), or
    "auto" (the CPU's own choice) when it is unset."""
    return os.environ.get(BLAS_CORETYPE_VARIABLE, "").strip() or "auto"


def git_commit(root: Path | None = None) -> str:
    """The checkout's HEAD commit, with " (uncommitted changes)" when tracked files differ
    from it, or "unknown" outside a git checkout. ``root`` defaults to this repository."""
    root = Path(__file__).resolve().parents[2] if root is None else root
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"],
                              capture_output=True, text=True, timeout=10,
                              check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + (" (uncommitted changes)" if dirty else "")


def record(commit: str | None = None) -> dict[str, Any]:
    """The provenance of a run: ``versions``, ``machine`` (the CPU architecture),
    ``blas_coretype`` (:func:`blas_coretype`), ``system`` and ``git_commit``
    (:func:`git_commit` unless given: pass the commit taken when the run started, before it
    wrote anything)."""
    return {"versions": versions(), "machine": platform.machine(),
            "blas_coretype": blas_coretype(),
            "system": f"{platform.system()} {platform.release()}",
            "git_commit": git_commit() if commit is None else commit}


def numerics_key(provenance: dict[str, Any]) -> dict[str, str]:
    """What must agree for two runs to be bit-identical: the dependency versions, Python's
    minor version (its patch releases do not touch float arithmetic), the CPU architecture
    and the OpenBLAS kernels; not this package's version, nor the commit: those are what a
    reference check tests."""
    shown = {k: str(v) for k, v in provenance.get("versions", {}).items() if k != PACKAGE}
    if "python" in shown:
        shown["python"] = ".".join(shown["python"].split(".")[:2])
    shown["machine"] = str(provenance.get("machine", "unknown"))
    shown["blas_coretype"] = str(provenance.get("blas_coretype", "not recorded"))
    return shown


def describe(provenance: dict[str, Any]) -> str:
    """One line: ``Python 3.11.7, phri_envs 0.1.0, mujoco 4.1.0, ...``."""
    items = provenance.get("versions", {})
    return ", ".join(("Python " if k == "python" else f"{k} ") + str(v)
                     for k, v in items.items())
