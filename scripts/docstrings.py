"""Keeps the native functions' docstrings equal to the type stub's.

The docstrings are written once, in ``python/ptseg_rs/_ptseg_rs.pyi`` (where
IDEs and type checkers read them). PyO3 takes a native function's or class's
``__doc__`` from the Rust doc comment above it, so this script copies each
stub docstring into the ``///`` comment of the matching item in
``src/python/*.rs``:

    python3 scripts/docstrings.py --write   # rewrite the Rust doc comments
    python3 scripts/docstrings.py --check   # exit 1 when any is out of date

Functions, classes, methods and properties are matched by their Python
name; dunder methods (whose docs Python's slot wrappers own) are left out.
``tests/python/test_docs.py`` checks the result at run time.
"""

from __future__ import annotations

import argparse
import ast
import re
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STUB = ROOT / "python" / "ptseg_rs" / "_ptseg_rs.pyi"
BINDINGS = ROOT / "src" / "python"


def stub_docs(path: Path = STUB) -> dict[str, str]:
    """``{"name": doc, "Class": doc, "Class.method": doc}`` from the stub
    (cleaned as `inspect.cleandoc` does)."""
    tree = ast.parse(path.read_text())
    docs: dict[str, str] = {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            doc = ast.get_docstring(node)
            if doc and not node.name.startswith("_"):
                docs.setdefault(node.name, doc)
        elif isinstance(node, ast.ClassDef):
            doc = ast.get_docstring(node)
            if doc:
                docs[node.name] = doc
            for item in node.body:
                if isinstance(item, ast.FunctionDef) and not item.name.startswith("__"):
                    doc = ast.get_docstring(item)
                    if doc:
                        docs.setdefault(f"{node.name}.{item.name}", doc)
    return docs


@dataclass
class Item:
    """A documented Rust item: its Python name and where its doc block goes."""

    name: str
    path: Path
    #: Line index of the first attribute (the doc block ends just above it).
    attr_line: int
    indent: str


_NAME = re.compile(r'\bname\s*=\s*"([^"]+)"')
_FN = re.compile(r"^\s*(?:pub(?:\([^)]*\))?\s+)?fn\s+(\w+)")
_STRUCT = re.compile(r"^\s*(?:pub(?:\([^)]*\))?\s+)?struct\s+(\w+)")
_FIELD = re.compile(r"^\s*(?:pub(?:\([^)]*\))?\s+)?(\w+)\s*:")
_IMPL = re.compile(r"^\s*impl\s+(\w+)\s*\{")


def _named(attrs: list[str], marker: str) -> str | None:
    """The ``name = "..."`` of the first attribute containing `marker`."""
    for a in attrs:
        if marker in a:
            m = _NAME.search(a)
            if m:
                return m.group(1)
    return None


def rust_items(folder: Path = BINDINGS) -> list[Item]:
    """Every #[pyfunction], #[pyclass], #[pyo3(get)] field and #[pymethods]
    method, by Python name."""
    items: list[Item] = []
    for path in sorted(folder.glob("*.rs")):
        lines = path.read_text().splitlines(keepends=True)
        classes: dict[str, str] = {}
        attrs: list[str] = []
        attr_start: int | None = None
        struct: str | None = None  # the pyclass whose fields we are in
        impl: str | None = None  # the pyclass whose #[pymethods] we are in
        depth = 0
        i = 0
        while i < len(lines):
            line = lines[i]
            stripped = line.lstrip()
            indent = line[: len(line) - len(stripped)]
            if stripped.startswith("#["):
                if attr_start is None:
                    attr_start = i
                text, balance = line, line.count("[") - line.count("]")
                i += 1
                while balance > 0 and i < len(lines):
                    text += lines[i]
                    balance += lines[i].count("[") - lines[i].count("]")
                    i += 1
                attrs.append(text)
                continue
            if stripped.startswith("///") or not stripped.strip():
                if stripped.startswith("///") and attrs:
                    # A doc comment after attributes: not a block we manage.
                    attrs, attr_start = [], None
                i += 1
                continue
            start = attr_start if attr_start is not None else i
            joined = " ".join(attrs)
            fn, st, impl_m = _FN.match(line), _STRUCT.match(line), _IMPL.match(line)
            if st and "#[pyclass" in joined:
                classes[st.group(1)] = _named(attrs, "pyclass") or st.group(1)
                items.append(Item(classes[st.group(1)], path, start, indent))
                struct = classes[st.group(1)] if line.rstrip().endswith("{") else None
            elif impl_m and "#[pymethods" in joined:
                impl = classes.get(impl_m.group(1), impl_m.group(1))
                depth = 0
            elif fn and "#[pyfunction" in joined:
                items.append(Item(_named(attrs, "pyo3(") or fn.group(1), path, start, indent))
            elif fn and impl is not None and depth == 1 and not re.search(r"#\[(new|setter|classattr)", joined):
                getter = re.search(r"#\[getter\((\w+)\)\]", joined)
                name = getter.group(1) if getter else (_named(attrs, "pyo3(") or fn.group(1))
                if not name.startswith("__"):
                    items.append(Item(f"{impl}.{name}", path, start, indent))
            elif struct is not None and "pyo3(get" in joined:
                field = _FIELD.match(line)
                if field:
                    items.append(Item(f"{struct}.{_named(attrs, 'pyo3(') or field.group(1)}", path, start, indent))
            if struct is not None and stripped.startswith("}"):
                struct = None
            if impl is not None:
                depth += line.count("{") - line.count("}")
                if depth <= 0 and "}" in line:
                    impl = None
            attrs, attr_start = [], None
            i += 1
    return items


def doc_block(doc: str, indent: str) -> list[str]:
    return [f"{indent}///{' ' + line if line else ''}\n" for line in doc.splitlines()]


def sync(write: bool) -> list[str]:
    """Rewrites (or checks) every item's doc block; returns what differs."""
    docs = stub_docs()
    stale: list[str] = []
    by_file: dict[Path, list[Item]] = {}
    for item in rust_items():
        if item.name in docs:
            by_file.setdefault(item.path, []).append(item)
    for path, items in by_file.items():
        lines = path.read_text().splitlines(keepends=True)
        # Bottom up, so earlier line indices stay valid.
        for item in sorted(items, key=lambda it: it.attr_line, reverse=True):
            top = item.attr_line
            while top > 0 and lines[top - 1].lstrip().startswith("///"):
                top -= 1
            want = doc_block(docs[item.name], item.indent)
            if lines[top : item.attr_line] != want:
                stale.append(f"{path.relative_to(ROOT)}: {item.name}")
                lines[top : item.attr_line] = want
        if write:
            path.write_text("".join(lines))
    return stale


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--write", action="store_true", help="rewrite the Rust doc comments from the stub")
    mode.add_argument("--check", action="store_true", help="exit 1 when a doc comment differs from the stub")
    args = ap.parse_args()
    stale = sync(write=args.write)
    if args.check and stale:
        print("docstrings out of date (python3 scripts/docstrings.py --write):", *stale, sep="\n  ", file=sys.stderr)
        return 1
    if args.write:
        print(f"{len(stale)} doc comments rewritten")
    return 0


if __name__ == "__main__":
    sys.exit(main())
