//! Euclidean clustering: connected components of the graph "distance <= eps".
//!
//! Boundary convention: two points are joined when their distance, computed
//! in f64 from the f32 coordinates, is at most `eps` (`<=`, as scikit-learn's
//! DBSCAN and Open3D do). Squared distances are compared, and the difference
//! of two f32 values is exact in f64, so points exactly eps apart on a grid
//! (multiples of 0.25, say) are joined, and no method disagrees with another
//! about them.
//!
//! Two methods compute the same partition (see [`ClusterMethod`]):
//!
//! * [`ClusterMethod::Grid`], the default: a voxel grid with cell side
//!   `eps / sqrt(3)`, so all points of one cell are connected and the union
//!   find runs over cells, not points. Neighbouring cells (up to two cells
//!   away per axis) are joined on the first point pair found within eps,
//!   after a bounding-box test, and a pair already in one set is never
//!   tested. Points are sorted by cell with a radix sort on a packed cell
//!   key; no hash map. A cloud too spread out for the key (one point
//!   far out is enough) is first cut at gaps wider than eps along an axis,
//!   each part on its own grid (`split.rs`).
//! * [`ClusterMethod::ParryBvh`]: one parry3d BVH over the points, queried
//!   once per point with its eps box, exact distance test, union-find over
//!   points. O(N k) with k the neighbours within eps; kept as the
//!   independent reference and for comparison in the benchmarks.
//!
//! Both return canonical labels (components numbered `0..k` in the order of
//! their first point), so results compare with `==` and never depend on the
//! thread count.

mod bvh;
mod grid;
mod split;
mod union_find;

pub use union_find::UnionFind;

use crate::error::{Error, Result};

/// How connectivity is computed; every method yields the same labels.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ClusterMethod {
    /// Voxel grid of side `eps / sqrt(3)` with union-find over cells: the
    /// fastest (see `benches/hierarchy.rs`), and the default.
    #[default]
    Grid,
    /// parry3d's BVH, one neighbourhood query per point: the reference.
    ParryBvh,
}

/// Component label per point at threshold `eps`, with the default method.
///
/// Labels are numbered `0..k` in order of each component's first point, so
/// the labelling is canonical and deterministic. Fails when `eps` is not
/// positive and finite, or a coordinate is NaN or infinite.
pub fn euclidean_clusters(xyz: &[[f32; 3]], eps: f32) -> Result<Vec<u32>> {
    euclidean_clusters_with(xyz, eps, ClusterMethod::default())
}

/// [`euclidean_clusters`] with an explicit [`ClusterMethod`].
pub fn euclidean_clusters_with(xyz: &[[f32; 3]], eps: f32, method: ClusterMethod) -> Result<Vec<u32>> {
    check_eps(eps, "eps")?;
    check_points(xyz, "points")?;
    Ok(clusters_unchecked(xyz, eps, method))
}

/// The partition, for validated input (positive finite eps, finite points).
pub(crate) fn clusters_unchecked(xyz: &[[f32; 3]], eps: f32, method: ClusterMethod) -> Vec<u32> {
    clusters_seeded(xyz, eps, method, None)
}

/// [`clusters_unchecked`], optionally told a partition that the result
/// must coarsen: `seed[i]` (below `xyz.len()`) labels point `i`'s component
/// at a smaller threshold. Points connected at a smaller radius are
/// connected at `eps` too, so the grid unites their cells up front and
/// skips every cell pair already in one set; the result is the same
/// partition as without the seed. The BVH ignores it.
pub(crate) fn clusters_seeded(xyz: &[[f32; 3]], eps: f32, method: ClusterMethod, seed: Option<&[u32]>) -> Vec<u32> {
    match method {
        // Clouds so spread out that the packed cell key would overflow
        // (kilometres at sub-millimetre eps, or one point very far out)
        // are cut at gaps wider than eps first (see `split`).
        ClusterMethod::Grid => {
            grid::grid_clusters(xyz, eps, seed).unwrap_or_else(|| split::split_clusters(xyz, eps, seed))
        }
        ClusterMethod::ParryBvh => bvh::bvh_clusters(xyz, eps),
    }
}

