//! Ground removal on simulated streets with slopes, curbs and bumps, and on
//! the real KITTI frames.

use ptseg_rs::sim::{simulate_frame, SceneConfig, Sensor};
use ptseg_rs::{remove_ground, BinStatus, GroundConfig};

/// Simulator truth: a point is ground when it hit no object (`instance ==
/// -1`) and lies less than this above the road plane (the sidewalks stand
/// 0.15 m above it, bumps at most 0.15 m). Clutter points below it (pole and wall feet) are
/// ambiguous and count for neither side.
const GROUND_BAND: f32 = 0.3;

/// Recall and precision of the ground mask against the simulator truth,
/// and the share of object points called ground.
fn score(cfg: &SceneConfig, seed: u64) -> (f64, f64, f64) {
    let frame = simulate_frame(cfg, &Sensor::hdl64e(), seed);
    let xyz = frame.scan.cloud.xyz_vec();
    let g = remove_ground(&xyz, &GroundConfig::default()).unwrap();
    let (mut tp, mut fp, mut fneg, mut obj, mut obj_ground) = (0usize, 0usize, 0usize, 0usize, 0usize);
    for (i, p) in xyz.iter().enumerate() {
        let above = p[2] - frame.scene.ground.height(p[0], p[1]);
        let inst = frame.scan.instance[i];
        let truth = if inst >= 0 {
            obj += 1;
            obj_ground += g.mask[i] as usize;
            Some(false)
        } else if above < GROUND_BAND {
            Some(true)
        } else {
            // Clutter: walls, poles, trees.
            (above > 0.5).then_some(false)
        };
        match (truth, g.mask[i]) {
            (Some(true), true) => tp += 1,
            (Some(true), false) => fneg += 1,
            (Some(false), true) => fp += 1,
            _ => {}
        }
    }
    (tp as f64 / (tp + fneg) as f64, tp as f64 / (tp + fp) as f64, obj_ground as f64 / obj as f64)
}

#[test]
fn sloped_streets_with_curbs() {
    // Thresholds: ground recall >= 0.95, precision >= 0.98, at most 3 % of
    // object points eaten (their lowest few centimetres are ground-like).
    for seed in 0..3 {
        for (slope, curbs) in [(0.0, true), (0.05, true), (0.05, false)] {
            // Curbed streets also get gentle bumps (8-15 cm caps, ~6 m wide).
            let bumps = if curbs { 8 } else { 0 };
            let cfg = SceneConfig { max_slope: slope, curbs, bumps, clutter: true, ..SceneConfig::default() };
            let (recall, precision, eaten) = score(&cfg, seed);
            eprintln!("seed {seed} slope {slope} curbs {curbs}: recall {recall:.4} precision {precision:.4} object points eaten {eaten:.4}");
            assert!(recall >= 0.95, "seed {seed} slope {slope} curbs {curbs}: recall {recall}");
            assert!(precision >= 0.98, "seed {seed} slope {slope} curbs {curbs}: precision {precision}");
            assert!(eaten <= 0.03, "seed {seed} slope {slope} curbs {curbs}: {eaten} of object points called ground");
        }
    }
}

#[test]
fn one_plane_is_not_enough_for_curbs() {
    // The thresholds above can fail: a single bin (one plane for the whole
    // sweep, what a RANSAC ground removal fits) leaves the raised sidewalks
    // standing.
    let one = GroundConfig {
        zone_edges: vec![2.7, 80.0],
        rings_per_zone: vec![1],
        sectors_per_zone: vec![1],
        elevation: vec![],
        flatness: vec![],
        max_step: 0.0,
        ..GroundConfig::default()
    };
    let cfg = SceneConfig { curbs: true, ..SceneConfig::default() };
    let frame = simulate_frame(&cfg, &Sensor::hdl64e(), 1);
    let xyz = frame.scan.cloud.xyz_vec();
    let zoned = remove_ground(&xyz, &GroundConfig::default()).unwrap();
    let single = remove_ground(&xyz, &one).unwrap();
    let sidewalk: Vec<usize> = (0..xyz.len())
        .filter(|&i| {
            let above = xyz[i][2] - frame.scene.ground.height(xyz[i][0], xyz[i][1]);
            frame.scan.instance[i] < 0 && (0.1..0.2).contains(&above)
        })
        .collect();
    assert!(sidewalk.len() > 1000, "only {} sidewalk points", sidewalk.len());
    let share = |m: &[bool]| sidewalk.iter().filter(|&&i| m[i]).count() as f64 / sidewalk.len() as f64;
    eprintln!("sidewalk points called ground: zones {:.3}, one plane {:.3}", share(&zoned.mask), share(&single.mask));
    assert!(share(&zoned.mask) >= 0.95);
    assert!(share(&single.mask) < 0.5);
}

