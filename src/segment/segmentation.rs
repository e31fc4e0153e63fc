//! The result of a search: labels, segments, scores and statistics.

use crate::segment::search::{Cut, Objective};
use crate::segment::tree::{NodeId, Tree};

/// The entry of [`Segmentation::labels`] for a noise point: one whose
/// segment had fewer than [`crate::SegmentOptions::min_segment_points`].
pub const NOISE_POINT: u32 = u32::MAX;

/// Label of noise points where labels are signed (Python, `segment_scan`,
/// the files the command line writes): -4, beside the ground (-1), cropped
/// (-2) and invalid (-3) labels of a sweep.
pub const NOISE_LABEL: i64 = -4;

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
    /// Seconds in the search itself (scoring and preprocessing excluded),
    /// with what follows the cut: fragment absorption and noise labelling.
    pub search_s: f64,
    /// Seconds in total.
    pub total_s: f64,
    /// Segments of the search's cut smaller than `min_segment_points`,
    /// labelled noise (0 when the option is off).
    pub noise_segments: usize,
    /// Their points.
    pub noise_points: usize,
    /// Segments under `min_points` points that joined a larger segment
    /// within [`crate::SegmentOptions::fragment_radius`] (0 when the option
    /// is off).
    pub fragments_absorbed: usize,
    /// Their points.
    pub fragment_points: usize,
}

/// A segmentation of a point cloud: every point in exactly one segment, or,
/// with [`crate::SegmentOptions::min_segment_points`], noise.
#[derive(Debug, Clone, PartialEq)]
pub struct Segmentation {
    /// Per point, the index of its segment in [`Segmentation::nodes`], or
    /// [`NOISE_POINT`] for a point of a segment dropped as noise.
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
    /// Its value on the search's cut (0 for an empty cloud); segments
    /// dropped as noise count in it, as the search chose them.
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

    /// Labels every segment with fewer than `min_points` points noise
    /// ([`NOISE_POINT`], DBSCAN's convention for points in no cluster) and
    /// numbers the others `0..` in their order; counts them in `stats`.
    /// `min_points` 0 or 1 changes nothing.
    pub fn drop_small(&mut self, min_points: usize) {
        if min_points <= 1 {
            return;
        }
        let into: Vec<Option<usize>> = (0..self.len())
            .map(|k| {
                let n = self.segment(k).len();
                if n < min_points {
                    self.stats.noise_segments += 1;
                    self.stats.noise_points += n;
                }
                (n >= min_points).then_some(k)
            })
            .collect();
        self.regroup(&into);
    }

    /// Rebuilds the segments from `into`, one entry per segment: segment
    /// `k` stays when `into[k] == Some(k)` (numbered `0..` in order),
    /// joins surviving segment `t` when `into[k] == Some(t)` (its points
    /// after `t`'s own, in segment order), and becomes noise when `None`.
    fn regroup(&mut self, into: &[Option<usize>]) {
        let mut joins: Vec<Vec<usize>> = vec![Vec::new(); self.len()];
        for (k, t) in into.iter().enumerate() {
            match *t {
                Some(t) if t != k => joins[t].push(k),
                _ => {}
            }
        }
        let mut new_label = vec![NOISE_POINT; self.len()];
        let (mut nodes, mut scores, mut indices, mut offsets) = (Vec::new(), Vec::new(), Vec::new(), vec![0u32]);
        for k in (0..self.len()).filter(|&k| into[k] == Some(k)) {
            let label = nodes.len() as u32;
            nodes.push(self.nodes[k]);
            scores.push(self.scores[k]);
            for &j in std::iter::once(&k).chain(&joins[k]) {
                new_label[j] = label;
                indices.extend_from_slice(self.segment(j));
            }
            offsets.push(indices.len() as u32);
        }
        for l in &mut self.labels {
            if *l != NOISE_POINT {
                *l = new_label[*l as usize];
            }
        }
        (self.nodes, self.scores, self.indices, self.offsets) = (nodes, scores, indices, offsets);
    }

