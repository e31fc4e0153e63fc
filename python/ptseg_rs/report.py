"""Error tables as text: the paper's Table I layout in Markdown, CSV or JSON."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Mapping

from ._ptseg_rs import ErrorTable

KITTI_CLASSES = ("Car", "Van", "Truck", "Pedestrian", "Person_sitting", "Cyclist", "Tram", "Misc")

Extra = Mapping[str, Mapping[str, "float | None"]]


def _class_total(t: ErrorTable | None, c: str) -> float | None:
    pc = t.per_class.get(c) if t is not None else None
    return pc["all"]["total"] if pc else None


def table_rows(
    tables: Mapping[str, ErrorTable],
    extra: Extra | None = None,
    ceilings: Mapping[str, ErrorTable] | None = None,
) -> list[dict[str, object]]:
    """One flat row per method: under/over/total for all objects and within 15 m,
    the per-class totals, the class mean, the counts, then any `extra` columns
    (`extra[column][method]`).

    With `ceilings` (method name -> the table of the same search on
    ground-truth objectness, the ceiling of any model; methods without one
    are left out of it), every row also has ``ceiling_all`` and, after each
    ``total_<class>``, ``ceiling_<class>``: the distance to the ceiling per
    class. Rows of methods without a ceiling hold None there."""
    classes = [c for c in KITTI_CLASSES if any(c in t.per_class for t in tables.values())]
    classes += sorted({c for t in tables.values() for c in t.per_class} - set(classes))
    with_ceiling = bool(ceilings)
    rows = []
    for name, t in tables.items():
        a, n = t.all, t.near
        mean_all, mean_near = t.class_mean_total
        ceiling = (ceilings or {}).get(name)
        row: dict[str, object] = {
            "method": name,
            "under_all": a["under"],
            "over_all": a["over"],
            "total_all": a["total"],
            "under_15m": n["under"],
            "over_15m": n["over"],
            "total_15m": n["total"],
        }
        if with_ceiling:
            row["ceiling_all"] = ceiling.all["total"] if ceiling is not None else None
        for c in classes:
            row[f"total_{c}"] = _class_total(t, c)
            if with_ceiling:
                row[f"ceiling_{c}"] = _class_total(ceiling, c)
        row.update(
            {
                "class_mean_all": mean_all,
                "class_mean_15m": mean_near,
                "objects": a["objects"],
                "objects_15m": n["objects"],
            }
        )
        for column, values in (extra or {}).items():
            row[column] = values.get(name)
        rows.append(row)
    return rows


def _csv(rows: list[dict[str, object]]) -> str:
    buf = io.StringIO()
    if rows:
        w = csv.DictWriter(buf, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return buf.getvalue()


def _markdown(rows: list[dict[str, object]], head: list[str]) -> str:
    keys = list(rows[0])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(_cell(r[k]) for k in keys) + " |" for r in rows]
    return "\n".join(lines)


def _cell(v: object) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.1f}"
    return str(v)


def format_tables(
    tables: Mapping[str, ErrorTable],
    fmt: str = "md",
    extra: Extra | None = None,
    ceilings: Mapping[str, ErrorTable] | None = None,
) -> str:
    """The tables of several methods in one of "md", "csv" or "json" (see
    `table_rows` for `extra` and `ceilings`)."""
    rows = table_rows(tables, extra, ceilings)
    if fmt == "json":
        per_class = {name: t.per_class for name, t in tables.items()}
        return json.dumps({"methods": rows, "per_class": per_class}, indent=2)
    if fmt == "csv":
        return _csv(rows)
    if fmt != "md":
        raise ValueError(f"unknown format {fmt!r}: expected 'md', 'csv' or 'json'")
    if not rows:
        return "(no methods)"
    names = {
        "under_all": "under",
        "over_all": "over",
        "total_all": "total",
        "under_15m": "under 15m",
        "over_15m": "over 15m",
        "total_15m": "total 15m",
        "class_mean_all": "class mean",
        "class_mean_15m": "class mean 15m",
        "objects_15m": "objects 15m",
        "ceiling_all": "ceiling",
    }

    def title(k: str) -> str:
        if k in names:
            return names[k]
        if k.startswith("total_"):
            return k.removeprefix("total_")
        if k.startswith("ceiling_"):
            return f"{k.removeprefix('ceiling_')} ceiling"
        return k

    head = [title(k) for k in rows[0]]
    return _markdown(rows, head)


def format_ap(results: Mapping[str, Mapping[str, object]], fmt: str = "md") -> str:
    """The instance-segmentation AP table: AP over IoU 0.5:0.95 overall, at
    0.5 and 0.75, and per class, one row per method (`APAccumulator.result()`)."""
    classes = [c for c in KITTI_CLASSES if any(c in r["per_class"] for r in results.values())]  # type: ignore[operator]
    rows = []
    for name, r in results.items():
        per_thr: Mapping[float, float] = r["per_threshold"]  # type: ignore[assignment]
        per_class: Mapping[str, float] = r["per_class"]  # type: ignore[assignment]
        row: dict[str, object] = {"method": name, "AP": r["ap"], "AP50": per_thr.get(0.5), "AP75": per_thr.get(0.75)}
        row.update({c: per_class.get(c) for c in classes})
        rows.append(row)
    if fmt == "json":
        return json.dumps(rows, indent=2)
    if fmt == "csv":
        return _csv(rows)
    if not rows:
        return "(no method with scores)"
    return _markdown(rows, list(rows[0]))