/// The components of every level of a hierarchy: canonical point labels
/// at the finest level, and for each coarser level (coarsest first, as in
/// `eps`) the canonical label of every finest component, indexed by its
/// label. Coarser levels are unions of finest components, so this is all
/// of them, without a label per point and level.
pub(crate) struct Levels {
    pub fine: Vec<u32>,
    pub coarse: Vec<Vec<u32>>,
    /// The points grouped by `fine`, for the tree.
    pub groups: crate::segment::tree::Groups,
}

impl Levels {
    /// From point labels per level (finest last, each refining the one
    /// before; `fine` canonical): each finest component's label at its
    /// first point.
    fn from_points(mut levels: Vec<Vec<u32>>) -> Levels {
        let fine = levels.pop().expect("validated: non-empty");
        let comps = fine.iter().max().map_or(0, |&l| l as usize + 1);
        let mut first = vec![u32::MAX; comps];
        for (i, &l) in fine.iter().enumerate() {
            if first[l as usize] == u32::MAX {
                first[l as usize] = i as u32;
            }
        }
        let coarse = levels.iter().map(|l| first.iter().map(|&i| l[i as usize]).collect()).collect();
        let groups = crate::segment::tree::Groups::new(&fine);
        Levels { fine, coarse, groups }
    }
}

/// The components of every level of a hierarchy over `eps` (validated
/// strictly descending; finite points).
pub(crate) fn hierarchy_levels(xyz: &[[f32; 3]], eps: &[f32], method: ClusterMethod) -> Levels {
    if method == ClusterMethod::Grid {
        if let Some(levels) = grid::grid_levels(xyz, eps) {
            return levels;
        }
    }
    // Level by level: the finest first, then every coarser one side by
    // side, seeded with it.
    let (finest, coarser) = eps.split_last().expect("validated: non-empty");
    let fine = clusters_unchecked(xyz, *finest, method);
    let mut levels: Vec<Vec<u32>> = crate::parallel::map(coarser, |&e| clusters_seeded(xyz, e, method, Some(&fine)));
    levels.push(fine);
    Levels::from_points(levels)
}

pub(crate) fn check_eps(eps: f32, argument: &str) -> Result<()> {
    if eps.is_finite() && eps > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(argument, format!("expected a positive finite threshold, got {eps}")))
    }
}

pub(crate) fn check_points(xyz: &[[f32; 3]], what: &str) -> Result<()> {
    // A value is NaN or infinite when its exponent bits are all set. Blocks
    // are screened with an OR over a whole block, which vectorises; only a
    // block with a bad value is searched.
    const EXP: u32 = 0x7f80_0000;
    let first_bad = xyz.chunks(256).enumerate().find_map(|(b, chunk)| {
        let any = chunk.iter().fold(false, |acc, p| acc | p.iter().fold(false, |a, v| a | (v.to_bits() & EXP == EXP)));
        any.then(|| b * 256 + chunk.iter().position(|p| p.iter().any(|v| !v.is_finite())).expect("screened"))
    });
    match first_bad {
        None => Ok(()),
        Some(k) => Err(Error::NonFinite {
            what: what.into(),
            index: k,
            value: *xyz[k].iter().find(|v| !v.is_finite()).unwrap_or(&f32::NAN),
        }),
    }
}

