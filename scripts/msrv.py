#!/usr/bin/env python3
"""Lower bound of the crate's MSRV from its dependencies.

Only one toolchain is at hand, so the MSRV cannot be found by building with
older ones. Instead this walks the dependency graph `cargo metadata` resolves
from Cargo.lock (normal and build dependencies, every target platform, with
the features the wheel and the sdist build: `python` and the defaults) and
prints the highest `rust-version` those crates declare, with the crates that
declare it. Clippy's `incompatible_msrv` lint (on in `make lint`) checks the
crate's own use of the standard library against `rust-version` in Cargo.toml.

    python3 scripts/msrv.py            # the figure, and which crates set it
    python3 scripts/msrv.py --check    # also fail unless Cargo.toml says the same
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys


def parse(version: str) -> tuple[int, ...]:
    return tuple(int(part) for part in version.split("."))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--features", default="python", help="cargo features to resolve with (default: python)")
    parser.add_argument("--check", action="store_true", help="fail unless Cargo.toml's rust-version matches")
    args = parser.parse_args()

    out = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--locked", "--features", args.features],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    meta = json.loads(out)
    packages = {p["id"]: p for p in meta["packages"]}
    nodes = {n["id"]: n for n in meta["resolve"]["nodes"]}
    root = meta["resolve"]["root"]

    # Breadth-first over normal and build edges; dev-dependencies (criterion)
    # never reach a user's build.
    seen = {root}
    queue = [root]
    while queue:
        for dep in nodes[queue.pop()]["deps"]:
            if any(kind["kind"] in (None, "build") for kind in dep["dep_kinds"]) and dep["pkg"] not in seen:
                seen.add(dep["pkg"])
                queue.append(dep["pkg"])

    declared = [(packages[i]["rust_version"], packages[i]["name"], packages[i]["version"]) for i in seen if i != root]
    declared = [d for d in declared if d[0]]
    top = max(parse(d[0]) for d in declared)
    top = top + (0,) * (3 - len(top))
    setters = sorted(f"{name} {version} ({rv})" for rv, name, version in declared if parse(rv)[:2] == top[:2])
    msrv = f"{top[0]}.{top[1]}"
    print(f"MSRV from the dependencies: Rust {msrv} ({len(seen) - 1} crates, {len(declared)} declare one)")
    print("set by: " + ", ".join(setters))

    if args.check:
        own = packages[root]["rust_version"]
        if own is None or parse(own)[:2] != top[:2]:
            print(f"Cargo.toml says rust-version = {own!r}; the dependencies need {msrv}", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
