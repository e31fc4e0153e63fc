//! The sum objective (Uzunbas et al. 2016): exact tree DP, optionally with
//! a cost per segment.
//!
//! Every cut's value is `sum_C (f(C) - cost)`. With cost 0 (the paper's sum)
//! more segments always mean more terms, so it over-segments. A cost makes
//! each segment pay its way: a split is taken only when its parts' scores
//! beat the node's by `cost` per extra segment. The exact mean (avg-exact)
//! is this search at the cost that equals the optimum mean (Dinkelbach), a
//! cost that moves with every sweep: on a sweep of walls and bushes scoring
//! near 0 it drops to a few hundredths, and then merging a person into a
//! hedge costs almost nothing. A fixed cost does not move.

use crate::error::{Error, Result};
use crate::segment::search::{check_len, collect_cut, Cut};
use crate::segment::tree::Tree;

/// Maximises the total score over all cuts: `S(C) = max(f(C), sum_i S(C_i))`,
/// ties keep `C`. Per root; the value is the sum over roots. The paper notes
/// it over-segments (more segments, more terms).
pub fn search_sum(tree: &Tree, scores: &[f32]) -> Result<Cut> {
    search_sum_cost(tree, scores, 0.0)
}

/// Maximises `sum_C (f(C) - cost)` over all cuts (the same DP on shifted
/// scores; ties keep the coarser node). The value is that sum. Fails on a
/// cost that is not finite or outside `[0, 1]` (scores lie in `[0, 1]`, so
/// a larger cost only ever merges).
pub fn search_sum_cost(tree: &Tree, scores: &[f32], cost: f32) -> Result<Cut> {
    check_cost(cost)?;
    check_len(tree, scores)?;
    let (value, split) = sum_dp(tree, |i| scores[i] as f64 - cost as f64);
    Ok(Cut { nodes: collect_cut(tree, &split), value })
}

/// A segment cost must be finite and in `[0, 1]`.
pub(crate) fn check_cost(cost: f32) -> Result<()> {
    if cost.is_finite() && (0.0..=1.0).contains(&cost) {
        Ok(())
    } else {
        Err(Error::invalid("segment_cost", format!("expected a value in [0, 1], got {cost}")))
    }
}

/// The DP for node weights `w(i)`: the best total and the split flags.
pub(crate) fn sum_dp(tree: &Tree, w: impl Fn(usize) -> f64) -> (f64, Vec<bool>) {
    let n = tree.len();
    let mut best = vec![0f64; n];
    let mut split = vec![false; n];
    for c in tree.ids().rev() {
        let i = c.index();
        let kids = tree.children(c);
        let fine: f64 = kids.iter().map(|k| best[k.index()]).sum();
        let coarse = w(i);
        if !kids.is_empty() && fine > coarse {
            (best[i], split[i]) = (fine, true);
        } else {
            best[i] = coarse;
        }
    }
    (tree.roots().iter().map(|r| best[r.index()]).sum(), split)
}
