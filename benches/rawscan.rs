//! Raw-scan stages on a full KITTI sweep (000001 from ../shared when
//! present, else a simulated HDL-64E sweep of the same size): ground
//! removal, crops and re-centring, segment boxes.
//!
//! `cargo bench --bench rawscan`; `PTSEG_NUM_THREADS` caps the threads.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use ptseg_rs::boxes::{describe_segments, BoxMethod};
use ptseg_rs::formats::RawCloud;
use ptseg_rs::ground::{remove_ground, GroundConfig};
use ptseg_rs::prepare::{prepare_scan, ScanOptions};
use ptseg_rs::PointCloud;

/// The sweep to measure, and where it came from.
fn sweep() -> (PointCloud, String) {
    let shared = std::env::var_os("PTSEG_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    let path = shared.join("data/kitti/training/velodyne/000001.bin");
    match ptseg_rs::kitti::read_bin(&path) {
        Ok(c) => (c, "KITTI 000001".into()),
        Err(_) => {
            let cfg = ptseg_rs::sim::SceneConfig { clutter: true, curbs: true, ..Default::default() };
            let f = ptseg_rs::sim::simulate_frame(&cfg, &ptseg_rs::sim::Sensor::hdl64e(), 1);
            (f.scan.cloud, "simulated sweep (no ../shared)".into())
        }
    }
}

fn bench(c: &mut Criterion) {
    let (cloud, what) = sweep();
    eprintln!("rawscan: {what}, {} points, {} threads", cloud.len(), ptseg_rs::parallel::num_threads());
    let xyz = cloud.xyz_vec();
    let cfg = GroundConfig::default();
    c.bench_function("ground_removal", |b| b.iter(|| remove_ground(black_box(&xyz), &cfg).map(|g| g.num_ground())));
    let raw = RawCloud::from_cloud(&cloud);
    let opts = ScanOptions::kitti();
    c.bench_function("prepare_scan (recentre + ground)", |b| {
        b.iter(|| prepare_scan(black_box(&raw), &opts).map(|p| p.kept.len()))
    });
    // Boxes for a sweep's worth of segments: EC(0.5 m) components of the
    // non-ground points.
    let prepared = prepare_scan(&raw, &opts).expect("prepare");
    let kept = prepared.kept_xyz();
    let labels = ptseg_rs::cluster::euclidean_clusters(&kept, 0.5).expect("finite points");
    let mut segs: Vec<Vec<u32>> = vec![Vec::new(); labels.iter().copied().max().map_or(0, |m| m as usize + 1)];
    for (i, &l) in labels.iter().enumerate() {
        segs[l as usize].push(i as u32);
    }
    eprintln!("rawscan: {} segments for the box benchmark", segs.len());
    c.bench_function("segment boxes (lshape)", |b| {
        b.iter(|| describe_segments(black_box(&kept), &segs, BoxMethod::LShape).len())
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench
}
criterion_main!(benches);
