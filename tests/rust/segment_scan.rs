//! The raw-scan pipeline: labels for every point, stage counts, precision
//! far from the origin.

use ptseg_rs::sim::{simulate_frame, SceneConfig, Sensor};
use ptseg_rs::GeometricScorer;
use ptseg_rs::RawCloud;
use ptseg_rs::SegmentOptions;
use ptseg_rs::{remove_ground, GroundConfig, Settle, NOISE_POINT};
use ptseg_rs::{segment_scan, Crop, ScanOptions, CROPPED_LABEL, GROUND_LABEL, INVALID_LABEL};

fn sim_raw(seed: u64) -> RawCloud {
    let frame = simulate_frame(
        &SceneConfig { clutter: true, curbs: true, max_slope: 0.03, ..SceneConfig::default() },
        &Sensor::hdl64e(),
        seed,
    );
    RawCloud::from_cloud(&frame.scan.cloud)
}

#[test]
fn every_point_is_labelled_and_counted() {
    let raw = sim_raw(2);
    let scan = ScanOptions { crop: Crop { max_range: 60.0, max_z: 0.5, ..Crop::default() }, ..ScanOptions::kitti() };
    let s = segment_scan(&raw, &mut GeometricScorer::default(), &scan, &SegmentOptions::default()).unwrap();
    let c = s.prepared.counts;
    assert_eq!(c.input, raw.len());
    assert_eq!(c.cropped_range + c.cropped_height + c.ground + c.kept, c.input);
    assert!(c.cropped_range > 0 && c.cropped_height > 0 && c.ground > c.input / 3);
    // Settled points are kept points the search segmented, labelled ground.
    assert_eq!(s.settled.len(), c.settled);
    assert_eq!(s.labels.iter().filter(|&&l| l == GROUND_LABEL).count(), c.ground + c.settled);
    assert_eq!(s.labels.iter().filter(|&&l| l == CROPPED_LABEL).count(), c.cropped_range + c.cropped_height);
    let in_segments: usize = s.segments.iter().map(Vec::len).sum();
    assert_eq!(in_segments, c.kept - c.settled);
    assert!(s.segments.iter().all(|seg| !seg.is_empty()));
    assert_eq!(s.segment_ids.len(), s.len());
    for (k, seg) in s.segments.iter().enumerate() {
        assert!(seg.iter().all(|&i| s.labels[i as usize] == k as i64));
    }
    let geo = s.geometry(ptseg_rs::BoxMethod::LShape);
    assert_eq!(geo.len(), s.len());
    assert!(geo.iter().all(|g| g.obb.size.iter().all(|v| v.is_finite())));
}

#[test]
fn far_from_origin_gives_the_same_segmentation() {
    let raw = sim_raw(3);
    let opts = SegmentOptions::default();
    let near = segment_scan(&raw, &mut GeometricScorer::default(), &ScanOptions::kitti(), &opts).unwrap();
    let shift = [4e5, -4e5, 35.0];
    let far_raw = RawCloud {
        xyz: raw.xyz.iter().map(|p| [p[0] + shift[0], p[1] + shift[1], p[2] + shift[2]]).collect(),
        ..raw.clone()
    };
    let far = segment_scan(
        &far_raw,
        &mut GeometricScorer::default(),
        &ScanOptions { origin: Some(shift), ..ScanOptions::kitti() },
        &opts,
    )
    .unwrap();
    assert_eq!(near.labels, far.labels);
    assert_eq!(near.segmentation.scores, far.segmentation.scores);
    let (gn, gf) = (near.geometry(Default::default()), far.geometry(Default::default()));
    for (a, b) in gn.iter().zip(&gf) {
        for (k, d) in shift.iter().enumerate() {
            assert!((b.obb.center[k] - d - a.obb.center[k]).abs() < 1e-6);
        }
    }
    // The same cloud narrowed to f32 in the map frame first is not the same:
    // 4e5 m in f32 has a 3 cm step, which is why re-centring comes first.
    let narrowed: Vec<[f64; 3]> = far_raw.xyz.iter().map(|p| p.map(|v| v as f32 as f64)).collect();
    let lossy = RawCloud { xyz: narrowed, ..raw.clone() };
    let bad = segment_scan(
        &lossy,
        &mut GeometricScorer::default(),
        &ScanOptions { origin: Some(shift), ..ScanOptions::kitti() },
        &opts,
    )
    .unwrap();
    assert_ne!(bad.labels, near.labels);
}

