//! Tree searches: min (worst case), avg (greedy), avg-exact and sum.
//!
//! Each search picks a vertex cut of the forest (a set of nodes, none an
//! ancestor of another, covering every point once) from per-node scores
//! `f(C)`. How a forest with several roots combines:
//!
//! - **min**: each root's subtree is solved on its own (Algorithm 1, pruning
//!   per root); the frame's value is the minimum of the roots' optima, which
//!   is the optimum of the frame since the roots' choices are independent.
//! - **sum**: likewise per root; the value is the sum over roots.
//! - **avg** (greedy): per root, as in the authors' code; the value is the
//!   mean over all chosen segments of the frame.
//! - **avg-exact**: the exact maximiser of the mean over all chosen segments
//!   of the whole frame (the roots are not independent for a mean).
//!
//! Ties always keep the coarse node.

use std::fmt;
use std::str::FromStr;

use crate::error::{Error, Result};
use crate::segment::tree::{NodeId, Tree};

mod avg;
mod avg_exact;
mod min;
mod sum;

pub use avg::search_avg;
pub use avg_exact::search_avg_exact;
pub use min::{search_min, search_min_lazy, search_min_unpruned, MinStats};
pub(crate) use sum::check_cost;
pub use sum::{search_sum, search_sum_cost};

/// Which segmentation objective to optimise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Objective {
    /// Maximise the minimum score (exact, Algorithm 1 with early exit).
    Min,
    /// The paper's greedy for the mean score.
    Avg,
    /// The exact maximiser of the mean score (Dinkelbach over the sum DP).
    AvgExact,
    /// Maximise the total score, less a cost per segment
    /// ([`crate::SegmentOptions::segment_cost`]; exact DP).
    Sum,
}

impl Objective {
    /// All objectives, in the order their names are listed in errors.
    pub const ALL: [Objective; 4] = [Objective::Min, Objective::Avg, Objective::AvgExact, Objective::Sum];

    /// The name used by the Python API and in errors.
    pub fn name(self) -> &'static str {
        match self {
            Objective::Min => "min",
            Objective::Avg => "avg",
            Objective::AvgExact => "avg-exact",
            Objective::Sum => "sum",
        }
    }
}

impl fmt::Display for Objective {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Objective {
    type Err = Error;

    fn from_str(s: &str) -> Result<Objective> {
        Objective::ALL.into_iter().find(|o| o.name() == s).ok_or_else(|| {
            let names: Vec<String> = Objective::ALL.iter().map(|o| format!("'{o}'")).collect();
            Error::invalid("objective", format!("expected one of {}, got '{s}'", names.join(", ")))
        })
    }
}

/// A chosen vertex cut and its objective value.
#[derive(Debug, Clone, PartialEq)]
pub struct Cut {
    /// The chosen nodes, in depth-first order of the forest (so their point
    /// ranges come in [`Tree::order`] order).
    pub nodes: Vec<NodeId>,
    /// The objective's value on this cut (`-inf`/0/NaN-free: an empty tree
    /// has value 0).
    pub value: f64,
}

/// Runs `objective` on `tree` with every node's score known (`scores[id]`).
pub fn search(tree: &Tree, scores: &[f32], objective: Objective) -> Result<Cut> {
    search_with_cost(tree, scores, objective, 0.0)
}

/// [`search`] with a cost per segment for the sum objective
/// ([`search_sum_cost`]); the other objectives ignore it. Fails on a cost
/// outside `[0, 1]`, whatever the objective.
pub fn search_with_cost(tree: &Tree, scores: &[f32], objective: Objective, segment_cost: f32) -> Result<Cut> {
    check_cost(segment_cost)?;
    check_len(tree, scores)?;
    Ok(match objective {
        Objective::Min => search_min(tree, scores)?.0,
        Objective::Avg => search_avg(tree, scores)?,
        Objective::AvgExact => search_avg_exact(tree, scores)?,
        Objective::Sum => search_sum_cost(tree, scores, segment_cost)?,
    })
}

/// The mean score of `nodes` (0 for none).
pub fn mean_score(nodes: &[NodeId], scores: &[f32]) -> f64 {
    if nodes.is_empty() {
        return 0.0;
    }
    nodes.iter().map(|n| scores[n.index()] as f64).sum::<f64>() / nodes.len() as f64
}

pub(crate) fn check_len(tree: &Tree, scores: &[f32]) -> Result<()> {
    if scores.len() != tree.len() {
        return Err(Error::invalid(
            "scores",
            format!("expected {} scores (one per node), got {}", tree.len(), scores.len()),
        ));
    }
    if let Some(i) = scores.iter().position(|s| s.is_nan()) {
        return Err(Error::invalid("scores", format!("score of node {i} is NaN")));
    }
    Ok(())
}

/// The cut where a node is kept when `split[id]` is false, walking down from
/// the roots; `split` must be false on every leaf.
pub(crate) fn collect_cut(tree: &Tree, split: &[bool]) -> Vec<NodeId> {
    let mut out = Vec::new();
    let mut stack: Vec<NodeId> = tree.roots().iter().rev().copied().collect();
    while let Some(c) = stack.pop() {
        if split[c.index()] {
            stack.extend(tree.children(c).iter().rev().copied());
        } else {
            out.push(c);
        }
    }
    out
}
