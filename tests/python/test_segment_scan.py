"""`segment_scan`: raw sweep to labels, stage counts, far-from-origin precision, real frames."""

from __future__ import annotations

import numpy as np
import pytest

import ptseg_rs


@pytest.fixture(scope="module")
def frame() -> ptseg_rs.SimulatedFrame:
    return ptseg_rs.simulate(5, clutter=True, max_slope=0.03)


def test_every_point_is_labelled(frame: ptseg_rs.SimulatedFrame) -> None:
    res = ptseg_rs.segment_scan(frame.points, max_range=60.0, max_z=0.5)
    s = res.stats
    n = len(frame.points)
    assert s["input"] == n
    assert s["cropped_range"] + s["cropped_height"] + s["ground"] + s["kept"] == n
    assert s["cropped_range"] > 0 and s["cropped_height"] > 0 and s["ground"] > n / 3
    assert res.labels.shape == (n,) and res.labels.dtype == np.int64
    # Settled points are kept points (the search segmented them) labelled ground.
    assert (res.labels == ptseg_rs.GROUND_LABEL).sum() == s["ground"] + s["settled"]
    assert (res.labels == ptseg_rs.CROPPED_LABEL).sum() == s["cropped_range"] + s["cropped_height"]
    assert sum(len(seg) for seg in res.segments) == s["kept"] - s["settled"]
    for k, seg in enumerate(res.segments):
        assert len(seg) and (res.labels[seg] == k).all()
    assert len(res.scores) == len(res) == s["segments"] == len(res.segment_ids)
    assert res.ground_mask.sum() == s["ground"] + s["settled"]
    assert s["total_s"] >= s["prepare_s"] > 0
    geo = res.geometry()
    assert len(geo) == len(res) and np.isfinite(geo.box_size).all()
    # Objects are mostly not ground.
    assert (res.labels[frame.instance >= 0] == ptseg_rs.GROUND_LABEL).mean() < 0.02


def test_far_from_origin_is_the_same_segmentation(frame: ptseg_rs.SimulatedFrame) -> None:
    near = ptseg_rs.segment_scan(frame.points)
    shift = np.array([4e5, 4e5, -20.0])
    far_pts = frame.points.astype(np.float64)
    far_pts[:, :3] += shift
    far = ptseg_rs.segment_scan(far_pts, origin=shift)
    np.testing.assert_array_equal(near.labels, far.labels)
    np.testing.assert_array_equal(near.scores, far.scores)
    np.testing.assert_allclose(far.geometry().box_center - shift, near.geometry().box_center, atol=1e-6)
    # Without the origin, the cloud is re-centred on its rounded median:
    # still float64-exact, but ground removal needs the sensor at the origin.
    assert far.origin == tuple(shift)


def test_no_ground_removal_and_options(frame: ptseg_rs.SimulatedFrame) -> None:
    res = ptseg_rs.segment_scan(frame.points[:20000], ground=False, objective="min", eps=[1.0, 0.5])
    assert res.stats["ground"] == 0 and res.stats["kept"] == 20000
    assert (res.labels >= 0).all()
    with pytest.raises(ptseg_rs.InvalidArgumentError):
        ptseg_rs.segment_scan(frame.points, max_range=-1.0)
    with pytest.raises(ptseg_rs.InvalidArgumentError):
        ptseg_rs.segment_scan(frame.points, objective="nope")


def test_real_frame(kitti_dir) -> None:
    pts = ptseg_rs.read_bin(kitti_dir / "velodyne" / "000001.bin")
    res = ptseg_rs.segment_scan(pts)
    assert res.stats["ground"] > 0.3 * len(pts)
    assert 20 < len(res) < 5000