#[test]
fn model_reports_every_bin() {
    let frame = simulate_frame(&SceneConfig { clutter: true, ..SceneConfig::default() }, &Sensor::hdl64e(), 4);
    let xyz = frame.scan.cloud.xyz_vec();
    let g = remove_ground(&xyz, &GroundConfig::default()).unwrap();
    assert_eq!(g.model.bins.len(), GroundConfig::default().num_bins());
    let in_bins: u32 = g.model.bins.iter().map(|b| b.points).sum();
    assert!(in_bins as usize <= xyz.len());
    assert!(g.model.bins.iter().filter(|b| b.status == BinStatus::Ground).count() > 100);
    for b in &g.model.bins {
        assert!(b.ground <= b.points);
        if let Some(p) = b.plane {
            assert!(p.normal.iter().all(|v| v.is_finite()) && p.offset.is_finite());
        }
    }
    // The ground under the sensor is where the simulator put it.
    assert!((g.model.height_at(6.0, 0.5) - frame.scene.ground.height(6.0, 0.5)).abs() < 0.05);
    assert!((g.model.global.z_at(0.0, 0.0).unwrap() + 1.73).abs() < 0.1);
}

#[test]
fn real_frames_lose_ground_but_not_objects() {
    let Some(root) = ptseg_rs::testing::kitti_training() else { return };
    let ds = ptseg_rs::KittiDataset::open(&root).unwrap();
    for id in ptseg_rs::testing::KITTI_FRAMES {
        let frame = ds.frame(id).unwrap();
        let xyz = frame.points.xyz_vec();
        let g = remove_ground(&xyz, &GroundConfig::default()).unwrap();
        let gt =
            ptseg_rs::eval::GroundTruth::compute(&frame.points, frame.labels.as_deref().unwrap_or(&[]), &frame.calib);
        // Boxes reach down to the road, so their lowest points are road by
        // right: count only box points more than 0.3 m above the box's
        // lowest point, within 40 m (a lone truck roof at 63 m in 000001
        // is flat and upright, and no elevation limit applies out there).
        let mut high = Vec::new();
        for pts in &gt.box_points {
            let far = pts.iter().any(|&i| xyz[i as usize][0].hypot(xyz[i as usize][1]) > 40.0);
            if far {
                continue;
            }
            let low = pts.iter().map(|&i| xyz[i as usize][2]).fold(f32::MAX, f32::min);
            high.extend(pts.iter().copied().filter(|&i| xyz[i as usize][2] > low + 0.3));
        }
        let eaten = high.iter().filter(|&&i| g.mask[i as usize]).count() as f64 / high.len().max(1) as f64;
        let share = g.num_ground() as f64 / xyz.len() as f64;
        eprintln!("{id}: ground {share:.3} of {} points; box points called ground {eaten:.3}", xyz.len());
        // KITTI sweeps are roughly half ground.
        assert!((0.3..0.75).contains(&share), "{id}: ground share {share}");
        assert!(eaten < 0.01, "{id}: {eaten} of box points called ground");
    }
}

/// Ten million points through re-centring, crop and ground removal:
/// `cargo test --release --test rust ten_million -- --ignored --nocapture`.
#[test]
#[ignore = "10 million points: run alone with --release -- --ignored --test-threads 1"]
fn ten_million_points_prepare() {
    use ptseg_rs::RawCloud;
    use ptseg_rs::{prepare_scan, ScanOptions};
    let frame =
        simulate_frame(&SceneConfig { clutter: true, curbs: true, ..SceneConfig::default() }, &Sensor::hdl64e(), 5);
    let base = frame.scan.cloud.xyz_vec();
    let copies = 10_000_000usize.div_ceil(base.len());
    let mut rng = ptseg_rs::Rng::new(1);
    let mut xyz = Vec::with_capacity(copies * base.len());
    for _ in 0..copies {
        for p in &base {
            xyz.push([p[0] as f64 + rng.normal() as f64 * 0.01 + 4e5, p[1] as f64 + 3e5, p[2] as f64]);
        }
    }
    xyz.truncate(10_000_000);
    let raw = RawCloud::new(xyz, None);
    let t = std::time::Instant::now();
    let (p, peak) = crate::alloc_meter::peak_during(|| {
        prepare_scan(&raw, &ScanOptions { origin: Some([4e5, 3e5, 0.0]), ..ScanOptions::kitti() }).unwrap()
    });
    let per_point = peak as f64 / 1e7;
    eprintln!(
        "10M points: prepare {:.2} s, ground {} kept {}, {per_point:.0} heap bytes per point",
        t.elapsed().as_secs_f64(),
        p.counts.ground,
        p.counts.kept,
    );
    assert_eq!(p.counts.ground + p.counts.kept, 10_000_000);
    assert!(per_point < 120.0, "prepare_scan peaked at {per_point:.0} bytes per point");
}

