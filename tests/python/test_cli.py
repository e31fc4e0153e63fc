"""The `ptseg` command line, run as a user would."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import ptseg_rs
from ptseg_rs.cli import main


def test_simulate_then_show(tmp_path: Path) -> None:
    assert main(["simulate", "--frames", "2", "--out", str(tmp_path / "sim"), "--seed", "3"]) == 0
    ds = ptseg_rs.KittiDataset(tmp_path / "sim")
    assert ds.ids == ["000000", "000001"]
    out = tmp_path / "f.png"
    assert main(["show", str(tmp_path / "sim" / "velodyne" / "000001.bin"), "--out", str(out), "--size", "200"]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"


def test_errors_are_reported_not_raised(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["show", str(tmp_path / "missing.bin")]) == 1
    err = capsys.readouterr().err
    assert "missing.bin" in err and "error" in err


def test_module_entry_point() -> None:
    r = subprocess.run([sys.executable, "-m", "ptseg_rs", "--version"], capture_output=True, text=True, check=True)
    assert ptseg_rs.__version__ in r.stdout