#[test]
fn r18_one_far_point_changes_neither_time_nor_labels() {
    // A sweep with one return at 2e8 m: the bounding-box origin put every
    // other point 1e8 m out (an 8 m float32 step), and the clustering's
    // fallback turned quadratic (0.06 s to 31 s). The median origin ignores
    // the stray point, and the clustering cuts it off.
    let raw = sim_raw(4);
    let opts = SegmentOptions::default();
    let t = std::time::Instant::now();
    let near = segment_scan(&raw, &mut GeometricScorer::default(), &ScanOptions::kitti(), &opts).unwrap();
    let t_near = t.elapsed().as_secs_f64();
    let mut with_far = raw.clone();
    with_far.xyz.push([2e8, 1.0, 0.0]);
    if let Some(i) = with_far.intensity.as_mut() {
        i.push(0.0);
    }
    let t = std::time::Instant::now();
    let far = segment_scan(&with_far, &mut GeometricScorer::default(), &ScanOptions::kitti(), &opts).unwrap();
    let t_far = t.elapsed().as_secs_f64();
    assert_eq!(far.prepared.origin, [0.0; 3]);
    assert_eq!(far.labels[..raw.len()], near.labels[..]);
    assert_eq!(far.labels[raw.len()], near.len() as i64, "the far point is a segment of its own, last");
    assert!(t_far < 3.0 * t_near + 0.5, "{t_far:.3} s with the far point, {t_near:.3} s without");
}

/// The heap one raw KITTI sweep needs through segment_scan, at its peak.
/// `cargo test --release --test rust one_frame_peak -- --ignored --nocapture --test-threads 1`
#[test]
#[ignore = "a memory measurement: run alone with --release -- --ignored --test-threads 1"]
fn one_frame_peak_heap() {
    let Some(root) = ptseg_rs::testing::kitti_training() else { return };
    let cloud = ptseg_rs::read_bin(root.join("velodyne/000001.bin")).unwrap();
    let raw = RawCloud::from_cloud(&cloud);
    let (s, peak) = crate::alloc_meter::peak_during(|| {
        segment_scan(&raw, &mut GeometricScorer::default(), &ScanOptions::kitti(), &SegmentOptions::default()).unwrap()
    });
    let mib = peak as f64 / 1048576.0;
    eprintln!("000001: {} segments; peak heap {mib:.1} MiB beyond the input ({} points)", s.len(), cloud.len());
    assert!(mib < 48.0, "segment_scan of one sweep peaked at {mib:.1} MiB");
}

