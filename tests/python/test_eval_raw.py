"""`ptseg eval --raw`: the whole-sweep protocol from the command line, on
simulated SemanticKITTI-layout folders and the shared KITTI sweeps; bad
label files fail their frame only; the cache and the formats."""

from __future__ import annotations

import csv
import io
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import ptseg_rs
from ptseg_rs.cli import PATCHWORK_NOTE, TRAVEL_NOTE, main

HELD_OUT = ["000007", "000010", "000021", "000114", "004139"]
FAST = ["--methods", "geometric", "ceiling", "ec", "--eps", "0.5", "1"]


@pytest.fixture(scope="module")
def sim(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("raw") / "sim"
    assert main(["simulate", "--frames", "3", "--out", str(d), "--seed", "12", "--clutter", "--semantic"]) == 0
    return d


def _json(capsys: pytest.CaptureFixture[str], argv: list[str], rc: int = 0) -> dict:
    assert main(argv) == rc
    return json.loads(capsys.readouterr().out)


def _rows(doc: dict) -> dict[str, dict]:
    return {r["method"]: r for r in doc["methods"]}


def test_simulate_semantic_writes_the_library_labels(sim: Path) -> None:
    for k in range(3):
        points = ptseg_rs.read_bin(sim / "velodyne" / f"{k:06d}.bin")
        labels = ptseg_rs.read_semantic_label(sim / "labels" / f"{k:06d}.label", len(points))
        frame = ptseg_rs.simulate(ptseg_rs.frame_seed(12, k), clutter=True)
        np.testing.assert_array_equal(labels, frame.semantic)


def test_tables_are_the_frames_merged(sim: Path, capsys: pytest.CaptureFixture[str]) -> None:
    doc = _json(capsys, ["eval", "--raw", str(sim), *FAST, "--format", "json"])
    rows = _rows(doc)
    assert list(rows) == [
        "segment_scan (geometric)",
        "ceiling (segment_scan tree)",
        "ground + EC(0.5)",
        "ground + EC(1)",
    ]
    assert doc["protocol"]["objects"] == "per-point instances (labels/)"
    # The same by hand, through the API.
    want = {mode: {n: ptseg_rs.ErrorTable() for n in rows} for mode in ("trimmed", "strict")}
    for k in range(3):
        points = ptseg_rs.read_bin(sim / "velodyne" / f"{k:06d}.bin")
        truth = ptseg_rs.sweep_truth(
            points, instances=ptseg_rs.read_semantic_label(sim / "labels" / f"{k:06d}.label", len(points))
        )
        res = ptseg_rs.segment_scan(points, "geometric", keep_hierarchy=True)
        prepared = ptseg_rs.prepare_scan(points)
        for mode in want:
            strict = mode == "strict"
            w = want[mode]
            w["segment_scan (geometric)"] = w["segment_scan (geometric)"].merged(
                ptseg_rs.sweep_error_table(truth, res.labels, strict=strict)
            )
            c = ptseg_rs.sweep_ceiling(truth, res.segmentation.hierarchy, res.kept, strict=strict)
            w["ceiling (segment_scan tree)"] = w["ceiling (segment_scan tree)"].merged(c.table)
            for eps in (0.5, 1.0):
                labels = prepared.labels.copy()
                labels[prepared.kept] = ptseg_rs.euclidean_clusters(prepared.kept_points, eps)
                name = f"ground + EC({eps:g})"
                w[name] = w[name].merged(ptseg_rs.sweep_error_table(truth, labels, strict=strict))
    for name, row in rows.items():
        t, s = want["trimmed"][name], want["strict"][name]
        assert (row["objects"], row["total_all"], row["total_15m"]) == (
            t.all["objects"],
            t.all["total"],
            t.near["total"],
        ), name
        assert (row["strict objects"], row["strict total"]) == (s.all["objects"], s.all["total"]), name
        assert doc["per_class"]["strict"][name] == s.per_class
    assert rows["ceiling (segment_scan tree)"]["objects"] > 30
    (ceiling,) = [c for c in doc["ceilings"] if c["mode"] == "trimmed"]
    assert ceiling["out of reach"] == ceiling["lost (ground, crop)"] + ceiling["split"] + ceiling["impure"]


def test_formats_and_boxes(sim: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["eval", "--raw", str(sim), *FAST]) == 0
    md = capsys.readouterr().out
    assert "objects: per-point instances (labels/)" in md and "| ground + EC(1) |" in md
    assert "| candidate set | mode | objects | out of reach |" in md
    assert main(["eval", "--raw", str(sim), *FAST, "--format", "csv"]) == 0
    methods, ceilings = capsys.readouterr().out.strip().split("\r\n\r\n")
    assert [r["method"] for r in csv.DictReader(io.StringIO(methods))][-1] == "ground + EC(1)"
    assert {r["mode"] for r in csv.DictReader(io.StringIO(ceilings))} == {"trimmed", "strict"}
    boxes = _json(capsys, ["eval", "--raw", str(sim), *FAST, "--objects", "boxes", "--format", "json"])
    assert boxes["protocol"]["objects"] == "boxes"
    assert "Car" in boxes["per_class"]["trimmed"]["ground + EC(1)"]


def test_bad_label_files_fail_their_frame_only(sim: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d = tmp_path / "bad"
    shutil.copytree(sim, d)
    shutil.copytree(d / "velodyne", d / "v2")
    for k in (3, 4, 5):  # three more frames: copies of frame 0
        shutil.copy(d / "velodyne" / "000000.bin", d / "velodyne" / f"{k:06d}.bin")
        shutil.copy(d / "labels" / "000000.label", d / "labels" / f"{k:06d}.label")
    short = d / "labels" / "000003.label"
    short.write_bytes(short.read_bytes()[:-8])
    (d / "labels" / "000004.label").unlink()
    unknown = np.fromfile(d / "labels" / "000005.label", "<u4")
    unknown[7] = 3  # RELLIS's "grass": no SemanticKITTI class
    unknown.tofile(d / "labels" / "000005.label")
    good = _json(capsys, ["eval", "--raw", str(sim), *FAST, "--format", "json"])
    assert main(["eval", "--raw", str(d), *FAST, "--format", "json"]) == 1
    out = capsys.readouterr()
    doc = json.loads(out.out)
    # The three good frames are the ones that count.
    assert _rows(doc)["ground + EC(1)"] == _rows(good)["ground + EC(1)"]
    assert "3 done, 0 skipped (already done), 3 failed" in out.err
    assert "frame 000003: ParseError:" in out.err and "expected one uint32 label per point" in out.err
    assert "frame 000004: InvalidArgumentError:" in out.err and "no label file" in out.err
    assert "frame 000005: ParseError:" in out.err and "unknown SemanticKITTI class id(s) 3" in out.err
    assert "known ids: 0, 1, 10, 11, 13" in out.err


def test_cache_resumes_and_rejects_bad_entries(sim: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cache = tmp_path / "cache"
    argv = ["eval", "--raw", str(sim), *FAST, "--format", "json", "--cache", str(cache)]
    first = _json(capsys, argv)
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out) == first and "0 done, 3 skipped" in captured.err
    entry = cache / "000001.stats.json"
    doc = json.loads(entry.read_text())
    assert doc["kind"] == "raw"
    doc["ceilings"]["ceiling (segment_scan tree)"]["trimmed"]["all"]["lost"] = -1
    entry.write_text(json.dumps(doc))
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out) == first and "1 done, 2 skipped" in captured.err
    # The paper mode's entries are not raw ones, and the other way round.
    assert main(["eval", str(sim), "--methods", "ec", "--cache", str(cache), "--format", "json"]) == 0
    assert "3 done, 0 skipped" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("method", "flag", "note", "row"),
    [
        ("patchwork", "patchwork_available", PATCHWORK_NOTE, "Patchwork++"),
        ("travel", "travel_available", TRAVEL_NOTE, "TRAVEL ("),
    ],
)
def test_a_missing_peer_is_skipped_with_a_note(
    sim: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    method: str,
    flag: str,
    note: str,
    row: str,
) -> None:
    from ptseg_rs.stream import tasks

    monkeypatch.setattr(tasks, flag, lambda: False)
    assert main(["eval", "--raw", str(sim), "--methods", "ec", method, "--eps", "1"]) == 0
    out = capsys.readouterr()
    assert note in out.err and f"Note: {note}" in out.out
    assert row not in out.out.split(note)[-1]


