//! The top-down Euclidean-clustering hierarchy over a descending eps list.
//!
//! Components at `eps[k+1]` refine those at `eps[k]` (a smaller radius can
//! only cut edges), so the levels nest and form a forest. It is stored as a
//! [`Tree`]: points sorted by their component at every level, so each
//! component is one contiguous range of the order.
//!
//! ```
//! use ptseg_rs::{ClusterMethod, HierarchyBuilder};
//!
//! let xyz = [[0.0, 0.0, 0.0], [0.8, 0.0, 0.0], [10.0, 0.0, 0.0]];
//! let h = HierarchyBuilder::new().eps(&[2.0, 0.5]).method(ClusterMethod::Grid).build(&xyz)?;
//! assert_eq!(h.tree().roots().len(), 2); // {0, 1} and {2}
//! assert_eq!(h.tree().len(), 4); // {0, 1} splits at 0.5; {2} spans both levels
//! # Ok::<(), ptseg_rs::Error>(())
//! ```
//!
//! # How it is built, and what it costs
//!
//! Every level is a Euclidean clustering of the whole cloud
//! ([`crate::segment::cluster`]), but the levels share work, finest first:
//!
//! * Points connected at a smaller radius are connected at a larger one, so
//!   each coarser level starts its union-find with the finest level's
//!   components already united and skips every cell pair inside one of
//!   them. The other direction, refining each level only inside the
//!   previous level's components, would not save work on LiDAR scans: one
//!   ground component holds 70-99 % of a raw KITTI scan's points at every
//!   level (000001: 119,051 of 120,268 points at 2 m, 84,146 at 0.25 m),
//!   and the pairs it would skip, between components, are the ones the grid
//!   already rejects in O(1) by bounding box.
//! * When the thresholds are the finest one times integers (the
//!   default is), the coarser grids are blocks of the finest grid's cells:
//!   the points are sorted once, each coarser level sorts cells, not
//!   points, and copies no point.
//! * A coarser level only unites finest components, so its labels are kept
//!   per finest component ([`crate::segment::cluster`]'s `Levels`), and the tree
//!   groups points by finest component once, while the coarser levels scan.
//!
//! The coarser levels then run side by side on the thread pool, and large
//! grids split their scan over the threads too. [`Tree::from_partitions`]'s
//! machinery then builds the tree in O(n * levels) with counting sorts; no
//! comparison sort.
//!
//! Memory is linear in N: the finest grid's sorted points and per-cell
//! arrays live until the coarser levels are done, and nothing else grows
//! faster than the point count (`ten_million_points_build_in_linear_memory`
//! in `tests/rust/hierarchy.rs` asserts a bound per point for two point
//! distributions). Measured costs, memory per distribution and their
//! history are in `benches/README.md`.

use crate::defaults::{DEFAULT_EPS, DEFAULT_Z_SCALE};
use crate::error::{Error, Result};
use crate::segment::cluster::{check_points, hierarchy_levels, ClusterMethod, Levels};
use crate::segment::tree::Tree;

/// Configures and builds a [`Hierarchy`].
#[derive(Debug, Clone)]
pub struct HierarchyBuilder {
    eps: Vec<f32>,
    method: ClusterMethod,
    z_scale: f32,
}

impl Default for HierarchyBuilder {
    fn default() -> Self {
        HierarchyBuilder { eps: DEFAULT_EPS.to_vec(), method: ClusterMethod::default(), z_scale: DEFAULT_Z_SCALE }
    }
}

impl HierarchyBuilder {
    /// A builder with [`DEFAULT_EPS`] and the default [`ClusterMethod`].
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets the thresholds; checked by [`HierarchyBuilder::build`].
    pub fn eps(mut self, eps: &[f32]) -> Self {
        self.eps = eps.to_vec();
        self
    }

    /// Sets the connectivity method; every method gives the same tree.
    pub fn method(mut self, method: ClusterMethod) -> Self {
        self.method = method;
        self
    }

    /// Sets the factor on z of the connectivity (default 1): the levels
    /// are the Euclidean clusterings of `(x, y, z_scale * z)` (each scaled
    /// coordinate rounded to f32), that is the single-linkage dendrogram of
    /// `sqrt(dx² + dy² + (z_scale dz)²)` cut at each eps. Below 1, vertical
    /// gaps count less than horizontal ones. Only connectivity sees the
    /// scaled coordinates; the tree holds point indices. Checked by
    /// [`HierarchyBuilder::build`] (positive and finite).
    pub fn z_scale(mut self, z_scale: f32) -> Self {
        self.z_scale = z_scale;
        self
    }

    pub(crate) fn eps_of(&self) -> &[f32] {
        &self.eps
    }

    pub(crate) fn z_scale_of(&self) -> f32 {
        self.z_scale
    }

    /// Builds the hierarchy of `xyz`. Fails when the thresholds are not
    /// positive, finite and strictly descending, `z_scale` is not positive
    /// and finite, or a coordinate is NaN or infinite (also once scaled);
    /// an empty cloud gives an empty tree.
    pub fn build(&self, xyz: &[[f32; 3]]) -> Result<Hierarchy> {
        validate_eps(&self.eps)?;
        validate_z_scale(self.z_scale)?;
        check_points(xyz, "points")?;
        let scaled: Vec<[f32; 3]>;
        let xyz = if self.z_scale == 1.0 {
            xyz
        } else {
            let s = self.z_scale;
            scaled = xyz.iter().map(|p| [p[0], p[1], p[2] * s]).collect();
            check_points(&scaled, "points scaled by z_scale")?;
            &scaled
        };
        let levels = hierarchy_levels(xyz, &self.eps, self.method);
        crate::interrupt::check()?;
        // A smaller radius only removes edges, so the levels nest and the
        // refinement check of `Tree::from_partitions` is not needed.
        let tree = assemble_levels(levels)?;
        Ok(Hierarchy { tree, eps: self.eps.clone(), z_scale: self.z_scale })
    }
}

