//! Oracles and fixtures for tests and benchmarks (feature `test-utils`):
//! nothing here is part of the library's API, and nothing here is fast.

use std::path::{Path, PathBuf};

use crate::eval::GroundTruth;
use crate::segment::cluster::dist2;
pub use crate::segment::cluster::UnionFind;

/// O(n²) reference: every pair is tested. The oracle for the clustering.
pub fn brute_force_clusters(xyz: &[[f32; 3]], eps: f32) -> Vec<u32> {
    let eps2 = (eps as f64) * (eps as f64);
    let mut uf = UnionFind::new(xyz.len());
    for i in 0..xyz.len() {
        for j in i + 1..xyz.len() {
            if dist2(&xyz[i], &xyz[j]) <= eps2 {
                uf.union(i as u32, j as u32);
            }
        }
    }
    uf.labels()
}

/// Environment variable that turns a missing `../shared` folder from a skip
/// into a failure (CI sets it where the data is present).
pub const REQUIRE_DATA_ENV: &str = "PTSEG_REQUIRE_DATA";

/// `rel` under the shared data root (`$PTSEG_SHARED`, else `../shared`
/// beside the crate) when it exists. When it does not, prints why the
/// caller skips and returns `None`, or panics when `PTSEG_REQUIRE_DATA=1`:
/// a test that needs real data must not pass by skipping where the data is
/// promised.
pub fn shared_dir(rel: &str) -> Option<PathBuf> {
    let root = std::env::var_os("PTSEG_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    let dir = root.join(rel);
    if dir.is_dir() {
        return Some(dir);
    }
    let required = std::env::var(REQUIRE_DATA_ENV).is_ok_and(|v| v == "1");
    assert!(!required, "{} not found and {REQUIRE_DATA_ENV}=1", dir.display());
    eprintln!("SKIPPED: {} not found (real data lives in ../shared)", dir.display());
    None
}

/// `../shared/data/kitti/training`, the 8 real KITTI object frames.
pub fn kitti_training() -> Option<PathBuf> {
    shared_dir("data/kitti/training")
}

/// `../shared/data/kitti_tracking/training`, the real tracking sequence.
pub fn kitti_tracking() -> Option<PathBuf> {
    shared_dir("data/kitti_tracking/training")
}

/// The 8 shared KITTI object frames.
pub const KITTI_FRAMES: [&str; 8] = ["000000", "000001", "000002", "000007", "000010", "000021", "000114", "004139"];

/// The xyz of frame `id`'s velodyne scan in a KITTI object folder.
pub fn read_scan(dir: &Path, id: &str) -> Vec<[f32; 3]> {
    crate::read_bin(dir.join("velodyne").join(format!("{id}.bin"))).expect("read scan").xyz_vec()
}

/// The xyz of frame `id`'s points inside its ground-truth boxes (the
/// paper's foreground).
pub fn foreground(dir: &Path, id: &str) -> Vec<[f32; 3]> {
    let ds = crate::KittiDataset::open(dir).expect("open KITTI folder");
    let frame = ds.frame(id).expect("read frame");
    let truth = GroundTruth::compute(&frame.points, frame.labels.as_deref().unwrap_or(&[]), &frame.calib);
    truth.foreground(&frame.points).expect("foreground").cloud.xyz_vec()
}

/// A seeded synthetic street-like scene: a ground plane and `objects` boxy
/// blobs of points, `n` points in all.
pub fn synthetic(n: usize, objects: usize, seed: u64) -> Vec<[f32; 3]> {
    let mut rng = crate::Rng::new(seed);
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
