//! The simulator's scene options seen from outside: older seeds' scenes
//! unchanged, and what `roadside` adds to a sweep.

use ptseg_rs::sim::{
    semantic_labels, simulate_frame, ObjectClass, SceneConfig, Sensor, SimFrame, SimObject, TIGHT_GAP,
};

/// FNV-1a over a scan's point bits and instance ids.
fn fingerprint(f: &SimFrame) -> u64 {
    let bits = f.scan.cloud.as_flat().iter().map(|v| v.to_bits() as u64);
    bits.chain(f.scan.instance.iter().map(|&i| i as u64))
        .fold(0xcbf2_9ce4_8422_2325u64, |h, v| (h ^ v).wrapping_mul(0x0000_0100_0000_01b3))
}

fn frame(cfg: &SceneConfig, seed: u64) -> SimFrame {
    simulate_frame(cfg, &Sensor::hdl64e(), seed)
}

fn roadside() -> SceneConfig {
    SceneConfig { roadside: true, ..SceneConfig::default() }
}

#[test]
fn roadside_off_keeps_older_seeds_scenes() {
    // Scans simulated before `roadside` existed: (points, fingerprint) for
    // the default scene and for one with every other scene option on.
    let before = [
        (0, (112_555, 17_166_223_980_755_412_023u64), (118_218, 2_440_188_943_814_670_608u64)),
        (1, (110_854, 16_976_474_419_214_650_497), (118_529, 14_921_440_655_036_685_892)),
        (2, (106_521, 8_150_328_020_398_154_658), (117_396, 15_280_057_374_144_914_008)),
        (3, (107_591, 825_905_667_095_669_382), (116_757, 10_120_350_276_087_392_115)),
    ];
    let busy = SceneConfig { clutter: true, curbs: true, bumps: 2, people_groups: 2, ..SceneConfig::default() };
    for (seed, plain, full) in before {
        for (cfg, (points, want)) in [(SceneConfig::default(), plain), (busy.clone(), full)] {
            assert!(!cfg.roadside);
            let f = frame(&cfg, seed);
            assert_eq!((f.scan.cloud.len(), fingerprint(&f)), (points, want), "seed {seed}");
        }
    }
}

/// Whether `p` lies in `o`'s label box.
fn in_box(o: &SimObject, p: &[f32; 4]) -> bool {
    let (s, c) = o.yaw.sin_cos();
    let (dx, dy) = (p[0] - o.bottom_center[0], p[1] - o.bottom_center[1]);
    let (lx, ly) = (c * dx + s * dy, -s * dx + c * dy);
    let dz = p[2] - o.bottom_center[2];
    lx.abs() <= o.size[0] / 2.0 && ly.abs() <= o.size[1] / 2.0 && (0.0..=o.size[2]).contains(&dz)
}

fn is_vehicle(o: &SimObject) -> bool {
    matches!(o.class, ObjectClass::Car | ObjectClass::Van | ObjectClass::Truck)
}

/// An object's extent along x (its footprint's corners).
fn x_span(o: &SimObject) -> (f32, f32) {
    let (s, c) = o.yaw.sin_cos();
    let ext = (o.size[0] / 2.0 * c).abs() + (o.size[1] / 2.0 * s).abs();
    (o.bottom_center[0] - ext, o.bottom_center[0] + ext)
}

/// The smallest gap between consecutive vehicles in the parking lanes.
fn tightest_parking_gap(objects: &[SimObject]) -> f32 {
    let mut best = f32::MAX;
    for side in [-1.0f32, 1.0] {
        let mut row: Vec<(f32, f32)> = objects
            .iter()
            .filter(|o| is_vehicle(o) && o.bottom_center[1] * side > 5.5 && o.bottom_center[1] * side < 7.9)
            .map(x_span)
            .collect();
        row.sort_by(|a, b| a.0.total_cmp(&b.0));
        for w in row.windows(2) {
            best = best.min(w[1].0 - w[0].1);
        }
    }
    best
}

