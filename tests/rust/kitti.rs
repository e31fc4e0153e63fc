//! KITTI I/O: byte-identical round trips on the shared frames, and a typed,
//! located error for every malformed input.

use std::path::{Path, PathBuf};

use ptseg_rs::{
    bin_bytes, format_calib, format_labels, format_tracking_labels, read_bin, read_bin_bytes, read_calib, read_labels,
    read_tracking_labels, write_bin, write_calib, write_labels, CalibLayout,
};
use ptseg_rs::{Error, KittiDataset, KittiTrackingDataset, PointCloud};

use ptseg_rs::testing::{kitti_tracking, kitti_training, KITTI_FRAMES};

/// A fresh folder under the system temp dir, removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("ptseg-test-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn generated_cloud(n: usize) -> PointCloud {
    let mut rng = ptseg_rs::Rng::new(7);
    let data = (0..n * 4).map(|_| rng.uniform(-80.0, 80.0)).collect();
    PointCloud::from_flat(data, "generated").unwrap()
}

#[test]
fn bin_round_trip_generated() {
    let tmp = TempDir::new("bin-generated");
    for n in [0, 1, 1000] {
        let cloud = generated_cloud(n);
        let path = tmp.0.join(format!("{n}.bin"));
        write_bin(&path, &cloud).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(bytes.len(), n * 16);
        let back = read_bin(&path).unwrap();
        assert_eq!(back, cloud);
        assert_eq!(read_bin_bytes(&bytes, "<buffer>").unwrap(), cloud);
    }
    // No temporary file is left behind.
    let names: Vec<_> = std::fs::read_dir(&tmp.0).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 3, "{names:?}");
}

#[test]
fn bin_round_trip_shared_frames() {
    let Some(root) = kitti_training() else { return };
    let tmp = TempDir::new("bin-shared");
    for id in KITTI_FRAMES {
        let src = root.join("velodyne").join(format!("{id}.bin"));
        let original = std::fs::read(&src).unwrap();
        let cloud = read_bin(&src).unwrap();
        assert_eq!(cloud.len() * 16, original.len(), "{id}");
        assert!(cloud.len() > 100_000, "{id}: a full scan");
        assert_eq!(bin_bytes(&cloud), original, "{id}");
        let out = tmp.0.join(format!("{id}.bin"));
        write_bin(&out, &cloud).unwrap();
        assert_eq!(std::fs::read(&out).unwrap(), original, "{id}: written file differs");
    }
}

#[test]
fn bin_errors_are_typed_and_located() {
    let tmp = TempDir::new("bin-errors");
    let ragged = tmp.0.join("ragged.bin");
    std::fs::write(&ragged, [0u8; 36]).unwrap();
    let err = read_bin(&ragged).unwrap_err();
    assert!(matches!(err, Error::Parse { .. }), "{err}");
    let msg = err.to_string();
    assert!(msg.contains("ragged.bin") && msg.contains("36 bytes") && msg.contains("multiple of 16"), "{msg}");

    let missing = tmp.0.join("missing.bin");
    let err = read_bin(&missing).unwrap_err();
    assert!(matches!(&err, Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound), "{err}");
    assert!(err.to_string().contains("missing.bin"), "{err}");

    for (k, bad) in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY].into_iter().enumerate() {
        let mut floats = [1.0f32; 12];
        floats[2 * 4 + 1] = bad;
        let bytes: Vec<u8> = floats.iter().flat_map(|v| v.to_le_bytes()).collect();
        let path = tmp.0.join(format!("nan{k}.bin"));
        std::fs::write(&path, &bytes).unwrap();
        let err = read_bin(&path).unwrap_err();
        assert!(matches!(err, Error::NonFinite { index: 2, .. }), "{err}");
        assert!(err.to_string().contains(&format!("nan{k}.bin")) && err.to_string().contains("point 2"), "{err}");
        assert!(matches!(read_bin_bytes(&bytes, "<buffer>"), Err(Error::NonFinite { index: 2, .. })));
    }
    assert!(matches!(read_bin_bytes(&[0u8; 17], "<buffer>"), Err(Error::Parse { .. })));
}

#[test]
fn label_round_trip_shared_frames() {
    let Some(root) = kitti_training() else { return };
    let tmp = TempDir::new("labels");
    for id in KITTI_FRAMES {
        let src = root.join("label_2").join(format!("{id}.txt"));
        let labels = read_labels(&src).unwrap();
        assert!(!labels.is_empty(), "{id}");
        assert_eq!(format_labels(&labels), std::fs::read_to_string(&src).unwrap(), "{id}: not byte-identical");
        let out = tmp.0.join(format!("{id}.txt"));
        write_labels(&out, &labels).unwrap();
        assert_eq!(read_labels(&out).unwrap(), labels, "{id}");
    }
    let l = read_labels(root.join("label_2/000001.txt")).unwrap();
    assert_eq!(l.iter().filter(|l| l.is_dontcare()).count(), 4);
    assert_eq!(l[0].class, "Truck");
    assert_eq!(l[0].dimensions, [2.85, 2.63, 12.34]);
    assert_eq!(l[0].location, [0.47, 1.49, 69.44]);
    assert_eq!(l[0].rotation_y, -1.56);
}

