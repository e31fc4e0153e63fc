//! Realism check of the simulator: points per car against range, and the
//! EC baselines' error table, on simulated frames next to the real KITTI
//! frames in `../shared` (when present).
//!
//! `cargo run --release --example sim_realism [FRAMES]`

use ptseg_rs::eval::GroundTruth;
use ptseg_rs::eval::{evaluate, ErrorTable, GtObject, OverlapPolicy};
use ptseg_rs::sim::{frame_seed, simulate_frame, SceneConfig, Sensor};
use ptseg_rs::KittiDataset;
use ptseg_rs::{HierarchyBuilder, DEFAULT_EPS};
use ptseg_rs::{PointCloud, Result};

const RANGE_BINS: [f32; 7] = [0.0, 10.0, 20.0, 30.0, 40.0, 60.0, 80.0];

fn report(name: &str, frames: &[(PointCloud, GroundTruth)]) -> Result<()> {
    let mut cars: Vec<Vec<usize>> = vec![Vec::new(); RANGE_BINS.len()];
    let mut tables = vec![ErrorTable::default(); DEFAULT_EPS.len()];
    let mut foreground = 0;
    for (cloud, gt) in frames {
        let fg = gt.foreground(cloud)?;
        foreground += fg.cloud.len();
        let xyz = fg.cloud.xyz_vec();
        for (b, pts) in fg.truth.boxes.iter().zip(&fg.truth.box_points) {
            if b.class != "Car" || pts.is_empty() {
                continue;
            }
            let mean = |a: usize| pts.iter().map(|&p| xyz[p as usize][a]).sum::<f32>() / pts.len() as f32;
            let r = mean(0).hypot(mean(1));
            let bin = RANGE_BINS.iter().rposition(|&lo| r >= lo).unwrap_or(0);
            cars[bin].push(pts.len());
        }
        let objects = GtObject::from_truth(&fg.truth);
        let h = HierarchyBuilder::new().build(&xyz)?;
        for (level, table) in tables.iter_mut().enumerate() {
            let labels = h.tree().labels_at_level(level as u8);
            table.merge(&ErrorTable::from_outcomes(&evaluate(&labels, &xyz, &objects, OverlapPolicy::SkipObject)?));
        }
    }
    let n = frames.len().max(1) as f64;
    let points: usize = frames.iter().map(|f| f.0.len()).sum();
    println!(
        "== {name}: {} frames, {:.0} points/frame, {:.0} foreground points/frame",
        frames.len(),
        points as f64 / n,
        foreground as f64 / n
    );
    for (bin, counts) in cars.iter_mut().enumerate().filter(|(_, c)| !c.is_empty()) {
        counts.sort_unstable();
        let hi = RANGE_BINS.get(bin + 1).map_or("inf".to_string(), |v| v.to_string());
        println!(
            "  cars {:>2}-{:<3} m: {:3} cars, median {:5} points",
            RANGE_BINS[bin],
            hi,
            counts.len(),
            counts[counts.len() / 2]
        );
    }
    for (eps, t) in DEFAULT_EPS.iter().zip(&tables) {
        let a = &t.all;
        println!(
            "  EC({eps}): under {:.1} over {:.1} total {:.1} ({} objects)",
            a.under_pct(),
            a.over_pct(),
            a.total_pct(),
            a.objects
        );
    }
    Ok(())
}

fn main() -> Result<()> {
    let frames: u64 = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(8);
    let real_dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/kitti/training");
    if real_dir.is_dir() {
        let ds = KittiDataset::open(&real_dir)?;
        let mut real = Vec::new();
        for f in ds.iter() {
            let f = f?;
            let gt = GroundTruth::compute(&f.points, &f.labels.unwrap_or_default(), &f.calib);
            real.push((f.points, gt));
        }
        report("real KITTI", &real)?;
    } else {
        println!("real KITTI frames not found at {}: simulated frames only", real_dir.display());
    }
    let cfg = SceneConfig::default();
    let sim: Vec<_> = (0..frames)
        .map(|i| {
            let f = simulate_frame(&cfg, &Sensor::hdl64e(), frame_seed(1, i));
            let gt = GroundTruth::compute(&f.scan.cloud, &f.labels, &f.calib);
            (f.scan.cloud, gt)
        })
        .collect();
    report("simulated", &sim)
}
