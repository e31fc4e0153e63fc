"""Resumable, atomic per-frame outputs.

Every file is written under a temporary name in its final folder, flushed
to disk and renamed over the final name, so an interrupted run never leaves
a half-written file under a final name. After a frame's files, a record
``.ptseg/<id>.json`` is written the same way: the sha256 of the frame's input,
a digest of the options (model included), and the sha256 of each output.
A re-run skips a frame only when its record matches on all three, the
outputs being re-hashed from disk, so a changed input, other options, or an
output edited or truncated since all make the frame run again.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["TMP_SUFFIX", "FrameStore", "atomic_write", "options_digest", "sha256_file"]

#: Temporary files end so; a run removes the ones an interrupted run left.
TMP_SUFFIX = ".ptseg-tmp"
RECORDS = ".ptseg"


def sha256_file(path: str | os.PathLike[str]) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _fsync_dir(folder: Path) -> None:
    # The rename itself must reach the disk, or a crash can undo it.
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write(path: str | os.PathLike[str], data: bytes, *, sync_dir: bool = True) -> str:
    """Writes `data` to `path` through a temporary file in the same folder
    (fsync, then rename). Returns the data's sha256."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}{TMP_SUFFIX}")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    if sync_dir:
        _fsync_dir(path.parent)
    return hashlib.sha256(data).hexdigest()


def options_digest(options: Mapping[str, Any]) -> str:
    """A stable digest of JSON-able options; a model given as a file is
    digested by content, so replacing the model re-runs every frame."""
    canon = dict(options)
    model = canon.get("model")
    if isinstance(model, (str, os.PathLike)) and os.path.isfile(model):
        canon["model"] = {"path": os.fspath(model), "sha256": sha256_file(model)}
    text = json.dumps(canon, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


class FrameStore:
    """An output folder filled frame by frame (see the module docs).

    ``FrameStore(out, options)``; `done` says whether a frame can be skipped,
    `commit` writes a frame's files and then its record. One run per folder
    at a time.
    """

    def __init__(self, out: str | os.PathLike[str], options: Mapping[str, Any]) -> None:
        self.out = Path(out)
        self.records = self.out / RECORDS
        self.records.mkdir(parents=True, exist_ok=True)
        self.options_digest = options_digest(options)
        self.stale_removed = self._remove_stale()

    def _remove_stale(self) -> int:
        n = 0
        for folder in (self.out, self.records):
            for p in folder.glob(f".*{TMP_SUFFIX}"):
                p.unlink(missing_ok=True)
                n += 1
        return n

    def _record_path(self, frame_id: str) -> Path:
        return self.records / f"{frame_id}.json"

    def done(self, frame_id: str, input_digest: str) -> bool:
        """True when `frame_id` was completed from the same input with the
        same options and its outputs are on disk unchanged."""
        try:
            rec = json.loads(self._record_path(frame_id).read_text())
        except (OSError, ValueError):
            return False
        if rec.get("input") != input_digest or rec.get("options") != self.options_digest:
            return False
        outputs = rec.get("outputs")
        if not isinstance(outputs, dict) or not outputs:
            return False
        for name, digest in outputs.items():
            p = self.out / name
            if not p.is_file() or sha256_file(p) != digest:
                return False
        return True

    def commit(self, frame_id: str, input_digest: str, files: Mapping[str, bytes]) -> None:
        """Writes `files` (names relative to the folder) atomically, then the
        frame's record; a crash before the record means the frame re-runs."""
        # An old record must not vouch for files being replaced.
        self._record_path(frame_id).unlink(missing_ok=True)
        digests = {}
        for name, data in files.items():
            path = self.out / name
            path.parent.mkdir(parents=True, exist_ok=True)
            digests[name] = atomic_write(path, data, sync_dir=False)
        _fsync_dir(self.out)
        rec = {"id": frame_id, "input": input_digest, "options": self.options_digest, "outputs": digests}
        atomic_write(self._record_path(frame_id), json.dumps(rec, indent=1).encode())
