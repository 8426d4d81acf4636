"""Paths of the files shipped with the package under ``phri_envs/assets`` (MJCF, READMEs)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["asset_path"]


def asset_path(relative: str) -> Path:
    """Absolute path of a file under ``phri_envs/assets`` (e.g. ``"kuka_kr5/kr5.xml"``)."""
    return Path(str(resources.files("phri_envs") / "assets" / relative))
