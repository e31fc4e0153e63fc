//! Raw-scan stages on a full KITTI sweep (000001 from ../shared when
//! present, else a simulated HDL-64E sweep of the same size): ground
//! removal (the fit, re-attachment), crops and re-centring, the sweep
//! hierarchy, segment boxes, and `segment_scan` end to end with its
//! defaults (raw sweep to labels, geometric scorer) and its stage split.
//!
//! `cargo bench --bench rawscan`; `PTSEG_NUM_THREADS` caps the threads.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use ptseg_rs::GeometricScorer;
use ptseg_rs::PointCloud;
use ptseg_rs::RawCloud;
use ptseg_rs::SegmentOptions;
use ptseg_rs::{describe_segments, BoxMethod};
use ptseg_rs::{fit_ground, reattach_ground, remove_ground, GroundConfig};
use ptseg_rs::{prepare_scan, prepare_scan_f32, segment_scan, ScanOptions};
use ptseg_rs::{HierarchyBuilder, DEFAULT_EPS, SWEEP_EPS, SWEEP_Z_SCALE};

/// The sweep to measure, and where it came from.
fn sweep() -> (PointCloud, String) {
    let shared = std::env::var_os("PTSEG_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    let path = shared.join("data/kitti/training/velodyne/000001.bin");
    match ptseg_rs::read_bin(&path) {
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
    eprintln!("rawscan: {what}, {} points, {} threads", cloud.len(), ptseg_rs::num_threads());
    let xyz = cloud.xyz_vec();
    let cfg = GroundConfig::default();
    c.bench_function("ground_removal", |b| b.iter(|| remove_ground(black_box(&xyz), &cfg).map(|g| g.num_ground())));
    let fitted = fit_ground(&xyz, &cfg).expect("ground");
    c.bench_function("ground re-attachment", |b| {
        b.iter(|| {
            let mut g = fitted.clone();
            reattach_ground(black_box(&xyz), &mut g, cfg.reattach_height, cfg.reattach_radius).expect("checked")
        })
    });
    let raw = RawCloud::from_cloud(&cloud);
    let opts = ScanOptions::default();
    c.bench_function("prepare_scan (recentre + ground)", |b| {
        b.iter(|| prepare_scan(black_box(&raw), &opts).map(|p| p.kept.len()))
    });
    c.bench_function("prepare_scan_f32 (the float32 rows, recentre + ground)", |b| {
        b.iter(|| prepare_scan_f32(black_box(cloud.as_flat()), 4, &opts).map(|p| p.kept.len()))
    });
    // Boxes for a sweep's worth of segments: EC(0.5 m) components of the
    // non-ground points.
    let prepared = prepare_scan(&raw, &opts).expect("prepare");
    let kept = prepared.kept_xyz();
    // The hierarchy on the kept points: the paper's ladder and the sweep's.
    let paper = HierarchyBuilder::new().eps(&DEFAULT_EPS);
    let sweep_h = HierarchyBuilder::new().eps(&SWEEP_EPS).z_scale(SWEEP_Z_SCALE);
    c.bench_function("hierarchy on kept points, paper eps", |b| {
        b.iter(|| paper.build(black_box(&kept)).map(|h| h.tree().len()))
    });
    c.bench_function("hierarchy on kept points, sweep eps and z_scale", |b| {
        b.iter(|| sweep_h.build(black_box(&kept)).map(|h| h.tree().len()))
    });
    let labels = ptseg_rs::euclidean_clusters(&kept, 0.5).expect("finite points");
    let mut segs: Vec<Vec<u32>> = vec![Vec::new(); labels.iter().copied().max().map_or(0, |m| m as usize + 1)];
    for (i, &l) in labels.iter().enumerate() {
        segs[l as usize].push(i as u32);
    }
    eprintln!("rawscan: {} segments for the box benchmark", segs.len());
    c.bench_function("segment boxes (lshape)", |b| {
        b.iter(|| describe_segments(black_box(&kept), &segs, BoxMethod::LShape).len())
    });

    // The whole raw-scan pipeline with the sweep defaults and the geometric
    // scorer, and the median stage split over 15 runs.
    let seg_opts = SegmentOptions::sweep();
    let mut scorer = GeometricScorer::default();
    let mut split: Vec<[f64; 9]> = Vec::new();
    for _ in 0..15 {
        let t = std::time::Instant::now();
        let s = segment_scan(&raw, &mut scorer, &opts, &seg_opts).expect("segment_scan");
        let st = &s.segmentation.stats;
        let pt = s.prepared.times;
        split.push([
            pt.crop_s,
            pt.sensor_height_s,
            pt.ground_s,
            pt.reattach_s,
            st.hierarchy_s,
            st.preprocess_s,
            st.scoring_s,
            st.search_s,
            t.elapsed().as_secs_f64(),
        ]);
    }
    let median = |k: usize| {
        let mut v: Vec<f64> = split.iter().map(|r| r[k]).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2] * 1e3
    };
    eprintln!(
        "rawscan: segment_scan stage split (median ms): crop {:.1}, sensor height {:.1}, ground fit {:.1}, re-attachment {:.1}, hierarchy {:.1}, preprocess {:.1}, scoring {:.1}, search {:.1}, total {:.1}",
        median(0), median(1), median(2), median(3), median(4), median(5), median(6), median(7), median(8)
    );
    c.bench_function("segment_scan (geometric, sweep defaults)", |b| {
        b.iter(|| segment_scan(black_box(&raw), &mut scorer, &opts, &seg_opts).map(|s| s.len()))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench
}
criterion_main!(benches);
