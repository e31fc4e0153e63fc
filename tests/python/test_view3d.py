"""The 3-D HTML view (`ptseg_rs.view3d.write_html`, `ptseg show --html`) and
the colour and box helpers it shares with the pictures."""

from __future__ import annotations

import base64
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import ptseg_rs
from ptseg_rs.cli import main
from ptseg_rs.view3d import write_html


def _data(page: str) -> dict:
    blob = re.search(r'<script id="data" type="application/json">(.*?)</script>', page, re.S)
    assert blob is not None
    return json.loads(blob.group(1))


def _decode(b64: str, dtype: type, cols: int) -> np.ndarray:
    return np.frombuffer(base64.b64decode(b64), dtype).reshape(-1, cols)


def test_page_holds_the_cloud_its_colourings_and_boxes(tmp_path: Path) -> None:
    f = ptseg_rs.simulate(2)
    truth = ptseg_rs.ground_truth(f.points, f.labels, f.calib).point_instance
    seg = ptseg_rs.euclidean_clusters(f.points, 1.0).astype(np.int64)
    out = write_html(tmp_path / "v.html", f.points, {"ec": seg, "truth": truth}, boxes=f.labels, calib=f.calib)
    assert out == tmp_path / "v.html" and [p.name for p in tmp_path.iterdir()] == ["v.html"]
    d = _data(out.read_text())
    assert d["count"] == len(f.points)
    np.testing.assert_array_equal(_decode(d["points"], np.float32, 3), f.points[:, :3])
    assert [layer["name"] for layer in d["layers"]] == ["ec", "truth"]
    for layer, lab in zip(d["layers"], (seg, truth), strict=True):
        np.testing.assert_array_equal(_decode(layer["colors"], np.uint8, 3), ptseg_rs.label_colors(lab))
        assert layer["segments"] == len(np.unique(lab[lab >= 0]))
    # Twelve edges per box; every object's points lie within its box's extent.
    edges = _decode(d["edges"], np.float32, 3)
    assert d["boxes"] == len(f.labels) and len(edges) == 24 * len(f.labels)
    for k in range(len(f.labels)):
        box, pts = edges[24 * k : 24 * (k + 1)], f.points[f.instance == k, :3]
        if len(pts):
            assert (pts >= box.min(axis=0) - 1e-3).all() and (pts <= box.max(axis=0) + 1e-3).all()


def test_colours_are_the_pictures_colours() -> None:
    labels = np.array([0, 1, 5, -1, 12])
    colors = ptseg_rs.label_colors(labels)
    assert colors.shape == (5, 3) and colors.dtype == np.uint8
    assert len({tuple(c) for c in colors}) == 5
    for lab, color in zip(labels, colors, strict=True):
        img = ptseg_rs.render_bev_image(np.array([[5.0, 3.0, 0.0]]), np.array([lab]), size=41, extent=10.0)
        blank = ptseg_rs.render_bev_image(np.zeros((0, 3)), size=41, extent=10.0)
        drawn = {tuple(p) for p in img[(img != blank).any(axis=2)]}
        assert drawn == {tuple(color)}


def test_box_corners_form_the_labelled_box() -> None:
    f = ptseg_rs.simulate(4)
    label = f.labels[0]
    c = ptseg_rs.box_corners(label, f.calib)
    h, w, length = label.dimensions
    assert c.shape == (8, 3) and c.dtype == np.float32
    np.testing.assert_allclose(c[4:, 2] - c[:4, 2], h, atol=1e-4)
    sides = sorted(np.linalg.norm(c[[1, 2, 3, 0], :2] - c[:4, :2], axis=1))
    np.testing.assert_allclose(sides, [w, w, length, length], atol=1e-3)
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="DontCare"):
        ptseg_rs.box_corners(ptseg_rs.Label("DontCare"), f.calib)


@pytest.mark.parametrize(
    ("points", "labels", "message"),
    [
        (np.zeros((0, 3)), None, "empty"),
        (np.array([[0.0, np.nan, 0.0]]), None, "not finite"),
        (np.zeros((3, 2)), None, "N, 3"),
        (np.zeros((3, 3)), np.zeros(2, int), "expected 3 integer labels"),
        (np.zeros((3, 3)), np.zeros(3), "integer"),
        (np.zeros((3, 3)), {}, "at least one"),
    ],
)
def test_bad_input_is_named_and_nothing_written(tmp_path: Path, points, labels, message) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match=message):
        write_html(tmp_path / "v.html", points, labels)
    assert not list(tmp_path.iterdir())


def test_boxes_need_calib(tmp_path: Path) -> None:
    f = ptseg_rs.simulate(1)
    with pytest.raises(ValueError, match="calib"):
        write_html(tmp_path / "v.html", f.points, boxes=f.labels)


def test_title_cannot_end_the_script(tmp_path: Path) -> None:
    page = write_html(tmp_path / "v.html", np.zeros((2, 3)), title="</script><b>x").read_text()
    assert "<title>&lt;/script&gt;&lt;b&gt;x</title>" in page
    assert _data(page)["title"] == "</script><b>x"


def test_script_parses(tmp_path: Path) -> None:
    node = shutil.which("node")
    if node is None:
        pytest.skip("node not installed: the page's script is not syntax-checked")
    page = write_html(tmp_path / "v.html", np.random.default_rng(0).normal(size=(50, 3))).read_text()
    scripts = re.findall(r"<script>(.*?)</script>", page, re.S)
    assert len(scripts) == 1
    (tmp_path / "view.js").write_text(scripts[0])
    subprocess.run([node, "--check", str(tmp_path / "view.js")], check=True)


def test_cli_show_html(tmp_path: Path) -> None:
    ptseg_rs.simulate_dataset(tmp_path / "sim", 1, seed=3)
    bin_path = tmp_path / "sim" / "velodyne" / "000000.bin"
    out = tmp_path / "frame.html"
    argv = ["show", str(bin_path), "--segment", "--truth", "--html", "--out", str(out)]
    assert main([*argv, "--model", "geometric"]) == 0
    d = _data(out.read_text())
    assert [layer["name"] for layer in d["layers"]] == ["segments", "ground truth"]
    assert d["boxes"] == len(ptseg_rs.read_label(tmp_path / "sim" / "label_2" / "000000.txt"))
    assert main(["show", str(bin_path), "--html"]) == 0
    assert bin_path.with_suffix(".html").is_file()
