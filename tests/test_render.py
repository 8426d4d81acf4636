"""Rendering: ``rgb_array`` offscreen (headless with MUJOCO_GL=egl), ``human`` guarded, video.

Tests that need OpenGL skip cleanly where no context can be made (no EGL, OSMesa or display).
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import phri_envs
from phri_envs.envs import base


@functools.cache
def _gl_error() -> str | None:
    """Why offscreen rendering is impossible here, or None."""
    try:
        model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='.1'/>"
                                               "</worldbody></mujoco>")
        with mujoco.Renderer(model, 16, 16) as renderer:
            renderer.update_scene(mujoco.MjData(model))
            renderer.render()
    except Exception as error:  # no EGL / OSMesa / GLFW context
        return f"{type(error).__name__}: {error}"
    return None


needs_gl = pytest.mark.skipif(
    "_gl_error() is not None",
    reason=f"no OpenGL context (MUJOCO_GL={os.environ.get('MUJOCO_GL', 'unset')})",
)


def test_every_env_declares_both_modes_and_none_renders_nothing() -> None:
    for env_id in phri_envs.ENV_IDS:
        env = gym.make(env_id)
        assert set(env.unwrapped.metadata["render_modes"]) == {"rgb_array", "human"}
        env.reset(seed=0)
        assert env.render() is None
        env.close()


@needs_gl
@pytest.mark.parametrize("env_id", phri_envs.ENV_IDS)
def test_rgb_array_is_an_image_of_the_scene_and_deterministic(env_id: str) -> None:
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    env.render()  # the first frame after the context is made may differ in a few pixels
    first = env.render()
    second = env.render()
    assert first.shape == (480, 640, 3) and first.dtype == np.uint8
    # Same state, same image, up to the GL driver's sampling noise (a few pixels).
    difference = np.abs(first.astype(int) - second.astype(int)).max(axis=2)
    assert difference.mean() < 0.05 and (difference > 8).mean() < 1e-4
    # A scene, not a blank frame: many distinct colours, no single colour dominating.
    colours, counts = np.unique(first.reshape(-1, 3), axis=0, return_counts=True)
    assert len(colours) > 500 and counts.max() < 0.5 * first.shape[0] * first.shape[1]
    env.step(env.action_space.sample() * 0)
    env.close()
    if isinstance(env.unwrapped, base.PhriEnv):
        assert env.unwrapped._renderer is None  # close released it


@needs_gl
def test_contact_force_visualisation_shows_a_sustained_contact() -> None:
    """Clamp scenario: once the hand presses on the tool, the force arrow changes the frame."""
    env = gym.make("phri_envs/KR5Collab-v1", scenario="clamp", render_mode="rgb_array")
    env.reset(seed=0)
    zero = np.zeros(6, dtype=np.float32)
    info: dict[str, Any] = {}
    for _ in range(800):
        _, _, _, truncated, info = env.step(zero)
        if (info["contact_active"] and info["contact_force_n"] > 10.0) or truncated:
            break
    assert info["contact_active"], "the clamp never pressed on the tool"
    inner = env.unwrapped
    plain = env.render()
    inner.render_scene_option.flags[mujoco.mjtVisFlag.mjVIS_CONTACTFORCE] = True
    inner.render_scene_option.flags[mujoco.mjtVisFlag.mjVIS_CONTACTPOINT] = True
    shown = env.render()
    changed = np.any(plain != shown, axis=2)
    assert 20 < changed.sum() < 0.2 * changed.size
    env.close()


class _FakeViewer:
    def __init__(self) -> None:
        self.syncs, self.closed, self.opt = 0, False, mujoco.MjvOption()

    def is_running(self) -> bool:
        return not self.closed

    def lock(self) -> Any:
        import contextlib

        return contextlib.nullcontext()

    def sync(self) -> None:
        self.syncs += 1

    def close(self) -> None:
        self.closed = True


def test_human_mode_syncs_the_viewer_every_step(monkeypatch: pytest.MonkeyPatch) -> None:
    viewers: list[_FakeViewer] = []

    def fake_open(model: mujoco.MjModel, data: mujoco.MjData) -> _FakeViewer:
        viewers.append(_FakeViewer())
        return viewers[-1]

    monkeypatch.setattr(base, "open_passive_viewer", fake_open)
    env = gym.make("phri_envs/LWR4Energy-v1", render_mode="human")
    env.reset(seed=0)
    env.unwrapped.render_scene_option.flags[mujoco.mjtVisFlag.mjVIS_CONTACTFORCE] = True
    for _ in range(3):
        env.step(np.zeros(7, dtype=np.float32))
    assert len(viewers) == 1 and viewers[0].syncs == 3
    assert viewers[0].opt.flags[mujoco.mjtVisFlag.mjVIS_CONTACTFORCE]
    env.close()
    assert viewers[0].closed


def test_human_mode_without_a_display_says_so(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(base.sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = gym.make("phri_envs/KR5Collab-v1", render_mode="human")
    env.reset(seed=0)
    with pytest.raises(RuntimeError, match=r"needs a display.*rgb_array"):
        env.step(np.zeros(6, dtype=np.float32))
    env.close()


def test_overlay_holds_detections_and_impacts() -> None:
    from baselines.render_video import Overlay

    overlay = Overlay()
    quiet = {"supervisor_mode": "task", "detection": "none", "impact": False,
             "contact_active": False, "impact_force_n": 0.0}
    overlay.update(1.0, {**quiet, "detection": "ee_collision", "impact": True,
                         "impact_force_n": 80.0, "contact_region": "hands_fingers"})
    lines = overlay.lines(1.2, {**quiet, "supervisor_mode": "ee_collision_stop"})
    assert lines[0].endswith("supervisor: ee_collision_stop")
    assert "ee_collision at 1.00 s" in lines[1]
    assert "peak 80 N (hands_fingers)" in lines[2]
    later = overlay.lines(2.5, quiet)  # after both holds
    assert later[1] == "detected: -" and later[2] == "contact: none"


@needs_gl
def test_video_frames_carry_the_overlay(tmp_path: Path) -> None:
    from PIL import Image

    from baselines.render_video import record, write

    frames = record(start_s=0.0, duration_s=0.3, fps=10.0, width=160, height=120)
    assert len(frames) == 3 and frames[0].shape == (120, 160, 3)
    band = frames[0][:40, :, :].astype(float)
    assert band.mean() < frames[0][60:, :, :].mean()  # the dark text band
    assert (band > 200).all(axis=2).sum() > 30  # white text on it
    path = write(frames, tmp_path / "clip.gif", 10.0)
    with Image.open(path) as gif:
        assert gif.n_frames == 3
