"""Issue 17, the first run: `ptseg segment` and `ptseg show --segment` pick
segment_scan for clouds that hold ground and segment for the others (and
give exactly what those calls give), every ground and crop option is a
flag, the sensor height is estimated from the sweep, the simulator has the
common lidars, small segments can be noise, and results are data (to_dict,
the JSON schema, DataFrames)."""

from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import ptseg_rs
from ptseg_rs import cli
from ptseg_rs.cli import main
from ptseg_rs.export import COLUMNS, schema

jsonschema = pytest.importorskip("jsonschema")

#: What the command line adds to `to_dict`'s document.
CONTEXT = ("input", "meta", "detection", "warnings", "invalid_points")


def _validate(doc: dict[str, Any]) -> None:
    jsonschema.validate(doc, schema(), cls=jsonschema.Draft202012Validator)


def _run(tmp_path: Path, inputs: list[Path], *extra: str, out: str = "out") -> Path:
    assert main(["segment", *map(str, inputs), "--out", str(tmp_path / out), *extra]) == 0
    return tmp_path / out


def _labels(out: Path, stem: str) -> np.ndarray:
    return np.load(out / f"{stem}.npy")


def _doc(out: Path, stem: str) -> dict[str, Any]:
    doc: dict[str, Any] = json.loads((out / f"{stem}.json").read_text())
    return doc


@pytest.fixture(scope="module")
def sweep() -> ptseg_rs.SimulatedFrame:
    return ptseg_rs.simulate(11, clutter=True)


def _files(tmp_path: Path, points: np.ndarray) -> dict[str, Path]:
    """`points` written as .bin, .npy, .pcd, .ply and .las."""
    paths = {}
    for ext in ("bin", "npy", "pcd", "ply", "las"):
        p = tmp_path / f"cloud_{ext}.{ext}"
        if ext == "bin":
            ptseg_rs.write_bin(p, points)
        elif ext == "npy":
            np.save(p, points)
        else:
            ptseg_rs.write_points(p, points)
        paths[ext] = p
    return paths


def _show_picture(path: Path, labels: np.ndarray, res_doc: dict[str, Any], mode: str) -> np.ndarray:
    """The picture `ptseg show PATH --segment` must draw for `labels`."""
    points = cli._load_points(path)
    n = res_doc["num_segments"]
    title = f"{path.name}: {n} segments ({'segment_scan' if mode == 'sweep' else 'segment'})"
    names = cli._SWEEP_NAMES if mode == "sweep" else {-4: "noise (small segments)"}
    return cli._picture(cli._rows(points), labels.reshape(-1), None, None, 300, 40.0, title=title, names=names)


def _check_show(tmp_path: Path, path: Path, want: np.ndarray, mode: str, *extra: str) -> None:
    """`ptseg show --segment` draws exactly the picture of `want`'s labels."""
    import io

    png = tmp_path / f"{path.stem}.show.png"
    buf = io.StringIO()
    stdout, sys.stdout = sys.stdout, buf
    try:
        assert main(["show", str(path), "--segment", "--size", "300", "--out", str(png), *extra]) == 0
    finally:
        sys.stdout = stdout
    line = buf.getvalue().splitlines()[0]
    assert f"mode {mode}" in line, line
    # Render the expected picture through the same code, then compare bytes.
    ref = tmp_path / f"{path.stem}.want.png"
    from ptseg_rs.stream.tasks import SegmentTaskOptions, segment_cloud

    model = extra[extra.index("--model") + 1] if "--model" in extra else None
    doc = segment_cloud(cli._load_points(path), SegmentTaskOptions(model=model), {}).doc
    ptseg_rs.write_png(ref, _show_picture(path, want, doc, mode))
    assert png.read_bytes() == ref.read_bytes()


