//! Euclidean clustering and the hierarchy: partitions against the O(n²)
//! oracle, nesting, determinism across runs and thread counts, real frames.

use ptseg_rs::testing::{brute_force_clusters, UnionFind};
use ptseg_rs::{euclidean_clusters_with, ClusterMethod};
use ptseg_rs::{Hierarchy, HierarchyBuilder, NodeId, Rng, Tree, DEFAULT_EPS, SWEEP_EPS, SWEEP_Z_SCALE};

use ptseg_rs::testing as common;

use ptseg_rs::testing as data;

const METHODS: [ClusterMethod; 2] = [ClusterMethod::Grid, ClusterMethod::ParryBvh];

fn random_cloud(n: usize, extent: f32, seed: u64) -> Vec<[f32; 3]> {
    let mut rng = Rng::new(seed);
    (0..n).map(|_| [rng.uniform(-extent, extent), rng.uniform(-extent, extent), rng.uniform(-1.0, 1.0)]).collect()
}

fn check_against_brute_force(xyz: &[[f32; 3]], eps: f32, what: &str) {
    let want = brute_force_clusters(xyz, eps);
    for m in METHODS {
        assert_eq!(euclidean_clusters_with(xyz, eps, m).unwrap(), want, "{what} eps {eps} {m:?}");
    }
}

#[test]
fn random_clouds_match_brute_force() {
    // From sparse (mostly singletons) to dense (one blob) at each eps.
    for (seed, (n, extent)) in [(300, 20.0), (600, 5.0), (800, 1.0), (50, 0.2)].into_iter().enumerate() {
        let xyz = random_cloud(n, extent, seed as u64);
        for eps in [0.05, 0.25, 0.6, 2.0] {
            check_against_brute_force(&xyz, eps, &format!("n {n} extent {extent}"));
        }
    }
}

#[test]
fn duplicates_and_dense_cells_match_brute_force() {
    let mut xyz = random_cloud(200, 3.0, 11);
    let copies: Vec<[f32; 3]> = xyz.iter().step_by(3).copied().collect();
    xyz.extend(copies);
    xyz.extend(std::iter::repeat_n([0.5, 0.5, 0.5], 100));
    for eps in [0.01, 0.3, 1.0] {
        check_against_brute_force(&xyz, eps, "duplicates");
    }
    // All points identical: one component, at any eps.
    for m in METHODS {
        assert_eq!(euclidean_clusters_with(&[[1.0, 2.0, 3.0]; 50], 0.1, m).unwrap(), vec![0; 50]);
    }
}

#[test]
fn points_exactly_eps_apart_are_joined() {
    // A lattice of step 0.25: every neighbour pair is exactly eps apart (an
    // exact f64 distance), diagonals are farther.
    let mut xyz = Vec::new();
    for i in 0..6 {
        for j in 0..6 {
            for k in 0..3 {
                if (i * 7 + j * 3 + k) % 4 != 0 {
                    xyz.push([i as f32 * 0.25, j as f32 * 0.25 - 1.0, k as f32 * 0.25 + 10.0]);
                }
            }
        }
    }
    for eps in [0.25, 0.2499999, 0.5, 0.75, 0.125] {
        check_against_brute_force(&xyz, eps, "lattice");
    }
    // A chain of points exactly eps apart is one component; just below eps,
    // all singletons.
    let chain: Vec<[f32; 3]> = (0..40).map(|i| [i as f32 * 0.5, 0.0, 0.0]).collect();
    for m in METHODS {
        assert_eq!(euclidean_clusters_with(&chain, 0.5, m).unwrap(), vec![0; 40], "{m:?}");
        let below = euclidean_clusters_with(&chain, 0.499_999, m).unwrap();
        assert_eq!(below, (0..40).collect::<Vec<u32>>(), "{m:?}");
    }
    // Two tight groups (several points per cell) whose only link is one
    // pair exactly eps apart: 3 + 3 points take the direct pair test, 12 + 12
    // the bounding-box filters.
    for k in [3, 12] {
        let mut two: Vec<[f32; 3]> = (0..k).map(|i| [-0.001 * i as f32, 5.0, 1.0]).collect();
        two.extend((0..k).map(|i| [0.25 + 0.001 * i as f32, 5.0, 1.0]));
        for m in METHODS {
            assert_eq!(euclidean_clusters_with(&two, 0.25, m).unwrap(), vec![0; 2 * k], "{k} {m:?}");
            let apart = euclidean_clusters_with(&two, 0.249_999, m).unwrap();
            assert_eq!(apart, [vec![0; k], vec![1; k]].concat(), "{k} {m:?}");
        }
    }
    // The diagonal of a cell of side eps / sqrt(3) is eps: exactly-eps pairs
    // two cells apart on every axis.
    let d = [[0.0, 0.0, 0.0], [1.0, 2.0, 2.0], [3.0, 4.0, 3.0]];
    for m in METHODS {
        assert_eq!(euclidean_clusters_with(&d, 3.0, m).unwrap(), vec![0, 0, 0], "{m:?}");
        assert_eq!(euclidean_clusters_with(&d, 2.999_999, m).unwrap(), vec![0, 1, 2], "{m:?}");
    }
}

