//! Segment boxes: L-shape and minimum-area fits, degenerate segments.

use ptseg_rs::{convex_hull, describe, BoxMethod};

fn all_finite(g: &ptseg_rs::SegmentGeometry) -> bool {
    let mut v: Vec<f64> = Vec::new();
    v.extend(g.centroid);
    v.push(g.range);
    v.extend(g.aabb.min);
    v.extend(g.aabb.max);
    v.extend(g.obb.center);
    v.extend(g.obb.size);
    v.push(g.obb.yaw);
    v.extend(g.footprint.iter().flatten());
    v.iter().all(|x| x.is_finite())
}

/// The two visible sides of a car (4.5 x 1.8 m) at heading `yaw`, seen from
/// the origin: an L of points, as a LiDAR sees it.
fn car_l(center: [f32; 2], yaw: f32) -> Vec<[f32; 3]> {
    let (s, c) = yaw.sin_cos();
    let mut local = Vec::new();
    for k in 0..=45 {
        local.push([-2.25 + 0.1 * k as f32, -0.9]);
    }
    for k in 1..=18 {
        local.push([-2.25, -0.9 + 0.1 * k as f32]);
    }
    let mut out = Vec::new();
    for z in [0.3f32, 0.8, 1.3] {
        for p in &local {
            out.push([center[0] + c * p[0] - s * p[1], center[1] + s * p[0] + c * p[1], z - 1.7]);
        }
    }
    out
}

#[test]
fn lshape_recovers_a_cars_heading_and_size() {
    for yaw in [0.0f32, 0.3, -0.7, 1.2] {
        let pts = car_l([12.0, 4.0], yaw);
        let idx: Vec<u32> = (0..pts.len() as u32).collect();
        let g = describe(&pts, &idx, BoxMethod::LShape);
        let want =
            (yaw as f64 + std::f64::consts::FRAC_PI_2).rem_euclid(std::f64::consts::PI) - std::f64::consts::FRAC_PI_2;
        let dyaw = (g.obb.yaw - want).abs();
        assert!(dyaw < 0.03 || (std::f64::consts::PI - dyaw) < 0.03, "yaw {yaw}: got {}", g.obb.yaw);
        assert!(
            (g.obb.size[0] - 4.5).abs() < 0.05 && (g.obb.size[1] - 1.8).abs() < 0.05,
            "yaw {yaw}: {:?}",
            g.obb.size
        );
        assert!((g.obb.size[2] - 1.0).abs() < 1e-5);
        // The rectangle's centre is the car's, not the L's centroid.
        assert!((g.obb.center[0] - 12.0).abs() < 0.05 && (g.obb.center[1] - 4.0).abs() < 0.05, "{:?}", g.obb.center);
        assert!(all_finite(&g));
        let mr = describe(&pts, &idx, BoxMethod::MinArea);
        assert!(mr.obb.size[0] * mr.obb.size[1] <= g.obb.size[0] * g.obb.size[1] + 1e-6);
    }
}

#[test]
fn degenerate_segments_give_finite_boxes() {
    let cases: Vec<Vec<[f32; 3]>> = vec![
        vec![],
        vec![[1.0, 2.0, 3.0]],
        vec![[1.0, 2.0, 3.0]; 5],
        vec![[1.0, 2.0, 3.0], [1.0, 2.0, 4.0]],
        vec![[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 2.0, 0.0], [3.0, 3.0, 0.0]],
        vec![[5.0, 0.0, 0.0], [5.0, 1.0, 0.0], [5.0, 2.0, 1.0]],
        vec![[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]],
    ];
    for pts in &cases {
        let idx: Vec<u32> = (0..pts.len() as u32).collect();
        for method in [BoxMethod::LShape, BoxMethod::MinArea] {
            let g = describe(pts, &idx, method);
            assert!(all_finite(&g), "{pts:?} {method:?}: {g:?}");
            assert_eq!(g.num_points, pts.len());
            assert!(g.obb.size.iter().all(|&s| s >= 0.0));
            assert!(g.obb.size[0] >= g.obb.size[1]);
            assert!((-std::f64::consts::FRAC_PI_2..std::f64::consts::FRAC_PI_2).contains(&g.obb.yaw));
            if !pts.is_empty() {
                for p in pts {
                    for (a, &v) in p.iter().enumerate() {
                        assert!(g.aabb.min[a] <= v as f64 && v as f64 <= g.aabb.max[a]);
                    }
                }
            }
        }
    }
    // Collinear points: a zero-width box along the line.
    let line = &cases[4];
    let g = describe(line, &[0, 1, 2, 3], BoxMethod::LShape);
    assert!((g.obb.size[0] - 18f64.sqrt()).abs() < 1e-6 && g.obb.size[1].abs() < 1e-6, "{:?}", g.obb);
    assert!((g.obb.yaw - std::f64::consts::FRAC_PI_4).abs() < 1e-6);
    assert_eq!(g.footprint.len(), 2);
    // One point, or duplicates of it: a zero-size box at the point.
    let g = describe(&cases[2], &[0, 1, 2, 3, 4], BoxMethod::LShape);
    assert_eq!(g.obb.center, [1.0, 2.0, 3.0]);
    assert_eq!(g.obb.size, [0.0; 3]);
    assert_eq!(g.footprint, vec![[1.0, 2.0]]);
}

#[test]
fn footprint_is_the_convex_hull_and_contains_every_point() {
    let mut rng = ptseg_rs::Rng::new(3);
    let pts: Vec<[f32; 3]> =
        (0..300).map(|_| [rng.uniform(-3.0, 3.0), rng.uniform(-1.0, 1.0), rng.uniform(0.0, 2.0)]).collect();
    let idx: Vec<u32> = (0..300).collect();
    let g = describe(&pts, &idx, BoxMethod::MinArea);
    let hull = &g.footprint;
    assert!(hull.len() >= 4);
    for p in &pts {
        for k in 0..hull.len() {
            let (a, b) = (hull[k], hull[(k + 1) % hull.len()]);
            let cross = (b[0] - a[0]) * (p[1] as f64 - a[1]) - (b[1] - a[1]) * (p[0] as f64 - a[0]);
            assert!(cross >= -1e-9, "point {p:?} outside the hull");
        }
    }
    // The box contains the hull.
    let (s, c) = g.obb.yaw.sin_cos();
    for v in hull {
        let (dx, dy) = (v[0] - g.obb.center[0], v[1] - g.obb.center[1]);
        assert!((c * dx + s * dy).abs() <= g.obb.size[0] / 2.0 + 1e-9);
        assert!((-s * dx + c * dy).abs() <= g.obb.size[1] / 2.0 + 1e-9);
    }
    assert_eq!(convex_hull(&[[0.0, 0.0], [f64::NAN, 1.0]]), vec![[0.0, 0.0]]);
}

#[test]
fn translation_moves_everything_but_the_range() {
    let pts = car_l([12.0, 4.0], 0.3);
    let idx: Vec<u32> = (0..pts.len() as u32).collect();
    let g = describe(&pts, &idx, BoxMethod::LShape);
    let t = g.clone().translated([4e5, -3e5, 10.0]);
    assert_eq!(t.range, g.range);
    assert_eq!(t.obb.yaw, g.obb.yaw);
    assert!((t.obb.center[0] - g.obb.center[0] - 4e5).abs() < 1e-9);
    assert!((t.footprint[0][1] - g.footprint[0][1] + 3e5).abs() < 1e-9);
}