def test_sweeps_in_every_format_give_segment_scans_result(tmp_path: Path, sweep: Any) -> None:
    files = _files(tmp_path, sweep.points)
    out = _run(tmp_path, list(files.values()), "--model", "geometric")
    for ext, path in files.items():
        pts = ptseg_rs.read_points(path) if ext in ("pcd", "ply", "las") else cli._load_points(path)
        want = ptseg_rs.segment_scan(pts, "geometric").labels
        got = _labels(out, path.stem)
        np.testing.assert_array_equal(got, want, err_msg=ext)
        doc = _doc(out, path.stem)
        assert doc["mode"] == "sweep" and doc["detection"]["has_ground"] and doc["detection"]["requested"] == "auto"
        assert doc["sensor_height"]["source"] == "estimated"
        assert abs(doc["sensor_height"]["value"] - 1.73) < 0.05
        _validate(doc)
    _check_show(tmp_path, files["pcd"], _labels(out, "cloud_pcd"), "sweep", "--model", "geometric")
    _check_show(tmp_path, files["las"], _labels(out, "cloud_las"), "sweep", "--model", "geometric")


def test_foreground_clouds_give_segments_result(tmp_path: Path, sweep: Any, capsys: Any) -> None:
    truth = ptseg_rs.ground_truth(sweep.points, sweep.labels, sweep.calib)
    fg = truth.foreground()[0]
    path = tmp_path / "fg.npy"
    np.save(path, fg)
    out = _run(tmp_path, [path], "--model", "geometric")
    want = ptseg_rs.segment(fg, "geometric")
    np.testing.assert_array_equal(_labels(out, "fg"), want.labels)
    doc = _doc(out, "fg")
    assert doc["mode"] == "foreground" and not doc["detection"]["has_ground"]
    _validate(doc)
    assert {k: v for k, v in doc.items() if k not in CONTEXT} == want.to_dict()
    _check_show(tmp_path, path, want.labels, "foreground", "--model", "geometric")
    # Forced the other way: --raw runs segment_scan on it.
    forced = _run(tmp_path, [path], "--model", "geometric", "--raw", out="raw")
    with pytest.warns(ptseg_rs.SensorHeightWarning):
        want_scan = ptseg_rs.segment_scan(fg, "geometric")
    np.testing.assert_array_equal(_labels(forced, "fg"), want_scan.labels)
    forced_doc = _doc(forced, "fg")
    assert forced_doc["detection"]["requested"] == "sweep"
    # Its unreliable sensor-height estimate is said, and kept in the JSON.
    assert "unreliable" in forced_doc["warnings"][0] and "warning: fg:" in capsys.readouterr().err
    _validate(forced_doc)


def test_foreground_forced_on_a_sweep_warns(tmp_path: Path, sweep: Any, capsys: Any) -> None:
    path = tmp_path / "sweep.bin"
    ptseg_rs.write_bin(path, sweep.points)
    out = _run(tmp_path, [path], "--model", "geometric", "--foreground")
    captured = capsys.readouterr()
    assert "1 cloud as foreground (segment: no ground removal)" in captured.out
    assert "hold ground" in captured.err and "segment_scan" in captured.err
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ptseg_rs.WholeSweepWarning)
        want = ptseg_rs.segment(sweep.points, "geometric")
    np.testing.assert_array_equal(_labels(out, "sweep"), want.labels)
    # The complaint, measured: ground and walls in one segment.
    assert np.bincount(want.labels).max() > 0.5 * len(sweep.points)


