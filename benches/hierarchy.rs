//! Criterion benchmarks of the Euclidean-clustering hierarchy (eps 2, 1,
//! 0.5, 0.25) on the real KITTI clouds from `../shared` (the foreground of
//! 000021 and the raw scan 000001) and on a seeded synthetic cloud, per
//! connectivity method. `PTSEG_BENCH_SYNTHETIC_N` sets the synthetic size.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ptseg_rs::{ClusterMethod, HierarchyBuilder};

use ptseg_rs::testing as data;

fn clouds() -> Vec<(String, Vec<[f32; 3]>)> {
    let mut out = Vec::new();
    match data::kitti_training() {
        Some(dir) => {
            out.push(("000021-foreground".to_string(), data::foreground(&dir, "000021")));
            out.push(("000001-raw".to_string(), data::read_scan(&dir, "000001")));
        }
        None => eprintln!("SKIPPED real KITTI clouds: ../shared/data/kitti/training not found; synthetic only"),
    }
    let n = std::env::var("PTSEG_BENCH_SYNTHETIC_N").ok().and_then(|v| v.parse().ok()).unwrap_or(100_000);
    out.push((format!("synthetic-{n}"), data::synthetic(n, 60, 7)));
    out
}

fn bench_hierarchy(c: &mut Criterion) {
    // `cargo test --all-targets` runs this binary without `--bench`, often
    // unoptimised: one pass of each bench there, and no BVH on large clouds
    // (seconds in release, minutes in debug).
    let measuring = std::env::args().any(|a| a == "--bench");
    let mut group = c.benchmark_group("hierarchy");
    for (name, xyz) in clouds() {
        eprintln!("{name}: {} points", xyz.len());
        for (label, method) in [("grid", ClusterMethod::Grid), ("parry-bvh", ClusterMethod::ParryBvh)] {
            if !measuring && method == ClusterMethod::ParryBvh && xyz.len() > 20_000 {
                continue;
            }
            let builder = HierarchyBuilder::new().method(method);
            // The BVH pass is O(N k): seconds on a raw scan, so fewer samples.
            group.sample_size(if method == ClusterMethod::ParryBvh && xyz.len() > 20_000 { 10 } else { 30 });
            group.bench_with_input(BenchmarkId::new(label, &name), &xyz, |b, xyz| {
                b.iter(|| builder.build(xyz).expect("hierarchy"))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench_hierarchy);
criterion_main!(benches);
