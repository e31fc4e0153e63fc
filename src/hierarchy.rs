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
//! ([`crate::cluster`]), but the levels share work, finest first:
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
//! * When the thresholds are the finest one times powers of two (the
//!   default is), the coarser grids are blocks of the finest grid's cells:
//!   the points are sorted once, each coarser level sorts cells, not
//!   points, and copies no point.
//! * A coarser level only unites finest components, so its labels are kept
//!   per finest component ([`crate::cluster`]'s `Levels`), and the tree
//!   groups points by finest component once, while the coarser levels scan.
//!
//! The coarser levels then run side by side on the thread pool, and large
//! grids split their scan over the threads too. On 000001 this cut the
//! single-thread cost from ~316 to ~180 million instructions per build
//! (seeding alone: ~263). [`assemble`] then builds the tree in
//! O(n * levels) with counting sorts; no comparison sort.
//!
//! Measured on the project's 2-core machine, shared with other builds (see
//! `benches/hierarchy.rs` and `benches/python/bench_hierarchy.py`; the
//! figures are in the README):
//!
//! * raw scan 000001 (120,268 points), eps 2, 1, 0.5, 0.25: tens of
//!   milliseconds with the grid, where scikit-learn's DBSCAN takes ~18 s and
//!   Open3D ~14 s;
//! * foreground of 000021 (3,903 points): ~1 ms, over 100x faster than both.
//!
//! Memory is linear in N: about 73 bytes per point at peak beyond the input
//! (a 10-million-point cloud peaks at ~810 MiB resident, 114 MiB of it the
//! cloud itself; `ten_million_points_build_in_linear_memory` in
//! `tests/rust/hierarchy.rs` measures it; ~1.05 GiB while every coarser
//! level copied the points into its block order). The finest grid's sorted
//! points and per-cell arrays live until the coarser levels are done, where
//! independent levels peaked at ~60 bytes per point (~730 MiB).

use crate::cluster::{check_points, hierarchy_levels, ClusterMethod, Levels};
use crate::error::{Error, Result};
use crate::tree::{Node, NodeId, Tree};

/// The paper's thresholds, in metres.
pub const DEFAULT_EPS: [f32; 4] = [2.0, 1.0, 0.5, 0.25];

/// Configures and builds a [`Hierarchy`].
#[derive(Debug, Clone)]
pub struct HierarchyBuilder {
    eps: Vec<f32>,
    method: ClusterMethod,
}

impl Default for HierarchyBuilder {
    fn default() -> Self {
        HierarchyBuilder { eps: DEFAULT_EPS.to_vec(), method: ClusterMethod::default() }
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

    /// Builds the hierarchy of `xyz`. Fails when the thresholds are not
    /// positive, finite and strictly descending, or a coordinate is NaN or
    /// infinite; an empty cloud gives an empty tree.
    pub fn build(&self, xyz: &[[f32; 3]]) -> Result<Hierarchy> {
        validate_eps(&self.eps)?;
        check_points(xyz, "points")?;
        let levels = hierarchy_levels(xyz, &self.eps, self.method);
        // A smaller radius only removes edges, so the levels nest and the
        // refinement check of `assemble` is not needed.
        let tree = assemble_levels(levels)?;
        Ok(Hierarchy { tree, eps: self.eps.clone() })
    }
}

/// Checks that `eps` is non-empty, finite, positive and strictly descending.
pub fn validate_eps(eps: &[f32]) -> Result<()> {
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
}

impl Hierarchy {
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
}

/// Builds the tree from per-level component labels, `levels[k][i]` being
/// point `i`'s component at level `k` (any `u32` below `n`); each level must
/// refine the previous one.
///
/// The order lists the finest components in lexicographic order of their
/// labels at all levels (coarsest first), each component's points in index
/// order, so it is a deterministic function of the partitions. It costs
/// O(n * levels): one counting sort of the points by finest label, then
/// stable counting sorts of the finest components by each coarser label.
pub fn assemble(n: usize, levels: &[Vec<u32>]) -> Result<Tree> {
    for (k, l) in levels.iter().enumerate() {
        if l.len() != n {
            return Err(Error::invalid("levels", format!("level {k} has {} labels for {n} points", l.len())));
        }
        if let Some(&bad) = l.iter().find(|&&v| v as usize >= n) {
            return Err(Error::invalid("levels", format!("level {k} has label {bad}, expected labels below {n}")));
        }
    }
    if levels.is_empty() {
        return if n == 0 {
            Tree::from_parts(Vec::new(), Vec::new())
        } else {
            Err(Error::invalid("levels", "expected at least one level for a non-empty cloud"))
        };
    }
    let groups = Groups::new(&levels[levels.len() - 1]);
    for k in 0..levels.len() - 1 {
        let l = &levels[k];
        if (0..n).any(|i| l[i] != l[groups.rep[levels[levels.len() - 1][i] as usize] as usize]) {
            return Err(Error::invalid("levels", format!("level {} does not refine level {k}", k + 1)));
        }
    }
    let coarse: Vec<Vec<u32>> = levels[..levels.len() - 1]
        .iter()
        .map(|l| groups.rep.iter().map(|&r| if r == u32::MAX { 0 } else { l[r as usize] }).collect())
        .collect();
    groups.into_tree(&coarse)
}

/// [`assemble`] for the builder's levels, nested by construction, without
/// the refinement check.
fn assemble_levels(levels: Levels) -> Result<Tree> {
    if levels.fine.is_empty() {
        return Tree::from_parts(Vec::new(), Vec::new());
    }
    levels.groups.into_tree(&levels.coarse)
}

/// The points grouped by finest label.
pub(crate) struct Groups {
    /// Points sorted by finest label (stable).
    points: Vec<u32>,
    /// `points[offset[g]..offset[g + 1]]` are group `g`'s points.
    offset: Vec<u32>,
    /// First point of each group (`u32::MAX` for an unused label).
    rep: Vec<u32>,
}

impl Groups {
    pub(crate) fn new(fine: &[u32]) -> Groups {
        let g = fine.iter().max().map_or(0, |&m| m as usize + 1);
        let mut offset = vec![0u32; g + 1];
        for &l in fine {
            offset[l as usize + 1] += 1;
        }
        for k in 1..=g {
            offset[k] += offset[k - 1];
        }
        let mut fill = offset.clone();
        let mut points = vec![0u32; fine.len()];
        let mut rep = vec![u32::MAX; g];
        for (i, &l) in fine.iter().enumerate() {
            let at = &mut fill[l as usize];
            points[*at as usize] = i as u32;
            if rep[l as usize] == u32::MAX {
                rep[l as usize] = i as u32;
            }
            *at += 1;
        }
        Groups { points, offset, rep }
    }