def test_cli_segment_raw(tmp_path, frame: ptseg_rs.SimulatedFrame) -> None:
    import json

    from ptseg_rs.cli import main

    src = tmp_path / "sweep.pcd"
    ptseg_rs.write_points(src, frame.points)
    assert main(["segment", "--raw", str(src), "--out", str(tmp_path / "out"), "--max-range", "50"]) == 0
    labels = np.load(tmp_path / "out" / "sweep.npy")
    doc = json.loads((tmp_path / "out" / "sweep.json").read_text())
    assert labels.shape == (len(frame.points),)
    st = doc["stages"]
    assert st["cropped_range"] + st["cropped_height"] + st["ground"] + st["kept"] == len(frame.points)
    assert (labels == -1).sum() == st["ground"] + st["settled"] and (labels == -2).sum() == st["cropped_range"]
    assert len(doc["segments"]) == st["segments"] == labels.max() + 1
    seg = doc["segments"][0]
    assert set(seg["box"]) == {"center", "size", "yaw"} and len(seg["footprint"]) >= 1
    raw = np.fromfile(tmp_path / "out" / "sweep.label", dtype=np.uint32)
    assert (raw[labels == -1] == 2**32 - 1).all()


def test_default_is_the_embedded_sweep_model(frame: ptseg_rs.SimulatedFrame) -> None:
    from ptseg_rs.models import default_model_path, default_scorer

    assert default_model_path("sweep").is_file() and default_model_path("sweep") != default_model_path()
    default = ptseg_rs.segment_scan(frame.points)
    explicit = ptseg_rs.segment_scan(frame.points, default_scorer("sweep"))
    np.testing.assert_array_equal(default.labels, explicit.labels)
    np.testing.assert_array_equal(default.scores, explicit.scores)
    with pytest.raises(ValueError, match="kind"):
        default_model_path("nope")  # type: ignore[arg-type]


def test_sweep_model_beats_every_ec_level_on_held_out_simulated_sweeps() -> None:
    # Scenes of a seed no model was trained or validated on (training uses
    # 3000, validation 4000, the model card's test set 5000). The error
    # leaves out the points the ground removal took, as eval_rawscan's
    # "ground excused" rows do: what is scored is the segmentation alone.
    tables: dict[str, ptseg_rs.ErrorTable] = {}
    for i in range(3):
        f = ptseg_rs.simulate(ptseg_rs.frame_seed(6000, i), clutter=True, curbs=True)
        prep = ptseg_rs.prepare_scan(f.points)
        truth = ptseg_rs.ground_truth(prep.kept_points, f.labels, f.calib)
        runs = {f"EC({e})": ptseg_rs.euclidean_clusters(prep.kept_points, e) for e in ptseg_rs.DEFAULT_EPS}
        kept = np.flatnonzero(prep.labels != ptseg_rs.CROPPED_LABEL)
        labels = ptseg_rs.segment_scan(f.points, settle_height=0.0).labels
        assert np.array_equal(np.flatnonzero(labels >= 0), prep.kept) and len(kept) >= len(prep.kept)
        runs["sweep model"] = labels[prep.kept]
        for name, lab in runs.items():
            t = ptseg_rs.error_table(truth, np.asarray(lab, np.int64))
            tables[name] = tables[name].merged(t) if name in tables else t
    ours = tables.pop("sweep model").all["total"]
    best_ec = min(t.all["total"] for t in tables.values())
    assert ours < best_ec, (ours, {k: t.all["total"] for k, t in tables.items()})


