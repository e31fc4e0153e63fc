"""Hostile arguments and files (issue #18): every case is a clean exception
(an `Exception`, a `PtsegError` where the library decides), raised before
anything large is allocated, in bounded time, with nothing half-written."""

from __future__ import annotations

import json
import pickle
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import ptseg_rs
from ptseg_rs import InvalidArgumentError, ModelError, PtsegError
from ptseg_rs.cli import main

ROOT = Path(__file__).resolve().parents[2]


def _cloud(n: int = 300, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(-5, 5, (n, 3)).astype(np.float32)


# --- 5: one far point ---------------------------------------------------------


def test_r18_far_point_clustering_stays_fast() -> None:
    xyz = ptseg_rs.simulate(1).points[:, :3]
    far = np.vstack([xyz, [[1e9, 0.0, 0.0]]]).astype(np.float32)

    def best(f: object) -> float:
        times = []
        for _ in range(2):
            t = time.perf_counter()
            f()  # type: ignore[operator]
            times.append(time.perf_counter() - t)
        return min(times)

    t_near = best(lambda: ptseg_rs.euclidean_clusters(xyz, 0.25))
    t_far = best(lambda: ptseg_rs.euclidean_clusters(far, 0.25))
    assert t_far < 10 * t_near + 0.5, (t_far, t_near)
    labels = ptseg_rs.euclidean_clusters(far, 0.25)
    assert np.array_equal(labels[:-1], ptseg_rs.euclidean_clusters(xyz, 0.25))
    # A sweep with a stray return far out: same labels for the other points.
    scan = ptseg_rs.simulate(2, clutter=True).points
    stray = np.vstack([scan, [[2e8, 0.0, 0.0, 0.0]]]).astype(np.float32)
    t = time.perf_counter()
    res = ptseg_rs.segment_scan(stray, "geometric")
    assert time.perf_counter() - t < 10.0
    assert res.origin == (0.0, 0.0, 0.0)
    np.testing.assert_array_equal(res.labels[:-1], ptseg_rs.segment_scan(scan, "geometric").labels)


# --- 8: drawing -----------------------------------------------------------------


def test_r18_far_and_nan_outlines_draw_in_bounded_time() -> None:
    pts = _cloud()
    labels = np.arange(len(pts)) % 3
    base = ptseg_rs.render_bev_image(pts, labels)
    hostile = [
        np.array([[1e30, 1e30], [1e30, 2e30], [2e30, 1e30]]),
        np.array([[1e8, 1e8], [1e8, 2e8], [3e8, 1e8]]),
        np.array([[np.nan, 0.0], [np.inf, 3.0], [5e38, -5e38]]),
    ]
    t = time.perf_counter()
    img = ptseg_rs.render_bev_image(pts, labels, outlines=hostile)
    assert time.perf_counter() - t < 2.0
    np.testing.assert_array_equal(img, base)


def test_r18_show_with_a_huge_box_is_fast(tmp_path: Path) -> None:
    ptseg_rs.simulate_dataset(tmp_path / "sim", 1, seed=2)
    label = tmp_path / "sim" / "label_2" / "000000.txt"
    # A 1e8 m car 1e8 m away: its outline took 4.8 s to draw (26 s under load).
    label.write_text(label.read_text() + "Car 0.00 0 0.0 0 0 50 50 1.5 1e8 1e8 1e8 2.0 1e8 0.0\n")
    try:
        ptseg_rs.read_label(label)
    except PtsegError as e:  # a reader that refuses such a box is fine too
        pytest.skip(f"the label reader refuses the box: {e}")
    bin_path = tmp_path / "sim" / "velodyne" / "000000.bin"
    t = time.perf_counter()
    assert main(["show", str(bin_path), "--out", str(tmp_path / "f.png")]) == 0
    assert time.perf_counter() - t < 3.0


# --- 9: sizes -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda p: ptseg_rs.segment(p, "geometric", votes=10**6), "votes"),
        (lambda p: ptseg_rs.segment(p, "geometric", num_points=2**40), "num_points"),
        (lambda p: ptseg_rs.preprocess(p, [np.arange(10)], num_points=2**40), "num_points"),
        (lambda p: ptseg_rs.preprocess(p, [np.arange(10)], votes=2**33), "votes"),
        (lambda p: ptseg_rs.preprocess(p, [np.arange(10)] * 2000, num_points=2**16), "segments.*limit"),
        (lambda p: ptseg_rs.sampling_indices(np.zeros((1, 8, 3), np.float32), [(2**31, [0.1], [4])]), "sampling"),
    ],
)
def test_r18_oversized_requests_are_refused_before_allocating(call, match: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InvalidArgumentError, match=match):
        call(_cloud())


