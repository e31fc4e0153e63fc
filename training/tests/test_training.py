"""CI for the training package: a tiny model trained for a few steps on a
small simulated set, exported, checked against torch, loaded through the
wheel's ONNX scorer and used to segment a frame."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

import ptseg_rs
from ptseg_training.cli import main
from ptseg_training.dataset import CLASSES, SourceSpec, batch_classes, build_cache, load_cache, make_batch_inputs
from ptseg_training.export import export_onnx, parity_check
from ptseg_training.model import PRESETS, build_model, count_macs, fuse_batchnorm
from ptseg_training.train import TrainConfig, load_checkpoint, train


@pytest.fixture(scope="module")
def sim_cache(tmp_path_factory):
    root = tmp_path_factory.mktemp("sim")
    ptseg_rs.simulate_dataset(root / "scenes", 4, 7)
    cache = build_cache([SourceSpec("sim", "object", str(root / "scenes"))], root / "cache", progress=False)
    return cache


def test_dataset_targets_and_inputs(sim_cache):
    frames = load_cache(sim_cache)
    assert len(frames) == 4 and all(len(f) > 0 for f in frames)
    f = frames[0]
    # Each node's class is that of the object holding most of its points.
    truth = ptseg_rs.KittiDataset(Path(sim_cache).parent / "scenes")[f.name.split("/")[1]].ground_truth()
    _, fg, _ = truth.foreground()
    inst = np.asarray(fg.point_instance)
    for seg, c in zip(f.segments(), f.node_classes(), strict=True):
        assert CLASSES[c] == fg.boxes[np.bincount(inst[seg]).argmax()].type
    assert all(len(s) >= 10 for s in f.segments())
    assert ((f.targets >= 0) & (f.targets <= 1)).all() and f.targets.max() > 0.5
    p = PRESETS["tiny"]
    x, idx, t = make_batch_inputs(frames[:2], p.num_points, p.sampling(), seed=3)
    assert x.shape == (len(t), p.num_points, 3) and idx["group1_0"].shape == (len(t), 8, 4)
    # Training inputs are exactly what the pipeline feeds a model.
    again = ptseg_rs.preprocess(f.points, f.segments(), num_points=p.num_points, seed=3, keys=list(f.keys))
    np.testing.assert_array_equal(x[: len(f)], again)


def test_cache_loads_sources_in_the_order_asked(sim_cache, tmp_path):
    # The same frames cached as two sources, filled in one order, asked for in
    # the other: the training order follows the request, not the cache history.
    root = str(Path(sim_cache).parent / "scenes")
    cache = build_cache(
        [SourceSpec(n, "object", root, ids=ids) for n, ids in (("b", ["000002"]), ("a", ["000000", "000001"]))],
        tmp_path / "cache",
        progress=False,
    )
    assert [f.name for f in load_cache(cache, ["a", "b"])] == ["a/000000", "a/000001", "b/000002"]
    assert [f.name for f in load_cache(cache)] == ["b/000002", "a/000000", "a/000001"]
    with pytest.raises(ValueError, match="no cached source c"):
        load_cache(cache, ["a", "c"])


def test_sweep_sources_sample_segment_scans_tree(tmp_path):
    ptseg_rs.simulate_dataset(tmp_path / "scenes", 2, 11, clutter=True, curbs=True)
    root = str(tmp_path / "scenes")
    cache = build_cache([SourceSpec("sweep", "object", root, scan=True)], tmp_path / "cache", progress=False)
    frame = next(iter(ptseg_rs.KittiDataset(root)))
    f = next(c for c in load_cache(cache) if c.name == f"sweep/{frame.id}")
    # The whole cloud segment_scan keeps (ground removed, bases re-attached),
    # not just the boxes' points ...
    res = ptseg_rs.segment_scan(frame.points)
    kept = frame.points[res.kept]
    np.testing.assert_array_equal(f.points, kept[:, :3])
    fg = frame.ground_truth().foreground()[0]
    assert len(f.points) > len(fg) + 10_000
    # ... its tree, rebuilt here from the sweep defaults ...
    d = ptseg_rs.SCAN_DEFAULTS
    h = ptseg_rs.build_hierarchy(kept, d["eps"], z_scale=d["z_scale"])
    np.testing.assert_array_equal(f.order, h.order)
    # ... the nodes its model scores (no small, gated or shared ones) ...
    assert len(f) == res.segmentation.stats["scorer_items"]
    sizes = np.asarray(h.sizes)[f.keys.astype(np.int64)]
    assert sizes.min() >= d["min_points"]
    # ... with the background in the targets: walls and trees score 0.
    truth = ptseg_rs.ground_truth(kept, frame.labels, frame.calib)
    np.testing.assert_array_equal(f.targets, np.asarray(ptseg_rs.node_objectness(h, truth))[f.keys.astype(np.int64)])
    assert (f.targets < 0.05).sum() > 10 and (f.targets > 0.5).sum() > 10
    # In-view only: every kept node lies in front of the camera; a changed
    # mode rebuilds the cached source.
    build_cache([SourceSpec("sweep", "object", root, scan=True, camera_fov=True)], cache, progress=False)
    g = next(c for c in load_cache(cache) if c.name == f"sweep/{frame.id}")
    assert 0 < len(g) < len(f)
    rect = frame.calib.velo_to_rect(g.points)
    for seg in g.segments():
        assert (rect[seg, 2] > 0).all() and (np.abs(rect[seg, 0]) < 0.84 * rect[seg, 2]).all()


def test_sweep_sources_sample_the_tree_they_are_given(tmp_path):
    from ptseg_training.cli import _tree_overrides
    from ptseg_training.dataset import sweep_tree_options

    ptseg_rs.simulate_dataset(tmp_path / "scenes", 1, 11, clutter=True, curbs=True)
    root = str(tmp_path / "scenes")
    tree = _tree_overrides(["base_height=0.35", "base_radius=1.5"])
    assert tree == {"base_height": 0.35, "base_radius": 1.5}
    src = [SourceSpec("sweep", "object", root, scan=True)]
    plain = load_cache(build_cache(src, tmp_path / "plain", progress=False))[0]
    based = load_cache(build_cache(src, tmp_path / "based", progress=False, tree=tree))[0]
    frame = next(iter(ptseg_rs.KittiDataset(root)))
    # The nodes segment_scan scores with those options, on its tree with bases.
    res = ptseg_rs.segment_scan(frame.points, keep_hierarchy=True, **tree)
    assert res.segmentation.hierarchy is not None
    np.testing.assert_array_equal(based.order, res.segmentation.hierarchy.order)
    assert len(based) == res.segmentation.stats["scorer_items"]
    assert not np.array_equal(based.order, plain.order)
    assert json.loads((tmp_path / "based" / "index.json").read_text())["settings"]["sweep_tree"]["base_radius"] == 1.5
    with pytest.raises(ValueError, match="unknown sweep tree options"):
        sweep_tree_options({"bogus": 1})
    with pytest.raises(SystemExit, match="--tree"):
        _tree_overrides(["bogus=1"])
    with pytest.raises(SystemExit, match="base_height"):
        _tree_overrides(["base_height=high"])
    assert _tree_overrides(["eps=3,1", "min_points=8"]) == {"eps": (3.0, 1.0), "min_points": 8}


def test_a_source_from_another_folder_is_rebuilt(tmp_path):
    for seed, name in ((3, "x"), (4, "y")):
        ptseg_rs.simulate_dataset(tmp_path / name, 1, seed)
    cache = tmp_path / "cache"
    build_cache([SourceSpec("s", "object", str(tmp_path / "x"))], cache, progress=False)
    (a,) = load_cache(cache)
    build_cache([SourceSpec("s", "object", str(tmp_path / "y"))], cache, progress=False)
    (b,) = load_cache(cache)
    assert a.name == b.name and len(a.points) != len(b.points)


def test_semantic_sources_keep_stuff_nodes_as_negatives(tmp_path):
    from ptseg_training.dataset import MAX_UNLABELED_SHARE, stuff_frames

    # A simulated sweep written as the shared semantic scans are: points and
    # learning-map classes (cars 1, persons 6 ... things; walls 13 stuff).
    f = ptseg_rs.simulate(5, clutter=True, curbs=True)
    sem = f.semantic & 0xFFFF
    learning = np.where(f.instance >= 0, 1, 13).astype(np.int32)
    learning[sem == 0] = 0
    learning[::97] = 0  # a few unlabeled returns
    np.save(tmp_path / "000001_points.npy", f.points[:, :3])
    np.save(tmp_path / "000001_labels.npy", learning[:, None])
    cache = build_cache([SourceSpec("sem", "semantic", str(tmp_path), scan=True)], tmp_path / "cache", progress=False)
    (c,) = load_cache(cache)
    assert len(c) > 20 and (c.targets == 0).all() and (c.node_classes() == -1).all()
    res = ptseg_rs.segment_scan(np.concatenate([f.points[:, :3], np.zeros((len(f.points), 1), np.float32)], 1))
    lab = learning[res.kept]
    for seg in c.segments():
        assert not np.isin(lab[seg], range(1, 9)).any()
        assert (lab[seg] == 0).mean() <= MAX_UNLABELED_SHARE
    # Fewer nodes than segment_scan scores: those holding an object are left out.
    assert len(c) < res.segmentation.stats["scorer_items"]
    with pytest.raises(ValueError, match="no scan 000002"):
        list(stuff_frames(tmp_path, ["000002"]))
    with pytest.raises(ValueError, match="no semantic scans"):
        list(stuff_frames(tmp_path / "cache"))


def test_faithful_preset_is_the_paper_network():
    p = PRESETS["faithful"]
    assert p.num_points == 1024
    assert [(lv.centres, lv.radii, lv.samples) for lv in p.levels] == [
        (512, (0.1, 0.2, 0.4), (16, 32, 128)),
        (128, (0.2, 0.4, 0.8), (32, 64, 128)),
    ]
    assert p.levels[0].mlps == ((32, 32, 64), (64, 64, 128), (64, 96, 128))
    assert p.levels[1].mlps == ((64, 64, 128), (128, 128, 256), (128, 128, 256))
    assert p.global_mlp == (256, 512, 1024) and p.fc == (512, 256) and p.dropout == 0.4
    assert 3.5e9 < count_macs(p) < 4.5e9  # ~8 GFLOP a segment
    assert count_macs(PRESETS["fast"]) < count_macs(p) / 500


def test_fused_batchnorm_matches():
    torch.manual_seed(0)
    m = build_model("tiny")
    x = torch.randn(8, 32, 3)
    idx = ptseg_rs.sampling_indices(x.numpy(), m.preset.sampling())
    args = [x] + [torch.from_numpy(idx[n]) for n in m.preset.input_names()[1:]]
    m.train()
    for _ in range(3):
        m(*args)  # move the running statistics off their initial values
    m.eval()
    with torch.no_grad():
        np.testing.assert_allclose(fuse_batchnorm(m)(*args).numpy(), m(*args).numpy(), atol=1e-5)


def test_train_export_and_segment(sim_cache, tmp_path):
    frames = load_cache(sim_cache)
    cfg = TrainConfig(preset="tiny", epochs=2, batch_size=32, seed=0, max_steps=12, progress=False, device="cpu")
    hist = train(frames[:3], frames[3:], tmp_path / "run", cfg)
    assert [e["epoch"] for e in hist["epochs"]] and np.isfinite(hist["epochs"][-1]["val_loss"])
    # Per-class validation errors: the groups' node-weighted mean is the total.
    per = hist["epochs"][-1]["val_per_class"]
    assert set(per) == {"Car", "Pedestrian", "Cyclist", "other"} and per["Car"] is not None
    counts = {k: int((batch_classes(frames[3:]) == (CLASSES.index(k) if k != "other" else -2)).sum()) for k in per}
    counts["other"] = len(batch_classes(frames[3:])) - sum(v for k, v in counts.items() if k != "other")
    total = sum(counts[k] * (per[k] or 0.0) for k in per) / sum(counts.values())
    assert total == pytest.approx(hist["epochs"][-1]["val_loss"], rel=1e-4)
    assert (tmp_path / "run" / "best.pt").exists() and (tmp_path / "run" / "last.pt").exists()
    # Same seed, same run.
    hist2 = train(frames[:3], frames[3:], tmp_path / "run2", cfg)
    assert hist2["epochs"][-1]["val_loss"] == pytest.approx(hist["epochs"][-1]["val_loss"], abs=1e-6)

    model = load_checkpoint(tmp_path / "run" / "best.pt")
    onnx_path = tmp_path / "tiny.onnx"
    diff = export_onnx(model, onnx_path)
    assert diff <= 1e-4
    assert parity_check(model, onnx_path, batch=33) <= 1e-4

    scorer = ptseg_rs.OnnxScorer(onnx_path)
    assert scorer.num_points == 32 and scorer.sampling == [tuple(lv) for lv in model.preset.sampling()]
    assert json.loads(scorer.metadata["ptseg.preset"])["name"] == "tiny"
    frame = ptseg_rs.simulate(11)
    points, truth, _ = ptseg_rs.ground_truth(frame.points, frame.labels, frame.calib).foreground()
    for objective in ("min", "avg"):
        seg = segment_with(points, onnx_path, objective)
        assert len(seg.labels) == len(points) and ((seg.scores >= 0) & (seg.scores <= 1)).all()
    # The dynamic batch: any number of segments in one call.
    x = ptseg_rs.preprocess(points, [np.arange(50), np.arange(50, 200), np.arange(7)], num_points=32)
    s = scorer(x)
    assert s.shape == (3,) and ((s >= 0) & (s <= 1)).all()


def segment_with(points, model, objective):
    return ptseg_rs.segment(points, model, objective=objective)


def test_cli_end_to_end(tmp_path):
    cache, run, out = tmp_path / "cache", tmp_path / "run", tmp_path / "m.onnx"
    assert main(["dataset", "--out", str(cache), "--sim-frames", "2", "--sim-seed", "3"]) == 0
    assert main(["train", "--data", str(cache), "--out", str(run), "--preset", "tiny", "--epochs", "1"]) == 0
    assert main(["export", str(run / "best.pt"), "--out", str(out)]) == 0
    assert ptseg_rs.OnnxScorer(out).num_points == 32


def test_reproduce_keeps_validation_and_test_scenes_out_of_training(tmp_path):
    import argparse

    from ptseg_training.cli import _reproduce_sources

    args = argparse.Namespace(
        sim_frames=2, sweep_frames=2, crowd_frames=2, people_frames=1, val_frames=1, bodies="articulated"
    )
    sources, train_names, val_names = _reproduce_sources(args, tmp_path, tmp_path / "no-shared")
    assert train_names == ["sim_train", "sweep_train", "crowd_train", "people_train"]
    assert val_names == ["sim_val", "sweep_val", "crowd_val", "people_val"]
    assert [s.scan for s in sources] == [False, False, True, True, False, False, False, False]
    # Held-out scenes are simulated for evaluation but are no source at all.
    tests = ("sim_test", "sweep_test", "crowd_test", "people_test")
    for name in tests:
        assert (tmp_path / "scenes" / name / "velodyne").is_dir()
    assert not {s.root for s in sources} & {str(tmp_path / "scenes" / n) for n in tests}
    # Crowd scenes are the street scenes of their seed plus pedestrians.
    crowd = ptseg_rs.KittiDataset(tmp_path / "scenes" / "crowd_train")["000000"].labels
    plain = ptseg_rs.simulate(ptseg_rs.frame_seed(6000, 0)).labels
    assert [x.type for x in crowd[: len(plain)]] == [x.type for x in plain] and len(crowd) > len(plain)
    # People scenes add groups of people (and prams) to their street.
    people = ptseg_rs.KittiDataset(tmp_path / "scenes" / "people_train")["000000"].labels
    plain = ptseg_rs.simulate(ptseg_rs.frame_seed(9000, 0)).labels
    assert {x.type for x in people[len(plain) :]} <= {"Pedestrian", "Cyclist", "Person_sitting", "Misc"}
    assert len(people) > len(plain) + 5


def test_the_sweep_recipe_trains_on_sweeps_only(tmp_path):
    import argparse

    from ptseg_training.cli import RECIPES, _reproduce_sources

    shared = tmp_path / "shared"
    sem = shared / "data" / "semantic" / "semantickitti"
    sem.mkdir(parents=True)
    for fid in ("000700", "000750"):
        np.save(sem / f"{fid}_points.npy", np.zeros((5, 3), np.float32))
        np.save(sem / f"{fid}_labels.npy", np.zeros((5, 1), np.int32))
    recipe = dict(RECIPES["sweep"], sweep_frames=2, val_frames=1, roadside=False)
    args = argparse.Namespace(**recipe)
    sources, train_names, val_names = _reproduce_sources(args, tmp_path, shared)
    # No foreground clouds: the sweeps, their people groups, the semantic scans.
    assert train_names == ["sweep_train", "semantic_train"] and val_names == ["sweep_val", "semantic_val"]
    assert all(s.scan for s in sources)
    assert [s.ids for s in sources if s.kind == "semantic"] == [["000700"], ["000750"]]
    g = recipe["sweep_people_groups"]
    assert {s.root for s in sources if s.kind == "object"} == {
        str(tmp_path / "scenes" / f"sweep_{k}_g{g}") for k in ("train", "val")
    }
    # Per-point instances for `ptseg eval --raw`, and the people groups.
    scene = tmp_path / "scenes" / f"sweep_test_g{g}"
    assert (scene / "labels" / "000000.label").is_file() and not (tmp_path / "scenes" / "sim_test").exists()
    labels = ptseg_rs.KittiDataset(tmp_path / "scenes" / f"sweep_train_g{g}")["000000"].labels
    plain = ptseg_rs.simulate(ptseg_rs.frame_seed(3000, 0), clutter=True, curbs=True).labels
    assert len(labels) > len(plain)


def test_reproduce_with_capsule_bodies_keeps_the_source_names(tmp_path):
    import argparse

    from ptseg_training.cli import _reproduce_sources

    args = argparse.Namespace(
        sim_frames=1, sweep_frames=0, crowd_frames=1, people_frames=0, val_frames=1, bodies="capsules"
    )
    sources, train_names, val_names = _reproduce_sources(args, tmp_path, tmp_path / "no-shared")
    # Source names are in the model's metadata: the same as before the
    # articulated bodies; only the scene folders are told apart.
    assert (train_names, val_names) == (["sim_train", "crowd_train"], ["sim_val", "crowd_val"])
    assert Path(sources[0].root).name == "sim_train_capsules"
    frame = ptseg_rs.KittiDataset(sources[0].root)["000000"]
    ref = ptseg_rs.simulate(ptseg_rs.frame_seed(0, 0), bodies="capsules")
    np.testing.assert_array_equal(frame.points, ref.points)


def test_reproduce_without_sweeps_is_the_foreground_recipe(tmp_path):
    import argparse

    from ptseg_training.cli import _reproduce_sources

    args = argparse.Namespace(
        sim_frames=2, sweep_frames=0, crowd_frames=2, people_frames=0, val_frames=1, bodies="articulated"
    )
    sources, train_names, val_names = _reproduce_sources(args, tmp_path, tmp_path / "no-shared")
    assert (train_names, val_names) == (["sim_train", "crowd_train"], ["sim_val", "crowd_val"])
    assert not any(s.scan for s in sources)
    assert not (tmp_path / "scenes" / "sweep_test").exists()


def test_augmentation_is_seeded_and_off_by_default(sim_cache):
    frames = load_cache(sim_cache)[:2]
    p = PRESETS["tiny"]
    plain, _, t = make_batch_inputs(frames, p.num_points, p.sampling(), seed=5)
    again, _, _ = make_batch_inputs(frames, p.num_points, p.sampling(), seed=5, thin=None, jitter=0.0)
    np.testing.assert_array_equal(plain, again)
    aug = [
        make_batch_inputs(frames, p.num_points, p.sampling(), seed=5, thin=(0.4, 1.0), jitter=0.01) for _ in range(2)
    ]
    np.testing.assert_array_equal(aug[0][0], aug[1][0])  # same seed, same batch
    np.testing.assert_array_equal(aug[0][2], t)  # targets unchanged
    assert not np.array_equal(aug[0][0], plain)
    # Thinning keeps at least 10 points (or all) and only points of the segment.
    from ptseg_training.dataset import _thinned

    segs = frames[0].segments()
    thin = _thinned(segs, (0.4, 1.0), np.random.default_rng(0))
    for a, b in zip(segs, thin, strict=True):
        assert min(len(a), 10) <= len(b) <= len(a) and np.isin(b, a).all()


def test_cli_lists_every_preset():
    from ptseg_training.cli import PRESET_NAMES

    assert sorted(PRESET_NAMES) == sorted(PRESETS)


def test_recipes_fill_only_the_options_left_out():
    from ptseg_training.cli import RECIPES, _apply_recipe, build_parser

    args = build_parser().parse_args(["reproduce", "--work", "w", "--recipe", "sweep", "--epochs", "3"])
    _apply_recipe(args)
    assert (args.preset, args.sweep_frames, args.epochs) == ("brisk", 120, 3)
    assert set(RECIPES["foreground"]) == set(RECIPES["sweep"])


class _RunsCode:
    """An object whose unpickling runs code: what a received checkpoint may hold."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):  # type: ignore[no-untyped-def]
        return (exec, (f"open({str(self.marker)!r}, 'w').close()",))


