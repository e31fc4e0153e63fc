"""Per-class segmentation error of a model on validation scenes: what the
selection rules in python/ptseg_rs/models/MODEL_CARD.md compare.

For each folder (KITTI layout) and for all of them pooled, the paper's
protocol on the foreground: total (under + over) error in % of the objects,
per class and over all objects, for `segment` with the model (objectives
``min`` and ``avg``, seed 0), next to the search with ground-truth
objectness (the ceiling of any model), the same search with ground-truth
objectness on the nodes the model is shown only (the nodes under
``min_points`` held at the small-node score: the ceiling of a model that
never sees them), and the best single EC threshold per class.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

import ptseg_rs
from ptseg_rs.segment import load_model, small_node_options

__all__ = ["REPORT_CLASSES", "validation_report", "format_report"]

REPORT_CLASSES = ("Car", "Pedestrian", "Cyclist")
EPS = (2.0, 1.0, 0.5, 0.25)


def _row(table: ptseg_rs.ErrorTable) -> dict[str, object]:
    row: dict[str, object] = {"all": table.all["total"], "objects": table.all["objects"]}
    for c in REPORT_CLASSES:
        pc = table.per_class.get(c)
        row[c] = pc["all"]["total"] if pc else None
        row[f"{c}_objects"] = pc["all"]["objects"] if pc else 0
    return row


def _tables(
    frames: Sequence[tuple[np.ndarray, ptseg_rs.GroundTruth]],
    model: object,
    objectives,
    seed: int,
    options: Mapping[str, object] | None = None,
):
    tables: dict[str, ptseg_rs.ErrorTable] = {}

    def add(name: str, truth: ptseg_rs.GroundTruth, labels: object) -> None:
        t = ptseg_rs.error_table(truth, np.asarray(labels, np.int64))
        tables[name] = tables[name].merged(t) if name in tables else t

    opts = dict(options or {})
    # Loaded once: `segment` takes a loaded model as it is.
    scorer = load_model(model)
    min_points, small_score = small_node_options(scorer, opts.get("min_points"), opts.get("small_score"))
    for points, truth in frames:
        h = ptseg_rs.build_hierarchy(points, list(EPS))
        for k, e in enumerate(EPS):
            add(f"EC({e:g})", truth, h.labels(k))
        scores = np.asarray(ptseg_rs.node_objectness(h, truth), np.float32)
        # The small nodes' subtrees all hold the same score, and ties keep
        # the coarse node: they are never split, as in `segment`.
        shown = scores.copy()
        shown[np.asarray(h.sizes) < min_points] = small_score
        for o in objectives:
            add(f"gt-{o}", truth, ptseg_rs.search_scores(h, scores, o).labels)
            if min_points > 1:
                add(f"gt-{o}, nodes >= {min_points}", truth, ptseg_rs.search_scores(h, shown, o).labels)
            seg = ptseg_rs.segment(points, scorer, objective=o, seed=seed, **opts)
            add(o, truth, seg.labels)
    return tables


def _summary(tables: Mapping[str, ptseg_rs.ErrorTable], objectives) -> dict[str, dict[str, object]]:
    out = {name: _row(t) for name, t in tables.items() if not name.startswith("EC(")}
    ec = {name: _row(t) for name, t in tables.items() if name.startswith("EC(")}
    best: dict[str, object] = {}
    for key in ("all",) + REPORT_CLASSES:
        vals = [(r[key], name) for name, r in ec.items() if r[key] is not None]
        best[key] = min(vals)[0] if vals else None
        best[f"{key}_threshold"] = min(vals)[1] if vals else None
    out["best EC"] = best
    return out


def validation_report(
    model: object,
    folders: Mapping[str, str | os.PathLike[str]],
    *,
    objectives: Sequence[str] = ("min", "avg"),
    seed: int = 0,
    options: Mapping[str, object] | None = None,
) -> dict[str, dict[str, dict[str, object]]]:
    """``{source: {method: row}}`` for each folder and ``"pooled"``; a row
    holds the total error over all objects (``all``), per class of
    `REPORT_CLASSES` and the object counts. Methods: the objectives, their
    ground-truth ceilings (``gt-min``, ``gt-avg``), the same with ground
    truth on the scored nodes only (``gt-min, nodes >= N``: nodes under
    ``min_points`` at the small-node score) and ``best EC`` (the best
    threshold per column, which may differ between columns). `seed` and
    `options` (more keywords: ``votes``, ``min_points``, ``small_score``,
    ...) are `segment`'s."""
    if isinstance(model, (str, os.PathLike)) and str(model) != "geometric":
        model = ptseg_rs.OnnxScorer(model)
    report: dict[str, dict[str, dict[str, object]]] = {}
    pooled: dict[str, ptseg_rs.ErrorTable] = {}
    for name, folder in folders.items():
        frames = [f.ground_truth().foreground()[:2] for f in ptseg_rs.KittiDataset(Path(folder))]
        tables = _tables(frames, model, objectives, seed, options)
        report[name] = _summary(tables, objectives)
        for k, t in tables.items():
            pooled[k] = pooled[k].merged(t) if k in pooled else t
    report["pooled"] = _summary(pooled, objectives)
    return report


def _cell(v: object) -> str:
    return "-" if v is None else f"{v:.1f}" if isinstance(v, float) else str(v)


def format_report(report: Mapping[str, Mapping[str, Mapping[str, object]]]) -> str:
    """Markdown, one table per source: methods by class."""
    lines = []
    for source, rows in report.items():
        counts = next(iter(rows.values()))
        head = ["all"] + [f"{c} ({counts.get(f'{c}_objects', 0)})" for c in REPORT_CLASSES]
        lines.append(f"\n{source} ({counts.get('objects')} objects): total error, %\n")
        lines.append("| method | " + " | ".join(head) + " |")
        lines.append("|---" * (len(head) + 1) + "|")
        for method, r in rows.items():
            cells = [_cell(r.get(k)) for k in ("all",) + REPORT_CLASSES]
            lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