fn car_line() -> &'static str {
    "Car 0.00 0 1.85 387.63 181.54 423.81 203.12 1.67 1.87 3.69 -16.53 2.39 58.49 1.57"
}

#[test]
fn label_errors_name_file_and_line() {
    let tmp = TempDir::new("label-errors");
    let short = tmp.0.join("short.txt");
    let fourteen = car_line().rsplit_once(' ').unwrap().0;
    std::fs::write(&short, format!("{}\n\n{fourteen}\n", car_line())).unwrap();
    let err = read_labels(&short).unwrap_err();
    assert!(matches!(err, Error::Parse { line: Some(3), .. }), "{err}");
    assert!(err.to_string().contains("short.txt:3:") && err.to_string().contains("got 14"), "{err}");

    let word = tmp.0.join("word.txt");
    std::fs::write(&word, car_line().replace("58.49", "far")).unwrap();
    let err = read_labels(&word).unwrap_err();
    assert!(err.to_string().contains("word.txt:1:") && err.to_string().contains("\"far\""), "{err}");

    let occluded = tmp.0.join("occluded.txt");
    std::fs::write(&occluded, car_line().replace(" 0 1.85", " x 1.85")).unwrap();
    assert!(matches!(read_labels(&occluded), Err(Error::Parse { line: Some(1), .. })));

    let with_score = tmp.0.join("score.txt");
    std::fs::write(&with_score, format!("{} 0.9876\n", car_line())).unwrap();
    let labels = read_labels(&with_score).unwrap();
    assert_eq!(labels[0].score, Some(0.9876));
    assert_eq!(format_labels(&labels), std::fs::read_to_string(&with_score).unwrap());

    assert!(matches!(read_labels(tmp.0.join("none.txt")), Err(Error::Io { .. })));
}

#[test]
fn calib_round_trip_shared_frames() {
    let Some(root) = kitti_training() else { return };
    let tmp = TempDir::new("calib");
    for id in KITTI_FRAMES {
        let src = root.join("calib").join(format!("{id}.txt"));
        let calib = read_calib(&src).unwrap();
        assert_eq!(calib.layout, CalibLayout::Object);
        assert_eq!(format_calib(&calib), std::fs::read_to_string(&src).unwrap(), "{id}: not byte-identical");
        let out = tmp.0.join(format!("{id}.txt"));
        write_calib(&out, &calib).unwrap();
        assert_eq!(read_calib(&out).unwrap(), calib);
    }
    let c = read_calib(root.join("calib/000001.txt")).unwrap();
    assert_eq!(c.p[2][(0, 3)], 44.85728);
    assert_eq!(c.r0_rect[(0, 1)], 0.00983776);
    assert_eq!(c.tr_velo_to_cam[(2, 3)], -0.2717806);
    // A point 10 m ahead of the velodyne is about 10.27 m ahead of camera 0.
    let q = c.velo_to_rect([10.0, 0.0, 0.0]);
    assert!((q[2] - 9.73).abs() < 0.05 && q[0].abs() < 0.2 && q[1].abs() < 0.2, "{q:?}");
}

#[test]
fn calib_errors_name_file_and_key() {
    let Some(root) = kitti_training() else { return };
    let tmp = TempDir::new("calib-errors");
    let text = std::fs::read_to_string(root.join("calib/000001.txt")).unwrap();
    for key in ["P0:", "P3:", "R0_rect:", "Tr_velo_to_cam:", "Tr_imu_to_velo:"] {
        let cut: String = text.lines().filter(|l| !l.starts_with(key)).map(|l| format!("{l}\n")).collect();
        let path = tmp.0.join("cut.txt");
        std::fs::write(&path, cut).unwrap();
        let err = read_calib(&path).unwrap_err();
        assert!(matches!(err, Error::Parse { line: None, .. }), "{err}");
        let name = key.trim_end_matches(':');
        assert!(
            err.to_string().contains("cut.txt") && err.to_string().contains(&format!("missing key {name}")),
            "{err}"
        );
    }
    let path = tmp.0.join("bad.txt");
    std::fs::write(&path, text.replacen("9.999239000000e-01", "one", 1)).unwrap();
    let err = read_calib(&path).unwrap_err();
    assert!(err.to_string().contains("bad.txt:5:") && err.to_string().contains("R0_rect"), "{err}");
}