/// Checks that `z_scale` is positive and finite.
pub(crate) fn validate_z_scale(z_scale: f32) -> Result<()> {
    if z_scale.is_finite() && z_scale > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid("z_scale", format!("expected a positive finite factor, got {z_scale}")))
    }
}

/// Checks that `eps` is non-empty, finite, positive and strictly descending.
pub(crate) fn validate_eps(eps: &[f32]) -> Result<()> {
    if eps.is_empty() {
        return Err(Error::invalid("eps", "expected at least one threshold"));
    }
    if eps.len() > u8::MAX as usize {
        return Err(Error::invalid("eps", format!("expected at most {} thresholds, got {}", u8::MAX, eps.len())));
    }
    for (k, &e) in eps.iter().enumerate() {
        if !(e.is_finite() && e > 0.0) {
            return Err(Error::invalid("eps", format!("expected positive finite thresholds, got eps[{k}] = {e}")));
        }
        if k > 0 && e >= eps[k - 1] {
            return Err(Error::invalid(
                "eps",
                format!(
                    "expected strictly descending thresholds, got eps[{}] = {} then eps[{k}] = {e}",
                    k - 1,
                    eps[k - 1]
                ),
            ));
        }
    }
    Ok(())
}

/// A Euclidean-clustering hierarchy: the tree and the thresholds behind it.
#[derive(Debug, Clone, PartialEq)]
pub struct Hierarchy {
    tree: Tree,
    eps: Vec<f32>,
    z_scale: f32,
}

impl Hierarchy {
    pub(crate) fn from_tree(tree: Tree, eps: Vec<f32>, z_scale: f32) -> Hierarchy {
        Hierarchy { tree, eps, z_scale }
    }

    /// Builds with the default thresholds.
    pub fn build(xyz: &[[f32; 3]]) -> Result<Hierarchy> {
        HierarchyBuilder::new().build(xyz)
    }

    /// The segment tree.
    pub fn tree(&self) -> &Tree {
        &self.tree
    }

    /// The tree, moved out.
    pub fn into_tree(self) -> Tree {
        self.tree
    }

    /// The thresholds, one per level.
    pub fn eps(&self) -> &[f32] {
        &self.eps
    }

    /// The factor on z the connectivity used.
    pub fn z_scale(&self) -> f32 {
        self.z_scale
    }
}

/// The tree of the builder's levels, nested by construction: no
/// refinement check.
fn assemble_levels(levels: Levels) -> Result<Tree> {
    if levels.fine.is_empty() {
        return Tree::from_parts(Vec::new(), Vec::new());
    }
    levels.groups.into_tree(&levels.coarse)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merges_unchanged_nodes_and_nests() {
        // Two far groups; the left one splits at 0.5, the right never does.
        let pts = [[0.0, 0.0, 0.0], [0.8, 0.0, 0.0], [10.0, 0.0, 0.0], [10.1, 0.0, 0.0]];
        let h = HierarchyBuilder::new().eps(&[2.0, 0.5]).build(&pts).unwrap();
        let t = h.tree();
        assert_eq!(t.roots().len(), 2);
        assert_eq!(t.len(), 4);
        let right = t.roots().iter().find(|r| t.points(**r).contains(&2)).unwrap();
        assert_eq!((t.node(*right).first_level, t.node(*right).last_level), (0, 1));
        assert!(t.is_leaf(*right));
    }

    #[test]
    fn rejects_bad_eps() {
        for eps in [&[][..], &[1.0, 1.0], &[1.0, 2.0], &[-1.0], &[f32::NAN]] {
            assert!(HierarchyBuilder::new().eps(eps).build(&[[0.0; 3]]).is_err(), "{eps:?}");
        }
    }

    #[test]
    fn rejects_bad_z_scale() {
        for z in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            assert!(HierarchyBuilder::new().z_scale(z).build(&[[0.0; 3]]).is_err(), "{z}");
        }
        // A finite point that overflows once scaled.
        assert!(HierarchyBuilder::new().z_scale(10.0).build(&[[0.0, 0.0, 3e38]]).is_err());
    }

    #[test]
    fn z_scale_joins_vertical_gaps() {
        // 0.8 m apart vertically: split at 0.5 m unscaled, joined at z_scale 0.5.
        let pts = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.8], [0.8, 0.0, 0.0]];
        let plain = HierarchyBuilder::new().eps(&[0.5]).build(&pts).unwrap();
        assert_eq!(plain.tree().roots().len(), 3);
        let h = HierarchyBuilder::new().eps(&[0.5]).z_scale(0.5).build(&pts).unwrap();
        assert_eq!(h.tree().roots().len(), 2);
        assert_eq!(h.z_scale(), 0.5);
    }

    #[test]
    fn empty_cloud_is_an_empty_tree() {
        let h = Hierarchy::build(&[]).unwrap();
        assert!(h.tree().is_empty());
    }
}