    /// Joins every segment of fewer than `min_points` points (a fragment:
    /// the search never showed it to the scorer) to the segment of the
    /// nearest point, within `radius` (m, 3-D, on `xyz`), that belongs to a
    /// segment of `min_points` points or more; a fragment with no such
    /// point in reach stays. Fragments move whole and never join each other.
    /// The joined segment keeps its node and score (it is no longer exactly
    /// a node of the tree: its points are the node's and the fragments').
    /// Segments keep their order; counts in `stats`. `radius` 0 or
    /// `min_points` 0 or 1 changes nothing.
    ///
    /// Why: the objective counts a fragment as a segment of its own only
    /// through its parent's split; where an object's node is split from the
    /// structure beside it at a level that also cuts off a few of the
    /// object's own points (a mirror, a wheel's edge), those points end up
    /// alone, and the object is over-segmented by a handful of points.
    pub fn absorb_fragments(&mut self, xyz: &[[f32; 3]], min_points: usize, radius: f32) {
        if radius <= 0.0 || min_points <= 1 || xyz.len() != self.labels.len() {
            return;
        }
        let small: Vec<usize> = (0..self.len()).filter(|&k| self.segment(k).len() < min_points).collect();
        if small.is_empty() || small.len() == self.len() {
            return;
        }
        // The fragments' points (a few hundred) in columns over their box;
        // every big segment's point looks for them in its 3 x 3 columns.
        let pieces: Vec<(u32, u32)> =
            small.iter().enumerate().flat_map(|(j, &k)| self.segment(k).iter().map(move |&p| (p, j as u32))).collect();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for &(p, _) in &pieces {
            for a in 0..2 {
                lo[a] = lo[a].min(xyz[p as usize][a] as f64);
                hi[a] = hi[a].max(xyz[p as usize][a] as f64);
            }
        }
        let columns = crate::grid::Columns::new(lo, hi, radius as f64);
        let (start, sorted) = columns.sort(&pieces, |&(p, _)| xyz[p as usize]);
        // Columns within reach of a fragment's point: the only ones whose
        // points can matter.
        let mut wanted = vec![false; columns.nx * columns.ny];
        for &(p, _) in &pieces {
            for (a, b) in columns.neighbourhood(&xyz[p as usize]) {
                wanted[a..=b].iter_mut().for_each(|w| *w = true);
            }
        }
        let is_big: Vec<bool> = (0..self.len()).map(|k| self.segment(k).len() >= min_points).collect();
        use crate::parallel::CHUNK_POINTS as CHUNK;
        let r2 = radius * radius;
        // Per fragment, the nearest big segment's point within the radius;
        // ties go to the lower segment, so the result depends on neither
        // the scan's order nor the threads.
        let closer = |a: Option<(f32, u32)>, d: f32, seg: u32| a.is_none_or(|(bd, bs)| d < bd || (d == bd && seg < bs));
        let parts = crate::parallel::map_range(xyz.len().div_ceil(CHUNK), |c| {
            let mut best: Vec<Option<(f32, u32)>> = vec![None; small.len()];
            for m in c * CHUNK..xyz.len().min((c + 1) * CHUNK) {
                let seg = self.labels[m];
                let o = &xyz[m];
                if !is_big.get(seg as usize).copied().unwrap_or(false) || !wanted[columns.index(o)] {
                    continue;
                }
                for (a, b) in columns.neighbourhood(o) {
                    for &(p, j) in &sorted[start[a] as usize..start[b + 1] as usize] {
                        let q = &xyz[p as usize];
                        let d = (q[0] - o[0]).powi(2) + (q[1] - o[1]).powi(2) + (q[2] - o[2]).powi(2);
                        if d <= r2 && closer(best[j as usize], d, seg) {
                            best[j as usize] = Some((d, seg));
                        }
                    }
                }
            }
            best
        });
        let mut nearest: Vec<Option<(f32, u32)>> = vec![None; small.len()];
        for part in &parts {
            for (n, b) in nearest.iter_mut().zip(part) {
                if let Some((d, seg)) = *b {
                    if closer(*n, d, seg) {
                        *n = Some((d, seg));
                    }
                }
            }
        }
        let target: Vec<Option<u32>> = nearest.iter().map(|b| b.map(|(_, seg)| seg)).collect();
        let mut into: Vec<Option<usize>> = (0..self.len()).map(Some).collect();
        let mut absorbed = 0;
        for (&k, t) in small.iter().zip(&target) {
            if let Some(t) = *t {
                into[k] = Some(t as usize);
                absorbed += 1;
                self.stats.fragment_points += self.segment(k).len();
            }
        }
        self.stats.fragments_absorbed += absorbed;
        if absorbed > 0 {
            self.regroup(&into);
        }
    }