#[test]
fn roadside_adds_hedges_fences_tight_rows_and_people_beside_cars() {
    let (mut hedged, mut fenced, mut near_car, mut tight) = (0, 0, 0, 0);
    for seed in 0..4 {
        let (plain, f) = (frame(&SceneConfig::default(), seed), frame(&roadside(), seed));
        let scene = &f.scene;
        assert!(scene.objects.len() > plain.scene.objects.len() + 4, "seed {seed}: too few added objects");
        // The objects of the scene without it are all there, in order.
        for (a, b) in plain.scene.objects.iter().zip(&scene.objects) {
            assert_eq!((a.class, a.bottom_center, a.size, a.yaw), (b.class, b.bottom_center, b.size, b.yaw));
        }
        // Without `clutter`, vegetation and fence points come from hedges and fences alone.
        let classes: Vec<u32> = semantic_labels(&f).iter().map(|l| l & 0xffff).collect();
        let background: Vec<[f32; 4]> =
            f.scan.cloud.points().iter().zip(&classes).filter(|(_, &c)| c == 70 || c == 51).map(|(p, _)| *p).collect();
        hedged += classes.contains(&70) as usize;
        fenced += classes.contains(&51) as usize;
        // Label boxes hold exactly their object's points.
        let pts = f.scan.cloud.points();
        for (p, &id) in pts.iter().zip(&f.scan.instance) {
            let boxes: Vec<usize> = (0..scene.objects.len()).filter(|&k| in_box(&scene.objects[k], p)).collect();
            let want: Vec<usize> = if id >= 0 { vec![id as usize] } else { vec![] };
            assert_eq!(boxes, want, "seed {seed} point {p:?}");
        }
        for k in (0..scene.objects.len()).filter(|&k| is_vehicle(&scene.objects[k])) {
            let own: Vec<&[f32; 4]> =
                pts.iter().zip(&f.scan.instance).filter(|(_, &i)| i == k as i32).map(|x| x.0).collect();
            let d2 = own
                .iter()
                .flat_map(|p| {
                    background
                        .iter()
                        .map(move |q| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2))
                })
                .fold(f32::MAX, f32::min);
            near_car += (d2 <= 0.25) as usize;
        }
        let gap = tightest_parking_gap(&scene.objects);
        assert!(gap > 0.0, "seed {seed}: parked boxes overlap");
        tight += (gap < TIGHT_GAP.1) as usize;
        assert!(tightest_parking_gap(&plain.scene.objects) >= 0.5 - 0.02, "seed {seed}: the plain rows were tighter");
        // A pedestrian whose box is within 0.5 m of a parked car's.
        let beside =
            scene.objects[plain.scene.objects.len()..].iter().filter(|o| o.class == ObjectClass::Pedestrian).any(|p| {
                scene.objects.iter().filter(|o| is_vehicle(o)).any(|v| {
                    let d = (p.bottom_center[0] - v.bottom_center[0]).hypot(p.bottom_center[1] - v.bottom_center[1]);
                    d < p.size[0].hypot(p.size[1]) / 2.0 + v.size[0].hypot(v.size[1]) / 2.0 + 0.5
                })
            });
        assert!(beside, "seed {seed}: no pedestrian beside a vehicle");
    }
    assert_eq!((hedged, fenced), (4, 4), "scenes with hedges and with fences");
    assert!(near_car >= 4, "only {near_car} vehicles have hedge or fence points within 0.5 m");
    assert_eq!(tight, 4, "scenes with a bumper-to-bumper pair");
}

#[test]
fn roadside_keeps_the_boxes_exact_with_clutter_and_curbs() {
    let cfg = SceneConfig { clutter: true, curbs: true, bumps: 3, people_groups: 3, max_slope: 0.03, ..roadside() };
    for seed in 10..13 {
        let f = frame(&cfg, seed);
        for (p, &id) in f.scan.cloud.points().iter().zip(&f.scan.instance) {
            let boxes: Vec<usize> = (0..f.scene.objects.len()).filter(|&k| in_box(&f.scene.objects[k], p)).collect();
            assert_eq!(boxes, if id >= 0 { vec![id as usize] } else { vec![] }, "seed {seed} point {p:?}");
        }
        assert_ne!(fingerprint(&f), fingerprint(&frame(&SceneConfig { roadside: false, ..cfg.clone() }, seed)));
    }
}