#[test]
fn dataset_reads_frames_lazily_and_by_split() {
    let Some(root) = kitti_training() else { return };
    let ds = KittiDataset::open(&root).unwrap();
    assert_eq!(ds.ids(), KITTI_FRAMES);
    assert!(ds.is_labelled());
    let frame = ds.frame("000021").unwrap();
    assert_eq!(frame.points.len(), 125_260);
    assert_eq!(frame.labels.as_ref().unwrap().len(), 10);
    let frames: Vec<_> = ds.iter().map(|f| f.unwrap()).collect();
    assert_eq!(frames.len(), 8);
    assert_eq!(frames[1].points.len(), 120_268);

    let tmp = TempDir::new("split");
    let split = tmp.0.join("val.txt");
    std::fs::write(&split, "000114\n\n000002\n").unwrap();
    let ds = KittiDataset::with_split(&root, &split).unwrap();
    assert_eq!(ds.ids(), ["000114", "000002"]);
    std::fs::write(&split, "000114\n999999\n").unwrap();
    let err = KittiDataset::with_split(&root, &split).unwrap_err();
    assert!(err.to_string().contains("val.txt:2:") && err.to_string().contains("999999"), "{err}");
    assert!(matches!(ds.frame("../x"), Err(Error::InvalidArgument { .. })));
    assert!(matches!(ds.frame("123456"), Err(Error::Io { .. })));
}

#[test]
fn dataset_without_labels() {
    let tmp = TempDir::new("testing");
    let root: &Path = &tmp.0;
    std::fs::create_dir_all(root.join("velodyne")).unwrap();
    std::fs::create_dir_all(root.join("calib")).unwrap();
    write_bin(root.join("velodyne/000003.bin"), &generated_cloud(10)).unwrap();
    let eye = "1 0 0 0 0 1 0 0 0 0 1 0";
    let calib = format!("P0: {eye}\nP1: {eye}\nP2: {eye}\nP3: {eye}\nR0_rect: 1 0 0 0 1 0 0 0 1\nTr_velo_to_cam: {eye}\nTr_imu_to_velo: {eye}\n");
    std::fs::write(root.join("calib/000003.txt"), calib).unwrap();
    let ds = KittiDataset::open(root).unwrap();
    assert!(!ds.is_labelled());
    let f = ds.frame("000003").unwrap();
    assert!(f.labels.is_none());
    assert_eq!(f.points.len(), 10);
}

#[test]
fn tracking_sequence() {
    let Some(root) = kitti_tracking() else { return };
    let ds = KittiTrackingDataset::open(&root, "0001").unwrap();
    assert_eq!(ds.frames(), (0..31).collect::<Vec<u32>>());
    assert_eq!(ds.calib().layout, CalibLayout::Tracking);
    let src = root.join("label_02/0001.txt");
    let all = read_tracking_labels(&src).unwrap();
    assert_eq!(format_tracking_labels(&all), std::fs::read_to_string(&src).unwrap(), "not byte-identical");
    let calib_src = root.join("calib/0001.txt");
    assert_eq!(format_calib(ds.calib()), std::fs::read_to_string(&calib_src).unwrap(), "calib not byte-identical");

    let mut objects = 0;
    let mut classes = std::collections::BTreeSet::new();
    for frame in ds.iter() {
        let frame = frame.unwrap();
        assert!(frame.points.len() > 100_000);
        for l in frame.labels.unwrap() {
            assert!(l.track_id.is_some());
            if !l.is_dontcare() {
                objects += 1;
                classes.insert(l.class.clone());
                assert!(l.track_id.unwrap() >= 0);
            } else {
                assert_eq!(l.track_id, Some(-1));
            }
        }
    }
    assert_eq!(objects, 247);
    assert_eq!(classes.into_iter().collect::<Vec<_>>(), ["Car", "Van"]);
    assert_eq!(ds.frame(5).unwrap().id, "000005");
    assert!(ds.frame(31).is_err());
    assert!(KittiTrackingDataset::open(&root, "0002").is_err());
}

/// Read time of a raw scan; run with `cargo test --release -- --ignored read_speed --nocapture`.
#[test]
#[ignore]
fn read_speed() {
    let Some(root) = kitti_training() else { return };
    let path = root.join("velodyne/000001.bin");
    let mut best = std::time::Duration::MAX;
    for _ in 0..50 {
        let t = std::time::Instant::now();
        let cloud = read_bin(&path).unwrap();
        best = best.min(t.elapsed());
        assert_eq!(cloud.len(), 120_268);
    }
    let calib = read_calib(root.join("calib/000001.txt")).unwrap();
    let labels = read_labels(root.join("label_2/000001.txt")).unwrap();
    let cloud = read_bin(&path).unwrap();
    let mut best_gt = std::time::Duration::MAX;
    for _ in 0..20 {
        let t = std::time::Instant::now();
        let gt = ptseg_rs::eval::GroundTruth::compute(&cloud, &labels, &calib);
        best_gt = best_gt.min(t.elapsed());
        assert_eq!(gt.num_boxes(), 3);
    }
    eprintln!("read_bin 000001 (120,268 points): best {best:?}; ground truth: best {best_gt:?}");
}
