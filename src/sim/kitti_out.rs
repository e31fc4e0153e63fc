//! Simulated frames in KITTI layout: `velodyne/`, `label_2/`, `calib/`.

use std::path::Path;

use nalgebra::{Matrix3, Matrix3x4};

use super::lidar::{scan, Scan};
use super::scene::{generate, wrap_angle, Scene, SceneConfig, SimObject};
use super::sensor::Sensor;
use crate::error::{Error, Result};
use crate::io::kitti::{write_bin, write_calib, write_labels, Calib, CalibLayout, Label};
use crate::rng::Rng;

/// Image size of KITTI's left colour camera, for 2D boxes.
pub const IMAGE_SIZE: [f64; 2] = [1242.0, 375.0];

/// One simulated frame: the scene, its sweep, labels and calibration.
#[derive(Debug, Clone)]
pub struct SimFrame {
    /// What was simulated.
    pub scene: Scene,
    /// The sweep and per-point object ids.
    pub scan: Scan,
    /// One label per object of `scene`, in the same order.
    pub labels: Vec<Label>,
    /// The calibration the labels are expressed with.
    pub calib: Calib,
}

/// A nominal KITTI calibration: the camera 0.27 m behind and 0.08 m below
/// the LiDAR, axes as in KITTI (camera x right, y down, z forward), no
/// rectification, KITTI-like intrinsics. Offsets are whole centimetres so
/// the quantised object geometry maps exactly onto two-decimal labels.
pub fn nominal_calib() -> Calib {
    let p = Matrix3x4::new(720.0, 0.0, 620.0, 0.0, 0.0, 720.0, 180.0, 0.0, 0.0, 0.0, 1.0, 0.0);
    let mut p2 = p;
    p2[(0, 3)] = 45.0;
    let mut p1 = p;
    p1[(0, 3)] = -387.0;
    Calib {
        p: [p, p1, p2, p1],
        r0_rect: Matrix3::identity(),
        tr_velo_to_cam: Matrix3x4::new(0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, -0.08, 1.0, 0.0, 0.0, -0.27),
        tr_imu_to_velo: Matrix3x4::new(1.0, 0.0, 0.0, -0.81, 0.0, 1.0, 0.0, 0.32, 0.0, 0.0, 1.0, -0.8),
        layout: CalibLayout::Object,
    }
}

/// The KITTI label of a simulated object under `calib`. Objects outside the
/// left camera's view get an empty 2D box and truncation 1; occlusion is
/// written as 3 ("unknown"): the simulator does not estimate it.
pub fn object_label(obj: &SimObject, calib: &Calib) -> Label {
    let c = obj.bottom_center;
    let loc = calib.velo_to_rect_f64([c[0] as f64, c[1] as f64, c[2] as f64]);
    let rotation_y = wrap_angle(-obj.yaw - std::f32::consts::FRAC_PI_2) as f64;
    let alpha = wrap_angle((rotation_y - loc[0].atan2(loc[2])) as f32) as f64;
    let (bbox, truncated) = image_box(obj, calib);
    Label {
        class: obj.class.kitti_name().to_string(),
        truncated,
        occluded: 3,
        alpha,
        bbox,
        dimensions: [obj.size[2] as f64, obj.size[1] as f64, obj.size[0] as f64],
        location: loc,
        rotation_y,
        score: None,
        track_id: None,
    }
}

/// The 2D box of the object's corners in the left colour image, and the
/// fraction of it cut by the image border.
fn image_box(obj: &SimObject, calib: &Calib) -> ([f64; 4], f64) {
    let (s, co) = obj.yaw.sin_cos();
    let mut lo = [f64::MAX; 2];
    let mut hi = [f64::MIN; 2];
    for (dx, dy, dz) in (0..8).map(|k| ((k & 1) as f32 - 0.5, ((k >> 1) & 1) as f32 - 0.5, ((k >> 2) & 1) as f32)) {
        let (lx, ly) = (dx * obj.size[0], dy * obj.size[1]);
        let p = [
            obj.bottom_center[0] + co * lx - s * ly,
            obj.bottom_center[1] + s * lx + co * ly,
            obj.bottom_center[2] + dz * obj.size[2],
        ];
        let r = calib.velo_to_rect_f64([p[0] as f64, p[1] as f64, p[2] as f64]);
        if r[2] < 0.5 {
            return ([0.0; 4], 1.0);
        }
        let m = &calib.p[2];
        let h = [0, 1, 2].map(|row| m[(row, 0)] * r[0] + m[(row, 1)] * r[1] + m[(row, 2)] * r[2] + m[(row, 3)]);
        for a in 0..2 {
            lo[a] = lo[a].min(h[a] / h[2]);
            hi[a] = hi[a].max(h[a] / h[2]);
        }
    }
    let area = (hi[0] - lo[0]) * (hi[1] - lo[1]);
    let cl = [lo[0].clamp(0.0, IMAGE_SIZE[0]), lo[1].clamp(0.0, IMAGE_SIZE[1])];
    let ch = [hi[0].clamp(0.0, IMAGE_SIZE[0]), hi[1].clamp(0.0, IMAGE_SIZE[1])];
    let inside = (ch[0] - cl[0]) * (ch[1] - cl[1]);
    if inside <= 0.0 {
        return ([0.0; 4], 1.0);
    }
    ([cl[0], cl[1], ch[0], ch[1]], (1.0 - inside / area).clamp(0.0, 1.0))
}

/// Generates and scans one frame.
pub fn simulate_frame(cfg: &SceneConfig, sensor: &Sensor, seed: u64) -> SimFrame {
    let scene = generate(cfg, seed);
    let scan = scan(&scene, sensor, seed);
    let calib = nominal_calib();
    let labels = scene.objects.iter().map(|o| object_label(o, &calib)).collect();
    SimFrame { scene, scan, labels, calib }
}

/// The seed of frame `index` of a dataset simulated with `seed`.
pub fn frame_seed(seed: u64, index: u64) -> u64 {
    Rng::for_item(seed, index).next_u64()
}

/// Writes `frame` as `id` under `root` in KITTI's object layout, creating
/// the folders; every file is written atomically.
pub fn write_frame(root: &Path, id: &str, frame: &SimFrame) -> Result<()> {
    for sub in ["velodyne", "label_2", "calib"] {
        let dir = root.join(sub);
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    }
    write_bin(root.join("velodyne").join(format!("{id}.bin")), &frame.scan.cloud)?;
    write_labels(root.join("label_2").join(format!("{id}.txt")), &frame.labels)?;
    write_calib(root.join("calib").join(format!("{id}.txt")), &frame.calib)
}

/// Simulates `frames` frames into `root` (ids `000000`, `000001`, ...),
/// calling `progress(done)` after each; frames are independent given `seed`.
pub fn simulate_dataset(
    root: &Path,
    frames: usize,
    seed: u64,
    cfg: &SceneConfig,
    sensor: &Sensor,
    mut progress: impl FnMut(usize),
) -> Result<()> {
    for i in 0..frames {
        let frame = simulate_frame(cfg, sensor, frame_seed(seed, i as u64));
        write_frame(root, &format!("{i:06}"), &frame)?;
        progress(i + 1);
    }
    Ok(())
}
