"""``ptseg-train``: build datasets, train, export, and rebuild the default
model in one command (``reproduce``)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path

__all__ = ["main", "DEFAULT_TRAIN_IDS", "DEFAULT_HELDOUT_IDS"]

# The presets of ptseg_training.model, without importing torch for --help.
PRESET_NAMES = ["brisk", "compact", "faithful", "fast", "lean", "tiny"]

# The 8 shared KITTI object frames: three for training, five held out.
DEFAULT_TRAIN_IDS = ("000000", "000001", "000002")
DEFAULT_HELDOUT_IDS = ("000007", "000010", "000021", "000114", "004139")
# Simulated sets: seeds of the training, validation and held-out test scenes;
# foreground scenes have no clutter, sweep scenes have walls, poles, trees
# and curbs (the raw-scan case).
SIM_TRAIN_SEED, SIM_VAL_SEED, SIM_TEST_SEED = 0, 1_000, 2_000
SWEEP_TRAIN_SEED, SWEEP_VAL_SEED, SWEEP_TEST_SEED = 3_000, 4_000, 5_000
# Foreground scenes with pedestrian crowds as well (`simulate(crowds=...)`):
# the dense groups that the street scenes' pairs and triples don't cover.
CROWD_TRAIN_SEED, CROWD_VAL_SEED, CROWD_TEST_SEED = 6_000, 7_000, 8_000
CROWDS_PER_SCENE = 2
# Foreground scenes with groups of people (`simulate(people_groups=...)`):
# side by side, queues, cyclists among pedestrians, prams, seated rows.
PEOPLE_TRAIN_SEED, PEOPLE_VAL_SEED, PEOPLE_TEST_SEED = 9_000, 10_000, 11_000
PEOPLE_GROUPS_PER_SCENE = 5
# Sweeps (the sweep recipe): groups of people per scene, and the real
# semantic scans (../shared/data/semantic/semantickitti: no instances, so
# only their nodes of stuff points, as negatives) for training and
# validation.
SWEEP_PEOPLE_GROUPS = 3
SEMANTIC_TRAIN_IDS, SEMANTIC_VAL_IDS = ("000700",), ("000750",)
# The embedded models (see python/ptseg_rs/models/MODEL_CARD.md): the
# defaults `reproduce --recipe NAME` fills in for the options left out.
RECIPES: dict[str, dict[str, object]] = {
    "foreground": {
        "out": "python/ptseg_rs/models/default.onnx",
        "preset": "fast",
        "sim_frames": 250,
        "sweep_frames": 0,
        "crowd_frames": 250,
        "people_frames": 250,
        "bodies": "articulated",
        "real_weight": 1,
        "epochs": 10,
        "small_score": 0.5,
        "sweep_people_groups": 0,
        "roadside": False,
        "semantic": False,
        "rank_weight": 0.0,
    },
    "sweep": {
        "out": "python/ptseg_rs/models/sweep.onnx",
        "preset": "brisk",
        "sim_frames": 0,
        "sweep_frames": 120,
        "crowd_frames": 0,
        "people_frames": 0,
        "bodies": "articulated",
        "real_weight": 2,
        "epochs": 12,
        "small_score": -1.0,
        "sweep_people_groups": SWEEP_PEOPLE_GROUPS,
        "roadside": False,
        "semantic": True,
        "rank_weight": 2.0,
    },
}


def _sources(args: argparse.Namespace):
    from .dataset import SourceSpec

    out = []
    for spec in args.kitti or []:
        root, _, ids = spec.partition(":")
        name = args.name or f"kitti_{Path(root).parent.name or 'object'}"
        out.append(SourceSpec(name, "object", root, ids.split(",") if ids else None))
    for spec in args.tracking or []:
        root, _, seq = spec.partition(":")
        out.append(SourceSpec(f"tracking_{seq or '0000'}", "tracking", root, sequence=seq or "0000"))
    for spec in getattr(args, "source", None) or []:
        out.append(SourceSpec(args.name or Path(spec).stem or "source", "stream", spec))
    return out


def _simulate(
    folder: Path,
    frames: int,
    seed: int,
    progress: bool = True,
    sweep: bool = False,
    crowds: int = 0,
    people_groups: int = 0,
    bodies: str = "articulated",
    roadside: bool = False,
) -> Path:
    from tqdm import tqdm

    import ptseg_rs

    have = folder / "velodyne"
    if have.is_dir() and len(list(have.glob("*.bin"))) >= frames:
        return folder
    bar = tqdm(total=frames, desc=f"simulate seed {seed}", disable=not progress, leave=False)
    ptseg_rs.simulate_dataset(
        folder,
        frames,
        seed,
        progress=lambda d, t: bar.update(d - bar.n),
        clutter=sweep,
        curbs=sweep,
        crowds=crowds,
        people_groups=people_groups,
        bodies=bodies,
        # Sweeps also get per-point instances: `ptseg eval --raw` reads them.
        semantic=sweep,
        **({"roadside": True} if roadside else {}),
    )
    bar.close()
    return folder


def _cmd_dataset(args: argparse.Namespace) -> int:
    from .dataset import SourceSpec, build_cache

    sources = _sources(args)
    if args.sim_frames:
        folder = Path(args.sim_dir or Path(args.out) / "scenes" / f"sim_{args.sim_seed}")
        sim = _simulate(folder, args.sim_frames, args.sim_seed)
        sources.append(SourceSpec(args.name or f"sim_{args.sim_seed}", "object", str(sim)))
    if not sources:
        raise SystemExit("nothing to build: give --kitti, --tracking, --source or --sim-frames")
    build_cache(sources, args.out, weighted=not args.vanilla_iou)
    print(f"cached {', '.join(s.name for s in sources)} in {args.out}")
    return 0


def _train_config(args: argparse.Namespace, **extra):
    """The options `train` and `reproduce` share, plus `extra`."""
    from .train import TrainConfig

    return TrainConfig(
        preset=args.preset,
        epochs=args.epochs,
        seed=args.seed,
        device=args.device,
        threads=args.threads,
        thin=tuple(args.thin) if args.thin else None,
        jitter=args.jitter,
        class_weights=_class_weights(getattr(args, "class_weight", None)),
        rank_weight=args.rank_weight or 0.0,
        rank_gap=args.rank_gap,
        **extra,
    )


def _class_weights(items: Sequence[str] | None) -> dict[str, float] | None:
    """``--class-weight NAME=W`` as `TrainConfig.class_weights`."""
    from .dataset import CLASSES

    out: dict[str, float] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        try:
            weight = float(value)
        except ValueError:
            weight = float("nan")
        if not sep or name not in CLASSES or not (weight > 0 and weight < float("inf")):
            raise SystemExit(
                f"--class-weight: expected NAME=W with NAME one of {', '.join(CLASSES)} and W > 0, got {item!r}"
            )
        out[name] = weight
    return out or None


def _augment_args(s: argparse.ArgumentParser) -> None:
    s.add_argument(
        "--thin",
        type=float,
        nargs=2,
        default=None,
        metavar=("LO", "HI"),
        help="augmentation: keep a random fraction in [LO, HI] of each segment's points",
    )
    s.add_argument("--jitter", type=float, default=0.0, help="augmentation: Gaussian jitter (m) on the inputs")
    s.add_argument(
        "--class-weight",
        nargs="+",
        default=None,
        metavar="NAME=W",
        help="loss weight of the nodes of a class (its majority object's), e.g. Pedestrian=2; default 1",
    )
    s.add_argument(
        "--rank-weight",
        type=_non_negative,
        default=None,
        metavar="W",
        help="weight of a hinge loss on the order of each node and its parent, beside the MSE "
        "(default: the recipe's, 2 for sweep, else 0: off)",
    )
    s.add_argument(
        "--rank-gap",
        type=_unit_interval,
        default=0.1,
        metavar="G",
        help="least target gap of a (node, parent) pair the order loss takes (default 0.1)",
    )


def _at_least_two(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        v = 0
    if v < 2:
        raise argparse.ArgumentTypeError(f"expected a whole number of points >= 2, got {text!r}")
    return v


def _non_negative(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not (0 <= v < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return v


def _unit_interval(text: str) -> float:
    v = _non_negative(text)
    if v > 1:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1], got {text!r}")
    return v


def _cmd_train(args: argparse.Namespace) -> int:
    from .dataset import load_cache
    from .train import train

    tr = load_cache(args.data, args.train_sources)
    va = load_cache(args.data, args.val_sources) if args.val_sources else []
    n_tr, n_va = sum(len(f) for f in tr), sum(len(f) for f in va)
    print(f"training on {n_tr} segments of {len(tr)} frames, validating on {n_va}")
    cfg = _train_config(args, batch_size=args.batch_size, lr=args.lr, max_steps=args.max_steps)
    train(tr, va, args.out, cfg)
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from .export import export_onnx
    from .train import load_checkpoint

    model = load_checkpoint(args.checkpoint)
    meta = {"ptseg.training": args.note} if args.note else None
    diff = export_onnx(model, args.out, metadata=meta)
    size = Path(args.out).stat().st_size / 1e6
    print(f"wrote {args.out} ({size:.2f} MB); onnxruntime vs torch max |diff| {diff:.2e}")
    return 0


def _scene_tags(args: argparse.Namespace) -> tuple[str, str]:
    """The suffixes of the scene folders: foreground and sweep scenes. Scenes
    of the first simulator's bodies, and sweeps of another make, carry one,
    so one work folder holds each kind apart (source names do not: they are
    part of the model's metadata)."""
    btag = "" if args.bodies == "articulated" else f"_{args.bodies}"
    groups = getattr(args, "sweep_people_groups", None) or 0
    stag = btag + (f"_g{groups}" if groups else "") + ("_roadside" if getattr(args, "roadside", None) else "")
    return btag, stag


def _reproduce_sources(args: argparse.Namespace, work: Path, shared: Path) -> tuple[list, list[str], list[str]]:
    """The sources of an embedded model: the simulated and real sets as
    foreground (the paper's protocol) and, with ``args.sweep_frames``, also
    as ground-removed sweeps (what `segment_scan` meets). Returns (sources,
    training names, validation names)."""
    from .dataset import SourceSpec

    scenes = work / "scenes"
    bodies = args.bodies
    btag, stag = _scene_tags(args)
    crowd_val = args.val_frames if args.crowd_frames else 0
    people_val = args.val_frames if args.people_frames else 0
    # Foreground clouds (the paper's protocol) are trained on unless only
    # sweeps are asked for.
    foreground = bool(args.sim_frames) or not args.sweep_frames
    groups = getattr(args, "sweep_people_groups", None) or 0
    roadside = bool(getattr(args, "roadside", None))
    # (name, seed, frames, sweep, crowds per scene, people groups per scene)
    sim = [
        ("sim_train", SIM_TRAIN_SEED, args.sim_frames, False, 0, 0),
        ("sim_val", SIM_VAL_SEED, args.val_frames if foreground else 0, False, 0, 0),
        ("sweep_train", SWEEP_TRAIN_SEED, args.sweep_frames, True, 0, groups),
        ("sweep_val", SWEEP_VAL_SEED, args.val_frames if args.sweep_frames else 0, True, 0, groups),
    ]
    crowds = [
        ("crowd_train", CROWD_TRAIN_SEED, args.crowd_frames, False, CROWDS_PER_SCENE, 0),
        ("crowd_val", CROWD_VAL_SEED, crowd_val, False, CROWDS_PER_SCENE, 0),
        ("people_train", PEOPLE_TRAIN_SEED, args.people_frames, False, 0, PEOPLE_GROUPS_PER_SCENE),
        ("people_val", PEOPLE_VAL_SEED, people_val, False, 0, PEOPLE_GROUPS_PER_SCENE),
    ]

    def simulated(table: list) -> list:
        return [
            SourceSpec(
                name,
                "object",
                str(
                    _simulate(
                        scenes / f"{name}{stag if sweep else btag}",
                        n,
                        seed,
                        sweep=sweep,
                        crowds=c,
                        people_groups=g,
                        bodies=bodies,
                        roadside=sweep and roadside,
                    )
                ),
                scan=sweep,
            )
            for name, seed, n, sweep, c, g in table
            if n > 0
        ]

    sources = simulated(sim)
    # Held out, for `ptseg eval` and benches/python/eval_rawscan.py only.
    if foreground:
        _simulate(scenes / f"sim_test{btag}", args.val_frames, SIM_TEST_SEED, bodies=bodies)
    if args.sweep_frames:
        _simulate(
            scenes / f"sweep_test{stag}",
            args.val_frames,
            SWEEP_TEST_SEED,
            sweep=True,
            people_groups=groups,
            bodies=bodies,
            roadside=roadside,
        )
    if args.crowd_frames:
        _simulate(
            scenes / f"crowd_test{btag}", args.val_frames, CROWD_TEST_SEED, crowds=CROWDS_PER_SCENE, bodies=bodies
        )
    if args.people_frames:
        _simulate(
            scenes / f"people_test{btag}",
            args.val_frames,
            PEOPLE_TEST_SEED,
            people_groups=PEOPLE_GROUPS_PER_SCENE,
            bodies=bodies,
        )
    kitti = shared / "data" / "kitti" / "training"
    tracking = shared / "data" / "kitti_tracking" / "training"
    for scan in [False] * foreground + [True] * bool(args.sweep_frames):
        tag = "_sweep" if scan else ""
        if tracking.is_dir():
            sources.append(
                SourceSpec(
                    f"tracking_0001{tag}", "tracking", str(tracking), sequence="0001", scan=scan, camera_fov=scan
                )
            )
        if kitti.is_dir():
            sources.append(
                SourceSpec(f"kitti{tag}", "object", str(kitti), ids=list(DEFAULT_TRAIN_IDS), scan=scan, camera_fov=scan)
            )
    semantic = shared / "data" / "semantic" / "semantickitti"
    if getattr(args, "semantic", None) and semantic.is_dir():
        for name, ids in (("semantic_train", SEMANTIC_TRAIN_IDS), ("semantic_val", SEMANTIC_VAL_IDS)):
            sources.append(SourceSpec(name, "semantic", str(semantic), ids=list(ids), scan=True))
    # The crowd scenes come after the real frames: the order frames are
    # trained in, which the shipped default.onnx was trained with.
    sources += simulated(crowds)
    if kitti.is_dir():
        (work / "heldout.txt").write_text("\n".join(DEFAULT_HELDOUT_IDS) + "\n")
    val = [s.name for s in sources if s.name.endswith("_val")]
    return sources, [s.name for s in sources if s.name not in val], val


def export_metadata(
    args: argparse.Namespace, train_names: Sequence[str], val_names: Sequence[str], best_epoch: int
) -> dict[str, str]:
    """The metadata `reproduce` writes into the model besides the preset's:
    the recipe as a note (``ptseg.training``) and, where the recipe sets
    one, the score of the nodes too small to score (``ptseg.small_score``)
    and, for a model trained on nodes other than segment's default of 10
    points or more, that size (``ptseg.min_points``); `ptseg_rs.segment`
    takes both when not told otherwise."""
    small = args.small_score if args.small_score is not None and args.small_score >= 0 else None
    note = {
        "recipe": args.recipe,
        "preset": args.preset,
        "sources": list(train_names),
        "validation": list(val_names),
        "sim_frames": args.sim_frames,
        "sweep_frames": args.sweep_frames,
        "crowd_frames": args.crowd_frames,
        "people_frames": args.people_frames,
        "bodies": args.bodies,
        "sweep_people_groups": args.sweep_people_groups,
        "roadside": args.roadside,
        "semantic": args.semantic,
        "real_weight": args.real_weight,
        "thin": args.thin,
        "jitter": args.jitter,
        "epochs": args.epochs,
        "best_epoch": best_epoch,
        "seed": args.seed,
    }
    tree = _tree_overrides(getattr(args, "tree", None))
    if tree:
        note["tree"] = tree
    weights = _class_weights(getattr(args, "class_weight", None))
    if weights:
        note["class_weights"] = weights
    declared = _declared_min_points(args)
    if declared is not None:
        note["min_points"] = declared
    if args.rank_weight:
        note["rank_loss"] = {"weight": args.rank_weight, "gap": args.rank_gap}
    if small is not None:
        note["small_score"] = small
    meta = {"ptseg.training": json.dumps(note)}
    if small is not None:
        meta["ptseg.small_score"] = repr(float(small))
    if declared is not None:
        meta["ptseg.min_points"] = str(declared)
    return meta


def _declared_min_points(args: argparse.Namespace) -> int | None:
    """``--min-points`` when it is not `segment`'s default: what the model
    declares (``ptseg.min_points``) and its cache is named by."""
    import ptseg_rs

    return args.min_points if args.min_points != ptseg_rs.DEFAULT_MIN_POINTS else None


def _tree_overrides(items: Sequence[str] | None) -> dict[str, object]:
    """``--tree KEY=VALUE`` as segment_scan options: numbers, or comma lists
    of numbers (``eps``); unknown keys and bad values raise SystemExit."""
    from .dataset import SWEEP_TREE_KEYS

    out: dict[str, object] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or key not in SWEEP_TREE_KEYS:
            raise SystemExit(f"--tree: expected KEY=VALUE with KEY one of {', '.join(SWEEP_TREE_KEYS)}, got {item!r}")
        try:
            nums = [float(v) for v in value.split(",")]
        except ValueError:
            raise SystemExit(f"--tree {key}: expected a number or comma-separated numbers, got {value!r}") from None
        out[key] = tuple(nums) if key == "eps" else int(nums[0]) if key == "min_points" else nums[0]
    return out


def _apply_recipe(args: argparse.Namespace) -> None:
    """Fills the options left out (None) from ``RECIPES[args.recipe]``."""
    for key, value in RECIPES[args.recipe].items():
        if getattr(args, key) is None:
            setattr(args, key, value)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    """Simulated scenes + the shared real frames -> cache -> train -> export.
    The checkpoint is the epoch with the lowest validation loss on the
    simulated validation scenes; no held-out frame takes part in any choice."""
    from .dataset import build_cache, load_cache
    from .export import export_onnx
    from .train import load_checkpoint, train

    t0 = time.perf_counter()
    _apply_recipe(args)
    work = Path(args.work)
    sources, train_names, val_names = _reproduce_sources(args, work, Path(args.shared))
    tree = _tree_overrides(args.tree)
    # A cache per tree: the sweep nodes depend on it.
    name = "cache" if args.bodies == "articulated" else f"cache_{args.bodies}"
    name += "".join(f"_{k}-{','.join(map(str, v)) if isinstance(v, tuple) else v}" for k, v in sorted(tree.items()))
    if _declared_min_points(args) is not None:
        name += f"_mp{args.min_points}"
    cache = build_cache(sources, work / name, tree=tree, min_points=args.min_points)
    tr, va = load_cache(cache, train_names), load_cache(cache, val_names)
    # Real frames are few next to the simulated ones: optionally repeat them.
    tr += [f for f in tr if not f.name.startswith(("sim_", "sweep_", "crowd_", "people_"))] * (args.real_weight - 1)
    n_tr, n_va = sum(len(f) for f in tr), sum(len(f) for f in va)
    print(f"training on {n_tr} segments ({', '.join(train_names)}); validating on {n_va} ({', '.join(val_names)})")
    cfg = _train_config(args)
    run = work / args.run
    train(tr, va, run, cfg)
    model = load_checkpoint(run / "best.pt")
    history = json.loads((run / "history.json").read_text())
    best = min(history["epochs"], key=lambda e: e["val_loss"])
    diff = export_onnx(model, args.out, metadata=export_metadata(args, train_names, val_names, best["epoch"]))
    per = best.get("val_per_class") or {}
    per_text = ", ".join(f"{k} {v:.4f}" for k, v in per.items() if v is not None)
    print(
        f"wrote {args.out}; parity {diff:.2e}; best epoch {best['epoch']} val mse {best['val_loss']:.4f}"
        + (f" ({per_text})" if per_text else "")
    )
    # The per-class segmentation error on the foreground validation scenes:
    # what the model card's selection rules compare.
    tag = "" if args.bodies == "articulated" else f"_{args.bodies}"
    folders = _validation_folders(work, [f"{n}{tag}" for n in val_names if not n.startswith("sweep_")])
    if folders:
        # The model declares its min_points, which the report's segment takes.
        _report_validation(args.out, folders, run / "validation.json")
    kitti = Path(args.shared) / "data" / "kitti" / "training"
    print(f"evaluate: ptseg eval {kitti} --split {work / 'heldout.txt'} --model {args.out}")
    print(f"          ptseg eval {work / 'scenes' / 'sim_test'} --model {args.out}")
    if args.sweep_frames:
        # The sweep recipe's selection figure (MODEL_CARD.md): the
        # floor-trimmed total on the validation sweeps.
        val = work / "scenes" / f"sweep_val{_scene_tags(args)[1]}"
        if tree:
            opts = " ".join(f"{k}={v}" for k, v in tree.items())
            print(f"validate: benches/python/eval_bases.py --model {args.out} (segment_scan with {opts}; {val})")
        else:
            print(f"validate: ptseg eval --raw {val} --model {args.out}")
    print(f"done in {time.perf_counter() - t0:.0f} s")
    return 0


def _validation_folders(work: Path, names: Sequence[str]) -> dict[str, Path]:
    return {n: work / "scenes" / n for n in names if (work / "scenes" / n / "velodyne").is_dir()}


def _report_validation(
    model: object,
    folders: dict[str, Path],
    out: Path | None,
    *,
    seed: int = 0,
    options: dict[str, object] | None = None,
) -> dict:
    from .validate import format_report, validation_report

    report = validation_report(model, folders, seed=seed, options=options)
    print(format_report(report))
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(report, indent=1))
        print(f"\nwrote {out}")
    return report


