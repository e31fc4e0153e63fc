//! Realism check of the simulator against the real KITTI frames in
//! `../shared` (when present):
//!
//! - cars: points per car against range, and the EC baselines' error table;
//! - people: for pedestrians and cyclists, per range bin (0-10, 10-20,
//!   20-30, 30-45 m), the point count (median and quartiles), the number of
//!   beams (rings) that hit the person and the points per ring, and the
//!   extents of the points over the box's: height, along the sensor's ray,
//!   across it; for all persons with points, then for those seen over at
//!   least 60 % of their box's height (the others are mostly hidden behind
//!   something). Before (the capsule bodies, `Bodies::Capsules`) and after
//!   (the articulated bodies, and the groups of `SceneConfig::people_groups`).
//!
//! `cargo run --release --example sim_realism [FRAMES] [--people]`
//! (`--people`: the people tables only; the real frames are read from
//! `$PTSEG_SHARED/data/kitti/training`, default `../shared`).

use ptseg_rs::eval::{evaluate, rectified, ErrorTable, GroundTruth, GtObject, OverlapPolicy};
use ptseg_rs::sim::{frame_seed, simulate_frame, Bodies, SceneConfig, Sensor};
use ptseg_rs::{Calib, PointCloud, Result};
use ptseg_rs::{HierarchyBuilder, KittiDataset, Label, DEFAULT_EPS};

const RANGE_BINS: [f32; 7] = [0.0, 10.0, 20.0, 30.0, 40.0, 60.0, 80.0];
const PEOPLE_BINS: [f32; 5] = [0.0, 10.0, 20.0, 30.0, 45.0];
/// Two returns of one object are on different rings when their elevations
/// differ by more than this (degrees): the HDL-64E's beams are 0.33-0.5
/// degrees apart.
const RING_GAP_DEG: f64 = 0.15;

/// One labelled frame: the sweep, its ground truth and calibration.
struct Labelled {
    cloud: PointCloud,
    truth: GroundTruth,
    calib: Calib,
}

