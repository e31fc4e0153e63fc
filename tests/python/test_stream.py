"""Streamed runs: sources, atomic resumable outputs, engines (Ray local with
2 CPUs where Ray is installed), bags."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import ptseg_rs
from ptseg_rs.cli import main
from ptseg_rs.stream import (
    EvalOptions,
    EvalTask,
    EvalTotals,
    FrameStore,
    LocalEngine,
    open_source,
    run_frames,
)
from ptseg_rs.stream.sources import CloudFilesSource, KittiObjectSource, KittiTrackingSource

EVAL = ["--methods", "ec", "oracle", "gt-avg", "avg", "--model", "geometric", "--format", "json"]


@pytest.fixture(scope="module")
def sim(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("stream") / "sim"
    ptseg_rs.simulate_dataset(d, 4, seed=5)
    return d


@pytest.fixture(scope="module")
def corrupt(sim: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("corrupt") / "sim"
    shutil.copytree(sim, d)
    bad = d / "velodyne" / "000001.bin"
    bad.write_bytes(bad.read_bytes()[:-3])
    return d


@pytest.fixture(scope="module")
def ray_local():  # type: ignore[no-untyped-def]
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, logging_level="error")
    yield ray
    ray.shutdown()


def _outputs(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def test_sources_name_what_they_read(sim: Path, tmp_path: Path) -> None:
    src = open_source(sim)
    assert isinstance(src, KittiObjectSource) and src.labelled and len(src) == 4
    split = tmp_path / "val.txt"
    split.write_text("000002\n000000\n")
    assert [r.id for r in open_source(sim, split=split)] == ["000002", "000000"]
    # A split file alone finds its folder (KITTI's ImageSets/ beside training/).
    (tmp_path / "ImageSets").mkdir()
    (tmp_path / "ImageSets" / "val.txt").write_text("000003\n")
    (tmp_path / "training").symlink_to(sim)
    assert [r.id for r in open_source(tmp_path / "ImageSets" / "val.txt")] == ["000003"]
    files = open_source([sim / "velodyne" / "000001.bin", sim / "velodyne" / "000003.bin"])
    assert isinstance(files, CloudFilesSource) and [r.id for r in files] == ["000001", "000003"]
    with pytest.raises(FileNotFoundError, match="nope.bin"):
        open_source(tmp_path / "nope.bin")
    with pytest.raises(ValueError, match="--split"):
        open_source(sim / "velodyne", split=split)
    ref = next(iter(src))
    frame = ref.load(truth=True)
    np.testing.assert_array_equal(frame.points, ptseg_rs.KittiDataset(sim)["000000"].points)
    assert ref.digest(truth=True) != ref.digest(truth=False)


def test_tracking_sequence_source(tracking_dir: Path) -> None:
    src = open_source(tracking_dir)
    assert isinstance(src, KittiTrackingSource) and src.sequence == "0001" and len(src) == 31
    ref = next(iter(src))
    assert ref.id == "0001_000000"
    ds = ptseg_rs.KittiTrackingDataset(tracking_dir, "0001")
    assert len(ref.load(truth=True).labels or []) == len(ds[0].labels or [])


def test_streamed_eval_matches_frame_by_frame(kitti_dir: Path) -> None:
    """The per-frame statistics merged in order give the tables the
    accumulate-as-you-go loop gives."""
    opts = EvalOptions(methods=("ec", "oracle", "gt-avg"))
    totals = EvalTotals()
    src = open_source(kitti_dir)
    summary = run_frames(
        "eval",
        src,
        len(src),
        EvalTask(opts),
        LocalEngine(),
        on_result=lambda r, res, d: totals.merge(res.value["stats"]),
    )
    assert summary.computed == 8 and not summary.failed
    ref: dict[str, ptseg_rs.ErrorTable] = {}
    ap = ptseg_rs.APAccumulator()
    for frame in ptseg_rs.KittiDataset(kitti_dir):
        pts, truth, _ = frame.ground_truth().foreground()
        h = ptseg_rs.build_hierarchy(pts, ptseg_rs.DEFAULT_EPS)
        ref["EC(2)"] = ref.get("EC(2)", ptseg_rs.ErrorTable()).merged(ptseg_rs.error_table(truth, h.labels(0)))
        seg = ptseg_rs.search_scores(h, ptseg_rs.node_objectness(h, truth), "avg")
        ap.add_frame(truth, seg.segments, list(seg.scores))
    assert totals.tables["EC(2)"].all == ref["EC(2)"].all
    assert totals.tables["EC(2)"].all["objects"] == 58
    assert totals.ap["avg (GT objectness)"].result() == ap.result()


def test_ray_and_local_give_identical_tables_and_outputs(ray_local, sim: Path, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["eval", str(sim), *EVAL]) == 0
    local = capsys.readouterr().out
    assert main(["eval", str(sim), *EVAL, "--engine", "ray", "--stats", str(tmp_path / "s.json")]) == 0
    captured = capsys.readouterr()
    assert captured.out == local
    assert "engine ray (2 workers)" in captured.err
    stats = json.loads((tmp_path / "s.json").read_text())
    assert stats["computed"] == 4 and stats["workers"] == 2 and stats["frames_per_s"] > 0
    assert "hierarchy_s" in stats["stage_mean_ms"]

    # The embedded ONNX model here: a worker's single-threaded session must
    # score as the local one does.
    seg = ["segment", str(sim)]
    assert main([*seg, "--out", str(tmp_path / "local")]) == 0
    assert main([*seg, "--out", str(tmp_path / "ray"), "--engine", "ray"]) == 0
    local_files, ray_files = _outputs(tmp_path / "local"), _outputs(tmp_path / "ray")
    assert len(local_files) == 12 and local_files == ray_files


def test_corrupt_frame_is_reported_and_the_rest_complete(ray_local, corrupt: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    docs = []
    for engine in ("local", "ray"):
        # Exit status 1: some frame failed; the tables cover the others.
        assert main(["eval", str(corrupt), *EVAL, "--engine", engine]) == 1
        captured = capsys.readouterr()
        assert "1 failed" in captured.err and "failed: frame 000001: ParseError" in captured.err
        assert "000001.bin" in captured.err and "3 done" in captured.err
        docs.append(captured.out)
    assert docs[0] == docs[1]
    ec2 = next(m for m in json.loads(docs[0])["methods"] if m["method"] == "EC(2)")
    full = sum(
        ptseg_rs.error_table(
            *(lambda t: (t[1], ptseg_rs.build_hierarchy(t[0], [2.0]).labels(0)))(f.ground_truth().foreground())
        ).all["objects"]
        for f in ptseg_rs.KittiDataset(corrupt, split=["000000", "000002", "000003"])
    )
    assert ec2["objects"] == full


def test_rerun_skips_by_content(sim: Path, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "out"
    args = ["segment", str(sim / "velodyne"), "--out", str(out), "--model", "geometric"]
    assert main(args) == 0
    first = _outputs(out)
    capsys.readouterr()
    assert main(args) == 0
    assert "4 skipped" in capsys.readouterr().err
    # An output damaged since, and an input changed under the same name, both re-run.
    (out / "000002.npy").write_bytes(b"junk")
    assert main(args) == 0
    assert "1 written, 3 skipped" in capsys.readouterr().err
    assert _outputs(out) == first
    other = tmp_path / "in"
    shutil.copytree(sim / "velodyne", other)
    pts = ptseg_rs.read_bin(other / "000003.bin")
    ptseg_rs.write_bin(other / "000003.bin", pts[::-1])
    assert main(["segment", str(other), "--out", str(out), "--model", "geometric"]) == 0
    assert "1 written, 3 skipped" in capsys.readouterr().err
    # Other options are other outputs.
    assert main([*args, "--objective", "min"]) == 0
    assert "4 written, 0 skipped" in capsys.readouterr().err


def test_killed_run_leaves_no_partial_file_and_resumes(tmp_path: Path) -> None:
    sim = tmp_path / "sim"
    ptseg_rs.simulate_dataset(sim, 10, seed=2)
    ref, out = tmp_path / "ref", tmp_path / "out"
    cmd = [sys.executable, "-m", "ptseg_rs", "segment", str(sim / "velodyne"), "--model", "geometric"]
    subprocess.run([*cmd, "--out", str(ref)], check=True, capture_output=True)
    expected = _outputs(ref)
    proc = subprocess.Popen([*cmd, "--out", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not list((out / ".ptseg").glob("000001.json")):
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = _outputs(out)
    assert 0 < len(done) < len(expected), "the run was not killed midway"
    for name, data in done.items():
        if not name.startswith("."):
            assert data == expected[name], f"{name} is partial"
    r = subprocess.run([*cmd, "--out", str(out)], check=True, capture_output=True, text=True)
    assert " skipped" in r.stderr and "0 skipped" not in r.stderr
    final = _outputs(out)
    assert {k: v for k, v in final.items() if not k.startswith(".")} == expected
    assert not list(out.glob(".*.ptseg-tmp"))


def test_store_commit_and_done(tmp_path: Path) -> None:
    store = FrameStore(tmp_path, {"model": None})
    assert not store.done("a", "x")
    store.commit("a", "x", {"a.txt": b"hello"})
    assert store.done("a", "x") and not store.done("a", "y")
    assert not FrameStore(tmp_path, {"model": "other"}).done("a", "x")
    (tmp_path / ".a.txt.123.ptseg-tmp").write_bytes(b"half")
    assert FrameStore(tmp_path, {"model": None}).stale_removed == 1


def test_simulate_streams_the_same_files_and_a_bag(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    pytest.importorskip("rosbags")
    ptseg_rs.simulate_dataset(tmp_path / "ref", 3, seed=4)
    bag = tmp_path / "scans"
    assert main(["simulate", "--frames", "3", "--seed", "4", "--out", str(tmp_path / "s"), "--bag", str(bag)]) == 0
    for sub in ("velodyne", "label_2", "calib"):
        assert _outputs(tmp_path / "ref" / sub) == _outputs(tmp_path / "s" / sub)
    src = open_source(bag)
    assert len(src) == 3
    for ref, frame in zip(src, ptseg_rs.KittiDataset(tmp_path / "ref"), strict=True):
        np.testing.assert_array_equal(ref.points, frame.points)
    capsys.readouterr()
    assert main(["simulate", "--frames", "3", "--seed", "4", "--out", str(tmp_path / "s")]) == 0
    assert "3 skipped" in capsys.readouterr().err


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_bag_round_trip_then_segment(storage: str, tmp_path: Path) -> None:
    pytest.importorskip("rosbags")
    from ptseg_rs.stream import write_bag

    scans = [ptseg_rs.simulate(s).points for s in (1, 2)]
    bag = tmp_path / "drive"
    assert write_bag(bag, scans, "/velodyne_points", storage=storage) == 2
    inputs = [bag] if storage == "sqlite3" else [bag, next(bag.glob("*.mcap"))]
    for path in inputs:
        src = open_source(path)
        refs = list(src)
        assert [r.id for r in refs] == ["000000", "000001"]
        for r, s in zip(refs, scans, strict=True):
            np.testing.assert_array_equal(r.points, s)
            assert r.meta["nonfinite"] == 0 and "shape" not in r.meta
    out = tmp_path / "out"
    assert main(["segment", str(bag), "--out", str(out), "--model", "geometric"]) == 0
    labels = np.fromfile(out / "000001.label", np.uint32)
    assert labels.shape == (len(scans[1]),)
    doc = json.loads((out / "000001.json").read_text())
    assert doc["input"].endswith("#/velodyne_points@1") and doc["meta"]["stamp_ns"] == 100_000_000
    with pytest.raises(ValueError, match="no PointCloud2 topic '/nope'"):
        open_source(bag, topic="/nope")


def test_pointcloud2_layouts() -> None:
    pytest.importorskip("rosbags")
    from rosbags.typesys import Stores, get_typestore

    from ptseg_rs.stream import pointcloud2_to_array

    ts = get_typestore(Stores.ROS2_HUMBLE)
    field_t, msg_t = ts.types["sensor_msgs/msg/PointField"], ts.types["sensor_msgs/msg/PointCloud2"]
    header = ts.types["std_msgs/msg/Header"](
        stamp=ts.types["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id=""
    )
    # Big-endian float64 xyz, uint16 intensity first, 2 bytes of padding per
    # point, 2 rows padded to 8 extra bytes; one NaN point.
    pts = np.array([[1, 2, 3, 7], [4, 5, 6, 8], [np.nan, 0, 0, 9], [7, 8, 9, 10]], np.float64)
    dt = np.dtype({"names": ["i", "x", "y", "z"], "formats": [">u2", ">f8", ">f8", ">f8"], "offsets": [0, 4, 12, 20]})
    rec = np.zeros(
        4,
        np.dtype({"names": dt.names, "formats": [dt[n] for n in dt.names], "offsets": [0, 4, 12, 20], "itemsize": 30}),
    )
    rec["x"], rec["y"], rec["z"], rec["i"] = pts[:, 0], pts[:, 1], pts[:, 2], pts[:, 3]
    rows = rec.view(np.uint8).reshape(2, 60)
    data = np.concatenate([rows, np.zeros((2, 8), np.uint8)], axis=1).reshape(-1)
    fields = [
        field_t(name="intensity", offset=0, datatype=4, count=1),
        *(field_t(name=n, offset=o, datatype=8, count=1) for n, o in (("x", 4), ("y", 12), ("z", 20))),
    ]
    msg = msg_t(
        header=header,
        height=2,
        width=2,
        fields=fields,
        is_bigendian=True,
        point_step=30,
        row_step=68,
        data=data,
        is_dense=False,
    )
    # Organised (2 x 2): every point kept where it was, the NaN one too.
    out, invalid = pointcloud2_to_array(msg)
    assert invalid == 1
    np.testing.assert_array_equal(out, pts.astype(np.float32).reshape(2, 2, 4))
    msg.height, msg.width, msg.row_step = 1, 4, 120
    msg.data = rec.view(np.uint8).reshape(-1)
    out, invalid = pointcloud2_to_array(msg)
    assert invalid == 1 and out.shape == (4, 4)
    np.testing.assert_array_equal(out, pts.astype(np.float32))
    msg.fields = fields[:2]
    with pytest.raises(ValueError, match="no field y, z"):
        pointcloud2_to_array(msg, "cloud 3")


def test_missing_extras_are_named(monkeypatch: pytest.MonkeyPatch, sim: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setitem(sys.modules, "ray", None)
    assert main(["eval", str(sim), *EVAL, "--engine", "ray"]) == 1
    assert "pip install 'ptseg-rs[ray]'" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "rosbags", None)
    os.makedirs(sim.parent / "x.bag", exist_ok=True)
    (sim.parent / "x.bag" / "metadata.yaml").write_text("")
    assert main(["segment", str(sim.parent / "x.bag"), "--out", str(sim.parent / "o")]) == 1
    assert "pip install 'ptseg-rs[bag]'" in capsys.readouterr().err


def test_eval_cache_resumes_with_the_same_tables(sim: Path, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    args = ["eval", str(sim), *EVAL, "--cache", str(tmp_path / "cache")]
    assert main(args) == 0
    first = capsys.readouterr()
    assert "4 done, 0 skipped" in first.err
    assert main(args) == 0
    again = capsys.readouterr()
    assert "0 done, 4 skipped" in again.err and again.out == first.out


class _DiesOnFrame2:
    """A per-frame function whose worker process dies on frame "2"."""

    def __call__(self):  # type: ignore[no-untyped-def]
        def run(item):  # type: ignore[no-untyped-def]
            if item.id == "2":
                os._exit(3)
            if item.id == "4":
                raise ValueError("bad frame")
            return int(item.id) * 10

        return run


def test_ray_engine_survives_a_dead_worker_and_keeps_order(ray_local) -> None:  # type: ignore[no-untyped-def]
    from ptseg_rs.stream import RayEngine
    from ptseg_rs.stream.tasks import SimItem

    # Workers cannot import this test module: ship its code by value.
    ray_local.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    items = [SimItem(str(i), i, 0) for i in range(8)]
    with RayEngine(workers=2) as engine:
        results = list(engine.map(_DiesOnFrame2(), items))
    assert [r.id for r in results] == [str(i) for i in range(8)]
    assert [r.value for r in results if r.ok] == [0, 10, 30, 50, 60, 70], [r.error for r in results]
    assert "worker failed" in (results[2].error or "")
    assert results[4].error == "ValueError: bad frame"
    local = list(LocalEngine().map(lambda: lambda item: int(item.id) * 10, items[:2]))
    assert [r.value for r in local] == [0, 10]


def test_ray_engine_stops_when_workers_cannot_start(ray_local) -> None:  # type: ignore[no-untyped-def]
    from ptseg_rs.stream import RayEngine
    from ptseg_rs.stream.tasks import SimItem

    def broken():  # type: ignore[no-untyped-def]
        raise FileNotFoundError("model.onnx")

    ray_local.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    with pytest.raises(RuntimeError, match="workers keep dying"):
        list(RayEngine(workers=2).map(broken, [SimItem(str(i), i, 0) for i in range(20)]))


def test_summary_says_written_skipped_failed_and_speedup_only_for_several_workers() -> None:
    from ptseg_rs.stream import RunSummary

    s = RunSummary("segment", "local", 1, total=24, computed=3, done=2, skipped=20, done_as="written")
    s.failed = [("000003", "ParseError: bad")]
    s.wall_s, s.busy_s, s.stages = 2.0, 1.5, {"load_s": 0.002, "ground_s": 0.01}
    text = s.text()
    assert text.splitlines()[0].startswith(
        "segment: 24 frames: 2 written, 20 skipped (already done), 1 failed, 1 not read; 2.00 s, 1.5 frames/s"
    )
    assert "per frame (mean ms): load 1.0, ground 5.0" in text
    assert "one process" not in text and s.speedup is None and s.to_dict()["speedup_over_one_process"] is None
    assert s.to_dict()["written"] == 2 and s.to_dict()["not_read"] == 1
    ray = RunSummary("eval", "ray", 2, total=3, computed=3, done=3, wall_s=1.0, busy_s=1.8)
    assert "worker time 1.80 s over 1.00 s wall: 1.80x one process" in ray.text()
    assert "3 done, 0 skipped (already done), 0 failed;" in ray.text()
    many = RunSummary("eval", "local", 1, total=30, failed=[(f"{k:06d}", "x") for k in range(30)])
    assert many.text().count("failed: frame") == 20 and "... and 10 more failed frames" in many.text()


def test_a_source_that_stops_midway_still_gives_the_summary(sim: Path, tmp_path: Path) -> None:
    from ptseg_rs.stream import FrameRef

    src = open_source(sim / "velodyne")

    def refs():  # type: ignore[no-untyped-def]
        it = iter(src)
        yield next(it)
        yield FrameRef("000001", "bag#/p@1", error="bag#/p@1: damaged")
        yield next(it)
        raise ptseg_rs.ParseError("drive.bag: index damaged")

    from ptseg_rs.stream import SegmentTask, SegmentTaskOptions

    seen: list[str] = []
    summary = run_frames(
        "segment",
        refs(),
        len(src),
        SegmentTask(SegmentTaskOptions(model="geometric")),
        LocalEngine(),
        on_result=lambda ref, res, digest: seen.append(ref.id),
        progress=False,
    )
    assert seen == ["000000", "000001"] and summary.done == 2 and summary.computed == 2
    assert summary.failed == [
        ("000001", "ParseError: bag#/p@1: damaged"),
        ("source", "reading stopped: ParseError: drive.bag: index damaged"),
    ]
    assert summary.not_read == 0 and "2 done, 0 skipped (already done), 2 failed;" in summary.text()


def test_progress_bar_is_tqdm_with_eta(monkeypatch: pytest.MonkeyPatch) -> None:
    import io

    import tqdm.std

    from ptseg_rs._progress import Progress

    # tqdm's clock, stepped by hand: the text is then exact.
    now = [100.0]
    monkeypatch.setattr(tqdm.std, "time", lambda: now[0])
    out = io.StringIO()
    bar = Progress(4, "segment", out, enabled=True)
    for done in range(1, 5):
        now[0] += 1.5
        bar.update(done)
    bar.close()
    lines = out.getvalue().split("\r")
    assert lines[3] == "segment:  50%|###############5               | 2/4 [00:03<00:02,  0.67 frames/s]"
    assert lines[-1] == "segment: 100%|###############################| 4/4 [00:06<00:00,  0.67 frames/s]\n"
    # Not a terminal and not asked for: nothing.
    quiet = io.StringIO()
    bar = Progress(4, "segment", quiet)
    bar.update(4)
    bar.close()
    assert quiet.getvalue() == "" and not bar.enabled


def test_cli_progress_and_ground_stage(sim: Path, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    args = ["segment", str(sim / "velodyne"), "--raw", "--model", "geometric", "--out", str(tmp_path / "o")]
    assert main([*args, "--progress"]) == 0
    err = capsys.readouterr().err
    assert "segment: 100%|" in err and "| 4/4 [" in err and " frames/s]" in err
    assert "segment: 4 frames: 4 written, 0 skipped (already done), 0 failed;" in err
    stages = next(line for line in err.splitlines() if "per frame (mean ms)" in line)
    assert "load " in stages and "ground " in stages and "hierarchy " in stages
    assert "one process" not in err
    assert main(args) == 0
    captured = capsys.readouterr()
    assert "%|" not in captured.err and "4 skipped (already done)" in captured.err
    assert f"{tmp_path / 'o'}: all 4 clouds already done, nothing written" in captured.out


def test_raw_eval_ray_and_local_give_identical_tables(ray_local, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    d = tmp_path / "semantic"
    ptseg_rs.simulate_dataset(d, 4, seed=5, semantic=True, clutter=True)
    argv = ["eval", "--raw", str(d), "--methods", "geometric", "ceiling", "ec", "--eps", "1", "--format", "json"]
    assert main(argv) == 0
    local = capsys.readouterr().out
    assert main([*argv, "--engine", "ray"]) == 0
    captured = capsys.readouterr()
    assert captured.out == local and "engine ray (2 workers)" in captured.err