def test_python_defaults_are_rusts(frame: ptseg_rs.SimulatedFrame) -> None:
    # segment_scan's keyword defaults are SCAN_DEFAULTS, which the extension
    # builds from Rust's ScanOptions::default() and SegmentOptions::sweep();
    # and Rust's segment_scan with those defaults labels a sweep exactly as
    # Python's does.
    import inspect

    from ptseg_rs import _ptseg_rs

    params = inspect.signature(ptseg_rs.segment_scan).parameters
    for name, value in ptseg_rs.SCAN_DEFAULTS.items():
        # None: the sweep cost with the sum objective, 0 with the others.
        expected = None if name == "segment_cost" else value
        assert params[name].default == expected, name
    d = ptseg_rs.SCAN_DEFAULTS
    assert d["ground"] is True and d["origin"] is None
    assert d["eps"] == ptseg_rs.SWEEP_EPS and d["z_scale"] == ptseg_rs.SWEEP_Z_SCALE
    assert d["objective"] == ptseg_rs.SWEEP_OBJECTIVE and d["min_points"] == ptseg_rs.SWEEP_MIN_POINTS
    assert (d["max_extent"], d["max_height"]) == (ptseg_rs.SWEEP_MAX_EXTENT, ptseg_rs.SWEEP_MAX_HEIGHT)
    assert d["share_ratio"] == ptseg_rs.SWEEP_SHARE_RATIO
    assert d["objective"] == "sum" and d["segment_cost"] == ptseg_rs.SWEEP_SEGMENT_COST
    assert (d["reattach_height"], d["reattach_radius"]) == (ptseg_rs.REATTACH_HEIGHT, ptseg_rs.REATTACH_RADIUS)
    floor = (d["reattach_floor_height"], d["reattach_floor_radius"])
    assert floor == (ptseg_rs.REATTACH_FLOOR_HEIGHT, ptseg_rs.REATTACH_FLOOR_RADIUS)
    bases = (d["base_height"], d["base_radius"], d["base_glue"])
    assert bases == (ptseg_rs.SWEEP_BASE_HEIGHT, ptseg_rs.SWEEP_BASE_RADIUS, ptseg_rs.SWEEP_BASE_GLUE)
    g = ptseg_rs.remove_ground(frame.points).bins  # the ground model's own defaults
    assert len(g["zone"]) > 0
    rust = _ptseg_rs._segment_scan_rust_defaults(frame.points)
    np.testing.assert_array_equal(ptseg_rs.segment_scan(frame.points, "geometric").labels, rust)
    # The paper's `segment` keeps its own defaults.
    seg = inspect.signature(ptseg_rs.segment).parameters
    assert seg["eps"].default == ptseg_rs.DEFAULT_EPS and seg["z_scale"].default == 1.0
    assert seg["objective"].default == "avg"


# The sweep defaults `segment_scan` hands to `segment`'s search.
SEARCH_KEYS = (
    "eps",
    "z_scale",
    "objective",
    "segment_cost",
    "fragment_radius",
    "min_points",
    "max_extent",
    "max_height",
    "share_ratio",
)


def _search_defaults() -> dict:
    return {k: ptseg_rs.SCAN_DEFAULTS[k] for k in SEARCH_KEYS}


def test_sweep_options_reach_the_search(frame: ptseg_rs.SimulatedFrame) -> None:
    prep = ptseg_rs.prepare_scan(frame.points)
    res = ptseg_rs.segment_scan(frame.points, "geometric")
    s = res.stats
    # Re-attachment is counted, and the prepare time is split.
    assert s["reattached"] == prep.counts["reattached"] > 0
    parts = s["crop_s"] + s["sensor_height_s"] + s["ground_fit_s"] + s["reattach_s"]
    assert parts <= s["prepare_s"] + 1e-3 and s["sensor_height_s"] > 0
    off = ptseg_rs.segment_scan(frame.points, "geometric", reattach_radius=0.0, reattach_floor_radius=0.0).stats
    assert off["reattached"] == 0 and off["ground"] == s["ground"] + s["reattached"]
    # The same as segment on the kept points with the sweep options.
    d = ptseg_rs.SCAN_DEFAULTS
    opts = _search_defaults()
    seg = ptseg_rs.segment(prep.kept_points, "geometric", **opts)
    np.testing.assert_array_equal(res.segmentation.labels, seg.labels)
    assert s["nodes"] == len(ptseg_rs.build_hierarchy(prep.kept_points, d["eps"], z_scale=d["z_scale"]))
    # The paper's options are one argument away.
    paper = ptseg_rs.segment_scan(frame.points, "geometric", eps=ptseg_rs.DEFAULT_EPS, z_scale=1.0)
    assert paper.stats["nodes"] == len(ptseg_rs.build_hierarchy(prep.kept_points, ptseg_rs.DEFAULT_EPS))