#[test]
fn tiny_clouds() {
    for m in METHODS {
        assert_eq!(euclidean_clusters_with(&[], 1.0, m).unwrap(), Vec::<u32>::new());
        assert_eq!(euclidean_clusters_with(&[[3.0, -4.0, 5.0]], 1.0, m).unwrap(), vec![0]);
    }
    let h = Hierarchy::build(&[[3.0, -4.0, 5.0]]).unwrap();
    assert_eq!(h.tree().len(), 1);
    let root = h.tree().node(NodeId(0));
    assert_eq!((root.first_level, root.last_level), (0, 3));
    let empty = Hierarchy::build(&[]).unwrap();
    assert!(empty.tree().is_empty() && empty.tree().num_points() == 0 && empty.tree().roots().is_empty());
}

/// Every invariant a user of the tree relies on, and that each level's
/// partition is the Euclidean clustering at that level's eps.
fn check_hierarchy(xyz: &[[f32; 3]], eps: &[f32], oracle: impl Fn(&[[f32; 3]], f32) -> Vec<u32>) -> Tree {
    check_scaled_hierarchy(xyz, eps, 1.0, oracle)
}

/// [`check_hierarchy`] with connectivity on `(x, y, z_scale * z)`: `oracle`
/// gets the original points.
fn check_scaled_hierarchy(
    xyz: &[[f32; 3]],
    eps: &[f32],
    z_scale: f32,
    oracle: impl Fn(&[[f32; 3]], f32) -> Vec<u32>,
) -> Tree {
    let tree = HierarchyBuilder::new().eps(eps).z_scale(z_scale).build(xyz).unwrap().into_tree();
    let n = xyz.len();
    assert_eq!(tree.num_points(), n);
    for id in tree.ids() {
        let node = tree.node(id);
        if let Some(p) = node.parent {
            let pn = tree.node(p);
            assert!(pn.start <= node.start && node.end <= pn.end, "node {id:?} outside its parent");
            assert_eq!(node.first_level, pn.last_level + 1);
        }
        // A node spanning levels has no children before its last level.
        for c in tree.children(id) {
            assert!(tree.node(*c).first_level > node.last_level);
        }
    }
    let mut covered = vec![0u32; n];
    for id in tree.ids().filter(|&id| tree.is_leaf(id)) {
        for &p in tree.points(id) {
            covered[p as usize] += 1;
        }
    }
    assert!(covered.iter().all(|&c| c == 1), "the leaves do not partition the cloud");
    for (k, &e) in eps.iter().enumerate() {
        assert_eq!(canonical(&tree.labels_at_level(k as u8)), oracle(xyz, e), "level {k} (eps {e})");
    }
    tree
}

/// Renumbers labels in order of first appearance.
fn canonical(labels: &[u32]) -> Vec<u32> {
    let mut uf = UnionFind::new(labels.len());
    let mut first = std::collections::HashMap::new();
    for (i, &l) in labels.iter().enumerate() {
        let f = *first.entry(l).or_insert(i as u32);
        uf.union(f, i as u32);
    }
    uf.labels()
}