def test_r18_segment_splits_big_batches() -> None:
    calls: list[int] = []

    def scorer(batch: np.ndarray) -> np.ndarray:
        calls.append(len(batch))
        return np.full(len(batch), 0.5, np.float32)

    rng = np.random.default_rng(1)
    centres = rng.uniform(-200, 200, (300, 3))
    pts = (centres[:, None] + rng.normal(0, 0.2, (300, 12, 3))).reshape(-1, 3).astype(np.float32)
    seg = ptseg_rs.segment(pts, scorer, num_points=2**14, eps=[1.0])
    per_call = ptseg_rs.SCORER_BATCH_FLOATS // (3 * 2**14)
    assert max(calls) <= per_call < sum(calls) == seg.stats["scorer_items"]


def _model(path: Path, in_shape: list, out_type: str) -> str:
    """Sigmoid of each segment's mean, cast to `out_type` ("FLOAT", "INT64")."""
    onnx = pytest.importorskip("onnx")
    from onnx import TensorProto, helper

    out = getattr(TensorProto, out_type)
    x = helper.make_tensor_value_info("x", TensorProto.FLOAT, in_shape)
    nodes = [
        helper.make_node("Flatten", ["x"], ["flat"], axis=1),
        helper.make_node("ReduceMean", ["flat"], ["m"], axes=[1], keepdims=0),
        helper.make_node("Sigmoid", ["m"], ["s"]),
        helper.make_node("Cast", ["s"], ["y"], to=out),
    ]
    y = helper.make_tensor_value_info("y", out, [in_shape[0]])
    model = helper.make_model(helper.make_graph(nodes, "m", [x], [y]), opset_imports=[helper.make_opsetid("", 13)])
    model.ir_version = 8
    onnx.save(model, str(path))
    return str(path)


@pytest.mark.parametrize(
    ("in_shape", "out_type", "match"),
    [
        (["batch", 2**31, 3], "FLOAT", "MAX_NUM_POINTS"),
        (["batch", 0, 3], "FLOAT", "MAX_NUM_POINTS"),
        ([2**30, 1024, 3], "FLOAT", "MAX_BATCH_FLOATS"),
        (["batch", 64, 3], "INT64", r"tensor\(int64\), expected float scores"),
    ],
)
def test_r18_models_that_would_allocate_or_truncate_are_refused(
    tmp_path: Path, in_shape: list, out_type: str, match: str
) -> None:
    path = _model(tmp_path / "m.onnx", in_shape, out_type)
    with pytest.raises(ModelError, match=match):
        ptseg_rs.OnnxScorer(path)