def test_segment_cost_follows_the_objective(frame: ptseg_rs.SimulatedFrame) -> None:
    # The sweep objective charges each segment SWEEP_SEGMENT_COST: more cost,
    # fewer segments; the plain sum (cost 0) splits the most. Another
    # objective takes no cost: segment_scan drops its default, and an
    # explicit one is refused by name.
    counts = {}
    for cost in (0.0, ptseg_rs.SWEEP_SEGMENT_COST, 0.3):
        counts[cost] = len(ptseg_rs.segment_scan(frame.points, "geometric", segment_cost=cost).segments)
    assert counts[0.0] > counts[ptseg_rs.SWEEP_SEGMENT_COST] > counts[0.3]
    default = ptseg_rs.segment_scan(frame.points, "geometric")
    assert len(default.segments) == counts[ptseg_rs.SWEEP_SEGMENT_COST]
    assert default.segmentation.objective == "sum"
    avg = ptseg_rs.segment_scan(frame.points, "geometric", objective="avg-exact")
    assert avg.segmentation.objective == "avg-exact"
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="segment_cost"):
        ptseg_rs.segment_scan(frame.points, "geometric", objective="avg", segment_cost=0.1)
    for bad in (-0.1, 1.5, float("nan")):
        with pytest.raises(ptseg_rs.InvalidArgumentError, match="segment_cost"):
            ptseg_rs.segment_scan(frame.points, "geometric", segment_cost=bad)
    # Under the cost, small nodes score 0 whatever the model declares
    # (default.onnx: 0.5, for the paper's objectives), unless given.
    from ptseg_rs.models import default_model_path

    m = ptseg_rs.OnnxScorer(default_model_path())
    a = ptseg_rs.segment_scan(frame.points, m)
    np.testing.assert_array_equal(a.labels, ptseg_rs.segment_scan(frame.points, m, small_score=0.0).labels)
    assert len(ptseg_rs.segment_scan(frame.points, m, small_score=0.5).segments) > len(a.segments)
    # search_scores takes the same cost.
    res = ptseg_rs.segment_scan(frame.points, "geometric", keep_hierarchy=True)
    h = res.segmentation.hierarchy
    flat = np.full(len(h), 0.5, np.float32)
    assert len(ptseg_rs.search_scores(h, flat, "sum", segment_cost=0.6).segments) == len(h.roots)


def test_fragments_join_a_larger_segment(frame: ptseg_rs.SimulatedFrame) -> None:
    # A segment under min_points points joins the segment of its nearest
    # point within SWEEP_FRAGMENT_RADIUS that belongs to a larger segment,
    # checked against scipy's KD-tree; the rest is the search's own result.
    from scipy.spatial import cKDTree

    off = ptseg_rs.segment_scan(frame.points, "geometric", fragment_radius=0.0)
    on = ptseg_rs.segment_scan(frame.points, "geometric")
    k, r = ptseg_rs.SWEEP_MIN_POINTS, ptseg_rs.SWEEP_FRAGMENT_RADIUS
    n = on.stats["fragments_absorbed"]
    assert n > 0 and off.stats["fragments_absorbed"] == 0
    assert len(on.segments) == len(off.segments) - n
    pts = frame.points[:, :3].astype(np.float64)
    big = [s for s in off.segments if len(s) >= k]
    big_pts = np.concatenate(big)
    owner = np.concatenate([np.full(len(s), j) for j, s in enumerate(big)])
    tree = cKDTree(pts[big_pts])
    moved = 0
    for s in off.segments:
        got = np.unique(on.labels[s])
        assert len(got) == 1  # fragments move whole
        if len(s) >= k:
            continue
        d, j = tree.query(pts[s])
        near = d <= r + 1e-6
        if near.any():
            moved += len(s)
            # The segment of the nearest large-segment point, whichever fragment point is nearest.
            target = big[owner[j[np.argmin(d)]]]
            assert on.labels[target[0]] == got[0]
        else:
            assert len(on.segments[got[0]]) == len(s)
    assert moved == on.stats["fragment_points"]
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ptseg_rs.InvalidArgumentError, match="fragment_radius"):
            ptseg_rs.segment_scan(frame.points, "geometric", fragment_radius=bad)