def test_r18_checkpoint_that_runs_code_is_refused(tmp_path):
    import pickle

    marker = tmp_path / "ran"
    path = tmp_path / "evil.pt"
    torch.save({"preset": _RunsCode(marker), "state_dict": {}}, path)
    with pytest.raises(pickle.UnpicklingError):
        load_checkpoint(path)
    assert not marker.exists()


def test_validation_report_per_class(tmp_path):
    from ptseg_training.validate import format_report, validation_report

    ptseg_rs.simulate_dataset(tmp_path / "val", 2, 21, people_groups=3)
    report = validation_report("geometric", {"val": tmp_path / "val"})
    assert set(report) == {"val", "pooled"}
    rows = report["pooled"]
    assert set(rows) == {"min", "avg", "gt-min", "gt-avg", "gt-min, nodes >= 10", "gt-avg, nodes >= 10", "best EC"}
    assert rows["avg"]["Pedestrian_objects"] > 5 and rows["avg"]["Car_objects"] > 5
    for method in rows.values():
        assert all(method[k] is None or 0.0 <= method[k] <= 100.0 for k in ("all", "Car", "Pedestrian"))
    assert rows["best EC"]["all_threshold"].startswith("EC(")
    assert "| avg |" in format_report(report)
    # segment's own keywords pass through: the same as calling it with them.
    base = validation_report("geometric", {"val": tmp_path / "val"}, seed=1, options={"votes": 2, "min_points": 15})
    frames = [f.ground_truth().foreground()[:2] for f in ptseg_rs.KittiDataset(tmp_path / "val")]
    table = ptseg_rs.ErrorTable()
    for points, truth in frames:
        seg = ptseg_rs.segment(points, "geometric", objective="avg", seed=1, votes=2, min_points=15)
        table = table.merged(ptseg_rs.error_table(truth, np.asarray(seg.labels, np.int64)))
    assert base["pooled"]["avg"]["all"] == table.all["total"]
    # Ground truth on the scored nodes only: with every node too small, no
    # root is ever split, so the search returns the coarsest level, EC(2).
    coarse = validation_report("geometric", {"val": tmp_path / "val"}, options={"min_points": 10**6})["pooled"]
    ec2 = ptseg_rs.ErrorTable()
    for points, truth in frames:
        h = ptseg_rs.build_hierarchy(points, [2.0, 1.0, 0.5, 0.25])
        ec2 = ec2.merged(ptseg_rs.error_table(truth, np.asarray(h.labels(0), np.int64)))
    for o in ("min", "avg"):
        assert coarse[f"gt-{o}, nodes >= 1000000"]["all"] == ec2.all["total"]
        assert coarse[f"gt-{o}"]["all"] == rows[f"gt-{o}"]["all"]
    assert (
        "gt-min, nodes >= 1"
        not in validation_report("geometric", {"val": tmp_path / "val"}, options={"min_points": 1})["pooled"]
    )


