"""Throughput of streamed `ptseg eval`: local engine vs Ray on one machine.

Simulates FRAMES frames, then runs `ptseg eval` over them with each engine
as a user would (a fresh process each, Ray's start-up included in the wall
time) and prints frames/s, per-stage mean times and the speed-up; checks
that both engines print the same tables.

    .venv/bin/python benches/python/bench_stream.py [--frames 200] [--model geometric] [--methods ...]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import ptseg_rs


def run(cmd: list[str], stats: Path) -> tuple[float, dict[str, object], str]:
    t0 = time.perf_counter()
    r = subprocess.run([*cmd, "--stats", str(stats)], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{r.stderr}")
    return wall, json.loads(stats.read_text()), r.stdout


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--model", default="geometric", help="'geometric', an .onnx path, or 'default' (embedded)")
    p.add_argument("--methods", nargs="+", default=["ec", "oracle", "gt-avg", "avg"])
    p.add_argument("--num-cpus", type=int, default=os.cpu_count() or 1)
    p.add_argument("--work", default=None, help="folder for the simulated frames (default: a temporary one)")
    args = p.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        work = Path(args.work or tmp)
        data = work / f"sim_{args.frames}_{args.seed}"
        if not (data / "velodyne").is_dir() or len(list((data / "velodyne").glob("*.bin"))) != args.frames:
            t0 = time.perf_counter()
            ptseg_rs.simulate_dataset(data, args.frames, args.seed)
            print(f"simulated {args.frames} frames in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
        base = [sys.executable, "-m", "ptseg_rs", "eval", str(data), "--methods", *args.methods, "--format", "json"]
        if args.model != "default":
            base += ["--model", args.model]
        results = {}
        for engine in ("local", "ray"):
            cmd = [*base, "--engine", engine]
            if engine == "ray":
                cmd += ["--num-cpus", str(args.num_cpus)]
            results[engine] = run(cmd, work / f"stats_{engine}.json")

    print(
        f"`ptseg eval` over {args.frames} simulated frames, methods {' '.join(args.methods)}, model {args.model}, "
        f"{os.cpu_count()} CPUs (a shared machine: figures vary from run to run)\n"
    )
    print("| engine | workers | wall s (process) | wall s (frames) | frames/s | speed-up | " + "stage ms/frame |")
    print("|---|---|---|---|---|---|---|")
    local_fps = results["local"][1]["frames_per_s"]
    for engine, (wall, stats, _) in results.items():
        stages = ", ".join(f"{k.removesuffix('_s')} {v:.1f}" for k, v in stats["stage_mean_ms"].items())
        fps = stats["frames_per_s"]
        print(
            f"| {engine} | {stats['workers']} | {wall:.1f} | {stats['wall_s']:.1f} | {fps:.1f} | "
            f"{fps / local_fps:.2f}x | {stages} |"
        )
    same = results["local"][2] == results["ray"][2]
    print(f"\ntables identical: {same}")
    if not same:
        sys.exit(1)


if __name__ == "__main__":
    main()