/// Ten million non-ground points (one sweep's objects and clutter tiled
/// over a 250 m grid) through segment_scan without ground removal.
/// `cargo test --release --test rust ten_million_segment_scan -- --ignored --nocapture`
#[test]
#[ignore = "10 million points: run alone with --release -- --ignored --test-threads 1"]
fn ten_million_segment_scan() {
    let frame = simulate_frame(&SceneConfig { clutter: true, ..SceneConfig::default() }, &Sensor::hdl64e(), 6);
    let xyz = frame.scan.cloud.xyz_vec();
    let g = ptseg_rs::remove_ground(&xyz, &ptseg_rs::GroundConfig::default()).unwrap();
    let objects: Vec<[f32; 3]> = g.non_ground().iter().map(|&i| xyz[i as usize]).collect();
    let tiles = 10_000_000usize.div_ceil(objects.len());
    let side = (tiles as f64).sqrt().ceil() as usize;
    let mut pts = Vec::with_capacity(tiles * objects.len());
    for t in 0..tiles {
        let (ox, oy) = ((t % side) as f64 * 250.0, (t / side) as f64 * 250.0);
        pts.extend(objects.iter().map(|p| [p[0] as f64 + ox, p[1] as f64 + oy, p[2] as f64]));
    }
    pts.truncate(10_000_000);
    let raw = RawCloud::new(pts, None);
    let scan = ScanOptions { origin: Some([0.0; 3]), ground: None, ..ScanOptions::default() };
    let t = std::time::Instant::now();
    let (s, peak) = crate::alloc_meter::peak_during(|| {
        segment_scan(&raw, &mut GeometricScorer::default(), &scan, &SegmentOptions::default()).unwrap()
    });
    let per_point = peak as f64 / 1e7;
    eprintln!(
        "10M points: {} segments in {:.1} s, {per_point:.0} heap bytes per point",
        s.len(),
        t.elapsed().as_secs_f64()
    );
    assert_eq!(s.segments.iter().map(Vec::len).sum::<usize>(), 10_000_000);
    assert!(per_point < 250.0, "segment_scan peaked at {per_point:.0} bytes per point");
}

#[test]
fn invalid_rows_keep_their_place() {
    // Issue 17: NaN rows (missing returns) are labelled, not dropped, and
    // the others get the labels they get without them.
    let raw = sim_raw(5);
    let mut holed = RawCloud::new(Vec::new(), Some(Vec::new()));
    let mut at = Vec::new();
    for (k, p) in raw.xyz.iter().enumerate() {
        if k % 7 == 3 {
            holed.xyz.push([f64::NAN, f64::NAN, f64::NAN]);
            holed.intensity.as_mut().unwrap().push(0.0);
        }
        at.push(holed.len());
        holed.xyz.push(*p);
        holed.intensity.as_mut().unwrap().push(raw.intensity.as_ref().unwrap()[k]);
    }
    let opts = SegmentOptions::default();
    let clean = segment_scan(&raw, &mut GeometricScorer::default(), &ScanOptions::kitti(), &opts).unwrap();
    let s = segment_scan(&holed, &mut GeometricScorer::default(), &ScanOptions::kitti(), &opts).unwrap();
    assert_eq!(s.labels.len(), holed.len());
    let c = s.prepared.counts;
    assert_eq!(c.invalid, holed.len() - raw.len());
    assert_eq!(c.invalid + c.cropped_range + c.cropped_height + c.ground + c.kept, c.input);
    assert_eq!(s.labels.iter().filter(|&&l| l == INVALID_LABEL).count(), c.invalid);
    for (k, &i) in at.iter().enumerate() {
        assert_eq!(s.labels[i], clean.labels[k]);
    }
}