# --- 13: integer arguments and labels ---------------------------------------------


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda p: ptseg_rs.segment(p, "geometric", min_points=-1), "min_points"),
        (lambda p: ptseg_rs.segment(p, "geometric", votes=-2), "votes"),
        (lambda p: ptseg_rs.segment(p, "geometric", seed=-1), "seed"),
        (lambda p: ptseg_rs.segment(p, "geometric", batch_size=-1), "batch_size"),
        (lambda p: ptseg_rs.segment(p, "geometric", votes=1.5), "votes"),
        (lambda p: ptseg_rs.segment(p, "geometric", seed=2**64), "seed"),
        (lambda p: ptseg_rs.segment(p, "geometric", num_points="8"), "num_points"),
        (lambda p: ptseg_rs.preprocess(p, [np.arange(3)], votes=-1), "votes"),
        (lambda p: ptseg_rs.preprocess(p, [np.arange(3)], keys=[-1]), "keys"),
        (lambda p: ptseg_rs.preprocess(p, [np.array([0.0, 0.5])]), "segments"),
        (lambda p: ptseg_rs.preprocess(p, [np.array([-1])]), "segments"),
        (lambda p: ptseg_rs.render_bev_image(p, size=-5), "size"),
        (lambda p: ptseg_rs.render_bev_image(p, size=2.5), "size"),
        (lambda p: ptseg_rs.render_bev_image(p, np.full(len(p), 0.5)), "labels"),
        (lambda p: ptseg_rs.label_colors(np.array([0.25])), "labels"),
        (lambda p: ptseg_rs.simulate(seed=-1), "seed"),
        (lambda p: ptseg_rs.frame_seed(1, -3), "index"),
        (lambda p: ptseg_rs.sampling_indices(np.zeros((1, 8, 3), np.float32), [(-2, [0.1], [4])]), "centres"),
    ],
)
def test_r18_bad_integers_name_the_argument(call, name: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InvalidArgumentError, match=name):
        call(_cloud())


@pytest.mark.parametrize("dtype", [np.complex64, str, bool, object])
def test_r18_points_must_be_numbers(dtype: type) -> None:
    # numpy would parse strings and drop imaginary parts without a word.
    pts = _cloud(20).astype(dtype)
    for call in (lambda: ptseg_rs.build_hierarchy(pts), lambda: ptseg_rs.remove_ground(pts)):
        with pytest.raises(InvalidArgumentError, match="points: expected a float array"):
            call()


def test_r18_whole_floats_are_integers() -> None:
    pts = _cloud()
    a = ptseg_rs.preprocess(pts, [np.arange(10)], num_points=16, votes=2)
    b = ptseg_rs.preprocess(pts, [np.arange(10).astype(np.float64)], num_points=16.0, votes=2.0)
    np.testing.assert_array_equal(a, b)
    assert ptseg_rs.segment(pts, "geometric", seed=np.uint8(3)).labels.shape == (len(pts),)


def test_r18_error_table_refuses_fractional_labels() -> None:
    f = ptseg_rs.simulate(3)
    pts, truth, _ = ptseg_rs.ground_truth(f.points, f.labels, f.calib).foreground()
    labels = ptseg_rs.euclidean_clusters(pts, 1.0)
    table = ptseg_rs.error_table(truth, labels.astype(np.float64))
    assert table.all == ptseg_rs.error_table(truth, labels).all
    for bad in (np.full(len(pts), 0.5), np.full(len(pts), np.nan), np.full(len(pts), -1.0)):
        with pytest.raises(InvalidArgumentError, match="labels"):
            ptseg_rs.error_table(truth, bad)


def test_r18_simulate_negative_frames_is_an_error(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["simulate", "--frames", "-5", "--out", str(tmp_path / "sim")]) == 1
    err = capsys.readouterr().err
    assert "--frames" in err and "-5" in err
    assert not (tmp_path / "sim" / "velodyne").exists()
    with pytest.raises(InvalidArgumentError, match="frames"):
        ptseg_rs.simulate_dataset(tmp_path / "lib", -5)


# --- 13: Ctrl-C -----------------------------------------------------------------