def _cmd_validate(args: argparse.Namespace) -> int:
    """Per-class validation errors of a model on a work folder's scenes."""
    work = Path(args.work)
    names = args.sources or sorted(
        p.name for p in (work / "scenes").iterdir() if p.name.removesuffix("_capsules").endswith("_val")
    )
    folders = _validation_folders(work, [n for n in names if not n.startswith("sweep_")])
    if not folders:
        raise SystemExit(f"no validation scenes under {work / 'scenes'}")
    from ptseg_rs.models import default_model_path

    out = Path(args.out) if args.out else None
    given = {"votes": args.votes, "min_points": args.min_points, "small_score": args.small_score}
    options: dict[str, object] = {k: v for k, v in given.items() if v is not None}
    model = args.model or str(default_model_path())
    _report_validation(model, folders, out, seed=args.seed, options=options)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ptseg-train", description="Train and export ptseg-rs objectness models.")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("dataset", help="build a cached training set (npz per frame)")
    s.add_argument("--out", required=True, help="cache folder (outside the repository)")
    s.add_argument("--kitti", action="append", help="KITTI object folder, optionally ROOT:id,id,...")
    s.add_argument("--tracking", action="append", help="KITTI tracking folder as ROOT:SEQUENCE")
    s.add_argument(
        "--source",
        action="append",
        help="any labelled source `ptseg eval` reads: KITTI object or tracking folder (one sequence), split file",
    )
    s.add_argument("--sim-frames", type=int, default=0, help="simulate this many frames (clutter off)")
    s.add_argument("--sim-seed", type=int, default=SIM_TRAIN_SEED)
    s.add_argument("--sim-dir", default=None, help="where the simulated frames go (default: OUT/scenes/sim_SEED)")
    s.add_argument("--name", default=None, help="source name in the cache")
    s.add_argument("--vanilla-iou", action="store_true", help="target: plain IoU instead of the weighted one (Eq. 9)")
    s.set_defaults(func=_cmd_dataset)

    s = sub.add_parser("train", help="train a model on a cache")
    s.add_argument("--data", required=True)
    s.add_argument("--out", required=True, help="run folder: checkpoints, history.json")
    s.add_argument("--train-sources", nargs="+", default=None, help="cache sources to train on (default: all)")
    s.add_argument("--val-sources", nargs="+", default=None)
    s.add_argument("--preset", default="fast", choices=PRESET_NAMES)
    s.add_argument("--epochs", type=int, default=20)
    s.add_argument("--batch-size", type=int, default=64)
    s.add_argument("--lr", type=float, default=2e-3)
    s.add_argument("--max-steps", type=int, default=None)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--device", default=None, help="cpu, cuda, ... (default: cuda when present)")
    s.add_argument("--threads", type=int, default=None, help="torch CPU threads (1 is fastest on a busy machine)")
    _augment_args(s)
    s.set_defaults(func=_cmd_train)

    s = sub.add_parser("export", help="export a checkpoint to ONNX (with the parity check)")
    s.add_argument("checkpoint")
    s.add_argument("--out", required=True)
    s.add_argument("--note", default=None, help="stored as metadata 'ptseg.training'")
    s.set_defaults(func=_cmd_export)

    s = sub.add_parser("reproduce", help="rebuild an embedded model from scratch")
    s.add_argument("--work", required=True, help="work folder: scenes, cache, checkpoints")
    s.add_argument(
        "--recipe",
        default="foreground",
        choices=sorted(RECIPES),
        help="foreground: default.onnx (segment clouds, the paper's protocol); sweep: sweep.onnx "
        "(ground-removed whole sweeps as well); each sets the defaults of the options below",
    )
    s.add_argument("--out", default=None, help="default: the recipe's file in python/ptseg_rs/models/")
    s.add_argument("--shared", default="../shared", help="folder holding data/kitti and data/kitti_tracking")
    s.add_argument("--preset", default=None, choices=PRESET_NAMES, help="default: the recipe's")
    s.add_argument("--sim-frames", type=int, default=None, help="simulated foreground scenes (no clutter)")
    s.add_argument("--sweep-frames", type=int, default=None, help="simulated sweeps with clutter (0: none)")
    s.add_argument(
        "--crowd-frames",
        type=int,
        default=None,
        help=f"simulated foreground scenes with {CROWDS_PER_SCENE} pedestrian crowds each (0: none)",
    )
    s.add_argument(
        "--people-frames",
        type=int,
        default=None,
        help=f"simulated foreground scenes with {PEOPLE_GROUPS_PER_SCENE} groups of people each (0: none)",
    )
    s.add_argument(
        "--bodies",
        default=None,
        choices=["articulated", "capsules"],
        help="how the simulated people are built (capsules: the first simulator's scenes)",
    )
    s.add_argument(
        "--sweep-people-groups",
        type=int,
        default=None,
        help="groups of people in each simulated sweep (simulate(people_groups=...))",
    )
    s.add_argument(
        "--roadside",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="simulated sweeps with hedges and fences behind parked cars, bumper-to-bumper rows and people "
        "beside cars (simulate(roadside=True))",
    )
    s.add_argument(
        "--semantic",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="train and validate on the real semantic scans' nodes of stuff points (negatives)",
    )
    s.add_argument(
        "--tree",
        nargs="+",
        default=None,
        metavar="KEY=VALUE",
        help="sweep sources: segment_scan options the nodes are sampled with, over its defaults "
        "(e.g. base_height=0.35 base_radius=1.5; eps=3,2,1): a model for that tree",
    )
    s.add_argument("--val-frames", type=int, default=20, help="simulated validation and test scenes, of each kind")
    s.add_argument("--run", default="run", help="subfolder of --work for the checkpoints and reports (default run)")
    s.add_argument("--real-weight", type=int, default=None, help="repeat the real training frames this many times")
    s.add_argument(
        "--small-score",
        type=float,
        default=None,
        help="score of the nodes under --min-points, stored in the model (ptseg.small_score); negative: none",
    )
    s.add_argument(
        "--min-points",
        type=_at_least_two,
        default=10,
        metavar="N",
        help="foreground sources: sample the nodes of at least N points (default 10, segment's min_points); "
        "the validation report runs segment with the same min_points",
    )
    s.add_argument("--epochs", type=int, default=None)
    s.add_argument("--seed", type=int, default=0)
    _augment_args(s)
    s.add_argument("--device", default=None)
    s.add_argument(
        "--threads", type=int, default=1, help="torch CPU threads (1: reproducible, and fastest on a busy machine)"
    )
    s.set_defaults(func=_cmd_reproduce)

    s = sub.add_parser("validate", help="per-class validation errors of a model on a reproduce work folder")
    s.add_argument("--work", required=True, help="a `reproduce` work folder (its scenes/*_val)")
    s.add_argument("--model", default=None, help="ONNX model (default: the embedded default.onnx)")
    s.add_argument("--sources", nargs="+", default=None, help="validation scene folders (default: all *_val)")
    s.add_argument("--out", default=None, help="also write the report as JSON here")
    s.add_argument("--seed", type=int, default=0, help="segment's resampling seed")
    s.add_argument("--votes", type=int, default=None, help="segment's resamplings per segment (default: its own)")
    s.add_argument("--min-points", type=int, default=None, help="segment's min_points (default: its own)")
    s.add_argument(
        "--small-score", type=float, default=None, help="score of nodes under min_points (default: the model's)"
    )
    s.set_defaults(func=_cmd_validate)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