def test_size_gates_and_score_sharing(frame: ptseg_rs.SimulatedFrame) -> None:
    prep = ptseg_rs.prepare_scan(frame.points)
    pts = prep.kept_points
    calls: list[int] = []

    def model(batch: np.ndarray) -> np.ndarray:
        calls.append(len(batch))
        return np.full(len(batch), 0.5, np.float32)

    base = ptseg_rs.segment(pts, model, num_points=32)
    assert base.stats["nodes_gated"] == base.stats["nodes_shared"] == 0
    gated = ptseg_rs.segment(pts, model, num_points=32, max_extent=3.0, max_height=1.0)
    assert gated.stats["nodes_gated"] > 0
    assert gated.stats["scorer_items"] == base.stats["scorer_items"] - gated.stats["nodes_gated"]
    # A gated node scores 0: no chosen segment is wider than the gate unless
    # it is a leaf of the search (small nodes are never split).
    shared = ptseg_rs.segment(pts, model, num_points=32, share_ratio=0.9)
    assert shared.stats["nodes_shared"] > 0
    assert shared.stats["scorer_items"] == base.stats["scorer_items"] - shared.stats["nodes_shared"]
    for bad in (dict(max_extent=-1.0), dict(max_height=float("nan")), dict(share_ratio=1.5), dict(z_scale=0.0)):
        with pytest.raises(ptseg_rs.InvalidArgumentError):
            ptseg_rs.segment(pts, model, num_points=32, **bad)