def test_patchwork_rows_when_installed(sim: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("pypatchworkpp")
    doc = _json(capsys, ["eval", "--raw", str(sim), "--methods", "patchwork", "--eps", "1", "--format", "json"])
    (row,) = doc["methods"]
    assert row["method"] == "Patchwork++ + EC(1)" and row["objects"] > 30


def test_attach_to_nearest_is_brute_force() -> None:
    pytest.importorskip("scipy")
    from ptseg_rs.stream.tasks import attach_to_nearest

    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 4, (400, 3))
    labels = rng.integers(-1, 5, 400)
    labels[rng.random(400) < 0.3] = ptseg_rs.NOISE_LABEL
    got = attach_to_nearest(pts, labels, 0.3)
    seg = np.flatnonzero(labels >= 0)
    for i in range(400):
        if labels[i] != ptseg_rs.NOISE_LABEL:
            assert got[i] == labels[i]
            continue
        d = np.linalg.norm(pts[seg] - pts[i], axis=1)
        assert got[i] == (labels[seg[d.argmin()]] if d.min() <= 0.3 else ptseg_rs.NOISE_LABEL)


def test_travel_row_when_installed(sim: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("travel_seg")
    pytest.importorskip("scipy")
    from ptseg_rs.stream.tasks import TRAVEL_NAME, travel_labels

    doc = _json(capsys, ["eval", "--raw", str(sim), "--methods", "travel", "--format", "json"])
    (row,) = doc["methods"]
    assert row["method"] == TRAVEL_NAME and row["objects"] > 30
    f = ptseg_rs.KittiDataset(sim)["000000"]
    labels = travel_labels(f.points)
    # One label per point; its ground takes most of the road; no stray output.
    assert labels.shape == (len(f.points),) and (labels == ptseg_rs.GROUND_LABEL).mean() > 0.3
    assert capsys.readouterr().out == ""


def test_usage_errors(sim: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["eval", str(sim), "--objective", "avg"]) == 1
    assert "give --raw too" in capsys.readouterr().err
    assert main(["eval", "--raw", str(sim), "--detections", str(sim)]) == 1
    assert "--detections" in capsys.readouterr().err
    assert main(["eval", "--raw", str(sim), "--methods", "nope"]) == 1
    assert "unknown raw method" in capsys.readouterr().err
    assert main(["eval", "--raw", str(sim / "velodyne")]) == 1
    assert "has no labels" in capsys.readouterr().err


def test_held_out_kitti_sweeps(kitti_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    split = tmp_path / "held.txt"
    split.write_text("\n".join(HELD_OUT) + "\n")
    doc = _json(capsys, ["eval", "--raw", str(kitti_dir), "--split", str(split), *FAST, "--format", "json"])
    rows = _rows(doc)
    assert doc["protocol"]["objects"] == "boxes"
    for row in rows.values():
        assert (row["objects"], row["strict objects"]) == (49, 52)
    assert {"Car", "Van", "Pedestrian", "Cyclist"} == set(doc["per_class"]["trimmed"]["ground + EC(1)"])
