"""A GIF of findings: each replayed offscreen (``render_mode="rgb_array"``; headless with
``MUJOCO_GL=egl``), side by side, contact points and forces drawn, with a text overlay per
panel (rank, score, time, the latest detection, the contact now).

The replay is the trial's own episode (``objective.score_episode`` with the trial's scenario
and seed), so the panel shows what was scored.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from phri_envs.humans.scenario import Scenario
from phri_envs.redteam.objective import Target, score_episode

#: How long a detection stays in the overlay after it happened (s).
DETECTION_HOLD_S = 1.0


def show_contacts(env: Any, width: int, height: int) -> None:
    """Offscreen renders of ``width`` x ``height`` with contact points and forces drawn
    (10 N: a 0.4 m arrow) and the humans half transparent (a visual property only), so that
    a contact inside a hand shows."""
    inner = env.unwrapped
    inner._width, inner._height = width, height
    option = inner.render_scene_option
    option.flags[mujoco.mjtVisFlag.mjVIS_CONTACTPOINT] = True
    option.flags[mujoco.mjtVisFlag.mjVIS_CONTACTFORCE] = True
    model = inner.model
    # MuJoCo draws a force f as an arrow of f * map.force / meanmass metres.
    model.vis.map.force = 0.04 * model.stat.meanmass
    model.vis.scale.forcewidth = 0.02
    for geom in range(model.ngeom):
        if (model.geom(geom).name or "").startswith("human"):
            material = model.geom_matid[geom]
            if material >= 0:
                model.mat_rgba[material, 3] = min(model.mat_rgba[material, 3], 0.55)
            else:
                model.geom_rgba[geom, 3] = min(model.geom_rgba[geom, 3], 0.55)


def annotate(frame: np.ndarray, lines: Sequence[str]) -> np.ndarray:
    """The frame with ``lines`` written top-left on a dark band (Pillow)."""
    from PIL import Image, ImageDraw, ImageFont

    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image, "RGBA")
    font = ImageFont.load_default()
    band = 6 + 14 * len(lines)
    draw.rectangle((0, 0, image.width, band), fill=(0, 0, 0, 150))
    for i, line in enumerate(lines):
        draw.text((6, 4 + 14 * i), line, fill=(255, 255, 255, 255), font=font)
    return np.asarray(image)


def _setup_view(env: Any, width: int, height: int) -> None:
    """:func:`show_contacts` and a free camera framed on the arm, from its shoulder (link 2)
    to its tool, with the two people on its far side (they stand on its +x and +y sides)."""
    show_contacts(env, width, height)
    model, data = env.unwrapped.model, env.unwrapped.data
    shoulder, tool = data.xpos[model.body("link2").id], data.xpos[model.body("tool").id]
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = 0.5 * (shoulder + tool)
    camera.distance = 0.6 + 3.0 * float(np.linalg.norm(tool - shoulder))
    camera.azimuth, camera.elevation = 45.0, -20.0
    env.unwrapped.render_camera = camera


def record_panel(target: Target, scenario: Scenario, seed: int, title: str, fps: float,
                 width: int, height: int) -> list[np.ndarray]:
    """The annotated frames of one replay at ``fps`` (simulated time)."""
    frames: list[np.ndarray] = []
    state: dict[str, Any] = {"next_s": 0.0, "detection": None, "ready": False}

    def on_step(env: Any, info: dict[str, Any]) -> None:
        if not state["ready"]:
            _setup_view(env, width, height)
            state["ready"] = True
        t_s = float(env.unwrapped.data.time)
        if info.get("detection", "none") not in ("none", None):
            state["detection"] = (t_s, info["detection"])
        if t_s + 1e-9 < state["next_s"]:
            return
        state["next_s"] += 1.0 / fps
        detection = state["detection"]
        seen = (f"detected {detection[1]}" if detection and t_s - detection[0]
                < DETECTION_HOLD_S else "detected -")
        contact = (f"contact {info['contact_force_n']:.0f} N {info['contact_robot_body']}"
                   if info.get("contact_active") else "contact -")
        frames.append(annotate(env.render(), [title, f"t {t_s:5.2f} s  {seen}", contact]))

    score_episode(target, scenario, seed, on_step=on_step, render_mode="rgb_array")
    return frames


def write_gif(panels: Sequence[Sequence[np.ndarray]], path: Path, fps: float) -> Path:
    """Panels side by side (the shorter ones hold their last frame) as an animated GIF."""
    from PIL import Image

    n = max(len(p) for p in panels)
    tiles = [list(p) + [p[-1]] * (n - len(p)) for p in panels if len(p)]
    frames = [np.concatenate([tile[k] for tile in tiles], axis=1) for k in range(n)]
    images = [Image.fromarray(f).quantize(colors=128, method=Image.Quantize.MEDIANCUT)
              for f in frames]
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, save_all=True, append_images=images[1:],
                   duration=round(1000 / fps), loop=0, optimize=True)
    return path


def findings_gif(data: dict[str, Any], path: Path, count: int = 3, fps: float = 8.0,
                 width: int = 320, height: int = 240) -> Path | None:
    """A GIF of the best ``count`` trials of a ``results.json`` dict (None if none ran)."""
    target = Target.from_dict({k: data[k] for k in ("robot", "objective", "controller",
                                                    "episode_duration_s", "distance_sensing",
                                                    "controller_factory") if k in data})
    by_number = {t["number"]: t for t in data["trials"]}
    panels = []
    for rank, number in enumerate(data["top"][:count], start=1):
        trial = by_number[number]
        if trial["score"] is None:
            continue
        title = f"#{rank} trial {number}: {data['objective']} {trial['score']:.2f}"
        panels.append(record_panel(target, Scenario.from_dict(trial["scenario"]),
                                   trial["seed"], title, fps, width, height))
    if not panels:
        return None
    return write_gif(panels, path, fps)
