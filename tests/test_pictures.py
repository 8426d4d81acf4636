"""The scene pictures of the docs' front page: the script that makes them works, and the
shipped ones are there, small, and of the size it makes."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from baselines import render_pictures
from tests.test_render import _gl_error, needs_gl  # noqa: F401 (needs_gl evaluates _gl_error)

ROOT = Path(__file__).resolve().parents[1]


def test_the_shipped_pictures_are_small_pngs_of_every_scene() -> None:
    from PIL import Image

    for picture in render_pictures.PICTURES:
        path = ROOT / "docs" / "images" / picture.file
        assert path.stat().st_size < 150_000, path
        with Image.open(path) as image:
            assert image.format == "PNG" and image.size == (480, 360), path
        assert f"images/{picture.file}" in (ROOT / "docs" / "index.md").read_text()


@needs_gl
@pytest.mark.parametrize("picture", render_pictures.PICTURES, ids=lambda p: p.file)
def test_a_picture_is_rendered_at_its_moment(picture: render_pictures.Picture,
                                             tmp_path: Path) -> None:
    early = dataclasses.replace(picture, time_s=0.1)  # the same path, a few steps in
    frame = render_pictures.render(early, 64, 48)
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8
    assert frame.std() > 5.0  # a scene, not a blank image
    path = render_pictures.save_png(frame, tmp_path / picture.file)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

