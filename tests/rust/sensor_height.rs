//! The sensor height estimated from the sweep, for every simulated sensor
//! and mount, and what it does for ground removal on a low mount.

use ptseg_rs::sim::{simulate_frame, SceneConfig, Sensor, SENSOR_PRESETS};
use ptseg_rs::{estimate_sensor_height, prepare_scan, GroundConfig, RawCloud, ScanOptions};

fn sweep(sensor: &str, height: f32, seed: u64, cfg: SceneConfig) -> ptseg_rs::sim::SimFrame {
    let sensor = Sensor::preset(sensor).unwrap().at_height(height);
    simulate_frame(&SceneConfig { sensor_height: height, ..cfg }, &sensor, seed)
}

#[test]
fn within_a_decimetre_for_every_sensor_and_mount() {
    let cfg = SceneConfig { clutter: true, ..SceneConfig::default() };
    for name in SENSOR_PRESETS {
        for height in [0.5f32, 1.0, 1.73, 2.5] {
            let frame = sweep(name, height, 3, cfg.clone());
            let e = estimate_sensor_height(&frame.scan.cloud.xyz_vec());
            let got = e.height.unwrap_or(f32::NAN);
            assert!((got - height).abs() < 0.1, "{name} at {height} m: {got}");
            // Far tighter in fact, and trusted.
            assert!((got - height).abs() < 0.03, "{name} at {height} m: {got}");
            assert!(e.reliable() && e.has_ground(), "{name} at {height} m: {e:?}");
        }
    }
}

#[test]
fn robust_to_curbs_slopes_and_bumps() {
    let cfg = SceneConfig { clutter: true, curbs: true, bumps: 3, max_slope: 0.03, ..SceneConfig::default() };
    for (seed, name) in SENSOR_PRESETS.iter().enumerate() {
        for height in [0.5f32, 1.73] {
            let frame = sweep(name, height, seed as u64, cfg.clone());
            let got = estimate_sensor_height(&frame.scan.cloud.xyz_vec()).height.unwrap();
            assert!((got - height).abs() < 0.05, "{name} at {height} m: {got}");
        }
    }
}

#[test]
fn objects_alone_are_no_sweep() {
    // A simulated street reduced to its objects: no ground to find.
    for seed in 0..4 {
        let frame =
            simulate_frame(&SceneConfig { clutter: seed % 2 == 1, ..SceneConfig::default() }, &Sensor::hdl64e(), seed);
        let xyz: Vec<[f32; 3]> = (0..frame.scan.cloud.len())
            .filter(|&i| frame.scan.instance[i] >= 0)
            .map(|i| frame.scan.cloud.xyz(i))
            .collect();
        let e = estimate_sensor_height(&xyz);
        assert!(!e.has_ground(), "seed {seed}: {e:?}");
        let whole = estimate_sensor_height(&frame.scan.cloud.xyz_vec());
        assert!(whole.has_ground(), "seed {seed}: {whole:?}");
    }
}

/// Ground points the simulator put on the road (no object, within 0.15 m
/// of the road plane) that ground removal labelled ground, as a share.
fn ground_recall(frame: &ptseg_rs::sim::SimFrame, options: &ScanOptions) -> f64 {
    let xyz = frame.scan.cloud.xyz_vec();
    let raw = RawCloud::new(xyz.iter().map(|p| p.map(f64::from)).collect(), None);
    let p = prepare_scan(&raw, options).unwrap();
    let truth: Vec<usize> = (0..xyz.len())
        .filter(|&i| {
            let q = xyz[i];
            frame.scan.instance[i] < 0 && q[2] - frame.scene.ground.height(q[0], q[1]) < 0.15
        })
        .collect();
    truth.iter().filter(|&&i| p.class[i] == ptseg_rs::GROUND_LABEL).count() as f64 / truth.len() as f64
}

#[test]
fn r17_low_and_high_mounts_keep_their_ground_with_the_estimate() {
    // Issue 17: the ground model assumed KITTI's 1.73 m whatever the mount;
    // on a low one its elevation checks reject every bin that is not very
    // flat (a curb, a bump, a slope), on a high one its seeds are misread.
    let rough = SceneConfig { clutter: true, curbs: true, bumps: 3, max_slope: 0.03, ..SceneConfig::default() };
    for (sensor, height) in [("hdl64e", 0.5f32), ("os1-64", 0.5), ("hdl64e", 2.5), ("os1-64", 2.5)] {
        let frame = sweep(sensor, height, 2, rough.clone());
        let fixed = ground_recall(&frame, &ScanOptions::kitti());
        let estimated = ground_recall(&frame, &ScanOptions { estimate_sensor_height: true, ..ScanOptions::kitti() });
        assert!(estimated > 0.98, "{sensor} at {height} m: {estimated}");
        assert!(estimated > fixed + 0.03, "{sensor} at {height} m: estimated {estimated}, fixed 1.73 m {fixed}");
    }
    let frame = sweep("vlp16", 0.5, 2, SceneConfig { clutter: true, ..SceneConfig::default() });
    // The estimate is what the ground model used, and what was reported.
    let xyz = frame.scan.cloud.xyz_vec();
    let raw = RawCloud::new(xyz.iter().map(|p| p.map(f64::from)).collect(), None);
    let p = prepare_scan(&raw, &ScanOptions { estimate_sensor_height: true, ..ScanOptions::kitti() }).unwrap();
    let e = p.height_estimate.unwrap();
    assert_eq!(p.sensor_height, e.height);
    assert!((p.sensor_height.unwrap() - 0.5).abs() < 0.05);
    // Without the flag the configured height is used and no estimate made.
    let p = prepare_scan(&raw, &ScanOptions::kitti()).unwrap();
    assert_eq!((p.sensor_height, p.height_estimate), (Some(GroundConfig::default().sensor_height), None));
    let p = prepare_scan(&raw, &ScanOptions { ground: None, estimate_sensor_height: true, ..ScanOptions::kitti() })
        .unwrap();
    assert_eq!((p.sensor_height, p.height_estimate), (None, None));
}

#[test]
fn on_the_real_kitti_sweeps() {
    let Some(dir) = ptseg_rs::testing::kitti_training() else { return };
    for id in ["000000", "000001", "000002", "000007", "000010", "000021", "000114", "004139"] {
        let e = estimate_sensor_height(&ptseg_rs::testing::read_scan(&dir, id));
        let h = e.height.unwrap();
        assert!((h - 1.73).abs() < 0.1, "{id}: {h}");
        assert!(e.reliable() && e.has_ground(), "{id}: {e:?}");
        // The paper's foreground cloud of the same frame holds no ground.
        let fg = estimate_sensor_height(&ptseg_rs::testing::foreground(&dir, id));
        assert!(!fg.has_ground(), "{id} foreground: {fg:?}");
    }
}