#[test]
fn settling_moves_only_the_low_points_of_background_segments() {
    let raw = sim_raw(3);
    let opts = SegmentOptions::sweep();
    let mut scorer = GeometricScorer::default();
    let on = segment_scan(&raw, &mut scorer, &ScanOptions::kitti(), &opts).unwrap();
    let off_scan = ScanOptions { settle: Settle::off(), ..ScanOptions::kitti() };
    let off = segment_scan(&raw, &mut scorer, &off_scan, &opts).unwrap();
    // Settling comes after the search and changes nothing in it.
    assert_eq!(on.segmentation.labels, off.segmentation.labels);
    assert!(off.settled.is_empty() && off.prepared.counts.settled == 0);
    assert!(!on.settled.is_empty(), "nothing settled on a cluttered street");
    // Brute force: the rule from its definition, on the search's segments.
    let rule = Settle::default();
    let seg = &on.segmentation;
    let heights = on.prepared.kept_surface_heights().unwrap().unwrap();
    let xyz = on.prepared.kept_xyz();
    let background: Vec<bool> = (0..seg.len())
        .map(|s| {
            let pts = seg.segment(s);
            let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
            for &k in pts {
                for d in 0..2 {
                    lo[d] = lo[d].min(xyz[k as usize][d]);
                    hi[d] = hi[d].max(xyz[k as usize][d]);
                }
            }
            seg.scores[s] < rule.score || ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2)).sqrt() > rule.extent
        })
        .collect();
    let want: Vec<u32> = (0..xyz.len())
        .filter(|&k| {
            let l = seg.labels[k];
            l != NOISE_POINT && background[l as usize] && heights[k] < rule.height
        })
        .map(|k| on.prepared.kept[k])
        .collect();
    assert_eq!(on.settled, want);
    // Every other label is the unsettled one, renumbered past segments
    // that settled whole.
    for (j, &s) in on.segment_ids.iter().enumerate() {
        let left: Vec<u32> =
            off.segments[s as usize].iter().copied().filter(|i| on.settled.binary_search(i).is_err()).collect();
        assert_eq!(on.segments[j], left);
    }
    for (i, (&a, &b)) in on.labels.iter().zip(&off.labels).enumerate() {
        if on.settled.binary_search(&(i as u32)).is_ok() {
            assert_eq!(a, GROUND_LABEL);
        } else if b >= 0 {
            assert_eq!(on.segment_ids[a as usize], b as u32);
        } else {
            assert_eq!(a, b);
        }
    }
    let bad = ScanOptions { settle: Settle { height: f32::NAN, ..Settle::default() }, ..ScanOptions::kitti() };
    assert!(segment_scan(&raw, &mut scorer, &bad, &opts).is_err());
}

#[test]
fn settled_ground_keeps_street_recall_over_099() {
    // Simulator truth: the returns off the ground surface itself (road,
    // sidewalks, bumps: no object, no clutter solid), the simulated street's
    // road, sidewalk and terrain. Threshold: recall >= 0.99 after settling,
    // never below the zone model's, and at most 1 % of object points
    // called ground.
    for seed in 0..2 {
        for (slope, curbs) in [(0.0, true), (0.05, true), (0.05, false)] {
            let bumps = if curbs { 8 } else { 0 };
            let cfg = SceneConfig { max_slope: slope, curbs, bumps, clutter: true, ..SceneConfig::default() };
            let frame = simulate_frame(&cfg, &Sensor::hdl64e(), seed);
            let xyz = frame.scan.cloud.xyz_vec();
            let plane = remove_ground(&xyz, &GroundConfig::default()).unwrap().mask;
            let raw = RawCloud::from_cloud(&frame.scan.cloud);
            let s =
                segment_scan(&raw, &mut GeometricScorer::default(), &ScanOptions::kitti(), &SegmentOptions::sweep())
                    .unwrap();
            let settled: Vec<bool> = s.labels.iter().map(|&l| l == GROUND_LABEL).collect();
            let surface: Vec<usize> =
                (0..xyz.len()).filter(|&i| frame.scan.instance[i] < 0 && frame.scan.clutter[i] < 0).collect();
            let recall = |m: &[bool]| surface.iter().filter(|&&i| m[i]).count() as f64 / surface.len() as f64;
            let objects: Vec<usize> = (0..xyz.len()).filter(|&i| frame.scan.instance[i] >= 0).collect();
            let eaten = objects.iter().filter(|&&i| settled[i]).count() as f64 / objects.len() as f64;
            let (before, after) = (recall(&plane), recall(&settled));
            eprintln!("seed {seed} slope {slope} curbs {curbs}: recall {before:.4} -> {after:.4}, objects {eaten:.4}");
            assert!(after >= 0.99 && after >= before, "seed {seed} slope {slope}: recall {before} -> {after}");
            assert!(eaten <= 0.01, "seed {seed} slope {slope}: {eaten} of object points called ground");
        }
    }
}
