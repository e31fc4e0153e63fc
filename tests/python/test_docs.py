"""Native functions, classes, methods and properties carry the stub's full
docstrings at run time (`help(ptseg_rs.remove_ground)` shows them): the
stub is the one place they are written, `scripts/docstrings.py` copies them
into the Rust doc comments that PyO3 turns into ``__doc__``."""

from __future__ import annotations

import importlib.util
import inspect
import subprocess
import sys
from pathlib import Path

import pytest

import ptseg_rs
from ptseg_rs import _ptseg_rs

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("docstrings", ROOT / "scripts" / "docstrings.py")
assert _spec is not None and _spec.loader is not None
docstrings = importlib.util.module_from_spec(_spec)
sys.modules["docstrings"] = docstrings  # dataclasses look their module up
_spec.loader.exec_module(docstrings)

STUB_DOCS = docstrings.stub_docs()
# Typed-dict helpers of the stub: no runtime object.
STUB_ONLY = {"_GroundOptions", "_SimOptions"}


def runtime(name: str) -> object:
    obj: object = _ptseg_rs
    for part in name.split("."):
        obj = inspect.getattr_static(obj, part) if isinstance(obj, type) else getattr(obj, part)
    return obj


@pytest.mark.parametrize("name", sorted(set(STUB_DOCS) - STUB_ONLY))
def test_runtime_docstring_equals_the_stub(name: str) -> None:
    doc = runtime(name).__doc__
    assert doc is not None, f"{name} has no docstring at run time"
    assert inspect.cleandoc(doc) == STUB_DOCS[name]


def test_every_public_native_function_is_documented() -> None:
    for name in ptseg_rs.__all__:
        obj = getattr(ptseg_rs, name)
        if callable(obj) and getattr(obj, "__module__", "").startswith("ptseg_rs"):
            assert obj.__doc__ and len(obj.__doc__.strip()) > 20, f"ptseg_rs.{name} has no real docstring"
            assert "see the stub" not in obj.__doc__


def test_help_shows_the_full_text() -> None:
    text = subprocess.run(
        [sys.executable, "-c", "import ptseg_rs; help(ptseg_rs.remove_ground)"], capture_output=True, text=True
    ).stdout
    assert "Patchwork++" in text and "origin" in text


def test_the_rust_doc_comments_are_in_sync() -> None:
    assert docstrings.sync(write=False) == [], "run: python3 scripts/docstrings.py --write"
