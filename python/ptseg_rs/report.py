"""Error tables as text: the paper's Table I layout in Markdown, CSV or JSON."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Mapping

from ._ptseg_rs import ErrorTable

KITTI_CLASSES = ("Car", "Van", "Truck", "Pedestrian", "Person_sitting", "Cyclist", "Tram", "Misc")


def table_rows(tables: Mapping[str, ErrorTable]) -> list[dict[str, object]]:
    """One flat row per method: under/over/total for all objects and within 15 m, the class mean, counts."""
    rows = []
    for name, t in tables.items():
        a, n = t.all, t.near
        mean_all, mean_near = t.class_mean_total
        rows.append(
            {
                "method": name,
                "under_all": a["under"],
                "over_all": a["over"],
                "total_all": a["total"],
                "under_15m": n["under"],
                "over_15m": n["over"],
                "total_15m": n["total"],
                "class_mean_all": mean_all,
                "class_mean_15m": mean_near,
                "objects": a["objects"],
                "objects_15m": n["objects"],
            }
        )
    return rows


def format_tables(tables: Mapping[str, ErrorTable], fmt: str = "md") -> str:
    """The tables of several methods in one of "md", "csv" or "json"."""
    rows = table_rows(tables)
    if fmt == "json":
        per_class = {name: t.per_class for name, t in tables.items()}
        return json.dumps({"methods": rows, "per_class": per_class}, indent=2)
    if fmt == "csv":
        buf = io.StringIO()
        if rows:
            w = csv.DictWriter(buf, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        return buf.getvalue()
    if fmt != "md":
        raise ValueError(f"unknown format {fmt!r}: expected 'md', 'csv' or 'json'")
    head = "| method | under | over | total | under 15m | over 15m | total 15m | class mean | objects |"
    lines = [head, "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['method']} | {r['under_all']:.1f} | {r['over_all']:.1f} | {r['total_all']:.1f} "
            f"| {r['under_15m']:.1f} | {r['over_15m']:.1f} | {r['total_15m']:.1f} "
            f"| {r['class_mean_all']:.1f} | {r['objects']} |"
        )
    return "\n".join(lines)
