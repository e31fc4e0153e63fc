"""The `ptseg` command line, run as a user would."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

import ptseg_rs
from ptseg_rs.cli import main


def test_simulate_then_show(tmp_path: Path) -> None:
    assert main(["simulate", "--frames", "2", "--out", str(tmp_path / "sim"), "--seed", "3"]) == 0
    ds = ptseg_rs.KittiDataset(tmp_path / "sim")
    assert ds.ids == ["000000", "000001"]
    out = tmp_path / "f.png"
    assert main(["show", str(tmp_path / "sim" / "velodyne" / "000001.bin"), "--out", str(out), "--size", "200"]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"


def test_simulate_crowds_matches_the_library(tmp_path: Path) -> None:
    out = tmp_path / "cli"
    assert main(["simulate", "--frames", "1", "--out", str(out), "--seed", "4", "--crowds", "2"]) == 0
    ptseg_rs.simulate_dataset(tmp_path / "lib", 1, seed=4, crowds=2)
    for sub in ("velodyne/000000.bin", "label_2/000000.txt"):
        assert (out / sub).read_bytes() == (tmp_path / "lib" / sub).read_bytes()
    plain = ptseg_rs.simulate_dataset(tmp_path / "plain", 1, seed=4)
    assert plain == ["000000"]
    assert (out / "label_2/000000.txt").read_bytes() != (tmp_path / "plain/label_2/000000.txt").read_bytes()


def test_simulate_people_options_match_the_library(tmp_path: Path) -> None:
    out = tmp_path / "cli"
    args = [
        "simulate",
        "--frames",
        "1",
        "--out",
        str(out),
        "--seed",
        "4",
        "--people-groups",
        "3",
        "--bodies",
        "capsules",
    ]
    assert main(args) == 0
    ptseg_rs.simulate_dataset(tmp_path / "lib", 1, seed=4, people_groups=3, bodies="capsules")
    for sub in ("velodyne/000000.bin", "label_2/000000.txt"):
        assert (out / sub).read_bytes() == (tmp_path / "lib" / sub).read_bytes()


def test_simulate_roadside_matches_the_library(tmp_path: Path) -> None:
    out = tmp_path / "cli"
    assert main(["simulate", "--frames", "1", "--out", str(out), "--seed", "4", "--roadside", "--semantic"]) == 0
    ptseg_rs.simulate_dataset(tmp_path / "lib", 1, seed=4, roadside=True, semantic=True)
    for sub in ("velodyne/000000.bin", "label_2/000000.txt", "labels/000000.label"):
        assert (out / sub).read_bytes() == (tmp_path / "lib" / sub).read_bytes()
    ptseg_rs.simulate_dataset(tmp_path / "plain", 1, seed=4)
    assert (out / "velodyne/000000.bin").read_bytes() != (tmp_path / "plain/velodyne/000000.bin").read_bytes()


def test_errors_are_reported_not_raised(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["show", str(tmp_path / "missing.bin")]) == 1
    err = capsys.readouterr().err
    assert "missing.bin" in err and "error" in err


def test_module_entry_point() -> None:
    r = subprocess.run([sys.executable, "-m", "ptseg_rs", "--version"], capture_output=True, text=True, check=True)
    assert ptseg_rs.__version__ in r.stdout


def test_eval_and_segment_on_simulated_frames(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    ptseg_rs.simulate_dataset(tmp_path / "sim", 2, seed=9)
    assert main(["eval", str(tmp_path / "sim"), "--methods", "ec", "oracle", "gt-avg", "avg"]) == 0
    out = capsys.readouterr().out
    for row in ("EC(2)", "EC(0.25)", "EC(all)*", "avg (GT objectness)", "ptseg (avg)"):
        assert f"| {row} |" in out
    assert "| Pedestrian ceiling |" in out
    # The per-class ceiling of ptseg (avg) is the avg search on ground-truth
    # objectness, whether or not that row was asked for.
    assert main(["eval", str(tmp_path / "sim"), "--methods", "min", "gt-avg", "avg", "--format", "json"]) == 0
    rows = {r["method"]: r for r in json.loads(capsys.readouterr().out)["methods"]}
    gt = rows["avg (GT objectness)"]
    assert rows["ptseg (avg)"]["ceiling_Car"] == gt["total_Car"] is not None
    assert rows["ptseg (min)"]["ceiling_all"] is not None and gt["ceiling_all"] is None
    assert main(["eval", str(tmp_path / "sim"), "--methods", "ec", "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [m["method"] for m in doc["methods"]] == ["EC(2)", "EC(1)", "EC(0.5)", "EC(0.25)"]
    assert doc["ap"] == []
    assert main(["eval", str(tmp_path / "sim"), "--methods", "gt-avg", "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["ap"][0]["method"] == "avg (GT objectness)" and 0 < doc["ap"][0]["AP"] <= 100
    assert main(["eval", str(tmp_path / "sim"), "--methods", "bogus"]) == 1

    # Simulated sweeps hold ground: segment_scan, chosen and said.
    velodyne = tmp_path / "sim" / "velodyne"
    assert main(["segment", str(velodyne), "--out", str(tmp_path / "out")]) == 0
    assert "2 clouds as sweep (segment_scan: ground removed first)" in capsys.readouterr().out
    for stem in ("000000", "000001"):
        n = len(ptseg_rs.read_bin(velodyne / f"{stem}.bin"))
        labels = np.fromfile(tmp_path / "out" / f"{stem}.label", np.uint32)
        assert labels.shape == (n,)
        npy = np.load(tmp_path / "out" / f"{stem}.npy")
        assert npy.dtype == np.int64
        np.testing.assert_array_equal(npy.astype(np.uint32), labels)
        doc = json.loads((tmp_path / "out" / f"{stem}.json").read_text())
        assert doc["mode"] == "sweep" and doc["detection"] == {
            **doc["detection"],
            "requested": "auto",
            "has_ground": True,
        }
        assert sum(s["num_points"] for s in doc["segments"]) == (npy >= 0).sum()
        assert (npy == ptseg_rs.GROUND_LABEL).sum() > n / 3


def test_demo_prints_the_table_and_draws(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["demo", "--seed", "4", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for row in ("| EC(2) |", "| EC(0.25) |", "| ptseg (avg) |"):
        assert row in out
    png = tmp_path / "demo_000004.png"
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_eval_with_detections(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    ptseg_rs.simulate_dataset(tmp_path / "sim", 1, seed=2)
    frame = ptseg_rs.KittiDataset(tmp_path / "sim")["000000"]
    dets = tmp_path / "dets"
    dets.mkdir()
    labels = frame.labels or []
    for k, lab in enumerate(labels):
        lab.score = 1.0 - k / 100
    ptseg_rs.write_label(dets / "000000.txt", labels)
    assert main(["eval", str(tmp_path / "sim"), "--methods", "ec", "--detections", str(dets)]) == 0
    out = capsys.readouterr().out
    detector = next(line for line in out.splitlines() if line.startswith("| Detector |"))
    assert detector.split("|")[4].strip() == "0.0"  # total error of perfect detections
    assert "| Detector++ |" in out


def test_show_segmented_beside_truth(tmp_path: Path) -> None:
    ptseg_rs.simulate_dataset(tmp_path / "sim", 1, seed=5)
    frame = tmp_path / "sim" / "velodyne" / "000000.bin"
    out = tmp_path / "both.png"
    assert main(["show", str(frame), "--segment", "--truth", "--out", str(out), "--size", "200"]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"
    assert main(["show", str(frame), "--labels", "x.npy", "--segment"]) == 1


def test_cli_on_the_shared_frames(kitti_dir: Path, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["eval", str(kitti_dir), "--methods", "ec", "oracle", "gt-min", "gt-avg"]) == 0
    table_i = capsys.readouterr().out.split("Instance-segmentation AP")[0]
    rows = {line.split("|")[1].strip(): line.split("|")[2:5] for line in table_i.splitlines() if line.startswith("| ")}
    # DESIGN.md's reference table: under, over, total (all objects).
    assert [c.strip() for c in rows["EC(2)"]] == ["25.9", "3.4", "29.3"]
    assert [c.strip() for c in rows["EC(all)*"]] == ["8.6", "3.4", "12.1"]
    assert [c.strip() for c in rows["avg (GT objectness)"]] == ["0.0", "12.1", "12.1"]
    frame = kitti_dir / "velodyne" / "000021.bin"
    assert main(["segment", str(frame), "--out", str(tmp_path)]) == 0
    doc = json.loads((tmp_path / "000021.json").read_text())
    assert all(len(s["box"]["size"]) == 3 and len(s["footprint"]) >= 1 for s in doc["segments"])
    assert main(["show", str(frame), "--segment", "--truth", "--out", str(tmp_path / "f.png")]) == 0