    /// Indices of the noise points, ascending.
    pub fn noise(&self) -> Vec<u32> {
        (0..self.labels.len() as u32).filter(|&i| self.labels[i as usize] == NOISE_POINT).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drop_small_labels_noise_and_renumbers() {
        // Three segments of 1, 4 and 2 points over 7 points.
        let tree = Tree::from_partitions(7, &[vec![0, 1, 1, 1, 1, 2, 2]]).unwrap();
        let cut = Cut { nodes: tree.ids().collect(), value: 0.5 };
        let scores = vec![0.1, 0.9, 0.4];
        let mut seg = Segmentation::from_cut(&tree, &cut, &scores, Objective::Avg);
        let before = seg.clone();
        seg.drop_small(1);
        assert_eq!(seg, before);
        seg.drop_small(3);
        assert_eq!(seg.len(), 1);
        assert_eq!(seg.labels.iter().filter(|&&l| l == NOISE_POINT).count(), 3);
        assert_eq!(seg.segment(0).len(), 4);
        assert!(seg.segment(0).iter().all(|&p| seg.labels[p as usize] == 0));
        assert_eq!(seg.scores, vec![0.9]);
        assert_eq!((seg.stats.noise_segments, seg.stats.noise_points), (2, 3));
        assert_eq!(seg.noise().len(), 3);
        assert_eq!(seg.objective_value, 0.5);
    }

    #[test]
    fn fragments_join_the_nearest_large_segment_within_reach() {
        // Segments: 0 = points 0..4 at x 0..0.3, 1 = point 4 at x 0.8 (a
        // fragment 0.5 m from segment 0), 2 = points 5..9 at x 3, 3 = point
        // 9 at x 10 (out of reach of everything).
        let xyz: Vec<[f32; 3]> =
            [0.0, 0.1, 0.2, 0.3, 0.8, 3.0, 3.1, 3.2, 3.3, 10.0].iter().map(|&x| [x, 0.0, 0.0]).collect();
        let tree = Tree::from_partitions(10, &[vec![0, 0, 0, 0, 1, 2, 2, 2, 2, 3]]).unwrap();
        let cut = Cut { nodes: tree.ids().collect(), value: 0.25 };
        let mut seg = Segmentation::from_cut(&tree, &cut, &[0.9, 0.0, 0.8, 0.0], Objective::Sum);
        let before = seg.clone();
        seg.absorb_fragments(&xyz, 3, 0.0);
        assert_eq!(seg, before);
        seg.absorb_fragments(&xyz, 3, 0.4);
        assert_eq!(seg, before, "0.5 m is out of a 0.4 m reach");
        seg.absorb_fragments(&xyz, 3, 0.6);
        assert_eq!(seg.len(), 3);
        assert_eq!(seg.segment(0), &[0, 1, 2, 3, 4]);
        assert_eq!(seg.labels, vec![0, 0, 0, 0, 0, 1, 1, 1, 1, 2]);
        assert_eq!(seg.scores, vec![0.9, 0.8, 0.0]);
        assert_eq!((seg.stats.fragments_absorbed, seg.stats.fragment_points), (1, 1));
        assert_eq!(seg.objective_value, 0.25);
    }

    /// The definition, by brute force: each fragment joins the segment of
    /// the nearest point of a large segment within reach, ties to the
    /// lower segment.
    fn absorbed_by_brute_force(seg: &Segmentation, xyz: &[[f32; 3]], min_points: usize, r: f32) -> Vec<Option<usize>> {
        (0..seg.len())
            .map(|k| {
                if seg.segment(k).len() >= min_points {
                    return None;
                }
                let mut best: Option<(f32, usize)> = None;
                for &p in seg.segment(k) {
                    for (m, o) in xyz.iter().enumerate() {
                        let t = seg.labels[m] as usize;
                        if seg.segment(t).len() < min_points {
                            continue;
                        }
                        let q = &xyz[p as usize];
                        let d = (q[0] - o[0]).powi(2) + (q[1] - o[1]).powi(2) + (q[2] - o[2]).powi(2);
                        if d <= r * r && best.is_none_or(|(bd, bt)| d < bd || (d == bd && t < bt)) {
                            best = Some((d, t));
                        }
                    }
                }
                best.map(|(_, t)| t)
            })
            .collect()
    }

    #[test]
    fn fragments_match_brute_force_on_random_clouds() {
        for seed in 0..20u64 {
            let mut rng = crate::rng::Rng::new(seed);
            let n = 300 + rng.below(300) as usize;
            // Coordinates on a coarse lattice: equal distances (ties) are common.
            let xyz: Vec<[f32; 3]> = (0..n)
                .map(|_| [rng.below(40) as f32 * 0.25, rng.below(40) as f32 * 0.25, rng.below(3) as f32 * 0.25])
                .collect();
            let parts = 5 + rng.below(60);
            let labels: Vec<u32> = (0..n).map(|_| rng.below(parts)).collect();
            let tree = Tree::from_partitions(n, &[labels]).unwrap();
            let cut = Cut { nodes: tree.ids().collect(), value: 0.0 };
            let scores = vec![0.5; tree.len()];
            let base = Segmentation::from_cut(&tree, &cut, &scores, Objective::Sum);
            let (min_points, r) = (3 + rng.below(10) as usize, 0.2 + rng.below(100) as f32 * 0.02);
            let want = absorbed_by_brute_force(&base, &xyz, min_points, r);
            let mut seg = base.clone();
            seg.absorb_fragments(&xyz, min_points, r);
            // Every point ends where the definition sends its segment.
            for (i, &l) in base.labels.iter().enumerate() {
                let home = want[l as usize].unwrap_or(l as usize);
                let (a, b) = (seg.labels[i] as usize, seg.labels[base.segment(home)[0] as usize] as usize);
                assert_eq!(a, b, "seed {seed}: point {i}");
            }
            assert_eq!(seg.stats.fragments_absorbed, want.iter().filter(|t| t.is_some()).count(), "seed {seed}");
        }
    }
}