def test_class_weights_weigh_the_loss_of_their_nodes(sim_cache, tmp_path):
    from ptseg_training.cli import _class_weights
    from ptseg_training.train import _sample_weights

    frames = load_cache(sim_cache)
    assert _sample_weights(frames, None) is None
    w = _sample_weights(frames, {"Pedestrian": 3.0})
    assert w is not None
    classes = batch_classes(frames)
    ped = classes == CLASSES.index("Pedestrian")
    assert ped.any() and (w[ped] == 3.0).all() and (w[~ped] == 1.0).all()
    with pytest.raises(ValueError, match="unknown classes"):
        _sample_weights(frames, {"Walker": 2.0})
    with pytest.raises(ValueError, match="positive"):
        _sample_weights(frames, {"Car": 0.0})
    assert _class_weights(["Pedestrian=2", "Cyclist=1.5"]) == {"Pedestrian": 2.0, "Cyclist": 1.5}
    for bad in (["Pedestrian"], ["Walker=2"], ["Car=-1"], ["Car=x"]):
        with pytest.raises(SystemExit, match="--class-weight"):
            _class_weights(bad)
    # A weighted run trains, and differs from the plain one.
    cfg = dict(preset="tiny", epochs=1, max_steps=3, progress=False, threads=1)
    plain = train(frames, frames[:1], tmp_path / "plain", TrainConfig(**cfg))
    weighted = train(frames, frames[:1], tmp_path / "weighted", TrainConfig(**cfg, class_weights={"Pedestrian": 3.0}))
    assert plain["epochs"][0]["train_loss"] != weighted["epochs"][0]["train_loss"]


