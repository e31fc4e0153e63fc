"""The readers' fuzzer (tests/fuzz/fuzz_readers.py), CI-sized: a few
hundred seeded mutants of files our writers made, per format, each read in
a worker under a 2 GiB address-space limit and a timeout. No reader may
panic, abort, hang, or raise anything but a clean error. `make fuzz` runs
10,000 per format."""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path
from types import ModuleType

FUZZ = Path(__file__).resolve().parents[1] / "fuzz" / "fuzz_readers.py"
PER_FORMAT = int(os.environ.get("PTSEG_FUZZ_MUTANTS", "300"))


def _fuzzer() -> ModuleType:
    spec = importlib.util.spec_from_file_location("fuzz_readers", FUZZ)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["fuzz_readers"] = mod
    spec.loader.exec_module(mod)
    return mod


def test_no_reader_panics_aborts_or_hangs() -> None:
    fz = _fuzzer()
    res = fz.fuzz(PER_FORMAT, seed=int(os.environ.get("PTSEG_FUZZ_SEED", "0")))
    print(fz.table(res))
    bad = {fmt: r["examples"] for fmt, r in res.items() if any(r.get(k) for k in fz.BAD)}
    assert not bad, f"{fz.table(res)}\n{bad}"
    core = [r for fmt, r in res.items() if fmt not in fz.BAGS]
    assert all(r["mutants"] == PER_FORMAT for r in core)
    # The mutants reach past the first check: some read, some fail.
    assert all(r["ok"] > 0 and r["error"] > 0 for r in core), fz.table(res)