def test_every_ground_and_crop_option_is_a_flag(tmp_path: Path, sweep: Any) -> None:
    path = tmp_path / "sweep.bin"
    ptseg_rs.write_bin(path, sweep.points)
    options = {
        "--sensor-height": ("sensor_height", 1.6),
        "--ground-distance": ("ground_distance", 0.2),
        "--max-step": ("max_step", 0.1),
        "--min-range": ("min_range", 3.0),
        "--max-range": ("max_range", 45.0),
        "--min-z": ("min_z", -1.72),
        "--max-z": ("max_z", 0.5),
        "--origin": ("origin", (0.5, -0.5, 0.0)),
    }
    flags: list[str] = []
    kwargs: dict[str, Any] = {}
    for flag, (name, value) in options.items():
        flags += [flag, *map(str, value if isinstance(value, tuple) else [value])]
        kwargs[name] = value
    out = _run(tmp_path, [path], "--model", "geometric", *flags)
    want = ptseg_rs.segment_scan(sweep.points, "geometric", **kwargs)
    np.testing.assert_array_equal(_labels(out, "sweep"), want.labels)
    doc = _doc(out, "sweep")
    assert doc["sensor_height"] == {"value": pytest.approx(1.6), "source": "given", "estimate": None}
    assert doc["origin"] == [0.5, -0.5, 0.0]
    assert doc["stages"]["cropped_range"] > 0 and doc["stages"]["cropped_height"] > 0
    assert {k: v for k, v in doc.items() if k not in CONTEXT} == want.to_dict()
    # --no-ground keeps the ground (crops only).
    kept = _run(tmp_path, [path], "--model", "geometric", "--raw", "--no-ground", "--max-range", "30", out="ng")
    labels = _labels(kept, "sweep")
    assert not (labels == ptseg_rs.GROUND_LABEL).any()
    np.testing.assert_array_equal(
        labels, ptseg_rs.segment_scan(sweep.points, "geometric", ground=False, max_range=30).labels
    )


def test_min_segment_points_labels_noise(tmp_path: Path, sweep: Any) -> None:
    path = tmp_path / "sweep.bin"
    ptseg_rs.write_bin(path, sweep.points)
    plain = ptseg_rs.segment_scan(sweep.points, "geometric")
    sizes = np.bincount(plain.labels[plain.labels >= 0])
    assert (sizes < 5).sum() > 0, "the sweep has small segments to drop"
    out = _run(tmp_path, [path], "--model", "geometric", "--min-segment-points", "5")
    labels = _labels(out, "sweep")
    res = ptseg_rs.segment_scan(sweep.points, "geometric", min_segment_points=5)
    np.testing.assert_array_equal(labels, res.labels)
    noise = labels == ptseg_rs.NOISE_LABEL
    assert noise.sum() == sizes[sizes < 5].sum() == res.stats["noise_points"]
    assert res.stats["noise_segments"] == (sizes < 5).sum() and len(res) == (sizes >= 5).sum()
    assert (np.bincount(labels[labels >= 0]) >= 5).all()
    # Everything else as without the option; the .label has -4's two's complement.
    np.testing.assert_array_equal(plain.labels < 0, (labels < 0) & ~noise)
    assert (np.fromfile(out / "sweep.label", np.uint32)[noise] == 2**32 - 4).all()
    doc = _doc(out, "sweep")
    assert doc["noise_label"] == -4 and doc["stages"]["noise_points"] == noise.sum()
    _validate(doc)
    # Off by default, and 0 and 1 change nothing.
    for n in (0, 1):
        np.testing.assert_array_equal(
            ptseg_rs.segment_scan(sweep.points, "geometric", min_segment_points=n).labels, plain.labels
        )
    assert main(["segment", str(path), "--min-segment-points", "-1", "--out", str(tmp_path / "bad")]) == 1


def test_segment_min_segment_points_in_python(sweep: Any) -> None:
    fg = ptseg_rs.ground_truth(sweep.points, sweep.labels, sweep.calib).foreground()[0]
    full = ptseg_rs.segment(fg, "geometric")
    seg = ptseg_rs.segment(fg, "geometric", min_segment_points=20)
    small = [s for s in full.segments if len(s) < 20]
    assert small and seg.stats["noise_segments"] == len(small) and len(seg) == len(full) - len(small)
    assert (seg.labels == ptseg_rs.NOISE_LABEL).sum() == sum(map(len, small)) == seg.stats["noise_points"]
    assert all(len(s) >= 20 for s in seg.segments) and len(seg.scores) == len(seg)
    for k, s in enumerate(seg.segments):
        assert (seg.labels[s] == k).all()
    assert full.stats["noise_segments"] == 0 and ptseg_rs.NOISE_LABEL == -4
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="min_segment_points"):
        ptseg_rs.segment(fg, "geometric", min_segment_points=-2)


