//! The paper's greedy for the average objective.

use crate::error::Result;
use crate::segment::search::{check_len, collect_cut, mean_score, Cut};
use crate::segment::tree::Tree;

/// Bottom-up greedy: at `C`, the segments chosen under its children are
/// flattened and averaged, and `C` is split when `f(C)` is below that mean
/// (ties keep `C`), as in the authors' code. Per root; the value is the mean
/// over all chosen segments of the frame. Not optimal in general (paper
/// Fig. 4): see [`crate::segment::search::search_avg_exact`].
pub fn search_avg(tree: &Tree, scores: &[f32]) -> Result<Cut> {
    check_len(tree, scores)?;
    let n = tree.len();
    // Sum and count of the chosen segments under each node, so the flattened
    // mean costs O(children) instead of re-walking the subtree.
    let mut sum = vec![0f64; n];
    let mut count = vec![0u64; n];
    let mut split = vec![false; n];
    for c in tree.ids().rev() {
        let i = c.index();
        let fc = scores[i] as f64;
        let kids = tree.children(c);
        let (s, m) = kids.iter().fold((0f64, 0u64), |(s, m), k| (s + sum[k.index()], m + count[k.index()]));
        if !kids.is_empty() && fc < s / m as f64 {
            (sum[i], count[i], split[i]) = (s, m, true);
        } else {
            (sum[i], count[i]) = (fc, 1);
        }
    }
    let nodes = collect_cut(tree, &split);
    let value = mean_score(&nodes, scores);
    Ok(Cut { nodes, value })
}