#[test]
fn bumps_raise_the_road_and_stay_ground() {
    let cfg = SceneConfig { bumps: 8, ..SceneConfig::default() };
    let frame = simulate_frame(&cfg, &Sensor::hdl64e(), 7);
    let flat = simulate_frame(&SceneConfig::default(), &Sensor::hdl64e(), 7);
    // Bumps are drawn last: the objects are the same as without them.
    assert_eq!(frame.labels, flat.labels);
    let xyz = frame.scan.cloud.xyz_vec();
    let raised: Vec<usize> = (0..xyz.len())
        .filter(|&i| {
            let above = xyz[i][2] - frame.scene.ground.height(xyz[i][0], xyz[i][1]);
            frame.scan.instance[i] < 0 && xyz[i][1].abs() < 5.5 && (0.04..0.16).contains(&above)
        })
        .collect();
    assert!(raised.len() > 200, "only {} points on bumps", raised.len());
    let g = remove_ground(&xyz, &GroundConfig::default()).unwrap();
    let kept = raised.iter().filter(|&&i| g.mask[i]).count() as f64 / raised.len() as f64;
    eprintln!("bump points called ground: {kept:.3} of {}", raised.len());
    assert!(kept >= 0.95, "{kept}");
}

/// A flat road at -1.73 m (0.2 m spacing, 3 to 25 m ahead) and a box-shaped
/// object on it at x 10-14 m whose points start `base` above the road.
fn road_and_object(base: f32) -> (Vec<[f32; 3]>, std::ops::Range<usize>) {
    let mut xyz = Vec::new();
    for i in 0..110 {
        for j in 0..60 {
            xyz.push([3.0 + 0.2 * i as f32, -6.0 + 0.2 * j as f32, -1.73]);
        }
    }
    let start = xyz.len();
    for i in 0..40 {
        for k in 0..12 {
            let z = -1.73 + base + 0.1 * k as f32;
            xyz.push([10.0 + 0.1 * i as f32, 2.0, z]);
            xyz.push([10.0 + 0.1 * i as f32, 3.6, z]);
        }
    }
    let end = xyz.len();
    (xyz, start..end)
}

#[test]
fn reattachment_gives_an_object_base_back() {
    use ptseg_rs::{fit_ground, reattach_ground};
    let (xyz, object) = road_and_object(0.05);
    let fitted = fit_ground(&xyz, &GroundConfig::default()).unwrap();
    // The object's base: its lowest row, 5 cm above the road, within the
    // plane's distance, so the fit calls it ground.
    let base: Vec<usize> = object.clone().filter(|&i| xyz[i][2] < -1.73 + 0.06).collect();
    assert!(base.iter().all(|&i| fitted.mask[i]), "the fit keeps the base: nothing to test");
    assert_eq!(fitted.reattached, 0);
    // Near an object the plane is raised by its underside: model that by
    // the heights the fit reports (a raised plane puts the base 0.12 m
    // above it), and add a control far from the object at the same height
    // and one next to it but below the threshold.
    let mut g = fitted.clone();
    for &i in &base {
        g.height[i] = 0.12;
    }
    let far = (0..object.start).find(|&i| xyz[i][0] > 20.0 && xyz[i][1] < -4.0).unwrap();
    g.height[far] = 0.2;
    let near_low =
        (0..object.start).find(|&i| (xyz[i][0] - 11.0).abs() < 0.05 && (xyz[i][1] - 2.0).abs() < 0.05).unwrap();
    g.height[near_low] = 0.05;
    // One pass: this candidate is within reach of a base point only, not of
    // a point that was non-ground before.
    let chained =
        (0..object.start).find(|&i| (xyz[i][0] - 11.0).abs() < 0.05 && (xyz[i][1] - 1.2).abs() < 0.05).unwrap();
    g.height[chained] = 0.2;
    let bin = g.model.bin_index(xyz[base[0]][0], xyz[base[0]][1]).unwrap();
    let before = g.model.bins[bin].ground;
    let n = reattach_ground(&xyz, &mut g, 0.1, 0.7).unwrap();
    assert_eq!(n, base.len());
    assert_eq!(g.reattached, base.len());
    assert!(base.iter().all(|&i| !g.mask[i]), "the base is given back");
    assert!(g.mask[far] && g.mask[near_low] && g.mask[chained]);
    let back_here = base.iter().filter(|&&i| g.model.bin_index(xyz[i][0], xyz[i][1]) == Some(bin)).count() as u32;
    assert_eq!(g.model.bins[bin].ground, before - back_here);
    // Radius 0 changes nothing.
    let mut off = fitted.clone();
    assert_eq!(reattach_ground(&xyz, &mut off, 0.1, 0.0).unwrap(), 0);
    assert_eq!(off, fitted);
    // Another cloud, or a bad threshold, is an error.
    assert!(reattach_ground(&xyz[1..], &mut off, 0.1, 0.7).is_err());
    assert!(reattach_ground(&xyz, &mut off, f32::NAN, 0.7).is_err());
    assert!(reattach_ground(&xyz, &mut off, 0.1, -1.0).is_err());
}

