//! The result of a search: labels, segments, scores and statistics.

use crate::segment::search::{Cut, Objective};
use crate::segment::tree::{NodeId, Tree};

/// Counters and timings of one segmentation.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SearchStats {
    /// Nodes in the hierarchy.
    pub nodes: usize,
    /// Nodes the search could choose from: those with `min_points` or more
    /// points, and the small nodes whose parent has that many (a small node
    /// is never split further).
    pub nodes_searched: usize,
    /// Distinct nodes scored (by the model or the small-segment rule).
    pub nodes_scored: usize,
    /// Searchable nodes never scored: skipped by the min search's early exit.
    pub nodes_pruned: usize,
    /// Scored nodes that got the fixed small-segment score instead of the model.
    pub nodes_small: usize,
    /// Scored nodes that the size gates
    /// ([`crate::SegmentOptions::max_extent`], `max_height`) gave score 0
    /// instead of the model.
    pub nodes_gated: usize,
    /// Scored nodes that took the score of an ancestor the scorer saw
    /// ([`crate::SegmentOptions::share_ratio`]).
    pub nodes_shared: usize,
    /// Calls to the scorer.
    pub scorer_calls: usize,
    /// Items the scorer was given (segments times votes).
    pub scorer_items: usize,
    /// Seconds building the hierarchy (0 when it was given).
    pub hierarchy_s: f64,
    /// Seconds preprocessing segments.
    pub preprocess_s: f64,
    /// Seconds in the scorer.
    pub scoring_s: f64,
    /// Seconds in the search itself (scoring and preprocessing excluded).
    pub search_s: f64,
    /// Seconds in total.
    pub total_s: f64,
}

/// A segmentation of a point cloud: every point in exactly one segment.
#[derive(Debug, Clone, PartialEq)]
pub struct Segmentation {
    /// Per point, the index of its segment in [`Segmentation::nodes`].
    pub labels: Vec<u32>,
    /// The chosen hierarchy nodes, one per segment.
    pub nodes: Vec<NodeId>,
    /// Point indices of all segments back to back; segment `k` is
    /// `indices[offsets[k]..offsets[k + 1]]`.
    pub indices: Vec<u32>,
    /// `len() + 1` offsets into [`Segmentation::indices`].
    pub offsets: Vec<u32>,
    /// Each segment's objectness score.
    pub scores: Vec<f32>,
    /// The objective that was optimised.
    pub objective: Objective,
    /// Its value on this segmentation (0 for an empty cloud).
    pub objective_value: f64,
    /// For avg and avg-exact when both were computed: the exact optimum of
    /// the mean objective.
    pub exact_value: Option<f64>,
    /// For avg and avg-exact when both were computed: whether the greedy
    /// reached the exact optimum (within 1e-9).
    pub greedy_optimal: Option<bool>,
    /// Counters and timings.
    pub stats: SearchStats,
}

impl Segmentation {
    /// A segmentation from a cut of `tree`; `scores` is indexed by node id.
    pub fn from_cut(tree: &Tree, cut: &Cut, scores: &[f32], objective: Objective) -> Segmentation {
        let mut labels = vec![u32::MAX; tree.num_points()];
        let mut indices = Vec::with_capacity(tree.num_points());
        let mut offsets = Vec::with_capacity(cut.nodes.len() + 1);
        offsets.push(0);
        for (k, &c) in cut.nodes.iter().enumerate() {
            for &p in tree.points(c) {
                labels[p as usize] = k as u32;
            }
            indices.extend_from_slice(tree.points(c));
            offsets.push(indices.len() as u32);
        }
        Segmentation {
            labels,
            nodes: cut.nodes.clone(),
            indices,
            offsets,
            scores: cut.nodes.iter().map(|c| scores[c.index()]).collect(),
            objective,
            objective_value: cut.value,
            exact_value: None,
            greedy_optimal: None,
            stats: SearchStats { nodes: tree.len(), ..SearchStats::default() },
        }
    }

    /// Number of segments.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when there is no segment (an empty cloud).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The point indices of segment `k`.
    pub fn segment(&self, k: usize) -> &[u32] {
        &self.indices[self.offsets[k] as usize..self.offsets[k + 1] as usize]
    }
}