#[test]
fn hierarchy_levels_are_the_clusterings_and_nest() {
    let xyz = random_cloud(700, 6.0, 21);
    check_hierarchy(&xyz, &DEFAULT_EPS, brute_force_clusters);
    check_hierarchy(&xyz, &[0.9, 0.3], brute_force_clusters);
    check_hierarchy(&xyz, &[1.0], brute_force_clusters);
}

#[test]
fn nested_grid_levels_match_brute_force() {
    // Thresholds a power of two apart share the finest level's sorted grid
    // (coarser cells are blocks of its cells, seeded with its components):
    // lattice points put many pairs exactly eps apart at every level,
    // random ones straddle the block boundaries.
    let mut lattice = random_cloud(600, 3.0, 31);
    lattice.iter_mut().for_each(|p| p.iter_mut().for_each(|v| *v = (*v * 8.0).round() / 8.0));
    let random = random_cloud(800, 8.0, 32);
    for xyz in [&lattice, &random] {
        for eps in [&[1.0, 0.25][..], &[2.0, 0.5, 0.25, 0.125], &[0.5, 0.25, 0.0625], &[4.0, 2.0], &[1.0, 0.5, 0.3]] {
            check_hierarchy(xyz, eps, brute_force_clusters);
        }
    }
}

#[test]
fn integer_ratio_ladders_share_the_grid_and_match_brute_force() {
    // Thresholds an integer (not a power of two) times the finest share the
    // finest grid as blocks of k x k x k cells: the sweep ladder (12, 8, 6,
    // 4, 2 times 0.25), odd factors, and a ladder that does not qualify
    // (clustered level by level) on lattice and random clouds.
    let mut lattice = random_cloud(600, 4.0, 41);
    lattice.iter_mut().for_each(|p| p.iter_mut().for_each(|v| *v = (*v * 8.0).round() / 8.0));
    let random = random_cloud(900, 10.0, 42);
    for xyz in [&lattice, &random] {
        for eps in [&SWEEP_EPS[..], &[1.5, 0.5], &[2.1, 0.7, 0.3], &[0.9, 0.6, 0.3], &[3.0, 2.0, 1.5, 1.0, 0.5, 0.2501]]
        {
            check_hierarchy(xyz, eps, brute_force_clusters);
        }
    }
}

/// Brute-force EC of `(x, y, z_scale * z)` (the scaled z rounded to f32,
/// as the builder does).
fn scaled_oracle(z_scale: f32) -> impl Fn(&[[f32; 3]], f32) -> Vec<u32> {
    move |xyz, eps| {
        let scaled: Vec<[f32; 3]> = xyz.iter().map(|p| [p[0], p[1], p[2] * z_scale]).collect();
        brute_force_clusters(&scaled, eps)
    }
}

#[test]
fn z_scaled_levels_are_the_scaled_clusterings_and_nest() {
    // Tall clouds, so that the vertical gaps matter.
    let mut rng = Rng::new(51);
    let xyz: Vec<[f32; 3]> =
        (0..800).map(|_| [rng.uniform(-6.0, 6.0), rng.uniform(-6.0, 6.0), rng.uniform(-2.0, 3.0)]).collect();
    let mut lattice = xyz.clone();
    lattice.iter_mut().for_each(|p| p.iter_mut().for_each(|v| *v = (*v * 4.0).round() / 4.0));
    for cloud in [&xyz, &lattice] {
        for z_scale in [SWEEP_Z_SCALE, 0.3, 1.0, 2.0] {
            for eps in [&SWEEP_EPS[..], &DEFAULT_EPS, &[0.9, 0.3]] {
                check_scaled_hierarchy(cloud, eps, z_scale, scaled_oracle(z_scale));
            }
        }
    }
    // Same as building the plain hierarchy of the scaled points.
    let scaled: Vec<[f32; 3]> = xyz.iter().map(|p| [p[0], p[1], p[2] * 0.5]).collect();
    let a = HierarchyBuilder::new().eps(&SWEEP_EPS).z_scale(0.5).build(&xyz).unwrap();
    let b = HierarchyBuilder::new().eps(&SWEEP_EPS).build(&scaled).unwrap();
    assert_eq!(a.tree(), b.tree());
    assert_eq!((a.z_scale(), b.z_scale()), (0.5, 1.0));
}

