//! The top-down Euclidean-clustering hierarchy over a descending eps list.
//!
//! Components at `eps[k+1]` refine those at `eps[k]` (a smaller radius can
//! only cut edges), so the levels nest and form a forest. It is stored as a
//! [`Tree`]: points sorted by their component at every level, so each
//! component is one contiguous range of the order.

use crate::cluster::euclidean_clusters;
use crate::error::{Error, Result};
use crate::tree::{Node, NodeId, Tree};

/// The paper's thresholds, in metres.
pub const DEFAULT_EPS: [f32; 4] = [2.0, 1.0, 0.5, 0.25];

/// Configures and builds a [`Hierarchy`].
#[derive(Debug, Clone)]
pub struct HierarchyBuilder {
    eps: Vec<f32>,
}

impl Default for HierarchyBuilder {
    fn default() -> Self {
        HierarchyBuilder { eps: DEFAULT_EPS.to_vec() }
    }
}

impl HierarchyBuilder {
    /// A builder with [`DEFAULT_EPS`].
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets the thresholds; checked by [`HierarchyBuilder::build`].
    pub fn eps(mut self, eps: &[f32]) -> Self {
        self.eps = eps.to_vec();
        self
    }

    /// Builds the hierarchy of `xyz`.
    pub fn build(&self, xyz: &[[f32; 3]]) -> Result<Hierarchy> {
        validate_eps(&self.eps)?;
        if let Some(k) = xyz.iter().position(|p| p.iter().any(|v| !v.is_finite())) {
            return Err(Error::NonFinite {
                what: "points".into(),
                index: k,
                value: *xyz[k].iter().find(|v| !v.is_finite()).unwrap_or(&f32::NAN),
            });
        }
        let levels: Vec<Vec<u32>> = crate::parallel::map(&self.eps, |&e| euclidean_clusters(xyz, e));
        let tree = assemble(xyz.len(), &levels)?;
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
                format!("expected strictly descending thresholds, got eps[{}] = {} then eps[{k}] = {e}", k - 1, eps[k - 1]),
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
/// point `i`'s component at level `k`; each level must refine the previous.
pub fn assemble(n: usize, levels: &[Vec<u32>]) -> Result<Tree> {
    let mut order: Vec<u32> = (0..n as u32).collect();
    // Sorting by the finest labels under the coarser ones makes every
    // component at every level one contiguous run; stable for determinism.
    order.sort_by(|&a, &b| levels.iter().map(|l| l[a as usize]).cmp(levels.iter().map(|l| l[b as usize])));
    let mut nodes: Vec<Node> = Vec::new();
    // (start, end, node) of the runs at the previous level, by start.
    let mut prev: Vec<(u32, u32, u32)> = Vec::new();
    for (k, labels) in levels.iter().enumerate() {
        let mut runs = Vec::new();
        let mut start = 0usize;
        for pos in 1..=n {
            if pos == n || labels[order[pos] as usize] != labels[order[start] as usize] {
                runs.push((start as u32, pos as u32));
                start = pos;
            }
        }
        let mut cur = Vec::with_capacity(runs.len());
        let mut p = 0usize;
        for (s, e) in runs {
            if k == 0 {
                cur.push((s, e, push(&mut nodes, s, e, None, 0)));
                continue;
            }
            while prev[p].1 <= s {
                p += 1;
            }
            let (ps, pe, pid) = prev[p];
            if e > pe {
                return Err(Error::invalid("levels", format!("level {k} does not refine level {}", k - 1)));
            }
            if ps == s && pe == e {
                nodes[pid as usize].last_level = k as u8;
                cur.push((s, e, pid));
            } else {
                cur.push((s, e, push(&mut nodes, s, e, Some(NodeId(pid)), k as u8)));
            }
        }
        prev = cur;
    }
    Tree::from_parts(order, nodes)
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
