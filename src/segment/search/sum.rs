//! The sum objective (Uzunbas et al. 2016): exact tree DP.

use crate::error::Result;
use crate::segment::search::{check_len, collect_cut, Cut};
use crate::segment::tree::Tree;

/// Maximises the total score over all cuts: `S(C) = max(f(C), sum_i S(C_i))`,
/// ties keep `C`. Per root; the value is the sum over roots. The paper notes
/// it over-segments (more segments, more terms).
pub fn search_sum(tree: &Tree, scores: &[f32]) -> Result<Cut> {
    check_len(tree, scores)?;
    let (value, split) = sum_dp(tree, |i| scores[i] as f64);
    Ok(Cut { nodes: collect_cut(tree, &split), value })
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