#[test]
fn z_scaled_real_sweep_matches_single_level_clusterings() {
    // The sweep defaults on a real ground-removed sweep: every level (the
    // coarser ones from blocks of the finest grid) equals a clustering of
    // the scaled points on its own grid.
    let Some(dir) = common::kitti_training() else { return };
    let raw = ptseg_rs::RawCloud::from_cloud(&ptseg_rs::read_bin(dir.join("velodyne/000002.bin")).unwrap());
    let kept = ptseg_rs::prepare_scan(&raw, &ptseg_rs::ScanOptions::default()).unwrap().kept_xyz();
    check_scaled_hierarchy(&kept, &SWEEP_EPS, SWEEP_Z_SCALE, |x, e| {
        let scaled: Vec<[f32; 3]> = x.iter().map(|p| [p[0], p[1], p[2] * SWEEP_Z_SCALE]).collect();
        euclidean_clusters_with(&scaled, e, ClusterMethod::Grid).unwrap()
    });
}

#[test]
fn methods_build_the_same_tree() {
    let xyz = data::synthetic(5000, 12, 5);
    let grid = HierarchyBuilder::new().method(ClusterMethod::Grid).build(&xyz).unwrap();
    let bvh = HierarchyBuilder::new().method(ClusterMethod::ParryBvh).build(&xyz).unwrap();
    assert_eq!(grid, bvh);
}