def test_segment_warns_on_a_whole_sweep(sweep: Any) -> None:
    with pytest.warns(ptseg_rs.WholeSweepWarning, match="segment_scan"):
        ptseg_rs.segment(sweep.points, "geometric")
    fg = ptseg_rs.ground_truth(sweep.points, sweep.labels, sweep.calib).foreground()[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ptseg_rs.segment(fg, "geometric")
        ptseg_rs.segment(sweep.points, "geometric", warn_sweep=False)
        ptseg_rs.segment_scan(sweep.points, "geometric")


def test_segment_scan_estimates_and_reports_the_sensor_height() -> None:
    low = ptseg_rs.simulate(4, sensor="os1-64", sensor_height=0.5, clutter=True, curbs=True, bumps=2)
    res = ptseg_rs.segment_scan(low.points, "geometric")
    assert res.sensor_height_source == "estimated" and abs(res.sensor_height - 0.5) < 0.05
    assert res.stats["sensor_height_estimated"] is True and res.stats["sensor_height"] == res.sensor_height
    assert res.height_estimate is not None and res.height_estimate.reliable
    given = ptseg_rs.segment_scan(low.points, "geometric", sensor_height=0.5)
    assert given.sensor_height_source == "given" and given.height_estimate is None
    assert ptseg_rs.segment_scan(low.points, "geometric", ground=False).sensor_height_source is None
    # The truth's road points: the estimate removes them as the true height does.
    road = (low.instance < 0) & (low.points[:, 2] + 0.5 < 0.2)
    assert (res.labels[road] == ptseg_rs.GROUND_LABEL).mean() > 0.98
    assert (res.labels == given.labels).mean() > 0.99


def test_an_unreliable_estimate_warns() -> None:
    # The objects of a street without the street: no ground to estimate from.
    f = ptseg_rs.simulate(0)
    objects = f.points[f.instance >= 0]
    with pytest.warns(ptseg_rs.SensorHeightWarning, match="sensor_height="):
        res = ptseg_rs.segment_scan(objects, "geometric")
    assert res.height_estimate is not None and not res.height_estimate.reliable
    # An unreliable plane is not used: the ground model keeps 1.73 m.
    assert res.sensor_height == pytest.approx(1.73) and res.sensor_height_source == "default"


@pytest.mark.parametrize("sensor", ptseg_rs.SENSOR_PRESETS)
def test_sensor_height_within_a_decimetre(sensor: str) -> None:
    for h in (0.5, 1.0, 1.73, 2.5):
        f = ptseg_rs.simulate(7, sensor=sensor, sensor_height=h, clutter=True)
        e = ptseg_rs.estimate_sensor_height(f.points)
        assert e.height is not None and abs(e.height - h) < 0.1, (sensor, h, e)
        assert e.reliable and e.has_ground, (sensor, h, e)
        d = e.as_dict()
        assert d["height"] == e.height and d["has_ground"] is True


def test_sensor_height_on_real_sweeps(kitti_dir: Path) -> None:
    for bin_path in sorted((kitti_dir / "velodyne").glob("*.bin")):
        e = ptseg_rs.estimate_sensor_height(ptseg_rs.read_bin(bin_path))
        assert e.height is not None and abs(e.height - 1.73) < 0.1 and e.has_ground, (bin_path.name, e)
    rellis = kitti_dir.parents[1] / "semantic" / "rellis3d" / "000104.bin"
    if rellis.is_file():
        # An Ouster OS1-64 on a small robot, about 1.25 m up; its zero returns included.
        e = ptseg_rs.estimate_sensor_height(ptseg_rs.read_bin(rellis))
        assert e.height is not None and abs(e.height - 1.25) < 0.1 and e.reliable and e.has_ground, e


def test_ground_detection_on_real_sweeps_and_foregrounds(kitti_dir: Path) -> None:
    for stem in ("000001", "000021"):
        ds = ptseg_rs.KittiDataset(kitti_dir)
        frame = ds[stem]
        assert ptseg_rs.estimate_sensor_height(frame.points).has_ground
        fg = frame.ground_truth().foreground()[0]
        assert not ptseg_rs.estimate_sensor_height(fg).has_ground


def test_raw_kitti_sweep_as_bin_pcd_and_las(kitti_dir: Path, tmp_path: Path) -> None:
    """KITTI 000021 with the embedded models, as a user runs it: the .bin,
    and the same sweep as PCD and LAS; the foreground cloud of its boxes."""
    points = ptseg_rs.read_bin(kitti_dir / "velodyne" / "000021.bin")
    pcd, las = tmp_path / "k21_pcd.pcd", tmp_path / "k21_las.las"
    ptseg_rs.write_points(pcd, points)
    ptseg_rs.write_points(las, points)
    out = _run(tmp_path, [kitti_dir / "velodyne" / "000021.bin", pcd, las])
    for stem, path in (("000021", kitti_dir / "velodyne" / "000021.bin"), ("k21_pcd", pcd), ("k21_las", las)):
        want = ptseg_rs.segment_scan(cli._load_points(path))
        np.testing.assert_array_equal(_labels(out, stem), want.labels, err_msg=stem)
        assert {k: v for k, v in _doc(out, stem).items() if k not in CONTEXT} == want.to_dict()
    _check_show(tmp_path, pcd, _labels(out, "k21_pcd"), "sweep")
    doc = _doc(out, "000021")
    assert doc["mode"] == "sweep" and abs(doc["sensor_height"]["value"] - 1.73) < 0.1
    _validate(doc)
    fg = ptseg_rs.KittiDataset(kitti_dir)["000021"].ground_truth().foreground()[0]
    np.save(tmp_path / "fg21.npy", fg)
    fg_out = _run(tmp_path, [tmp_path / "fg21.npy"], out="fg")
    np.testing.assert_array_equal(_labels(fg_out, "fg21"), ptseg_rs.segment(fg).labels)
    assert _doc(fg_out, "fg21")["mode"] == "foreground"


def test_to_dict_and_dataframe(sweep: Any) -> None:
    res = ptseg_rs.segment_scan(sweep.points, "geometric")
    doc = res.to_dict()
    _validate(doc)
    assert json.loads(json.dumps(doc)) == doc
    assert doc["num_segments"] == len(res) == len(doc["segments"])
    fg = ptseg_rs.ground_truth(sweep.points, sweep.labels, sweep.calib).foreground()[0]
    seg = ptseg_rs.segment(fg, "geometric")
    d = seg.to_dict()
    _validate(d)
    np.testing.assert_array_equal(seg.points, fg[:, :3])
    assert d == seg.to_dict(points=fg)
    pd = pytest.importorskip("pandas")
    df = res.to_dataframe()
    assert list(df.columns) == list(COLUMNS) and len(df) == len(res)
    assert df["label"].tolist() == [s["label"] for s in doc["segments"]]
    np.testing.assert_allclose(
        df[["centroid_x", "centroid_y", "centroid_z"]].to_numpy(), [s["centroid"] for s in doc["segments"]]
    )
    assert isinstance(seg.to_dataframe(), pd.DataFrame)
    # A search over given scores has no points: to_dict asks for them.
    h = ptseg_rs.build_hierarchy(fg, ptseg_rs.DEFAULT_EPS)
    scored = ptseg_rs.search_scores(h, np.full(h.num_nodes, 0.5, np.float32))
    assert scored.points is None
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="points="):
        scored.to_dict()
    _validate(scored.to_dict(points=fg))