/// Squared distance in f64 (exact for the differences of f32 values).
#[inline]
pub(crate) fn dist2(a: &[f32; 3], b: &[f32; 3]) -> f64 {
    let dx = a[0] as f64 - b[0] as f64;
    let dy = a[1] as f64 - b[1] as f64;
    let dz = a[2] as f64 - b[2] as f64;
    dx * dx + dy * dy + dz * dz
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::brute_force_clusters;

    const METHODS: [ClusterMethod; 2] = [ClusterMethod::Grid, ClusterMethod::ParryBvh];

    #[test]
    fn boundary_is_inclusive() {
        let pts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.5, 0.0, 0.0]];
        for m in METHODS {
            assert_eq!(euclidean_clusters_with(&pts, 1.0, m).unwrap(), vec![0, 0, 1], "{m:?}");
            assert_eq!(euclidean_clusters_with(&pts, 1.5, m).unwrap(), vec![0, 0, 0], "{m:?}");
        }
        assert_eq!(brute_force_clusters(&pts, 1.0), vec![0, 0, 1]);
    }

    #[test]
    fn methods_match_brute_force() {
        let mut rng = crate::Rng::new(3);
        let pts: Vec<[f32; 3]> =
            (0..400).map(|_| [rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0), rng.uniform(-1.0, 1.0)]).collect();
        for eps in [0.1, 0.3, 0.7, 2.0] {
            let want = brute_force_clusters(&pts, eps);
            for m in METHODS {
                assert_eq!(euclidean_clusters_with(&pts, eps, m).unwrap(), want, "eps {eps} {m:?}");
            }
        }
    }

    #[test]
    fn far_points_match_brute_force() {
        // Far outliers overflow the grid's key: the cloud is cut at gaps and
        // each part clustered apart. Parts far out along each axis, a far
        // pair within eps of each other, and a far point exactly eps from a
        // near one along a cut axis.
        let mut rng = crate::Rng::new(5);
        let mut pts: Vec<[f32; 3]> =
            (0..300).map(|_| [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0), rng.uniform(-0.5, 0.5)]).collect();
        pts.extend([[1e9, 0.0, 0.0], [1e9, 0.2, 0.0], [0.0, -3e8, 1.0], [0.0, 0.0, 7e8], [-2e9, 5e8, -1e9]]);
        pts.extend([[1e9 + 128.0, 0.0, 0.0], [1e9 + 256.0, 0.0, 0.0], [3.0, 1e9, 0.0], [3.25, 1e9, 0.0]]);
        for eps in [0.1, 0.25, 1.0] {
            let want = brute_force_clusters(&pts, eps);
            for m in METHODS {
                assert_eq!(euclidean_clusters_with(&pts, eps, m).unwrap(), want, "eps {eps} {m:?}");
            }
            assert!(grid::grid_clusters(&pts, eps, None).is_none(), "the grid must overflow for this test");
        }
        // A part cut along one axis whose grid still overflows along
        // another is cut again: a chain along x, one point far out in y and
        // one far out in z.
        let mut chain: Vec<[f32; 3]> = (0..200).map(|k| [k as f32 * 0.2, 0.0, 0.0]).collect();
        chain.extend([[1.0, 4e9, 0.0], [2.0, 0.0, 4e9]]);
        assert_eq!(euclidean_clusters(&chain, 0.25).unwrap(), brute_force_clusters(&chain, 0.25));
    }

    #[test]
    fn split_respects_a_seed() {
        let mut rng = crate::Rng::new(8);
        let mut pts: Vec<[f32; 3]> =
            (0..400).map(|_| [rng.uniform(-4.0, 4.0), rng.uniform(-4.0, 4.0), rng.uniform(-0.5, 0.5)]).collect();
        pts.push([5e8, 0.0, 0.0]);
        let fine = clusters_unchecked(&pts, 0.2, ClusterMethod::Grid);
        let coarse = clusters_seeded(&pts, 0.7, ClusterMethod::Grid, Some(&fine));
        assert_eq!(coarse, brute_force_clusters(&pts, 0.7));
    }

    #[test]
    fn rejects_bad_input() {
        for eps in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            assert!(euclidean_clusters(&[[0.0; 3]], eps).is_err(), "{eps}");
        }
        assert!(matches!(euclidean_clusters(&[[0.0, f32::NAN, 0.0]], 1.0), Err(Error::NonFinite { index: 0, .. })));
    }
}
