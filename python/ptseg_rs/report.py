"""Error tables as text: the paper's Table I layout in Markdown, CSV or JSON."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Mapping

from ._ptseg_rs import ErrorTable, InvalidArgumentError

KITTI_CLASSES = ("Car", "Van", "Truck", "Pedestrian", "Person_sitting", "Cyclist", "Tram", "Misc")

Extra = Mapping[str, Mapping[str, "float | None"]]


#: Markdown headers of the tables' columns (the keys are the csv/json names).
_COLUMN_NAMES = {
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
        raise InvalidArgumentError(f"unknown format {fmt!r}: expected 'md', 'csv' or 'json'")
    if not rows:
        return "(no methods)"
    names = _COLUMN_NAMES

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


# --- `ptseg eval --raw`: the whole-sweep protocol ------------------------------

RawTables = Mapping[str, Mapping[str, ErrorTable]]
#: ``ceilings[name][mode][part]``: the ceiling's misses by cause (objects,
#: lost, split, impure), part "all" or "near".
Ceilings = Mapping[str, Mapping[str, Mapping[str, Mapping[str, int]]]]


def raw_table_rows(tables: RawTables) -> list[dict[str, object]]:
    """One row per method: the floor-trimmed columns of `table_rows`, then
    the strict total (all objects and within 15 m) and object count."""
    trimmed, strict = tables["trimmed"], tables["strict"]
    extra: dict[str, dict[str, float | None]] = {"strict total": {}, "strict total 15m": {}, "strict objects": {}}
    for name, t in strict.items():
        extra["strict total"][name] = t.all["total"]
        extra["strict total 15m"][name] = t.near["total"]
        extra["strict objects"][name] = t.all["objects"]
    return table_rows(trimmed, extra)


def ceiling_rows(ceilings: Ceilings) -> list[dict[str, object]]:
    """One row per candidate set and mode: objects, those out of reach by
    cause, the ceiling (percent), all and within 15 m."""
    rows = []
    for name, per_mode in ceilings.items():
        for mode in ("trimmed", "strict"):
            if mode not in per_mode:
                continue
            a, n = per_mode[mode]["all"], per_mode[mode]["near"]

            def missed(c: Mapping[str, int]) -> int:
                return c["lost"] + c["split"] + c["impure"]

            def pct(c: Mapping[str, int]) -> float:
                return 100.0 * missed(c) / c["objects"] if c["objects"] else 0.0

            rows.append(
                {
                    "candidate set": name,
                    "mode": mode,
                    "objects": a["objects"],
                    "out of reach": missed(a),
                    "lost (ground, crop)": a["lost"],
                    "split": a["split"],
                    "impure": a["impure"],
                    "ceiling": pct(a),
                    "objects 15m": n["objects"],
                    "ceiling 15m": pct(n),
                }
            )
    return rows


def format_raw_tables(
    tables: RawTables, ceilings: Ceilings, fmt: str = "md", protocol: Mapping[str, object] | None = None
) -> str:
    """The whole-sweep tables in "md", "csv" or "json": the floor-trimmed
    main table with the strict totals beside it (`raw_table_rows`), and the
    ceilings' misses by cause (`ceiling_rows`). JSON also holds both modes'
    per-class counts and the `protocol` parameters."""
    rows, crows = raw_table_rows(tables), ceiling_rows(ceilings)
    if fmt == "json":
        per_class = {mode: {name: t.per_class for name, t in ts.items()} for mode, ts in tables.items()}
        doc = {"protocol": dict(protocol or {}), "methods": rows, "ceilings": crows, "per_class": per_class}
        return json.dumps(doc, indent=2)
    if fmt == "csv":
        # A blank line (csv's own terminator) between the two tables.
        return _csv(rows) + ("\r\n" + _csv(crows) if crows else "")
    if fmt != "md":
        raise InvalidArgumentError(f"unknown format {fmt!r}: expected 'md', 'csv' or 'json'")
    if not rows:
        return "(no methods)"
    names = _COLUMN_NAMES
    head = [names.get(k, k.removeprefix("total_") if k.startswith("total_") else k) for k in rows[0]]
    out = _markdown(rows, head)
    if crows:
        out += "\n\n" + _markdown(crows, list(crows[0]))
    return out
