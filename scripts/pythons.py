#!/usr/bin/env python3
"""The CPython versions the wheel is tested on, oldest first: the
``Programming Language :: Python :: 3.x`` classifiers of pyproject.toml, the
one list that tests/python/test_wheel.py and the workflows read.

    python3 scripts/pythons.py          # one a line
    python3 scripts/pythons.py --json   # ["3.10", ...], for a workflow matrix
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"


def supported_versions(pyproject: Path = PYPROJECT) -> list[str]:
    text = pyproject.read_text(encoding="utf-8")
    found = set(re.findall(r'"Programming Language :: Python :: (3\.\d+)"', text))
    if not found:
        raise SystemExit(f"no 'Programming Language :: Python :: 3.x' classifier in {pyproject}")
    return sorted(found, key=lambda v: int(v.split(".")[1]))


if __name__ == "__main__":
    versions = supported_versions()
    print(json.dumps(versions) if sys.argv[1:] == ["--json"] else "\n".join(versions))
