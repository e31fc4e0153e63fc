//! Simulated frames in KITTI layout: `velodyne/`, `label_2/`, `calib/`;
//! and per-point labels in SemanticKITTI's, `labels/`.

use std::path::Path;

use nalgebra::{Matrix3, Matrix3x4};

use super::lidar::{scan, Scan};
use super::scene::{generate, wrap_angle, ObjectClass, Part, Scene, SceneConfig, SimObject};
use super::sensor::Sensor;
use crate::error::{Error, Result};
use crate::io::kitti::{write_bin, write_calib, write_labels, Calib, CalibLayout, Label};
use crate::io::semantic::{pack_semantic, write_semantic_labels};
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

/// The SemanticKITTI class id a simulated object is labelled with: car 10,
/// other-vehicle 20 (vans), truck 18, on-rails 16 (trams), person 30
/// (walking or seated), bicyclist 31, other-object 99 (misc: a stuff class,
/// so misc objects are no instances).
pub fn semantic_class(class: ObjectClass) -> u16 {
    match class {
        ObjectClass::Car => 10,
        ObjectClass::Van => 20,
        ObjectClass::Truck => 18,
        ObjectClass::Tram => 16,
        ObjectClass::Pedestrian | ObjectClass::PersonSitting => 30,
        ObjectClass::Cyclist => 31,
        ObjectClass::Misc => 99,
    }
}

/// The SemanticKITTI class of a clutter solid, told by its shape: an
/// upright box at most 12 cm thick is a fence 51 (panels, posts and
/// rails), a slab (thinner than it is long and wide) sidewalk 48, any
/// other box building 50; a thin cylinder is a pole 80, a thicker one a trunk 71; a
/// ball a tree crown, vegetation 70, unless it is large enough to be a road
/// bump (road 40); anything else other-structure 52.
fn clutter_class(part: &Part) -> u16 {
    // Walls are 0.6 m thick and sidewalks tens of metres wide.
    const FENCE_HALF_THICKNESS: f32 = 0.06;
    let shape = part.shape.as_ref();
    if let Some(c) = shape.as_cuboid() {
        let h = c.half_extents;
        if h.x.min(h.y) <= FENCE_HALF_THICKNESS {
            return 51;
        }
        return if h.z < h.x && h.z < h.y { 48 } else { 50 };
    }
    if let Some(c) = shape.as_cylinder() {
        return if c.radius < 0.1 { 80 } else { 71 };
    }
    if let Some(b) = shape.as_ball() {
        return if b.radius > 10.0 { 40 } else { 70 };
    }
    52
}

/// Per-point labels of `frame` in the SemanticKITTI layout (`class |
/// instance << 16`): each object's points carry its class
/// ([`semantic_class`]) and, for thing classes, instance id `index + 1` in
/// scene order (capped at 65535); the ground is road (40) and clutter is
/// classed by shape (building, fence, sidewalk, pole, trunk, vegetation,
/// road),
/// with instance 0.
pub fn semantic_labels(frame: &SimFrame) -> Vec<u32> {
    let objects = &frame.scene.objects;
    let clutter = &frame.scene.clutter;
    frame
        .scan
        .instance
        .iter()
        .zip(&frame.scan.clutter)
        .map(|(&obj, &part)| {
            if obj >= 0 {
                let class = semantic_class(objects[obj as usize].class);
                let instance = if class == 99 { 0 } else { (obj as usize + 1).min(u16::MAX as usize) as u16 };
                pack_semantic(class, instance)
            } else if part >= 0 {
                pack_semantic(clutter_class(&clutter[part as usize]), 0)
            } else {
                pack_semantic(40, 0)
            }
        })
        .collect()
}

/// Writes `frame`'s per-point labels ([`semantic_labels`]) as
/// `labels/ID.label` under `root`, creating the folder, atomically.
pub fn write_semantic_frame(root: &Path, id: &str, frame: &SimFrame) -> Result<()> {
    let dir = root.join("labels");
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    write_semantic_labels(dir.join(format!("{id}.label")), &semantic_labels(frame))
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::semantic::{read_semantic_labels, unpack_semantic};

    #[test]
    fn semantic_labels_follow_the_instances_and_the_clutter() {
        let cfg = SceneConfig { clutter: true, curbs: true, bumps: 3, ..SceneConfig::default() };
        let frame = simulate_frame(&cfg, &Sensor::hdl64e(), 21);
        let labels = semantic_labels(&frame);
        assert_eq!(labels.len(), frame.scan.cloud.len());
        let mut seen = std::collections::BTreeSet::new();
        for (i, &l) in labels.iter().enumerate() {
            let (class, instance) = unpack_semantic(l);
            seen.insert(class);
            let obj = frame.scan.instance[i];
            if obj >= 0 {
                assert_eq!(class, semantic_class(frame.scene.objects[obj as usize].class));
                assert_eq!(instance as i32, if class == 99 { 0 } else { obj + 1 });
            } else {
                assert_eq!(instance, 0);
                assert!([40, 48, 50, 70, 71, 80].contains(&class), "point {i}: class {class}");
                assert_eq!(class == 40 && frame.scan.clutter[i] < 0, frame.scan.clutter[i] < 0);
            }
        }
        for class in [10, 40, 48, 50, 70, 71, 80] {
            assert!(seen.contains(&class), "no point of class {class}: {seen:?}");
        }
        let dir = std::env::temp_dir().join(format!("ptseg-sim-semantic-{}", std::process::id()));
        write_semantic_frame(&dir, "000000", &frame).unwrap();
        assert_eq!(read_semantic_labels(dir.join("labels/000000.label"), labels.len()).unwrap(), labels);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn roadside_hedges_are_vegetation_and_fences_fence() {
        let cfg = SceneConfig { roadside: true, curbs: true, ..SceneConfig::default() };
        let frame = simulate_frame(&cfg, &Sensor::hdl64e(), 22);
        let mut seen = std::collections::BTreeSet::new();
        for (&l, &part) in semantic_labels(&frame).iter().zip(&frame.scan.clutter) {
            let (class, _) = unpack_semantic(l);
            if part >= 0 {
                seen.insert(class);
            }
        }
        // Without `clutter`, no walls or trees: every box but the sidewalks is a fence.
        assert_eq!(seen.into_iter().collect::<Vec<_>>(), [48, 51, 70]);
    }
}