def _bases_reference(
    xyz: np.ndarray, bases: np.ndarray, eps: list[float], radius: float, glue: float, zs: float
) -> list[np.ndarray]:
    """Bases by scipy: raised points clustered per threshold, each base with
    its nearest raised point within `radius` and every raised point within
    `glue`, the others among themselves."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    s = np.asarray(xyz[:, :3], np.float32).copy()
    s[:, 2] *= np.float32(zs)
    s = s.astype(np.float64)
    raised, low = np.flatnonzero(~bases), np.flatnonzero(bases)
    d, j = cKDTree(s[raised]).query(s[low], distance_upper_bound=radius)
    follows = np.isfinite(d)
    alone = low[~follows]
    touch = cKDTree(s[low]).query_ball_tree(cKDTree(s[raised]), glue) if glue > 0 else [[] for _ in low]
    tr = np.concatenate([np.full(len(t), b) for b, t in zip(low, touch, strict=True)] + [np.zeros(0)]).astype(np.int64)
    tc = raised[np.concatenate([np.asarray(t, np.int64) for t in touch] + [np.zeros(0, np.int64)])]
    out = []
    for e in eps:
        rows, cols = [], []
        for group in (raised, alone):
            pairs = cKDTree(s[group]).query_pairs(e, output_type="ndarray")
            rows.append(group[pairs[:, 0]])
            cols.append(group[pairs[:, 1]])
        rows += [low[follows], tr]
        cols += [raised[j[follows]], tc]
        r, c = np.concatenate(rows), np.concatenate(cols)
        graph = coo_matrix((np.ones(len(r)), (r, c)), shape=(len(s), len(s)))
        out.append(connected_components(graph, directed=False)[1])
    return out


def _same_partition(a: np.ndarray, b: np.ndarray) -> bool:
    pairs = np.unique(np.stack([a, b], axis=1), axis=0)
    return len(pairs) == len(np.unique(a)) == len(np.unique(b))


def test_bases_link_only_through_raised_points_as_scipy_says() -> None:
    rng = np.random.default_rng(3)
    eps = [1.5, 0.8, 0.4, 0.2]
    for trial in range(6):
        xyz = rng.uniform([0, 0, 0], [6, 6, 1.5], size=(300, 3)).astype(np.float32)
        heights = xyz[:, 2] - 0.05
        radius, zs = [0.3, 0.6, 1.0][trial % 3], [1.0, 0.5][trial % 2]
        glue = [0.0, 0.25, radius][trial % 3]
        seg = ptseg_rs.segment(
            xyz,
            "geometric",
            eps=eps,
            z_scale=zs,
            keep_hierarchy=True,
            heights=heights,
            base_height=0.35,
            base_radius=radius,
            base_glue=glue,
        )
        h = seg.hierarchy
        assert h is not None
        want = _bases_reference(xyz, heights < 0.35, eps, radius, glue, zs)
        for level, w in enumerate(want):
            assert _same_partition(np.asarray(h.labels(level)), w), (trial, level)


def test_a_ground_strip_no_longer_joins_two_objects() -> None:
    # Two 0.5 m blocks 2.5 m apart on a dense strip 0.05 m above the road.
    g = np.stack(np.meshgrid(np.arange(5) * 0.1, np.arange(5) * 0.1, np.arange(5) * 0.1 + 0.4), -1).reshape(-1, 3)
    strip = np.stack([np.linspace(0.3, 3.2, 60), np.zeros(60), np.full(60, 0.05)], 1)
    xyz = np.concatenate([g, g + [3.0, 0, 0], strip]).astype(np.float32)
    heights = xyz[:, 2].copy()
    plain = ptseg_rs.segment(xyz, "geometric", eps=[1.0, 0.5, 0.25], keep_hierarchy=True)
    assert plain.hierarchy is not None and len(plain.hierarchy.roots) == 1
    based = ptseg_rs.segment(
        xyz, "geometric", eps=[1.0, 0.5, 0.25], keep_hierarchy=True, heights=heights, base_height=0.2, base_radius=0.5
    )
    assert based.hierarchy is not None
    fine = np.asarray(based.hierarchy.labels(2))
    assert fine[0] != fine[125], "the blocks stay apart"
    # Off: no heights, or either option 0.
    for kw in ({}, {"heights": heights, "base_radius": 0.5}, {"heights": heights, "base_height": 0.2}):
        again = ptseg_rs.segment(xyz, "geometric", eps=[1.0, 0.5, 0.25], keep_hierarchy=True, **kw)
        np.testing.assert_array_equal(again.labels, plain.labels)


def test_bad_heights_and_base_options_are_named() -> None:
    xyz = np.random.default_rng(0).uniform(0, 3, size=(50, 3)).astype(np.float32)
    h = np.zeros(50, np.float32)
    with pytest.raises(ptseg_rs.InvalidArgumentError, match=r"heights.*49 heights for 50 points"):
        ptseg_rs.segment(xyz, "geometric", heights=h[1:], base_height=0.3, base_radius=1.0)
    bad = h.copy()
    bad[7] = np.nan
    with pytest.raises(ptseg_rs.InvalidArgumentError, match=r"heights.*NaN at point 7"):
        ptseg_rs.segment(xyz, "geometric", heights=bad, base_height=0.3, base_radius=1.0)
    with pytest.raises(ptseg_rs.InvalidArgumentError, match=r"heights.*shape"):
        ptseg_rs.segment(xyz, "geometric", heights=h.reshape(5, 10), base_height=0.3, base_radius=1.0)
    for name in ("base_height", "base_radius", "base_glue"):
        with pytest.raises(ptseg_rs.InvalidArgumentError, match=name):
            ptseg_rs.segment(xyz, "geometric", heights=h, **{name: -1.0})
    with pytest.raises(ptseg_rs.InvalidArgumentError, match=r"base_glue.*from 0 to base_radius"):
        ptseg_rs.segment(xyz, "geometric", heights=h, base_height=0.3, base_radius=0.5, base_glue=0.6)


def test_segment_scan_passes_the_kept_heights(frame: ptseg_rs.SimulatedFrame) -> None:
    prep = ptseg_rs.prepare_scan(frame.points, estimate_sensor_height=True)
    g = ptseg_rs.remove_ground(frame.points, sensor_height=prep.sensor_height)
    assert prep.kept_heights is not None
    np.testing.assert_array_equal(prep.kept_heights, np.asarray(g.height)[prep.kept])
    assert ptseg_rs.prepare_scan(frame.points, ground=False).kept_heights is None
    opts = {"base_height": 0.3, "base_radius": 1.0}
    res = ptseg_rs.segment_scan(frame.points, "geometric", **opts)
    seg = ptseg_rs.segment(
        prep.kept_points, "geometric", warn_sweep=False, heights=prep.kept_heights, **_search_defaults(), **opts
    )
    np.testing.assert_array_equal(res.segmentation.labels, seg.labels)
    assert not np.array_equal(res.labels, ptseg_rs.segment_scan(frame.points, "geometric").labels)


def test_settling_takes_the_low_points_of_background_segments_only(frame: ptseg_rs.SimulatedFrame) -> None:
    d = ptseg_rs.SCAN_DEFAULTS
    on = ptseg_rs.segment_scan(frame.points)
    off = ptseg_rs.segment_scan(frame.points, settle_height=0.0)
    # The search is the same; off settles nothing.
    np.testing.assert_array_equal(on.segmentation.labels, off.segmentation.labels)
    assert off.stats["settled"] == 0 and on.stats["settled"] > 0
    # The rule from its definition, in numpy, on the search's segments.
    prep = ptseg_rs.prepare_scan(frame.points, estimate_sensor_height=True, surface=True)
    assert ptseg_rs.prepare_scan(frame.points).kept_surface_heights is None  # measured only when asked
    np.testing.assert_array_equal(prep.kept, on.kept)
    seg = on.segmentation
    lab, scores, xy = np.asarray(seg.labels), np.asarray(seg.scores), prep.kept_points[:, :2].astype(np.float64)
    lo = np.full((len(scores), 2), np.inf)
    hi = np.full((len(scores), 2), -np.inf)
    np.minimum.at(lo, lab, xy)
    np.maximum.at(hi, lab, xy)
    background = (scores < d["settle_score"]) | (np.hypot(*(hi - lo).T) > d["settle_extent"])
    want = background[lab] & (prep.kept_surface_heights < d["settle_height"])
    settled = on.labels[on.kept] == ptseg_rs.GROUND_LABEL
    np.testing.assert_array_equal(settled, want)
    # Every other point keeps its segment, renumbered past the segments
    # that settled whole; the scores follow.
    rest = ~settled
    np.testing.assert_array_equal(on.segment_ids[on.labels[on.kept][rest]], off.labels[off.kept][rest])
    np.testing.assert_array_equal(on.scores, off.scores[on.segment_ids])
    assert len(off.segment_ids) == len(off) and len(on) <= len(off)
    # Settled points never come from an object's segment.
    assert not (settled & ~background[lab]).any()
    assert len(on.geometry()) == len(on)


def test_bad_settle_options_are_named_before_any_work() -> None:
    pts = ptseg_rs.simulate(1).points
    for name, value in (("settle_height", -0.1), ("settle_height", float("nan")), ("settle_score", float("inf"))):
        with pytest.raises(ptseg_rs.InvalidArgumentError, match=name):
            ptseg_rs.segment_scan(pts, "geometric", **{name: value})
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="settle_extent"):
        ptseg_rs.segment_scan(pts, "geometric", settle_extent=0.0)
    with pytest.raises(ptseg_rs.InvalidArgumentError, match="labels"):
        ptseg_rs._ptseg_rs.settle_points(
            np.zeros((2, 3), np.float32), [0.0, 0.0], [0, 3], [0.5], height=0.2, score=0.03, extent=10.0
        )
