"""The benchmark scripts this round leans on still run, and the ground
table they print is the one `benches/README.md` documents."""

from __future__ import annotations

import os
import subprocess
import sys

from conftest import ROOT, SHARED, shared_or_skip

BENCHES = ROOT / "benches" / "python"


def run(script: str, *args: str) -> str:
    env = {**os.environ, "PTSEG_SHARED": str(SHARED)}
    out = subprocess.run(
        [sys.executable, str(BENCHES / script), *args], capture_output=True, text=True, env=env, timeout=300, check=True
    )
    return out.stdout


def test_eval_ground_reproduces_the_documented_table(kitti_dir):
    shared_or_skip(SHARED / "data" / "semantic", "real semantic scans")
    shared_or_skip(SHARED / "data" / "kitti_tracking" / "training", "KITTI tracking sequence")
    out = run("eval_ground.py")
    # benches/README.md, "Ground recall and object loss", both rules.
    assert "SemanticKITTI 000700: recall 96.11 %" in out, out
    assert "SemanticKITTI 000750: recall 98.07 %" in out, out
    assert "RELLIS-3D 000104: recall 97.66 %, standing called ground 13.10 %" in out, out
    assert "held-out 5 / all 8: 6 / tracking 35; those box points called ground 0.39 %" in out, out


def test_bench_scan_runs_in_blocks_and_after_the_peers(kitti_dir):
    out = run("bench_scan.py", "--repeat", "1", "--no-peers")
    assert "timing: a block of calls per method" in out, out
    assert "median over 8 frames: segment_scan" in out, out
    out = run("bench_scan.py", "--repeat", "1", "--after", "--no-peers")
    assert "segment_scan median over 8 frames: after nothing" in out, out


def test_eval_bases_prints_the_grid_rows(tmp_path):
    shared_or_skip(SHARED / "data" / "kitti_tracking" / "training", "KITTI tracking sequence")
    out = run("eval_bases.py", "--frames", "2", "--only", "off", "0.3,1.5", "--work", str(tmp_path))
    rows = [line for line in out.splitlines() if line.startswith(("| off", "| 0.3, 1.5"))]
    assert len(rows) == 2, out
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        totals = [float(c.split()[0]) for c in cells[2:-1]]
        assert len(totals) == 2 and abs(sum(totals) - float(cells[-1])) < 0.11, row


def test_eval_ground_names_the_peers_it_cannot_run_or_prints_their_rows(kitti_dir):
    shared_or_skip(SHARED / "data" / "semantic", "real semantic scans")
    shared_or_skip(SHARED / "data" / "kitti_tracking" / "training", "KITTI tracking sequence")
    out = run("eval_ground.py", "--peers")
    for peer, package in (("Patchwork++", "pypatchworkpp"), ("TRAVEL", "travel-seg")):
        assert f"{peer}: {package} not installed" in out or f"\n{peer}\nSemanticKITTI 000700: recall" in out, out
