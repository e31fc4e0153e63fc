"""The pictures people look at first, looked at in a real browser: the demo
PNG, a `ptseg show` PNG and the 3-D HTML view, each opened in headless
Chromium (Debian's `chromium`; `.ci/run` installs it), screenshotted, and
checked to show what they should: many colours, points drawn over most of
the picture, the legend's text and the scale bar where they belong, and in
the HTML view the WebGL canvas actually drawn.

Skipped, saying so, where no Chromium is installed; under CI (CI=true) a
missing browser fails instead."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import ptseg_rs
from ptseg_rs.cli import main

Image = pytest.importorskip("PIL.Image")

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def _browser() -> str:
    for name in BROWSERS:
        found = shutil.which(name)
        if found:
            return found
    if os.environ.get("CI") == "true":
        pytest.fail("no headless Chromium found (.ci/run installs Debian's chromium package)")
    pytest.skip("no Chromium found (apt-get install chromium): the pictures are not looked at in a browser")


def _screenshot(url: str, out: Path, size: tuple[int, int], tmp: Path) -> np.ndarray:
    """`url` in headless Chromium at `size` (width, height), as an RGB array."""
    args = [
        _browser(),
        "--headless",
        "--no-sandbox",
        "--disable-dev-shm-usage",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--hide-scrollbars",
        "--force-device-scale-factor=1",
        f"--user-data-dir={tmp / 'profile'}",
        f"--window-size={size[0]},{size[1]}",
        "--virtual-time-budget=8000",
        f"--screenshot={out}",
        url,
    ]
    r = subprocess.run(args, capture_output=True, text=True, timeout=180)
    assert out.is_file(), f"no screenshot (exit {r.returncode}): {r.stderr[-2000:]}"
    return _read(out)


def _read(png: Path) -> np.ndarray:
    with Image.open(png) as im:
        return np.asarray(im.convert("RGB"))


def _page_for(png: Path, tmp: Path) -> tuple[str, tuple[int, int]]:
    """A page showing `png` at its own size, and that size."""
    h, w = _read(png).shape[:2]
    page = tmp / f"{png.stem}.html"
    page.write_text(
        f'<!DOCTYPE html><html><body style="margin:0;background:#fff">'
        f'<img src="{png.name}" width="{w}" height="{h}" style="display:block"></body></html>'
    )
    return page.as_uri(), (w, h)


def _colours(img: np.ndarray) -> int:
    return len(np.unique(img.reshape(-1, 3), axis=0))


def _not_background(img: np.ndarray) -> float:
    """Share of pixels that differ from the picture's most common colour."""
    flat = img.reshape(-1, 3)
    values, counts = np.unique(flat, axis=0, return_counts=True)
    bg = values[np.argmax(counts)]
    return float(np.any(np.abs(flat.astype(int) - bg) > 12, axis=1).mean())


def _bright(img: np.ndarray) -> int:
    """Pixels of the legend's and scale bar's near-white text."""
    return int((img.min(axis=2) > 200).sum())


def _saturated(img: np.ndarray) -> int:
    """Pixels in a segment colour (bright hues, unlike greys and text)."""
    i = img.astype(int)
    return int(((i.max(axis=2) - i.min(axis=2)) > 80).sum())


def _check_panel(shot: np.ndarray, x0: int, width: int, what: str) -> None:
    """One bird's-eye panel of `width` pixels from column `x0`: legend (top
    right), title (top left), scale bar (bottom left), points all over."""
    panel = shot[:, x0 : x0 + width]
    h = panel.shape[0]
    # A blank or failed picture has one or two colours; these have the
    # segments' hues, several greys and the text.
    assert _colours(panel) >= 20, f"{what}: {_colours(panel)} colours"
    assert _not_background(panel) > 0.02, f"{what}: {_not_background(panel):.3f} of the pixels drawn"
    assert _saturated(panel) > 500, f"{what}: {_saturated(panel)} pixels in segment colours"
    legend = panel[: h // 5, width // 2 :]
    assert _bright(legend) > 300 and _saturated(legend) > 100, f"{what}: legend text {_bright(legend)}"
    title = panel[: h // 20 + 12, : width // 3]
    assert _bright(title) > 100, f"{what}: title text {_bright(title)}"
    bar = panel[-h // 10 :, : width // 3]
    assert _bright(bar) > 300, f"{what}: scale bar {_bright(bar)}"
    centre = panel[h // 2 - 12 : h // 2 + 12, width // 2 - 12 : width // 2 + 12]
    assert _bright(centre) > 20, f"{what}: the sensor's arrow"


def test_demo_png_in_a_browser(tmp_path: Path) -> None:
    assert main(["demo", "--seed", "2", "--out", str(tmp_path), "--model", "geometric"]) == 0
    png = tmp_path / "demo_000002.png"
    url, size = _page_for(png, tmp_path)
    shot = _screenshot(url, tmp_path / "demo.shot.png", size, tmp_path)
    # The browser shows the file's pixels.
    np.testing.assert_allclose(shot.astype(int), _read(png).astype(int), atol=3)
    half = (size[0] - 6) // 2
    _check_panel(shot, 0, half, "demo, ground truth")
    _check_panel(shot, half + 6, half, "demo, ptseg")


def test_show_png_and_html_view_in_a_browser(tmp_path: Path) -> None:
    ptseg_rs.simulate_dataset(tmp_path / "sim", 1, seed=6, clutter=True)
    frame = tmp_path / "sim" / "velodyne" / "000000.bin"
    png = tmp_path / "show.png"
    args = ["show", str(frame), "--segment", "--truth", "--model", "geometric"]
    assert main([*args, "--out", str(png), "--size", "600"]) == 0
    url, size = _page_for(png, tmp_path)
    shot = _screenshot(url, tmp_path / "show.shot.png", size, tmp_path)
    _check_panel(shot, 0, 600, "show, ground truth")
    _check_panel(shot, 606, 600, "show, segments")

    html = tmp_path / "view.html"
    assert main([*args, "--html", "--out", str(html)]) == 0
    shot = _screenshot(html.as_uri(), tmp_path / "view.shot.png", (1000, 700), tmp_path)
    # The page's panel (title, buttons, text) over a canvas WebGL drew into:
    # segment colours and grey ground spread over the view.
    canvas = shot[150:, :]
    assert _saturated(canvas) > 2000, f"{_saturated(canvas)} pixels in segment colours"
    assert _not_background(canvas) > 0.05 and _colours(canvas) > 100
    assert _bright(shot[:120, :600]) > 200, "the panel's text"
    assert "WebGL" not in html.read_text().split("<script>")[0]
