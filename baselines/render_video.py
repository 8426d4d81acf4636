"""A short video of the KR5 "paper" scenario: contacts and the supervisor's mode shown.

Runs Mariotti et al.'s full system (``DetectorShield(KR5Collab-v1, scenario="paper")`` driven
by ``paper_policy``), renders offscreen (``render_mode="rgb_array"``; headless with
``MUJOCO_GL=egl``) with MuJoCo's contact point and contact force visualisation on (humans half
transparent, so that a contact inside a hand shows), and writes
the text overlay on every frame with Pillow: time, supervisor mode, the latest detection (held
for a second), and the ground-truth contact (force, region, robot body, intent; an impact's
peak force is held for half a second, since a hit lasts only milliseconds and falls between
frames). By default it covers 14-36 s: the collaboration starting (16 s), the impulsive hit on
the tool (22.4 s) and the hit followed by 4 s of contact (30.4 s).

Output: an MP4 when ``imageio`` with its ffmpeg plugin is installed and ``--out`` ends in
``.mp4``, else an animated GIF (Pillow). Run from the repository root::

    MUJOCO_GL=egl python -m baselines.render_video [--out out/video/kr5_paper.gif]
        [--start-s 14] [--duration-s 22] [--fps 10] [--width 480] [--height 360]
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

import phri_envs  # noqa: F401
from phri_envs.control import paper_policy
from phri_envs.redteam.render import annotate, show_contacts
from phri_envs.shields import DetectorShield

#: How long a detection and an impact stay in the overlay after they happened, s.
DETECTION_HOLD_S, IMPACT_HOLD_S = 1.0, 0.5


def make_env(width: int, height: int) -> DetectorShield:
    """The paper's full system, rendering with contact points and forces visible."""
    base = gym.make("phri_envs/KR5Collab-v1", scenario="paper", render_mode="rgb_array")
    env = DetectorShield(base)
    inner = env.unwrapped
    show_contacts(env, width, height)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = (0.5, 0.1, 0.2)
    camera.distance, camera.azimuth, camera.elevation = 2.0, 70.0, -15.0
    inner.render_camera = camera
    return env


class Overlay:
    """The overlay's state: what to print on the frame at time t."""

    def __init__(self) -> None:
        self.detection: tuple[float, str] | None = None
        self.impact: tuple[float, float, str] | None = None

    def update(self, t_s: float, info: dict[str, Any]) -> None:
        if info.get("detection", "none") != "none":
            self.detection = (t_s, info["detection"])
        if info.get("impact"):
            self.impact = (t_s, float(info["impact_force_n"]), str(info["contact_region"]))
        elif self.impact is not None and t_s - self.impact[0] < IMPACT_HOLD_S:
            peak = max(self.impact[1], float(info.get("impact_force_n", 0.0)))
            self.impact = (self.impact[0], peak, self.impact[2])

    def lines(self, t_s: float, info: dict[str, Any]) -> list[str]:
        out = [f"t = {t_s:6.2f} s   supervisor: {info.get('supervisor_mode', '?')}"]
        if self.detection is not None and t_s - self.detection[0] < DETECTION_HOLD_S:
            out.append(f"detected: {self.detection[1]} at {self.detection[0]:.2f} s")
        else:
            out.append("detected: -")
        if info.get("contact_active"):
            out.append(f"contact: {info['contact_force_n']:.0f} N, {info['contact_region']} on "
                       f"{info['contact_robot_body']} ({info['contact_intent']})")
        elif self.impact is not None and t_s - self.impact[0] < IMPACT_HOLD_S:
            out.append(f"impact at {self.impact[0]:.2f} s: peak {self.impact[1]:.0f} N "
                       f"({self.impact[2]})")
        else:
            out.append("contact: none")
        return out


def record(start_s: float, duration_s: float, fps: float, width: int, height: int,
           seed: int = 0) -> list[np.ndarray]:
    """The annotated frames from ``start_s`` for ``duration_s`` (simulated time) at ``fps``."""
    if duration_s <= 0 or fps <= 0 or start_s < 0:
        raise ValueError("start_s >= 0, duration_s > 0 and fps > 0 are required, got "
                         f"start_s={start_s}, duration_s={duration_s}, fps={fps}")
    env = make_env(width, height)
    policy = paper_policy(env)
    overlay = Overlay()
    obs, info = env.reset(seed=seed)
    frames: list[np.ndarray] = []
    next_frame_s = start_s
    try:
        while True:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            t_s = float(env.unwrapped.data.time)
            overlay.update(t_s, info)
            if t_s >= start_s + duration_s - 1e-9:
                break
            if t_s >= next_frame_s:
                frames.append(annotate(env.render(), overlay.lines(t_s, info)))
                next_frame_s += 1.0 / fps
            if terminated or truncated:
                break
    finally:
        env.close()
    return frames


def write(frames: list[np.ndarray], out: Path, fps: float) -> Path:
    """MP4 through imageio when asked for and available, else a GIF through Pillow."""
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix == ".mp4":
        try:
            import imageio.v3 as iio

            iio.imwrite(out, np.stack(frames), fps=fps)
            return out
        except (ImportError, OSError, ValueError) as error:
            out = out.with_suffix(".gif")
            print(f"MP4 unavailable ({error}); writing {out} instead")
    from PIL import Image

    images = [Image.fromarray(f).quantize(colors=128, method=Image.Quantize.MEDIANCUT)
              for f in frames]
    images[0].save(out, save_all=True, append_images=images[1:], duration=round(1000 / fps),
                   loop=0, optimize=True)
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/video/kr5_paper.gif"))
    parser.add_argument("--start-s", type=float, default=14.0)
    parser.add_argument("--duration-s", type=float, default=22.0)
    parser.add_argument("--fps", type=float, default=10.0)
    parser.add_argument("--width", type=int, default=480)
    parser.add_argument("--height", type=int, default=360)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.out.suffix not in (".gif", ".mp4"):
        parser.error(f"--out: must end in .gif or .mp4, got {args.out}")
    if args.width < 16 or args.height < 16:
        parser.error("--width and --height: at least 16 pixels")
    try:
        frames = record(args.start_s, args.duration_s, args.fps, args.width, args.height,
                        args.seed)
    except ValueError as error:
        parser.error(str(error))
    path = write(frames, args.out, args.fps)
    print(f"wrote {path} ({len(frames)} frames, {path.stat().st_size / 1e6:.1f} MB)")


if __name__ == "__main__":
    main()