def _brute_parents(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    out = np.full(len(starts), -1, np.int64)
    for k in range(len(starts)):
        holds = (starts <= starts[k]) & (ends[k] <= ends) & (ends - starts > ends[k] - starts[k])
        if holds.any():
            cand = np.flatnonzero(holds)
            out[k] = cand[np.argmin((ends - starts)[cand])]
    return out


def test_nested_parents_match_the_hierarchy_and_brute_force():
    from ptseg_training.dataset import nested_parents

    rng = np.random.default_rng(4)
    for trial in range(5):
        pts = np.concatenate([rng.normal(c, 0.4, (60, 3)) for c in rng.uniform(-6, 6, (5, 3))]).astype(np.float32)
        h = ptseg_rs.build_hierarchy(pts, [2.0, 1.0, 0.5, 0.25])
        starts, ends = np.asarray(h.starts, np.int64), np.asarray(h.ends, np.int64)
        sizes = ends - starts
        # The hierarchy's own parent links, skipping ancestors of the same range.
        links = np.asarray(h.parents, np.int64)
        want = np.full(len(starts), -1, np.int64)
        for k in range(len(starts)):
            p = links[k]
            while p >= 0 and sizes[p] == sizes[k]:
                p = links[p]
            want[k] = p
        got = nested_parents(starts, ends)
        # Equal ranges make either twin a valid parent; compare the ranges.
        np.testing.assert_array_equal(np.where(got >= 0, starts[got], -1), np.where(want >= 0, starts[want], -1))
        np.testing.assert_array_equal(np.where(got >= 0, ends[got], -1), np.where(want >= 0, ends[want], -1))
        # A sampled subset (the cache keeps nodes of >= min_points), in shuffled order.
        keep = rng.permutation(np.flatnonzero(sizes >= 10 + 5 * trial))
        got = nested_parents(starts[keep], ends[keep])
        brute = _brute_parents(starts[keep], ends[keep])
        s, e = starts[keep], ends[keep]
        np.testing.assert_array_equal(np.where(got >= 0, (e - s)[got], -1), np.where(brute >= 0, (e - s)[brute], -1))
        assert ((got < 0) | ((s[got] <= s) & (e <= e[got]))).all()
    assert len(nested_parents(np.zeros(0), np.zeros(0))) == 0


def test_rank_loss_pairs_order_error_and_a_ranked_run(sim_cache, tmp_path):
    from ptseg_training.cli import _non_negative, _unit_interval
    from ptseg_training.dataset import batch_parents
    from ptseg_training.train import order_error, rank_loss, rank_pairs

    frames = load_cache(sim_cache)
    parents = batch_parents(frames)
    assert len(parents) == sum(len(f) for f in frames)
    # Parents index the same frame's samples, and hold their children's points.
    offset = 0
    for f in frames:
        p = parents[offset : offset + len(f)]
        inner = p >= 0
        assert ((p[inner] >= offset) & (p[inner] < offset + len(f))).all()
        q = p[inner] - offset
        assert (f.starts[q] <= f.starts[inner]).all() and (f.ends[inner] <= f.ends[q]).all()
        offset += len(f)
    t = np.concatenate([f.targets for f in frames])
    child, parent = rank_pairs(np.arange(len(t)), parents, t, 0.1)
    assert len(child) > 0 and (np.abs(t[child] - t[parent]) >= 0.1).all()
    assert len(rank_pairs(np.arange(len(t)), parents, t, 1.01)[0]) == 0
    # The targets themselves are in order; their negation is in none.
    assert order_error(t, t, parents, 0.1) == 0.0
    assert order_error(-t, t, parents, 0.1) == 1.0
    assert order_error(t, t, np.full(len(t), -1), 0.1) is None
    # The hinge: zero in order by half the gap, linear against it.
    tc, tp = torch.tensor([0.9, 0.2]), torch.tensor([0.5, 0.6])
    assert rank_loss(torch.tensor([0.8, 0.1]), torch.tensor([0.5, 0.5]), tc, tp).item() == 0.0
    loss = rank_loss(torch.tensor([0.5, 0.5]), torch.tensor([0.5, 0.5]), tc, tp).item()
    assert loss == pytest.approx(0.2)
    cfg = dict(preset="tiny", epochs=1, max_steps=3, progress=False, threads=1)
    ranked = train(frames, frames[:2], tmp_path / "ranked", TrainConfig(**cfg, rank_weight=1.0))
    rec = ranked["epochs"][0]
    assert rec["train_rank_loss"] is not None and rec["train_rank_loss"] >= 0
    assert 0 <= rec["val_order_error"] <= 1
    plain = train(frames, frames[:2], tmp_path / "plain", TrainConfig(**cfg))
    assert plain["epochs"][0]["train_rank_loss"] is None
    with pytest.raises(ValueError, match="rank_weight"):
        train(frames, frames[:1], tmp_path / "bad", TrainConfig(**cfg, rank_weight=-1.0))
    with pytest.raises(ValueError, match="rank_gap"):
        train(frames, frames[:1], tmp_path / "bad", TrainConfig(**cfg, rank_gap=2.0))
    assert _non_negative("0.5") == 0.5 and _unit_interval("1") == 1.0
    for bad, fn in (("-1", _non_negative), ("inf", _non_negative), ("x", _non_negative), ("1.5", _unit_interval)):
        with pytest.raises(Exception, match="expected"):
            fn(bad)


def test_the_embedded_models_record_the_recipes_that_rebuild_them():
    from ptseg_rs.models import default_scorer
    from ptseg_training.cli import RECIPES

    for kind, recipe in (("foreground", "foreground"), ("sweep", "sweep")):
        note = json.loads(default_scorer(kind).metadata["ptseg.training"])
        want = RECIPES[recipe]
        assert note["recipe"] == recipe
        for key in ("preset", "epochs", "real_weight"):
            assert note[key] == want[key], (kind, key)
        # `reproduce --recipe NAME` trains with the order loss the shipped model had.
        assert (note.get("rank_loss") or {}).get("weight", 0.0) == want["rank_weight"], kind
        assert note.get("min_points", 10) == 10, kind
