//! Real and synthetic clouds for the hierarchy benchmarks and tests.
//!
//! Reads the shared KITTI frames with a few lines of its own (the library's
//! reader and ground-truth module live elsewhere) so the benchmarks measure
//! only clustering.

#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// `../shared/data/kitti/training` (or `$PTSEG_SHARED/data/kitti/training`).
pub fn kitti_dir() -> Option<PathBuf> {
    let root = std::env::var_os("PTSEG_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    let dir = root.join("data/kitti/training");
    dir.is_dir().then_some(dir)
}

/// The xyz of a KITTI velodyne scan (f32 LE x, y, z, reflectance).
pub fn read_scan(dir: &Path, frame: &str) -> Vec<[f32; 3]> {
    let bytes = std::fs::read(dir.join("velodyne").join(format!("{frame}.bin"))).expect("read scan");
    let f: Vec<f32> = bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    f.chunks_exact(4).map(|p| [p[0], p[1], p[2]]).collect()
}

/// The points of `frame` inside any ground-truth 3D box (DontCare excluded):
/// velodyne -> rectified camera via `R0_rect * Tr_velo_to_cam`, then the box
/// test `|x| <= l/2, |z| <= w/2, -h <= y <= 0` in the box frame.
pub fn foreground(dir: &Path, frame: &str) -> Vec<[f32; 3]> {
    let calib = std::fs::read_to_string(dir.join("calib").join(format!("{frame}.txt"))).expect("read calib");
    let row = |name: &str| -> Vec<f64> {
        let line = calib.lines().find(|l| l.starts_with(name)).expect("calib key");
        line.split_whitespace().skip(1).map(|v| v.parse().expect("calib value")).collect()
    };
    let (r0, tr) = (row("R0_rect:"), row("Tr_velo_to_cam:"));
    let labels = std::fs::read_to_string(dir.join("label_2").join(format!("{frame}.txt"))).expect("read labels");
    // (h, w, l, x, y, z, ry) per box.
    let boxes: Vec<[f64; 7]> = labels
        .lines()
        .filter(|l| !l.starts_with("DontCare") && !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().skip(8).take(7).map(|v| v.parse().expect("label value")).collect();
            [v[0], v[1], v[2], v[3], v[4], v[5], v[6]]
        })
        .collect();
    read_scan(dir, frame)
        .into_iter()
        .filter(|p| {
            let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
            let c: Vec<f64> =
                (0..3).map(|r| tr[4 * r] * x + tr[4 * r + 1] * y + tr[4 * r + 2] * z + tr[4 * r + 3]).collect();
            let q: Vec<f64> = (0..3).map(|r| r0[3 * r] * c[0] + r0[3 * r + 1] * c[1] + r0[3 * r + 2] * c[2]).collect();
            boxes.iter().any(|b| {
                let (dx, dy, dz) = (q[0] - b[3], q[1] - b[4], q[2] - b[5]);
                let (s, co) = b[6].sin_cos();
                let bx = co * dx - s * dz;
                let bz = s * dx + co * dz;
                bx.abs() <= b[2] / 2.0 && bz.abs() <= b[1] / 2.0 && dy >= -b[0] && dy <= 0.0
            })
        })
        .collect()
}

/// A seeded synthetic street-like scene: a ground plane and `objects` boxy
/// blobs of points, `n` points in all.
pub fn synthetic(n: usize, objects: usize, seed: u64) -> Vec<[f32; 3]> {
    let mut rng = ptseg_rs::Rng::new(seed);
    let centers: Vec<[f32; 3]> =
        (0..objects).map(|_| [rng.uniform(-40.0, 40.0), rng.uniform(-40.0, 40.0), rng.uniform(-1.0, 1.0)]).collect();
    (0..n)
        .map(|i| {
            if i % 2 == 0 || centers.is_empty() {
                [rng.uniform(-50.0, 50.0), rng.uniform(-50.0, 50.0), -1.7 + 0.05 * rng.normal()]
            } else {
                let c = centers[rng.below(centers.len() as u32) as usize];
                [c[0] + rng.uniform(-2.0, 2.0), c[1] + rng.uniform(-1.0, 1.0), c[2] + rng.uniform(-0.8, 0.8)]
            }
        })
        .collect()
}