def test_to_dataframe_without_pandas_names_the_extra(monkeypatch: pytest.MonkeyPatch, sweep: Any) -> None:
    monkeypatch.setitem(sys.modules, "pandas", None)
    res = ptseg_rs.segment_scan(sweep.points[:5000], "geometric", sensor_height=1.73)
    with pytest.raises(ImportError, match=r"ptseg-rs\[pandas\]"):
        res.to_dataframe()


def test_simulate_sensors_from_the_command_line(tmp_path: Path, capsys: Any) -> None:
    assert (
        main(["simulate", "--frames", "1", "--out", str(tmp_path / "v"), "--sensor", "vlp16", "--sensor-height", "0.5"])
        == 0
    )
    assert "vlp16 at 0.5 m" in capsys.readouterr().out
    pts = ptseg_rs.read_bin(tmp_path / "v" / "velodyne" / "000000.bin")
    want = ptseg_rs.simulate(ptseg_rs.frame_seed(0, 0), sensor="vlp16", sensor_height=0.5).points
    np.testing.assert_array_equal(pts, want)
    el = np.degrees(np.arctan2(pts[:, 2], np.hypot(pts[:, 0], pts[:, 1])))
    assert el.min() > -15.5 and el.max() < 15.5
    assert abs(ptseg_rs.estimate_sensor_height(pts).height - 0.5) < 0.05
    # The default is still KITTI's HDL-64E at 1.73 m, bit for bit.
    np.testing.assert_array_equal(
        ptseg_rs.simulate(3).points, ptseg_rs.simulate(3, sensor="hdl64e", sensor_height=1.73).points
    )
    with pytest.raises(SystemExit):
        main(["simulate", "--frames", "1", "--out", str(tmp_path / "x"), "--sensor", "velodyne"])