_LONG_CALL = """
import sys, time
import numpy as np
import ptseg_rs
rng = np.random.default_rng(0)
centres = rng.uniform(-300, 300, (8000, 3)).astype(np.float32)
pts = (centres[:, None, :] + rng.normal(0, 0.3, (len(centres), 40, 3))).reshape(-1, 3).astype(np.float32)
print("start", flush=True)
ptseg_rs.segment(pts, "geometric", num_points=4096, votes=4, objective="avg")
print("finished", flush=True)
"""


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child is POSIX")
def test_r18_ctrl_c_stops_a_long_segment_promptly(tmp_path: Path) -> None:
    script = tmp_path / "long.py"
    script.write_text(_LONG_CALL)
    child = subprocess.Popen(
        [sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path
    )
    assert child.stdout is not None and child.stdout.readline().strip() == "start"
    time.sleep(1.0)  # well inside the Rust call (uninterrupted it takes several seconds)
    t = time.perf_counter()
    child.send_signal(signal.SIGINT)
    out, err = child.communicate(timeout=60)
    delay = time.perf_counter() - t
    assert "finished" not in out, "the call ended before the signal: make it longer"
    assert "KeyboardInterrupt" in err and child.returncode != 0
    assert delay < 1.5, f"{delay:.2f} s from SIGINT to exit"


# --- 2: the evaluation cache ------------------------------------------------------


def test_r18_eval_cache_is_json_and_a_planted_pickle_never_runs(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    ptseg_rs.simulate_dataset(tmp_path / "sim", 2, seed=5)
    cache = tmp_path / "cache"
    argv = ["eval", str(tmp_path / "sim"), "--methods", "ec", "gt-avg", "--format", "json", "--cache", str(cache)]
    assert main(argv) == 0
    first = json.loads(capsys.readouterr().out)
    assert sorted(p.name for p in cache.iterdir() if p.is_file()) == ["000000.stats.json", "000001.stats.json"]
    # Plant what used to be loaded: a pickle that runs code, vouched for by
    # a record in the same folder, and a stats entry that is not ours.
    marker = tmp_path / "ran"

    class RunsCode:
        def __reduce__(self):  # type: ignore[no-untyped-def]
            return (exec, (f"open({str(marker)!r}, 'w').close()",))

    from ptseg_rs.stream.outputs import sha256_file

    planted = cache / "000000.pkl"
    planted.write_bytes(pickle.dumps(RunsCode()))
    rec_path = cache / ".ptseg" / "000000.json"
    rec = json.loads(rec_path.read_text())
    rec["outputs"]["000000.pkl"] = sha256_file(planted)
    rec_path.write_text(json.dumps(rec))
    bad = cache / "000001.stats.json"
    bad.write_text(json.dumps({"format": 1, "tables": {"EC(2)": [[1, 2], [0, 0, 0], []]}, "ap": {}}))
    rec_path = cache / ".ptseg" / "000001.json"
    rec = json.loads(rec_path.read_text())
    rec["outputs"]["000001.stats.json"] = sha256_file(bad)
    rec_path.write_text(json.dumps(rec))
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out) == first
    assert not marker.exists()
    # Frame 0 was skipped (its JSON entry is intact); frame 1 recomputed.
    assert "1 done, 1 skipped" in captured.err
    assert json.loads(bad.read_text())["tables"]["EC(2)"] != [[1, 2], [0, 0, 0], []]


def test_r18_cache_entries_are_checked() -> None:
    from ptseg_rs.stream.tasks import EvalStats

    f = ptseg_rs.simulate(2)
    pts, truth, _ = ptseg_rs.ground_truth(f.points, f.labels, f.calib).foreground()
    h = ptseg_rs.build_hierarchy(pts)
    stats = EvalStats()
    seg = ptseg_rs.search_scores(h, ptseg_rs.node_objectness(h, truth), "avg")
    stats.add("gt", truth, seg.labels, seg)
    doc = json.loads(json.dumps(stats.to_json()))
    back = EvalStats.from_json(doc)
    assert back.tables["gt"].all == stats.tables["gt"].all and back.ap["gt"].result() == stats.ap["gt"].result()
    for broken in (
        [],
        {**doc, "format": 0},
        {**doc, "tables": {"gt": [[1, 2, -3], [0, 0, 0], []]}},
        {**doc, "tables": {"gt": [[True, 0, 0], [0, 0, 0], []]}},
        {**doc, "tables": {"gt": [[2**70, 0, 0], [0, 0, 0], []]}},
        {**doc, "ap": {"gt": [False, [[], [[[0.5, 7, None]]]]]}},
        {**doc, "ap": {"gt": [False, [[], []]]}},
        {**doc, "worst": {"gt": "x"}},
    ):
        with pytest.raises(ptseg_rs.ParseError):
            EvalStats.from_json(broken)


# --- 11: the 3-D view -------------------------------------------------------------


def test_r18_hostile_titles_and_layer_names_cannot_break_the_page(tmp_path: Path) -> None:
    from ptseg_rs.view3d import write_html

    hostile = "<!--<script>alert(1)</script>--></script>&amp;\u2028\u2029__DATA__"
    n = 5
    out = write_html(
        tmp_path / "v.html", _cloud(n), {hostile: np.arange(n), "b</script>": np.zeros(n, int)}, title=hostile
    )
    page = out.read_text(encoding="utf-8")
    head, rest = page.split('<script id="data" type="application/json">', 1)
    data, rest = rest.split("</script>", 1)
    assert not any(c in data for c in "<>&\u2028\u2029")
    doc = json.loads(data)
    assert doc["title"] == hostile and [la["name"] for la in doc["layers"]] == [hostile, "b</script>"]
    # The page's own script follows, intact, and the title is text.
    template = (ROOT / "python" / "ptseg_rs" / "view3d.html").read_text(encoding="utf-8")
    assert rest == template.split("__DATA__</script>", 1)[1]
    assert "<" not in head.split("<title>", 1)[1].split("</title>", 1)[0]
    node = shutil.which("node")
    if node is None:
        pytest.skip("node not installed: the data is not parsed by a JavaScript engine")
    (tmp_path / "data.json").write_text(data, encoding="utf-8")
    js = "const d = JSON.parse(require('fs').readFileSync(process.argv[1], 'utf8'));"
    js += "console.log(JSON.stringify(d.title))"
    r = subprocess.run([node, "-e", js, str(tmp_path / "data.json")], capture_output=True, text=True, check=True)
    assert json.loads(r.stdout) == hostile
    script = rest.split("<script>", 1)[1].split("</script>", 1)[0]
    (tmp_path / "view.js").write_text(script, encoding="utf-8")
    subprocess.run([node, "--check", str(tmp_path / "view.js")], check=True)


def test_r18_one_nan_row_is_counted(tmp_path: Path) -> None:
    from ptseg_rs.view3d import write_html

    pts = _cloud(10).astype(np.float64)
    pts[3, 1] = np.nan
    pts[7] = np.inf
    with pytest.raises(InvalidArgumentError, match=r"2 of 10 points are not finite \(the first is row 3\)"):
        write_html(tmp_path / "v.html", pts)
    assert not list(tmp_path.iterdir())


# --- panics: the last line of defence ----------------------------------------------


@pytest.mark.parametrize("site", ["here", "detached", "pool"])
def test_r18_a_rust_panic_is_an_internal_error(site: str) -> None:
    from ptseg_rs._ptseg_rs import _panic_for_tests

    with pytest.raises(ptseg_rs.InternalError, match="panicked, a bug: .*on purpose"):
        _panic_for_tests(site)
    caught = None
    try:
        _panic_for_tests(site)
    except Exception as e:  # a PanicException is a BaseException and would escape
        caught = e
    assert isinstance(caught, PtsegError)
    assert ptseg_rs.num_threads() >= 1  # the module still works
    assert "_panic_for_tests" not in ptseg_rs.__all__


def _bindings(source: str) -> list[tuple[str, str]]:
    """(name, first body line) of every #[pyfunction] and #[pymethods] fn."""
    lines, out, methods, pending = source.split("\n"), [], None, False
    for i, line in enumerate(lines):
        s, indent = line.strip(), len(line) - len(line.lstrip())
        if s == "#[pymethods]":
            methods = -1
        elif methods == -1 and s.startswith("impl "):
            methods = indent
        elif methods is not None and methods >= 0 and s == "}" and indent == methods:
            methods = None
        pending = pending or s == "#[pyfunction]"
        m = re.match(r"(pub(\(\w+\))? )?fn (\w+)", s)
        if m and (pending or (methods is not None and methods >= 0 and indent == methods + 4)):
            pending = False
            j = i
            while not lines[j].rstrip().endswith("{"):
                j += 1
            out.append((m.group(3), lines[j + 1].strip()))
    return out


def test_r18_every_binding_is_guarded() -> None:
    found = 0
    for path in sorted((ROOT / "src" / "python").glob("*.rs")):
        for name, first in _bindings(path.read_text()):
            found += 1
            assert first.startswith("guard(||"), f"{path.name}: {name} does not run its body under guard(|| ...)"
    assert found > 100
