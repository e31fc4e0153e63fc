//! Preprocessing: centring, rotation to +x, resampling, determinism.

use ptseg_rs::Rng;
use ptseg_rs::{preprocess, FeatureConfig};

fn cloud(n: usize, seed: u64) -> Vec<[f32; 3]> {
    let mut r = Rng::new(seed);
    (0..n).map(|_| [r.uniform(5.0, 9.0), r.uniform(-8.0, -2.0), r.uniform(-1.5, 0.5)]).collect()
}

#[test]
fn centred_and_rotated_to_plus_x() {
    // Points on the ray at 30 degrees from 10 m to 14 m: after the rotation
    // they must lie on the x axis, centred on 0.
    let a = 30f32.to_radians();
    let xyz: Vec<[f32; 3]> = (0..50).map(|k| 10.0 + k as f32 * 0.08).map(|r| [r * a.cos(), r * a.sin(), 1.0]).collect();
    let idx: Vec<u32> = (0..50).collect();
    let cfg = FeatureConfig { num_points: 4000, votes: 1, seed: 3 };
    let f = preprocess(&xyz, &[&idx], &[0], &cfg).unwrap();
    let pts = f.item(0).as_chunks::<3>().0;
    assert!(pts.iter().all(|p| p[1].abs() < 1e-4 && p[2].abs() < 1e-5), "off the x axis");
    let mx = pts.iter().map(|p| p[0] as f64).sum::<f64>() / pts.len() as f64;
    assert!(mx.abs() < 0.05, "resampled mean {mx} not ~0");
    assert!(pts.iter().all(|p| p[0].abs() <= 1.96 + 1e-4));
    let c = f.centroids[0];
    assert!((c[1].atan2(c[0]) - a).abs() < 1e-5);
    // The mean direction after rotation: the centroid itself maps onto +x.
    let (r, t) = ((c[0] * c[0] + c[1] * c[1]).sqrt(), -c[1].atan2(c[0]));
    assert!((c[0] * t.cos() - c[1] * t.sin() - r).abs() < 1e-4);
}

#[test]
fn mean_near_zero_and_only_own_points() {
    let xyz = cloud(500, 1);
    let idx: Vec<u32> = (100..160).collect();
    let cfg = FeatureConfig { num_points: 8192, votes: 1, seed: 9 };
    let f = preprocess(&xyz, &[&idx], &[5], &cfg).unwrap();
    let pts = f.item(0).as_chunks::<3>().0;
    for d in 0..3 {
        let m = pts.iter().map(|p| p[d] as f64).sum::<f64>() / pts.len() as f64;
        assert!(m.abs() < 0.06, "dim {d} mean {m}");
    }
    // Invert the transform and check every sample is one of the segment's points.
    let c = f.centroids[0];
    let t = c[1].atan2(c[0]);
    let own: Vec<[f32; 3]> = idx.iter().map(|&i| xyz[i as usize]).collect();
    for p in pts {
        let q = [p[0] * t.cos() - p[1] * t.sin() + c[0], p[0] * t.sin() + p[1] * t.cos() + c[1], p[2] + c[2]];
        let hit = own.iter().any(|o| (0..3).all(|d| (o[d] - q[d]).abs() < 1e-4));
        assert!(hit, "sample {q:?} is not a point of the segment");
    }
}

#[test]
fn deterministic_across_threads_batches_and_votes() {
    let xyz = cloud(3000, 2);
    let segs: Vec<Vec<u32>> = (0..40).map(|k| (k * 70..k * 70 + 10 + k * 3).collect()).collect();
    let refs: Vec<&[u32]> = segs.iter().map(|s| s.as_slice()).collect();
    let keys: Vec<u64> = (0..40).map(|k| 1000 + k).collect();
    let cfg = FeatureConfig { num_points: 256, votes: 2, seed: 42 };
    let a = preprocess(&xyz, &refs, &keys, &cfg).unwrap();
    let b = preprocess(&xyz, &refs, &keys, &cfg).unwrap();
    assert_eq!(a, b);
    #[cfg(feature = "parallel")]
    for threads in [1, 3] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let c = pool.install(|| preprocess(&xyz, &refs, &keys, &cfg).unwrap());
        assert_eq!(a, c, "{threads} threads changed the output");
    }
    // A segment's sample depends on its key, not on its batch neighbours.
    let alone = preprocess(&xyz, &refs[7..8], &keys[7..8], &cfg).unwrap();
    assert_eq!(alone.item(0), a.item(14));
    assert_eq!(alone.item(1), a.item(15));
    assert_ne!(a.item(14), a.item(15), "votes must be distinct resamplings");
    let other = preprocess(&xyz, &refs, &keys, &FeatureConfig { seed: 43, ..cfg }).unwrap();
    assert_ne!(a, other);
}

#[test]
fn rejects_bad_input() {
    let xyz = cloud(10, 3);
    let cfg = FeatureConfig::default();
    assert!(preprocess(&xyz, &[&[]], &[0], &cfg).is_err());
    assert!(preprocess(&xyz, &[&[3, 10]], &[0], &cfg).is_err());
    assert!(preprocess(&xyz, &[&[3]], &[], &cfg).is_err());
    assert!(preprocess(&xyz, &[&[3]], &[0], &FeatureConfig { num_points: 0, ..cfg }).is_err());
    assert!(preprocess(&xyz, &[&[3]], &[0], &FeatureConfig { votes: 0, ..cfg }).is_err());
}
