"""The `--split` argument of the evaluation scripts in this folder."""

from __future__ import annotations

from pathlib import Path


def parse_split(value: str | None) -> str | list[str] | None:
    """A split file as is (`KittiDataset` reads it, naming it in errors), or
    comma-separated ids."""
    if value is None or Path(value).is_file():
        return value
    return [v for v in value.split(",") if v]
