//! The exact maximiser of the average objective (beyond the paper).
//!
//! The mean has no optimal substructure, but a parametric version does:
//! for a given `lambda`, `max over cuts of sum_C (f(C) - lambda)` is the sum
//! DP with shifted scores, and it is positive exactly when some cut has a
//! mean above `lambda`. Dinkelbach's iteration sets `lambda` to the mean of
//! the last DP cut; `lambda` strictly increases over a finite set of cuts,
//! so it stops at the optimum, in a handful of O(nodes) passes in practice.

use crate::error::Result;
use crate::segment::search::sum::sum_dp;
use crate::segment::search::{check_len, collect_cut, mean_score, search_avg, Cut};
use crate::segment::tree::Tree;

/// Iteration cap: far above what convergence needs (superlinear), it only
/// guards against a float cycle.
const MAX_ITERS: usize = 100;

/// The cut with the largest mean score over the whole forest (the roots are
/// coupled through the common denominator). Among optimal cuts the DP's tie
/// rule keeps coarse nodes, but which optimal cut is returned is otherwise
/// unspecified.
pub fn search_avg_exact(tree: &Tree, scores: &[f32]) -> Result<Cut> {
    check_len(tree, scores)?;
    if tree.is_empty() {
        return Ok(Cut { nodes: Vec::new(), value: 0.0 });
    }
    // Starting from the greedy makes the answer never worse than it, even
    // where rounding ends the iteration early.
    let mut best = search_avg(tree, scores)?;
    for _ in 0..MAX_ITERS {
        let lambda = best.value;
        let (_, split) = sum_dp(tree, |i| scores[i] as f64 - lambda);
        let nodes = collect_cut(tree, &split);
        let value = mean_score(&nodes, scores);
        if value <= lambda + 1e-12 {
            break;
        }
        best = Cut { nodes, value };
    }
    Ok(best)
}