fn report(name: &str, frames: &[Labelled]) -> Result<()> {
    let mut cars: Vec<Vec<usize>> = vec![Vec::new(); RANGE_BINS.len()];
    let mut tables = vec![ErrorTable::default(); DEFAULT_EPS.len()];
    let mut foreground = 0;
    for f in frames {
        let fg = f.truth.foreground(&f.cloud)?;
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
    let points: usize = frames.iter().map(|f| f.cloud.len()).sum();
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

/// The measurements of one person's returns.
#[derive(Debug, Clone, Copy)]
struct PersonStats {
    range: f32,
    points: f64,
    rings: f64,
    height: f64,
    along: f64,
    across: f64,
}

/// Every pedestrian's or cyclist's (`class`) returns in `frame`, measured;
/// boxes that share points with another, or hold fewer than 3, are left out.
fn people_stats(frame: &Labelled, class: &str) -> Vec<PersonStats> {
    let rect = rectified(&frame.cloud, &frame.calib);
    let pts = frame.cloud.points();
    let mut out = Vec::new();
    for (k, (label, idx)) in frame.truth.boxes.iter().zip(&frame.truth.box_points).enumerate() {
        if label.class != class || idx.len() < 3 || frame.truth.overlapping[k] {
            continue;
        }
        let n = idx.len() as f64;
        let (mx, my) = idx.iter().fold((0.0, 0.0), |(a, b), &i| (a + pts[i as usize][0], b + pts[i as usize][1]));
        let range = (mx / n as f32).hypot(my / n as f32);
        let mut elev: Vec<f64> = idx
            .iter()
            .map(|&i| {
                let p = pts[i as usize];
                (p[2] as f64).atan2((p[0] as f64).hypot(p[1] as f64)).to_degrees()
            })
            .collect();
        elev.sort_by(f64::total_cmp);
        let rings = 1 + elev.windows(2).filter(|w| w[1] - w[0] > RING_GAP_DEG).count();
        let (along_box, across_box, u) = ray_extents(label);
        let v = [-u[1], u[0]];
        let spread = |f: &dyn Fn(&[f64; 3]) -> f64| {
            let vals = idx.iter().map(|&i| f(&rect[i as usize]));
            let (lo, hi) = vals.fold((f64::MAX, f64::MIN), |(lo, hi), x| (lo.min(x), hi.max(x)));
            hi - lo
        };
        out.push(PersonStats {
            range,
            points: n,
            rings: rings as f64,
            height: spread(&|p| p[1]) / label.dimensions[0],
            along: spread(&|p| p[0] * u[0] + p[2] * u[1]) / along_box,
            across: spread(&|p| p[0] * v[0] + p[2] * v[1]) / across_box,
        });
    }
    out
}

/// The box's extents along the horizontal ray from the camera to its
/// centre and across it, and that ray's unit direction (camera x, z).
fn ray_extents(label: &Label) -> (f64, f64, [f64; 2]) {
    let [_, w, l] = label.dimensions;
    let [x, _, z] = label.location;
    let norm = x.hypot(z).max(1e-9);
    let u = [x / norm, z / norm];
    let v = [-u[1], u[0]];
    // The box's length axis in camera (x, z) is (cos ry, -sin ry), its
    // width axis (sin ry, cos ry).
    let (s, c) = label.rotation_y.sin_cos();
    let ext = |d: [f64; 2]| l * (c * d[0] - s * d[1]).abs() + w * (s * d[0] + c * d[1]).abs();
    (ext(u), ext(v), u)
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// The people table of `frames`; with `seen` > 0, only the persons whose
/// returns span at least that share of their box's height.
fn people_table(name: &str, frames: &[Labelled], seen: f64) {
    for class in ["Pedestrian", "Cyclist"] {
        let all: Vec<PersonStats> =
            frames.iter().flat_map(|f| people_stats(f, class)).filter(|s| s.height >= seen).collect();
        let which = if seen > 0.0 { format!(", seen over >= {seen} of their height") } else { String::new() };
        println!("\n{class}s, {name}{which} ({} frames, {} persons):\n", frames.len(), all.len());
        println!(
            "| range (m) | n | points: median [IQR] | rings | points/ring | height/box | along ray/box | across/box |"
        );
        println!("|---|---|---|---|---|---|---|---|");
        for b in 0..PEOPLE_BINS.len() - 1 {
            let (lo, hi) = (PEOPLE_BINS[b], PEOPLE_BINS[b + 1]);
            let sel: Vec<&PersonStats> = all.iter().filter(|s| s.range >= lo && s.range < hi).collect();
            if sel.is_empty() {
                println!("| {lo}-{hi} | 0 | - | - | - | - | - | - |");
                continue;
            }
            let col = |f: &dyn Fn(&PersonStats) -> f64| {
                let mut v: Vec<f64> = sel.iter().map(|s| f(s)).collect();
                v.sort_by(f64::total_cmp);
                v
            };
            let pts = col(&|s| s.points);
            let med = |f: &dyn Fn(&PersonStats) -> f64| quantile(&col(f), 0.5);
            println!(
                "| {lo}-{hi} | {} | {:.0} [{:.0}-{:.0}] | {:.0} | {:.1} | {:.2} | {:.2} | {:.2} |",
                sel.len(),
                quantile(&pts, 0.5),
                quantile(&pts, 0.25),
                quantile(&pts, 0.75),
                med(&|s| s.rings),
                med(&|s| s.points / s.rings),
                med(&|s| s.height),
                med(&|s| s.along),
                med(&|s| s.across),
            );
        }
    }
}

fn simulated(cfg: &SceneConfig, seed: u64, frames: u64) -> Vec<Labelled> {
    (0..frames)
        .map(|i| {
            let f = simulate_frame(cfg, &Sensor::hdl64e(), frame_seed(seed, i));
            let truth = GroundTruth::compute(&f.scan.cloud, &f.labels, &f.calib);
            Labelled { cloud: f.scan.cloud, truth, calib: f.calib }
        })
        .collect()
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let people_only = args.iter().any(|a| a == "--people");
    let frames: u64 = args.iter().find_map(|a| a.parse().ok()).unwrap_or(8);
    // As the tests find it: $PTSEG_SHARED, else ../shared beside the checkout.
    let shared = std::env::var_os("PTSEG_SHARED")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    let real_dir = shared.join("data/kitti/training");
    if real_dir.is_dir() {
        let ds = KittiDataset::open(&real_dir)?;
        let mut real = Vec::new();
        for f in ds.iter() {
            let f = f?;
            let truth = GroundTruth::compute(&f.points, &f.labels.unwrap_or_default(), &f.calib);
            real.push(Labelled { cloud: f.points, truth, calib: f.calib });
        }
        if !people_only {
            report("real KITTI", &real)?;
        }
        for seen in [0.0, 0.6] {
            people_table("real KITTI (all 8 shared frames)", &real, seen);
        }
    } else {
        println!("real KITTI frames not found at {}: simulated frames only", real_dir.display());
    }
    if !people_only {
        report("simulated", &simulated(&SceneConfig::default(), 1, frames))?;
    }
    // Street scenes with a crowd each, people as before and as now; and
    // the people groups.
    let before = SceneConfig { crowds: 1, bodies: Bodies::Capsules, ..SceneConfig::default() };
    let after = SceneConfig { crowds: 1, ..SceneConfig::default() };
    let groups = SceneConfig { people_groups: 6, ..SceneConfig::default() };
    let sets = [
        ("simulated, capsule bodies (before), street + 1 crowd", before),
        ("simulated, articulated bodies, street + 1 crowd", after),
        ("simulated, articulated bodies, street + 6 people groups", groups),
    ];
    for (name, cfg) in sets {
        let frames = simulated(&cfg, 1, frames);
        for seen in [0.0, 0.6] {
            people_table(name, &frames, seen);
        }
    }
    Ok(())
}