/// Seconds `f` takes (the best of two runs: one scheduler hiccup on a
/// loaded machine must not fail a timing comparison).
fn seconds<R>(mut f: impl FnMut() -> R) -> f64 {
    (0..2)
        .map(|_| {
            let t = std::time::Instant::now();
            std::hint::black_box(f());
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn r18_one_far_point_keeps_clustering_fast() {
    // One point at 1e9 m used to widen every BVH query (the grid's fallback)
    // to ~10 km, so every point met every other: 40k points went from 0.01 s
    // to 10-40 s. Now the far point costs about as much as any other.
    let near = data::synthetic(40_000, 30, 3);
    let mut far = near.clone();
    far.push([1e9, 0.0, 0.0]);
    let labels = euclidean_clusters_with(&far, 0.25, ClusterMethod::Grid).unwrap();
    let want = euclidean_clusters_with(&near, 0.25, ClusterMethod::Grid).unwrap();
    assert_eq!(labels[..near.len()], want[..]);
    assert_eq!(labels[near.len()] as usize, *want.iter().max().unwrap() as usize + 1);
    let t_near = seconds(|| euclidean_clusters_with(&near, 0.25, ClusterMethod::Grid).unwrap());
    let t_far = seconds(|| euclidean_clusters_with(&far, 0.25, ClusterMethod::Grid).unwrap());
    assert!(t_far < 10.0 * t_near + 0.5, "grid: {t_far:.3} s with the far point, {t_near:.3} s without");
    let t_near = seconds(|| Hierarchy::build(&near).unwrap());
    let t_far = seconds(|| Hierarchy::build(&far).unwrap());
    assert!(t_far < 10.0 * t_near + 0.5, "hierarchy: {t_far:.3} s with the far point, {t_near:.3} s without");
    // The BVH itself widens each query by its own point's magnitude.
    let (near, far) = (&near[..5000], [&near[..5000], &[[1e9, 0.0, 0.0]]].concat());
    let t_near = seconds(|| euclidean_clusters_with(near, 0.25, ClusterMethod::ParryBvh).unwrap());
    let t_far = seconds(|| euclidean_clusters_with(&far, 0.25, ClusterMethod::ParryBvh).unwrap());
    assert!(t_far < 10.0 * t_near + 0.5, "bvh: {t_far:.3} s with the far point, {t_near:.3} s without");
    assert_eq!(
        HierarchyBuilder::new().method(ClusterMethod::ParryBvh).build(&far).unwrap(),
        HierarchyBuilder::new().method(ClusterMethod::Grid).build(&far).unwrap()
    );
}

#[test]
fn far_points_hierarchies_match_brute_force() {
    let mut xyz = random_cloud(500, 5.0, 41);
    xyz.extend([[2e9, 0.0, 0.0], [2e9, 0.25, 0.0], [0.0, -1e9, 0.0], [4.0, 3e8, 9e8]]);
    for eps in [&DEFAULT_EPS[..], &[0.9, 0.3]] {
        check_hierarchy(&xyz, eps, brute_force_clusters);
    }
}

#[test]
fn deterministic_across_runs() {
    let xyz = data::synthetic(20_000, 30, 8);
    assert_eq!(Hierarchy::build(&xyz).unwrap(), Hierarchy::build(&xyz).unwrap());
}

#[cfg(feature = "parallel")]
#[test]
fn deterministic_across_thread_counts() {
    let xyz = data::synthetic(20_000, 30, 8);
    let once = Hierarchy::build(&xyz).unwrap();
    for threads in [1, 2, 3] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        for m in METHODS {
            let h = pool.install(|| HierarchyBuilder::new().method(m).build(&xyz).unwrap());
            assert_eq!(h, once, "{threads} threads, {m:?}");
        }
    }
}

#[test]
fn assemble_checks_its_input() {
    // Level 1 does not refine level 0: points 0 and 1 are apart at level 0
    // but together at level 1.
    assert!(Tree::from_partitions(3, &[vec![0, 1, 1], vec![0, 0, 1]]).is_err());
    assert!(Tree::from_partitions(2, &[vec![0, 0, 0]]).is_err());
    assert!(Tree::from_partitions(2, &[vec![0, 7]]).is_err());
    assert!(Tree::from_partitions(2, &[]).is_err());
    let t = Tree::from_partitions(4, &[vec![0, 0, 1, 0], vec![0, 1, 2, 0]]).unwrap();
    assert_eq!(t.order(), &[0, 3, 1, 2]);
    assert_eq!(t.len(), 4); // {0,1,3} -> {0,3} + {1}; {2} spans both levels
}

#[test]
fn bad_eps_and_points_are_rejected() {
    for eps in [&[][..], &[1.0, 1.0], &[0.5, 1.0], &[1.0, -0.5], &[f32::INFINITY], &[1.0, f32::NAN]] {
        let err = HierarchyBuilder::new().eps(eps).build(&[[0.0; 3]]).unwrap_err();
        assert!(err.to_string().contains("eps"), "{eps:?}: {err}");
    }
    let err = Hierarchy::build(&[[0.0; 3], [1.0, f32::NAN, 0.0]]).unwrap_err();
    assert!(matches!(err, ptseg_rs::Error::NonFinite { index: 1, .. }), "{err}");
}

#[test]
fn real_frames_match_the_bvh_and_nest() {
    let Some(dir) = common::kitti_training() else { return };
    for frame in common::KITTI_FRAMES {
        let fg = data::foreground(&dir, frame);
        assert!(!fg.is_empty(), "{frame}: no foreground points");
        check_hierarchy(&fg, &DEFAULT_EPS, |x, e| euclidean_clusters_with(x, e, ClusterMethod::ParryBvh).unwrap());
    }
    // A raw scan at the two finest levels, where the BVH is still quick.
    let raw = data::read_scan(&dir, "000001");
    assert_eq!(raw.len(), 120_268);
    let eps = [0.5, 0.25];
    check_hierarchy(&raw, &eps, |x, e| euclidean_clusters_with(x, e, ClusterMethod::ParryBvh).unwrap());
}

#[test]
fn real_foreground_matches_brute_force() {
    let Some(dir) = common::kitti_training() else { return };
    let fg = data::foreground(&dir, "000021");
    for eps in DEFAULT_EPS {
        check_against_brute_force(&fg, eps, "000021 foreground");
    }
}

#[test]
#[ignore = "slow randomised oracle check; run with --release -- --ignored"]
fn many_random_clouds_match_brute_force() {
    let mut rng = Rng::new(1234);
    for round in 0..2000 {
        let n = 1 + rng.below(1500) as usize;
        let extent = 0.1 + 10.0 * rng.unit_f64() as f32;
        let mut xyz = random_cloud(n, extent, round);
        if round % 3 == 0 {
            // Snap to a 0.25 lattice: many exactly-eps pairs and duplicates.
            xyz.iter_mut().for_each(|p| p.iter_mut().for_each(|v| *v = (*v * 4.0).round() / 4.0));
        }
        let eps = [0.25, 0.5, 0.05 + 2.0 * rng.unit_f64() as f32][round as usize % 3];
        check_against_brute_force(&xyz, eps, &format!("round {round} n {n} extent {extent}"));
    }
}

#[test]
#[ignore = "slow randomised oracle check; run with --release -- --ignored"]
fn many_random_hierarchies_match_brute_force() {
    // The hierarchy path (finest grid shared, coarser levels seeded) on the
    // default thresholds and on the sweep's (integer factors, z scaled),
    // half the clouds snapped to a 0.125 lattice.
    let mut rng = Rng::new(4321);
    for round in 0..1000 {
        let n = 1 + rng.below(1200) as usize;
        let extent = 0.1 + 8.0 * rng.unit_f64() as f32;
        let mut xyz = random_cloud(n, extent, 10_000 + round);
        if round % 2 == 0 {
            xyz.iter_mut().for_each(|p| p.iter_mut().for_each(|v| *v = (*v * 8.0).round() / 8.0));
        }
        if round % 4 < 2 {
            check_hierarchy(&xyz, &DEFAULT_EPS, brute_force_clusters);
        } else {
            check_scaled_hierarchy(&xyz, &SWEEP_EPS, SWEEP_Z_SCALE, scaled_oracle(SWEEP_Z_SCALE));
        }
    }
}

#[test]
#[ignore = "raw scans against the BVH at every level; run with --release -- --ignored"]
fn real_raw_scans_match_the_bvh() {
    let Some(dir) = common::kitti_training() else { return };
    for frame in common::KITTI_FRAMES {
        let raw = data::read_scan(&dir, frame);
        check_hierarchy(&raw, &DEFAULT_EPS, |x, e| euclidean_clusters_with(x, e, ClusterMethod::ParryBvh).unwrap());
    }
}

/// Heap bytes per point that building the hierarchy of `xyz` adds at its
/// peak, the tree it returns included.
fn build_bytes_per_point(xyz: &[[f32; 3]]) -> f64 {
    let (h, peak) = crate::alloc_meter::peak_during(|| Hierarchy::build(xyz).unwrap());
    assert_eq!(h.tree().num_points(), xyz.len());
    peak as f64 / xyz.len() as f64
}

#[test]
#[ignore = "10 million points, ~3.5 GiB: run alone with --release -- --ignored --test-threads 1 linear_memory"]
fn ten_million_points_build_in_linear_memory() {
    // Per distribution: a street-like cloud (half ground, dense blobs) and a
    // uniform random one, whose many small components cost more per point.
    // Linear: the bytes per point at 10 M stay within 15 % of those at 1 M.
    let street = |n| data::synthetic(n, 2000, 99);
    let uniform = |n: usize| random_cloud(n, 100.0 * (n as f32 / 1e6).sqrt(), 7);
    for (name, make, bound) in
        [("street", &street as &dyn Fn(usize) -> Vec<[f32; 3]>, 145.0), ("uniform", &uniform, 340.0)]
    {
        let small = build_bytes_per_point(&make(1_000_000));
        let large = build_bytes_per_point(&make(10_000_000));
        eprintln!("{name}: {small:.1} bytes per point at 1 M, {large:.1} at 10 M (input: 12)");
        assert!(large <= bound, "{name}: {large:.1} bytes per point beyond the input, expected <= {bound}");
        assert!(large <= small * 1.15, "{name}: {small:.1} bytes per point at 1 M but {large:.1} at 10 M");
    }
}
