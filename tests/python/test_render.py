"""Bird's-eye pictures and the PNG writer."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ptseg_rs


def test_picture_of_a_simulated_frame(tmp_path: Path) -> None:
    f = ptseg_rs.simulate(1)
    img = ptseg_rs.render_bev_image(f.points, f.instance, boxes=f.labels, calib=f.calib, size=300)
    assert img.shape == (300, 300, 3) and img.dtype == np.uint8
    white = (img == 255).all(axis=2).sum()
    assert white > 100  # box outlines
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 10  # segment colours
    out = tmp_path / "f.png"
    ptseg_rs.write_png(out, img)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bad_arguments() -> None:
    pts = np.zeros((4, 4), np.float32)
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="labels"):
        ptseg_rs.render_bev_image(pts, np.zeros(3, int))
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="calib"):
        ptseg_rs.render_bev_image(pts, boxes=[ptseg_rs.Label("Car")])
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="image"):
        ptseg_rs.write_png("x.png", np.zeros((4, 4, 4), np.uint8))