def test_simulate_sensor_options_are_checked() -> None:
    for bad in ({"sensor": "velodyne"}, {"sensor_height": 0.0}, {"sensor_height": float("nan")}, {"sensor": 3}):
        with pytest.raises(ptseg_rs.InvalidArgumentError, match="sensor"):
            ptseg_rs.simulate(0, **bad)  # type: ignore[arg-type]
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="sensor_height"):
        ptseg_rs.simulate(0, clutterr=True)  # type: ignore[call-arg]
    # The preset first, then its overrides, whatever the keyword order.
    a = ptseg_rs.simulate(1, dropout=0.0, sensor="vlp16")
    b = ptseg_rs.simulate(1, sensor="vlp16", dropout=0.0)
    np.testing.assert_array_equal(a.points, b.points)
    assert len(a.points) > len(ptseg_rs.simulate(1, sensor="vlp16").points)


def test_show_reads_every_format_and_draws_the_scene(tmp_path: Path, sweep: Any) -> None:
    pts = sweep.points.astype(np.float64)
    pts[::97, 0] = np.nan  # missing returns: kept, never drawn
    for ext in ("pcd", "ply", "npy"):
        path = tmp_path / f"scan.{ext}"
        if ext == "npy":
            np.save(path, pts)
        else:
            ptseg_rs.write_points(path, pts)
        png = tmp_path / f"{ext}.png"
        assert main(["show", str(path), "--out", str(png), "--size", "256"]) == 0
        assert png.read_bytes()[:4] == b"\x89PNG"
        assert main(["show", str(path), "--segment", "--model", "geometric", "--out", str(png), "--size", "256"]) == 0
        html = tmp_path / f"{ext}.html"
        assert main(["show", str(path), "--segment", "--model", "geometric", "--html", "--out", str(html)]) == 0
        assert "segments" in html.read_text()