#[test]
fn reattachment_matches_brute_force() {
    // Random ground verdicts and heights on a random cloud: exactly the
    // candidates within reach of a point that was not ground come back.
    let mut rng = ptseg_rs::Rng::new(17);
    let xyz: Vec<[f32; 3]> =
        (0..3000).map(|_| [rng.uniform(-30.0, 30.0), rng.uniform(-30.0, 30.0), rng.uniform(-2.0, 0.5)]).collect();
    let mut g = ptseg_rs::fit_ground(&xyz, &GroundConfig::default()).unwrap();
    for i in 0..xyz.len() {
        g.mask[i] = rng.below(3) > 0;
        g.height[i] = rng.uniform(-0.1, 0.3);
    }
    for (h, r) in [(0.1, 0.7), (0.0, 2.0), (0.2, 0.3)] {
        let mut got = g.clone();
        ptseg_rs::reattach_ground(&xyz, &mut got, h, r).unwrap();
        for i in 0..xyz.len() {
            let cand = g.mask[i] && g.height[i] > h;
            let near = (0..xyz.len()).any(|j| {
                !g.mask[j] && {
                    let d: f32 = (0..3).map(|a| (xyz[i][a] - xyz[j][a]).powi(2)).sum();
                    d <= r * r
                }
            });
            assert_eq!(got.mask[i], g.mask[i] && !(cand && near), "point {i}, h {h}, r {r}");
        }
    }
}

#[test]
fn floor_rule_matches_brute_force() {
    // The floor rule alone and with the plane rule, against a direct
    // reading of its definition: the floor is the lowest ground point of
    // the 3 x 3 cells of FLOOR_CELL (cells counted from -r, r the last zone
    // edge, on both axes), and a candidate comes back when a point that was
    // not ground lies within its rule's reach (the larger one when both
    // apply).
    use ptseg_rs::{reattach_ground_with, Reattach, FLOOR_CELL};
    let mut rng = ptseg_rs::Rng::new(29);
    let xyz: Vec<[f32; 3]> =
        (0..2500).map(|_| [rng.uniform(-12.0, 12.0), rng.uniform(-12.0, 12.0), rng.uniform(-2.0, -1.2)]).collect();
    let mut g = ptseg_rs::fit_ground(&xyz, &GroundConfig::default()).unwrap();
    for i in 0..xyz.len() {
        g.mask[i] = rng.below(4) > 0;
        g.height[i] = rng.uniform(-0.1, 0.3);
    }
    let ground: Vec<usize> = (0..xyz.len()).filter(|&i| g.mask[i]).collect();
    let edge = *GroundConfig::default().zone_edges.last().unwrap() as f64;
    let lo = [-edge, -edge];
    let cell = |p: &[f32; 3]| [0, 1].map(|a| ((p[a] as f64 - lo[a]) / FLOOR_CELL as f64) as i64);
    let floor = |p: &[f32; 3]| {
        let c = cell(p);
        ground
            .iter()
            .filter(|&&j| {
                let d = cell(&xyz[j]);
                (d[0] - c[0]).abs() <= 1 && (d[1] - c[1]).abs() <= 1
            })
            .map(|&j| xyz[j][2])
            .fold(f32::INFINITY, f32::min)
    };
    let within = |i: usize, r: f32| {
        (0..xyz.len()).any(|j| !g.mask[j] && (0..3).map(|a| (xyz[i][a] - xyz[j][a]).powi(2)).sum::<f32>() <= r * r)
    };
    for rule in [
        Reattach { height: 0.1, radius: 0.0, floor_height: 0.25, floor_radius: 0.5 },
        Reattach { height: 0.1, radius: 0.3, floor_height: 0.2, floor_radius: 0.6 },
        Reattach { height: 0.15, radius: 0.7, floor_height: 0.3, floor_radius: 0.35 },
    ] {
        let mut got = g.clone();
        let n = reattach_ground_with(&xyz, &mut got, &rule).unwrap();
        let mut expected = 0;
        for (i, p) in xyz.iter().enumerate() {
            let plane = rule.radius > 0.0 && g.mask[i] && g.height[i] > rule.height;
            let raised = g.mask[i] && p[2] - floor(p) > rule.floor_height;
            let reach = match (plane, raised) {
                (true, true) => rule.radius.max(rule.floor_radius),
                (true, false) => rule.radius,
                (false, true) => rule.floor_radius,
                (false, false) => -1.0,
            };
            let back = reach >= 0.0 && within(i, reach);
            expected += back as usize;
            assert_eq!(got.mask[i], g.mask[i] && !back, "point {i}, {rule:?}");
        }
        assert_eq!(n, expected);
        assert!(n > 0, "{rule:?} gave nothing back: the test exercises nothing");
    }
}

