"""Seeded mutation fuzzer for every file reader of ptseg_rs.

Seed files are written by the library's own writers (`write_bin`,
`write_points` in every encoding, `write_label`, `write_tracking_label`,
`write_calib`, `ptseg_rs.stream.BagWriter` for ROS 2 sqlite3 and MCAP bags;
ROS 1 bags with rosbags' own writer, as BagWriter writes ROS 2 only), then
mutated (bit flips, byte sets, truncation, insertions and deletions, chunk
duplication, header fields set to 0, huge or negative values) with a
`random.Random` seeded by (seed, format, index): a mutant is reproducible
from its three numbers.

Mutants run in a worker process under an address-space limit
(``RLIMIT_AS``, 2 GiB by default) that reads them in a loop and reports one
JSON line each; the driver gives every mutant a timeout and restarts the
worker after a crash. Outcomes:

- ``ok``: read without error;
- ``error``: a clean error (for ptseg_rs readers a ``PtsegError`` subclass or
  an ``OSError``; for the bag readers, owned by `ptseg_rs.stream`, any
  ``Exception``);
- ``unclean``: another exception type from a ptseg_rs reader;
- ``panic``: a Rust panic (``PanicException``);
- ``abort``: the worker died (a signal, such as an allocation failure's
  abort) or a ptseg_rs reader raised ``MemoryError`` (an allocation past the
  limit); a bag reader's ``MemoryError`` is a clean error, counted apart as
  ``memory``;
- ``hang``: no answer within the timeout.

Run ``python tests/fuzz/fuzz_readers.py --per-format 10000`` (``make fuzz``);
``--json FILE`` writes the counts, ``--save DIR`` keeps the mutants that
panicked, aborted or hung.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import resource
import selectors
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

FORMATS = (
    "bin",
    "npy",
    "pcd_ascii",
    "pcd_binary",
    "pcd_compressed",
    "ply_ascii",
    "ply_binary",
    "las",
    "laz",
    "label",
    "tracking_label",
    "calib",
    "bag_ros1",
    "bag_sqlite3",
    "bag_mcap",
)
BAGS = ("bag_ros1", "bag_sqlite3", "bag_mcap")
BAD = ("unclean", "panic", "abort", "hang")
EXTENSION = {
    "bin": ".bin",
    "npy": ".npy",
    "pcd_ascii": ".pcd",
    "pcd_binary": ".pcd",
    "pcd_compressed": ".pcd",
    "ply_ascii": ".ply",
    "ply_binary": ".ply",
    "las": ".las",
    "laz": ".laz",
    "label": ".txt",
    "tracking_label": ".txt",
    "calib": ".txt",
    "bag_ros1": ".bag",
}

# --- seeds ---------------------------------------------------------------------------------------


def _clouds() -> list[Any]:
    import numpy as np

    rng = np.random.default_rng(7)
    small = np.column_stack([rng.uniform(-20, 20, (40, 3)), rng.random(40)])
    organised = np.column_stack([rng.uniform(-5, 5, (24, 3)), rng.random(24)]).reshape(4, 6, 4)
    organised[1, 2, :3] = np.nan
    return [small, organised]


def write_seeds(folder: Path) -> dict[str, list[Path]]:
    """Seed files per format, written by our writers into `folder`."""
    import numpy as np

    import ptseg_rs

    folder.mkdir(parents=True, exist_ok=True)
    seeds: dict[str, list[Path]] = {f: [] for f in FORMATS}
    clouds = _clouds()

    def add(fmt: str, name: str, write: Callable[[Path], object]) -> None:
        p = folder / f"{fmt}-{name}"
        write(p)
        seeds[fmt].append(p)

    flat = clouds[0]
    labels = np.arange(len(flat)) % 5 - 3
    ring = (np.arange(len(flat)) % 16).astype(np.uint16)
    add("bin", "a.bin", lambda p: ptseg_rs.write_bin(p, flat.astype(np.float32)))
    for k, c in enumerate(clouds):
        add("npy", f"{k}.npy", lambda p, c=c, k=k: ptseg_rs.write_points(p, c, double=k == 1))
        for fmt, opts in (
            ("pcd_ascii", {"binary": False}),
            ("pcd_binary", {}),
            ("pcd_compressed", {"compressed": True}),
        ):
            extra = {} if c.ndim == 3 else {"labels": labels, "fields": {"ring": ring}}
            add(fmt, f"{k}.pcd", lambda p, c=c, o=opts, e=extra: ptseg_rs.write_points(p, c, **o, **e))
    for fmt, binary in (("ply_ascii", False), ("ply_binary", True)):
        add(fmt, "a.ply", lambda p, b=binary: ptseg_rs.write_points(p, flat, binary=b, labels=labels))
        add(fmt, "d.ply", lambda p, b=binary: ptseg_rs.write_points(p, flat[:, :3], binary=b, double=True))
    for fmt in ("las", "laz"):
        ext = "." + fmt
        add(fmt, "a" + ext, lambda p: ptseg_rs.write_points(p, flat, labels=labels, fields={"ring": ring}))
        add(fmt, "b" + ext, lambda p: ptseg_rs.write_points(p, flat[:, :3] + [4e5, 3e5, 0.0]))
    frame = ptseg_rs.simulate(1)
    add("label", "a.txt", lambda p: ptseg_rs.write_label(p, frame.labels))
    add(
        "tracking_label",
        "a.txt",
        lambda p: ptseg_rs.write_tracking_label(p, [(k, lab) for k, lab in enumerate(frame.labels)]),
    )
    add("calib", "a.txt", lambda p: ptseg_rs.write_calib(p, frame.calib))
    try:
        from ptseg_rs.stream import BagWriter
    except ImportError:  # pragma: no cover - the stream package is part of the wheel
        return seeds
    try:
        import rosbags  # noqa: F401
    except ImportError:
        for fmt in BAGS:
            seeds[fmt] = []
        return seeds
    small = [flat[:10], flat[10:25]]
    for fmt, storage in (("bag_sqlite3", "sqlite3"), ("bag_mcap", "mcap")):
        p = folder / f"{fmt}-a"
        with BagWriter(p, storage=storage) as w:
            for c in small:
                w.write(c)
        seeds[fmt].append(p)
    p = folder / "bag_ros1-a.bag"
    _write_ros1(p, small)
    seeds["bag_ros1"].append(p)
    return seeds


def _write_ros1(path: Path, clouds: list[Any]) -> None:
    import numpy as np
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    pc2, field_t = ts.types["sensor_msgs/msg/PointCloud2"], ts.types["sensor_msgs/msg/PointField"]
    header_t, time_t = ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]
    fields = [field_t(name=n, offset=4 * k, datatype=7, count=1) for k, n in enumerate(("x", "y", "z", "intensity"))]
    with Writer(path) as w:
        conn = w.add_connection("/points", pc2.__msgtype__, typestore=ts)
        for k, c in enumerate(clouds):
            data = np.ascontiguousarray(c, "<f4").reshape(-1).view(np.uint8)
            msg = pc2(
                header=header_t(seq=k, stamp=time_t(sec=k, nanosec=0), frame_id="velodyne"),
                height=1,
                width=len(c),
                fields=fields,
                is_bigendian=False,
                point_step=16,
                row_step=16 * len(c),
                data=data,
                is_dense=True,
            )
            w.write(conn, k * 10**9, ts.serialize_ros1(msg, pc2.__msgtype__))


# --- mutations -----------------------------------------------------------------------------------

SPECIAL_NUMBERS = (
    "0",
    "-1",
    "1",
    "2",
    "255",
    "65536",
    "2147483648",
    "4294967295",
    "4294967296",
    "18446744073709551615",
    "18446744073709551616",
    "1000000000000",
    "100000000",
    "99999999999999999999999",
    "-9223372036854775808",
    "nan",
    "inf",
    "1e39",
    "",
)
SPECIAL_INTS = (
    0,
    1,
    0x7F,
    0x80,
    0xFF,
    0x7FFF,
    0xFFFF,
    0x7FFFFFFF,
    0x80000000,
    0xFFFFFFF0,
    0xFFFFFFFF,
    1 << 40,
    (1 << 63) - 1,
    (1 << 64) - 1,
)
# Offsets of LAS header fields: header size, offset to points, VLR count,
# point format, record length, legacy count, EVLR start and count, 1.4 count.
LAS_FIELDS = ((94, 2), (96, 4), (100, 4), (104, 1), (105, 2), (107, 4), (235, 8), (243, 4), (247, 8))


def _header_end(data: bytes) -> int:
    for marker in (b"DATA ", b"end_header\n"):
        k = data.find(marker)
        if k >= 0:
            return data.find(b"\n", k) + 1 or len(data)
    return min(len(data), 512)


def mutate(data: bytes, fmt: str, rng: random.Random) -> bytes:
    """One mutant of `data`: one to three operators."""
    b = bytearray(data)
    for _ in range(rng.choice((1, 1, 2, 3))):
        op = rng.randrange(8)
        if not b:
            b += bytes(rng.randrange(256) for _ in range(rng.randrange(1, 16)))
            continue
        if op == 0:  # bit flips
            for _ in range(rng.randrange(1, 9)):
                k = rng.randrange(len(b))
                b[k] ^= 1 << rng.randrange(8)
        elif op == 1:  # byte sets
            for _ in range(rng.randrange(1, 5)):
                b[rng.randrange(len(b))] = rng.choice((0, 0xFF, 0x7F, 0x80, rng.randrange(256)))
        elif op == 2:  # truncation
            del b[rng.randrange(len(b)) :]
        elif op == 3:  # insertion or deletion
            k = rng.randrange(len(b) + 1)
            if rng.random() < 0.5:
                b[k:k] = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 64)))
            else:
                del b[k : k + rng.randrange(1, 64)]
        elif op == 4:  # chunk duplication
            i = rng.randrange(len(b))
            j = min(len(b), i + rng.randrange(1, 256))
            k = rng.randrange(len(b) + 1)
            b[k:k] = b[i:j]
        elif op in (5, 6) and fmt in ("las", "laz"):  # a header field
            at, size = (
                rng.choice(LAS_FIELDS) if op == 5 else (rng.randrange(0, max(1, len(b) - 8)), rng.choice((2, 4, 8)))
            )
            if at + size <= len(b):
                v = rng.choice(SPECIAL_INTS) & ((1 << (8 * size)) - 1)
                b[at : at + size] = v.to_bytes(size, "little")
        elif op in (5, 6):  # a number of a text header (all of a text file)
            end = len(b) if fmt in ("label", "tracking_label", "calib", "pcd_ascii", "ply_ascii") else _header_end(b)
            nums = [m for m in re.finditer(rb"-?\d+(\.\d+)?(e-?\d+)?", bytes(b[:end]))]
            if nums:
                m = rng.choice(nums)
                b[m.start() : m.end()] = rng.choice(SPECIAL_NUMBERS).encode()
        else:  # a binary integer anywhere
            size = rng.choice((1, 2, 4, 8))
            if len(b) >= size:
                at = rng.randrange(len(b) - size + 1)
                v = rng.choice(SPECIAL_INTS) & ((1 << (8 * size)) - 1)
                b[at : at + size] = v.to_bytes(size, "little")
    return bytes(b)


def write_mutant(seed: Path, fmt: str, rng: random.Random, where: Path) -> Path:
    """The mutant of `seed` as a file (or bag folder) under `where`."""
    if seed.is_dir():
        target = where / "bag"
        if target.exists():
            shutil.rmtree(target)
        target.mkdir(parents=True)
        files = sorted(p for p in seed.iterdir() if p.is_file())
        data_files = [p for p in files if p.suffix in (".db3", ".mcap")]
        victim = rng.choice(files) if rng.random() < 0.1 else rng.choice(data_files or files)
        for p in files:
            raw = p.read_bytes()
            (target / p.name).write_bytes(mutate(raw, fmt, rng) if p == victim else raw)
        return target
    path = where / f"m{EXTENSION[fmt]}"
    path.write_bytes(mutate(seed.read_bytes(), fmt, rng))
    return path


# --- worker --------------------------------------------------------------------------------------


def _read(path: str, fmt: str) -> None:
    import ptseg_rs

    if fmt == "bin":
        ptseg_rs.read_bin(path)
        ptseg_rs.read_points(path)
    elif fmt in ("label",):
        ptseg_rs.read_label(path)
    elif fmt == "tracking_label":
        ptseg_rs.read_tracking_label(path)
    elif fmt == "calib":
        ptseg_rs.read_calib(path)
    elif fmt in BAGS:
        from ptseg_rs.stream.bags import BagSource

        for _ in BagSource(path):
            pass
    else:
        ptseg_rs.read_points(path)
        # (Builds before read_points(fields=...) can be fuzzed too.)
        if "fields" in (getattr(ptseg_rs.read_points, "__text_signature__", None) or ""):
            ptseg_rs.read_points(path, fields="all")


def worker() -> None:
    """Reads ``path\\tformat`` lines from stdin, answers one JSON line each."""
    import ptseg_rs

    clean: tuple[type[BaseException], ...] = (ptseg_rs.PtsegError, OSError)
    out = sys.stdout
    print(json.dumps({"ready": True}), file=out, flush=True)
    for line in sys.stdin:
        path, fmt = line.rstrip("\n").split("\t")
        t = time.perf_counter()
        try:
            _read(path, fmt)
            res = {"outcome": "ok"}
        except MemoryError as e:
            res = {"outcome": "memory", "detail": f"MemoryError: {str(e)[:200]}"}
        except BaseException as e:  # noqa: BLE001 - classifying is the point
            name = type(e).__name__
            if name == "PanicException":
                res = {"outcome": "panic", "detail": str(e)[:300]}
            elif isinstance(e, clean) or (fmt in BAGS and isinstance(e, Exception)):
                res = {"outcome": "error", "detail": f"{name}: {str(e)[:200]}"}
            elif isinstance(e, Exception):
                res = {"outcome": "unclean", "detail": f"{name}: {str(e)[:300]}"}
            else:
                raise
        res["s"] = time.perf_counter() - t
        print(json.dumps(res), file=out, flush=True)


# --- driver --------------------------------------------------------------------------------------


class Worker:
    """A worker process under an address-space limit."""

    def __init__(self, limit: int, log: Path, python: str = sys.executable) -> None:
        self.limit, self.log_path = limit, log
        self.log = open(log, "ab")

        def limit_memory() -> None:
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

        env = dict(os.environ, PTSEG_NUM_THREADS="1", RUST_BACKTRACE="0")
        self.proc = subprocess.Popen(
            [python, os.path.abspath(__file__), "--worker"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self.log,
            preexec_fn=limit_memory,
            env=env,
        )
        self.sel = selectors.DefaultSelector()
        assert self.proc.stdout is not None
        self.sel.register(self.proc.stdout, selectors.EVENT_READ)
        self.buf = b""
        ready = self._line(120.0)
        if ready is None or not ready.get("ready"):
            raise RuntimeError(f"fuzz worker did not start; see {log}")

    def _line(self, timeout: float) -> dict[str, Any] | None:
        """The next JSON line, ``None`` after `timeout`, ``{"eof": True}``
        when the worker is gone."""
        deadline = time.monotonic() + timeout
        assert self.proc.stdout is not None
        while b"\n" not in self.buf:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            if not self.sel.select(left):
                continue
            chunk = os.read(self.proc.stdout.fileno(), 1 << 16)
            if not chunk:
                return {"eof": True}
            self.buf += chunk
        line, self.buf = self.buf.split(b"\n", 1)
        return json.loads(line)

    def run(self, path: Path, fmt: str, timeout: float) -> dict[str, Any]:
        assert self.proc.stdin is not None
        try:
            self.proc.stdin.write(f"{path}\t{fmt}\n".encode())
            self.proc.stdin.flush()
        except BrokenPipeError:
            return self._died()
        res = self._line(timeout)
        if res is None:
            self.kill()
            return {"outcome": "hang", "detail": f"no answer in {timeout} s", "s": timeout}
        if res.get("eof"):
            return self._died()
        return res

    def _died(self) -> dict[str, Any]:
        code = self.proc.wait()
        self.log.flush()
        tail = self.log_path.read_bytes()[-2000:].decode(errors="replace").strip().splitlines()
        why = f"signal {signal.Signals(-code).name}" if code < 0 else f"exit {code}"
        return {"outcome": "abort", "detail": f"{why}: {' | '.join(tail[-3:])}"[:400], "s": 0.0}

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()

    def close(self) -> None:
        if self.proc.stdin:
            try:
                self.proc.stdin.close()
            except BrokenPipeError:
                pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.kill()
        self.sel.close()
        if self.proc.stdout:
            self.proc.stdout.close()
        self.log.close()


def fuzz(
    per_format: int,
    seed: int = 0,
    formats: tuple[str, ...] = FORMATS,
    timeout: float = 10.0,
    limit: int = 2 << 30,
    save: Path | None = None,
    progress: bool = False,
    python: str = sys.executable,
) -> dict[str, dict[str, Any]]:
    """Runs `per_format` mutants of each format's seeds; returns per format
    the outcome counts, the slowest read (s) and examples of bad outcomes.
    Seeds are written with this interpreter's ptseg_rs, mutants read by
    `python`'s (another build can be fuzzed on the same mutants)."""
    results: dict[str, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory(prefix="ptseg-fuzz-") as tmp:
        root = Path(tmp)
        seeds = write_seeds(root / "seeds")
        where = root / "mutant"
        where.mkdir()
        log = root / "worker.log"
        w = Worker(limit, log, python)
        try:
            for fmt in formats:
                counts: Counter[str] = Counter()
                examples: list[dict[str, Any]] = []
                slowest = 0.0
                t0 = time.perf_counter()
                if not seeds.get(fmt):
                    results[fmt] = {"skipped": "no seed (rosbags not installed)"}
                    continue
                for i in range(per_format):
                    rng = random.Random(f"{seed}:{fmt}:{i}")
                    path = write_mutant(rng.choice(seeds[fmt]), fmt, rng, where)
                    res = w.run(path, fmt, timeout)
                    if res["outcome"] == "memory":
                        # A MemoryError: an allocation past the limit, from a
                        # length the file claims. From the bag readers (not
                        # ours) it is a clean Python exception, counted apart.
                        counts["memory"] += 1
                        res["outcome"] = "error" if fmt in BAGS else "abort"
                    counts[res["outcome"]] += 1
                    slowest = max(slowest, float(res.get("s", 0.0)))
                    if res["outcome"] in BAD:
                        if len(examples) < 5:
                            examples.append({"index": i, "outcome": res["outcome"], "detail": res.get("detail", "")})
                        if save is not None:
                            dest = save / f"{fmt}-{seed}-{i}-{res['outcome']}{EXTENSION.get(fmt, '')}"
                            save.mkdir(parents=True, exist_ok=True)
                            if path.is_dir():
                                shutil.copytree(path, dest, dirs_exist_ok=True)
                            else:
                                shutil.copy(path, dest)
                        if res["outcome"] in ("abort", "hang"):
                            w.close()
                            w = Worker(limit, log, python)
                results[fmt] = {
                    "mutants": per_format,
                    **{k: counts.get(k, 0) for k in ("ok", "error", *BAD, "memory")},
                    "slowest_s": round(slowest, 4),
                    "wall_s": round(time.perf_counter() - t0, 2),
                    "examples": examples,
                }
                if progress:
                    r = results[fmt]
                    bad = " ".join(f"{k}={r[k]}" for k in BAD)
                    print(
                        f"{fmt:15s} {per_format} mutants: ok={r['ok']} error={r['error']} {bad} ({r['wall_s']} s)",
                        file=sys.stderr,
                    )
        finally:
            w.close()
    return results


COLUMNS = ("mutants", "ok", "error", "unclean", "panic", "abort", "hang", "memory", "slowest_s")


def table(results: dict[str, dict[str, Any]]) -> str:
    """The counts as a Markdown table."""
    head = ("format", "mutants", "ok", "clean error", "unclean", "panic", "abort", "hang", "of which MemoryError")
    rows = ["| " + " | ".join((*head, "slowest read (s)")) + " |", "|" + "---|" * (len(head) + 1)]
    for fmt, r in results.items():
        cells = [f"skipped: {r['skipped']}"] + [""] * 8 if "skipped" in r else [str(r[k]) for k in COLUMNS]
        rows.append("| " + " | ".join([fmt, *cells]) + " |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--per-format", type=int, default=300, help="mutants per format (default 300)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--formats", nargs="*", default=list(FORMATS), choices=FORMATS)
    ap.add_argument("--timeout", type=float, default=10.0, help="seconds per mutant before it counts as a hang")
    ap.add_argument("--limit-gb", type=float, default=2.0, help="the worker's address-space limit (GiB)")
    ap.add_argument("--save", type=Path, help="keep the mutants with bad outcomes here")
    ap.add_argument("--json", type=Path, help="write the results here")
    ap.add_argument("--worker-python", default=sys.executable, help="the interpreter whose ptseg_rs reads the mutants")
    args = ap.parse_args(argv)
    if args.worker:
        worker()
        return 0
    t = time.perf_counter()
    res = fuzz(
        args.per_format,
        args.seed,
        tuple(args.formats),
        args.timeout,
        int(args.limit_gb * (1 << 30)),
        args.save,
        progress=True,
        python=args.worker_python,
    )
    print(table(res))
    print(f"\n{time.perf_counter() - t:.1f} s", file=sys.stderr)
    for fmt, r in res.items():
        for e in r.get("examples", []):
            print(f"{fmt} #{e['index']}: {e['outcome']}: {e['detail']}", file=sys.stderr)
    if args.json:
        args.json.write_text(json.dumps(res, indent=1))
    return 1 if any(r.get(k, 0) for r in res.values() for k in BAD) else 0


if __name__ == "__main__":
    sys.exit(main())