    /// The tree, given each group's label at every coarser level
    /// (`coarse[k][g]`, coarsest first).
    fn into_tree(self, coarse: &[Vec<u32>]) -> Result<Tree> {
        let n = self.points.len();
        let used: Vec<u32> = (0..self.rep.len() as u32).filter(|&g| self.rep[g as usize] != u32::MAX).collect();
        // LSD: stable counting sorts by the coarser levels, finest first, give
        // the lexicographic order (level 0 most significant).
        let mut seq = used;
        let mut tmp = vec![0u32; seq.len()];
        for l in coarse.iter().rev() {
            let key = |g: u32| l[g as usize] as usize;
            let range = seq.iter().map(|&g| key(g)).max().map_or(0, |m| m + 1);
            let mut count = vec![0u32; range + 1];
            for &g in &seq {
                count[key(g) + 1] += 1;
            }
            for k in 1..=range {
                count[k] += count[k - 1];
            }
            for &g in &seq {
                let at = &mut count[key(g)];
                tmp[*at as usize] = g;
                *at += 1;
            }
            std::mem::swap(&mut seq, &mut tmp);
        }

        let mut order = Vec::with_capacity(n);
        let mut start = Vec::with_capacity(seq.len() + 1);
        for &g in &seq {
            start.push(order.len() as u32);
            order.extend_from_slice(
                &self.points[self.offset[g as usize] as usize..self.offset[g as usize + 1] as usize],
            );
        }
        start.push(n as u32);

        let mut nodes: Vec<Node> = Vec::new();
        // (end, node) of the previous level's runs, in position order.
        let mut prev: Vec<(u32, u32)> = Vec::new();
        let mut cur: Vec<(u32, u32)> = Vec::new();
        for k in 0..=coarse.len() {
            cur.clear();
            let label = |s: usize| if k < coarse.len() { coarse[k][seq[s] as usize] } else { seq[s] };
            let mut p = 0usize;
            let mut s = 0usize;
            while s < seq.len() {
                let mut e = s + 1;
                while e < seq.len() && label(e) == label(s) {
                    e += 1;
                }
                let (rs, re) = (start[s], start[e]);
                if k == 0 {
                    cur.push((re, push(&mut nodes, rs, re, None, 0)));
                } else {
                    while prev[p].0 <= rs {
                        p += 1;
                    }
                    let (pe, pid) = prev[p];
                    let ps = nodes[pid as usize].start;
                    if ps == rs && pe == re {
                        nodes[pid as usize].last_level = k as u8;
                        cur.push((re, pid));
                    } else {
                        cur.push((re, push(&mut nodes, rs, re, Some(NodeId(pid)), k as u8)));
                    }
                }
                s = e;
            }
            std::mem::swap(&mut prev, &mut cur);
        }
        Tree::from_parts(order, nodes)
    }
}

fn push(nodes: &mut Vec<Node>, start: u32, end: u32, parent: Option<NodeId>, level: u8) -> u32 {
    nodes.push(Node { start, end, parent, first_level: level, last_level: level });
    (nodes.len() - 1) as u32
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
    fn empty_cloud_is_an_empty_tree() {
        let h = Hierarchy::build(&[]).unwrap();
        assert!(h.tree().is_empty());
    }
}
