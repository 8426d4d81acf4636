"""Pictures of the two scenes for the docs' front page and the README (``make pictures``).

Each picture is a frame of a paper scenario under the paper's full system, at a moment of
contact, rendered offscreen (``render_mode="rgb_array"``; headless with ``MUJOCO_GL=egl``)
with MuJoCo's contact force visualisation on:

- ``kr5_scene.png``: ``DetectorShield(KR5Collab-v1, scenario="paper")`` driven by
  ``paper_policy``, at 19 s: person 0 guides the tool (the collaboration that began with
  the soft push at 16 s; Mariotti et al. Sec. IV), person 1 stands by;
- ``lwr4_scene.png``: ``EnergyShield(LWR4Energy-v1, scenario="paper")`` driven by
  ``paper_policy``, at 7.5 s: the person's hand blocks the A-B path and the constrained robot
  holds in front of it (the energy paper's Sec. 4 experiment).

PNG files, palette-quantised to stay small (about 50 kB each at the default 480 x 360). The
shipped pictures live in ``docs/images/`` (``make pictures`` passes ``--out docs/images``);
by default this writes to ``out/pictures/`` so that a run leaves the checkout as it was::

    MUJOCO_GL=egl python -m baselines.render_pictures [--out DIR] [--width W] [--height H]
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

import phri_envs  # noqa: F401
from phri_envs.control import paper_policy
from phri_envs.shields import DetectorShield, EnergyShield


@dataclass(frozen=True)
class Picture:
    """One scene's picture: the env, its shield, the moment and the free camera."""

    file: str
    env_id: str
    shield: Callable[[gym.Env], gym.Env]
    time_s: float
    lookat_m: tuple[float, float, float]
    distance_m: float
    azimuth_deg: float
    elevation_deg: float


PICTURES: tuple[Picture, ...] = (
    Picture("kr5_scene.png", "phri_envs/KR5Collab-v1", DetectorShield, 19.0,
            (0.45, 0.05, 0.15), 2.3, 60.0, -18.0),
    Picture("lwr4_scene.png", "phri_envs/LWR4Energy-v1", EnergyShield, 7.5,
            (0.45, 0.0, 0.25), 2.4, 60.0, -18.0),
)


def render(picture: Picture, width: int, height: int, seed: int = 0) -> np.ndarray:
    """The frame of ``picture``'s scenario at its time, (height, width, 3) uint8."""
    env = picture.shield(gym.make(picture.env_id, scenario="paper", render_mode="rgb_array"))
    inner = env.unwrapped
    inner._width, inner._height = width, height
    option = inner.render_scene_option
    option.flags[mujoco.mjtVisFlag.mjVIS_CONTACTFORCE] = True
    inner.model.vis.map.force = 0.02 * inner.model.stat.meanmass  # 10 N -> 0.2 m arrow
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = picture.lookat_m
    camera.distance = picture.distance_m
    camera.azimuth, camera.elevation = picture.azimuth_deg, picture.elevation_deg
    inner.render_camera = camera
    policy = paper_policy(env)
    obs, _ = env.reset(seed=seed)
    try:
        while inner.data.time < picture.time_s - 1e-9:
            obs, _, terminated, truncated, _ = env.step(policy(obs))
            if terminated or truncated:
                raise ValueError(f"{picture.env_id}: the scenario ended before "
                                 f"{picture.time_s} s")
        return env.render()
    finally:
        env.close()


def save_png(frame: np.ndarray, path: Path) -> Path:
    """``frame`` as a palette PNG (256 colours), optimised."""
    from PIL import Image

    path.parent.mkdir(parents=True, exist_ok=True)
    image = Image.fromarray(frame).quantize(colors=256, method=Image.Quantize.MEDIANCUT)
    image.save(path, optimize=True)
    return path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/pictures"), metavar="DIR",
                        help="output folder (default: out/pictures; make pictures: "
                             "docs/images)")
    parser.add_argument("--width", type=int, default=480)
    parser.add_argument("--height", type=int, default=360)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.width < 16 or args.height < 16:
        parser.error("--width and --height: at least 16 pixels")
    for picture in PICTURES:
        path = save_png(render(picture, args.width, args.height, args.seed),
                        args.out / picture.file)
        print(f"wrote {path} ({path.stat().st_size / 1e3:.0f} kB)")


if __name__ == "__main__":
    main()