#[test]
fn reattachment_keeps_simulated_objects_whole_and_the_road_ground() {
    // Simulated streets (clutter, curbs, bumps): re-attachment returns object
    // points, never costs recall beyond a few tenths of a percent, and the
    // counts add up in prepare_scan.
    let (mut lost_before, mut lost_after, mut objects) = (0, 0, 0);
    let curbed = SceneConfig { clutter: true, curbs: true, bumps: 8, ..SceneConfig::default() };
    let sloped = SceneConfig { clutter: true, max_slope: 0.05, ..SceneConfig::default() };
    for (seed, cfg) in (0..4).map(|s| (s, &curbed)).chain((4..6).map(|s| (s, &sloped))) {
        let frame = simulate_frame(cfg, &Sensor::hdl64e(), 100 + seed);
        let xyz = frame.scan.cloud.xyz_vec();
        let off = GroundConfig { reattach_radius: 0.0, reattach_floor_radius: 0.0, ..GroundConfig::default() };
        let (a, b) = (remove_ground(&xyz, &off).unwrap(), remove_ground(&xyz, &GroundConfig::default()).unwrap());
        let road: Vec<usize> = (0..xyz.len())
            .filter(|&i| {
                frame.scan.instance[i] < 0 && xyz[i][2] - frame.scene.ground.height(xyz[i][0], xyz[i][1]) < GROUND_BAND
            })
            .collect();
        let recall = |m: &[bool]| road.iter().filter(|&&i| m[i]).count() as f64 / road.len() as f64;
        let (ra, rb) = (recall(&a.mask), recall(&b.mask));
        eprintln!("seed {seed}: road recall {ra:.4} -> {rb:.4}, re-attached {}", b.reattached);
        assert!(rb >= ra - 0.005, "seed {seed}: recall {ra} -> {rb}");
        assert_eq!(a.num_ground(), b.num_ground() + b.reattached);
        // Objects that lose a point more than 0.2 m above the road.
        for k in 0..frame.labels.len() as i32 {
            let pts: Vec<usize> = (0..xyz.len())
                .filter(|&i| {
                    frame.scan.instance[i] == k && xyz[i][2] - frame.scene.ground.height(xyz[i][0], xyz[i][1]) > 0.2
                })
                .collect();
            if pts.len() < 10 {
                continue;
            }
            objects += 1;
            lost_before += pts.iter().any(|&i| a.mask[i]) as usize;
            lost_after += pts.iter().any(|&i| b.mask[i]) as usize;
        }
        let raw = ptseg_rs::RawCloud::from_cloud(&frame.scan.cloud);
        let p = ptseg_rs::prepare_scan(&raw, &ptseg_rs::ScanOptions::default()).unwrap();
        let c = p.counts;
        assert_eq!(c.reattached, b.reattached);
        assert_eq!(c.input, c.invalid + c.cropped_range + c.cropped_height + c.ground + c.kept);
    }
    eprintln!("objects losing a point: {lost_before} -> {lost_after} of {objects}");
    assert!(lost_after < lost_before, "{lost_before} -> {lost_after}");
}
