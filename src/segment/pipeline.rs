//! The whole pipeline: hierarchy, scoring and search in one call.

use std::time::Instant;

use crate::defaults::{
    DEFAULT_EPS, DEFAULT_MIN_POINTS, DEFAULT_Z_SCALE, SWEEP_BASE_GLUE, SWEEP_BASE_HEIGHT, SWEEP_BASE_RADIUS, SWEEP_EPS,
    SWEEP_FRAGMENT_RADIUS, SWEEP_MAX_EXTENT, SWEEP_MAX_HEIGHT, SWEEP_MIN_POINTS, SWEEP_OBJECTIVE, SWEEP_SEGMENT_COST,
    SWEEP_SHARE_RATIO, SWEEP_Z_SCALE,
};
use crate::error::{Error, Result};
use crate::segment::features::{preprocess, FeatureConfig};
use crate::segment::hierarchy::{validate_z_scale, Hierarchy, HierarchyBuilder};
use crate::segment::score::{check_scores, Objectness};
use crate::segment::search::{
    check_cost, search_avg, search_avg_exact, search_min_lazy, search_min_unpruned, search_sum_cost, Objective,
};
use crate::segment::segmentation::{SearchStats, Segmentation};
use crate::segment::tree::{Node, NodeId, Tree};

/// Options of [`segment`] and [`segment_tree`].
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentOptions {
    /// Hierarchy thresholds (metres, strictly descending).
    pub eps: Vec<f32>,
    /// The factor on z of the hierarchy's connectivity
    /// ([`HierarchyBuilder::z_scale`]); features and boxes keep the
    /// original coordinates.
    pub z_scale: f32,
    /// The objective to optimise.
    pub objective: Objective,
    /// Nodes with fewer points are not shown to the scorer: they get
    /// `small_score`, and they are never split further (their descendants
    /// are even smaller). 0 or 1 turns the rule off.
    pub min_points: usize,
    /// The fixed score of nodes under `min_points`, in `[0, 1]`. The default
    /// 0 makes every objective prefer keeping a small piece inside its
    /// parent; a small root is still its own segment and counts in the value.
    pub small_score: f32,
    /// Preprocessing: points per segment, votes, seed.
    pub features: FeatureConfig,
    /// Clip scores outside `[0, 1]` instead of failing (NaN still fails).
    pub clip_scores: bool,
    /// For avg and avg-exact, also run the other one and report whether the
    /// greedy reached the exact optimum.
    pub compare_exact: bool,
    /// Most segments per scorer call (`None`: as many as fit in
    /// [`crate::SCORER_BATCH_FLOATS`], a limit that always applies).
    pub batch_size: Option<usize>,
    /// For min, use the early exit and score lazily (the default); `false`
    /// scores every node in one call and runs the unpruned search.
    pub prune: bool,
    /// Segments of the result with fewer points are labelled noise
    /// ([`crate::NOISE_POINT`]; DBSCAN-style) after the search. 0 (the
    /// default) keeps every segment, as the paper's protocol needs.
    pub min_segment_points: usize,
    /// Size gate (m): a node whose horizontal extent, the diagonal of its
    /// axis-aligned xy box, exceeds this is not shown to the scorer and
    /// scores 0, like a wall or a row of parked cars joined to a hedge.
    /// `f32::INFINITY` (the default) turns the gate off.
    pub max_extent: f32,
    /// Size gate (m): a node taller than this (its z extent) is not shown
    /// to the scorer and scores 0. `f32::INFINITY` (the default) turns the
    /// gate off.
    pub max_height: f32,
    /// Score sharing, in `[0, 1]`: a node holding at least this share of
    /// the points of the nearest ancestor the scorer saw (a parent that
    /// only lost a few stray points) takes that ancestor's score instead of
    /// being shown to the scorer: the model would see nearly the same
    /// resampled points. 0 (the default) shares nothing; 1 only nodes
    /// equal in size.
    pub share_ratio: f32,
    /// For the sum objective, the cost of a segment, in `[0, 1]`: the
    /// search maximises the sum of `score - segment_cost` over the
    /// segments, so a split must raise the total score by this much per
    /// extra segment. 0 (the default) is the paper's sum; the other
    /// objectives ignore it. Keep `small_score` at or below it (0, the
    /// default): a small node scoring more than the cost pays for its own
    /// split, and a sweep shatters into fragments.
    pub segment_cost: f32,
    /// After the search, a segment under `min_points` points joins the
    /// segment of its nearest point within this distance (m, 3-D) that
    /// belongs to a larger segment ([`Segmentation::absorb_fragments`]),
    /// before `min_segment_points`. 0 (the default) keeps every segment
    /// as the search chose it, as the paper's protocol needs.
    pub fragment_radius: f32,
    /// Bases (m): with the points' heights above the ground
    /// ([`segment_with_heights`]), a point less than this high is a base,
    /// which links only through the raised points: it follows its nearest
    /// raised point within `base_radius` into all of that point's nodes
    /// ([`HierarchyBuilder::build_with_bases`]), so a strip of ground-level
    /// points cannot join the car and the pole it touches. 0 (the default)
    /// turns bases off.
    pub base_height: f32,
    /// How far (m, on `(x, y, z_scale * z)`) a base looks for the raised
    /// point it follows; 0 (the default) turns bases off.
    pub base_radius: f32,
    /// A base also joins the components of every raised point within this
    /// distance (m, at most `base_radius`), at every level: the pieces of
    /// one object that only its base connects stay one. 0 (the default)
    /// joins none.
    pub base_glue: f32,
}

impl Default for SegmentOptions {
    fn default() -> Self {
        SegmentOptions {
            eps: DEFAULT_EPS.to_vec(),
            objective: Objective::Avg,
            min_points: DEFAULT_MIN_POINTS,
            small_score: 0.0,
            features: FeatureConfig::default(),
            clip_scores: false,
            compare_exact: true,
            batch_size: None,
            prune: true,
            min_segment_points: 0,
            z_scale: DEFAULT_Z_SCALE,
            max_extent: f32::INFINITY,
            max_height: f32::INFINITY,
            share_ratio: 0.0,
            segment_cost: 0.0,
            fragment_radius: 0.0,
            base_height: 0.0,
            base_radius: 0.0,
            base_glue: 0.0,
        }
    }
}

impl SegmentOptions {
    /// The sweep defaults of [`crate::segment_scan`] (and of Python's
    /// `segment_scan`): the anisotropic hierarchy ([`SWEEP_EPS`] on
    /// `(x, y, SWEEP_Z_SCALE * z)`), [`SWEEP_OBJECTIVE`] with
    /// [`SWEEP_SEGMENT_COST`], fragments absorbed within
    /// [`SWEEP_FRAGMENT_RADIUS`], bases below [`SWEEP_BASE_HEIGHT`]
    /// following within [`SWEEP_BASE_RADIUS`], the size gates
    /// [`SWEEP_MAX_EXTENT`] and [`SWEEP_MAX_HEIGHT`], [`SWEEP_MIN_POINTS`]
    /// and [`SWEEP_SHARE_RATIO`]; the rest as
    /// [`SegmentOptions::default`], the paper's foreground defaults.
    pub fn sweep() -> SegmentOptions {
        SegmentOptions {
            eps: SWEEP_EPS.to_vec(),
            z_scale: SWEEP_Z_SCALE,
            objective: SWEEP_OBJECTIVE,
            max_extent: SWEEP_MAX_EXTENT,
            max_height: SWEEP_MAX_HEIGHT,
            share_ratio: SWEEP_SHARE_RATIO,
            segment_cost: SWEEP_SEGMENT_COST,
            fragment_radius: SWEEP_FRAGMENT_RADIUS,
            base_height: SWEEP_BASE_HEIGHT,
            base_radius: SWEEP_BASE_RADIUS,
            base_glue: SWEEP_BASE_GLUE,
            min_points: SWEEP_MIN_POINTS,
            ..SegmentOptions::default()
        }
    }

    /// Whether bases are on: both `base_height` and `base_radius` above 0.
    pub fn uses_bases(&self) -> bool {
        self.base_height > 0.0 && self.base_radius > 0.0
    }

    fn validate(&self, scorer: &dyn Objectness) -> Result<()> {
        self.features.validate()?;
        check_cost(self.segment_cost)?;
        if !(self.fragment_radius.is_finite() && self.fragment_radius >= 0.0) {
            return Err(Error::invalid(
                "fragment_radius",
                format!("expected a finite distance >= 0 (0 turns it off), got {}", self.fragment_radius),
            ));
        }
        validate_z_scale(self.z_scale)?;
        for (name, v) in
            [("base_height", self.base_height), ("base_radius", self.base_radius), ("base_glue", self.base_glue)]
        {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::invalid(name, format!("expected a finite value >= 0 (0 turns bases off), got {v}")));
            }
        }
        for (name, v) in [("max_extent", self.max_extent), ("max_height", self.max_height)] {
            if v.is_nan() || v < 0.0 {
                return Err(Error::invalid(name, format!("expected a size >= 0 (inf turns the gate off), got {v}")));
            }
        }
        if !(0.0..=1.0).contains(&self.share_ratio) {
            return Err(Error::invalid("share_ratio", format!("expected a value in [0, 1], got {}", self.share_ratio)));
        }
        if !(0.0..=1.0).contains(&self.small_score) {
            return Err(Error::invalid("small_score", format!("expected a value in [0, 1], got {}", self.small_score)));
        }
        if self.batch_size == Some(0) {
            return Err(Error::invalid("batch_size", "expected at least 1 segment per call"));
        }
        if let Some(p) = scorer.num_points() {
            if p != self.features.num_points {
                return Err(Error::invalid(
                    "num_points",
                    format!("the model takes {p} points per segment, got num_points={}", self.features.num_points),
                ));
            }
        }
        Ok(())
    }
}

/// Segments `xyz`: builds the hierarchy with `options.eps`, then
/// [`segment_tree`]. An empty cloud gives an empty segmentation.
pub fn segment(xyz: &[[f32; 3]], scorer: &mut dyn Objectness, options: &SegmentOptions) -> Result<Segmentation> {
    segment_with_hierarchy(xyz, scorer, options).map(|(seg, _)| seg)
}

/// [`segment`], also returning the hierarchy it searched: the candidate
/// set whose ceiling ([`crate::eval::SweepTruth::ceiling`]) bounds the
/// result.
pub fn segment_with_hierarchy(
    xyz: &[[f32; 3]],
    scorer: &mut dyn Objectness,
    options: &SegmentOptions,
) -> Result<(Segmentation, Hierarchy)> {
    segment_with_heights(xyz, None, scorer, options)
}

/// [`segment_with_hierarchy`] with each point's height above the ground
/// (m; `remove_ground`'s, as [`crate::segment_scan`] passes them), which
/// `options.base_height` and `options.base_radius` turn into bases; `None`
/// (or either option 0) builds the plain hierarchy. Fails for heights that
/// are not one finite value per point.
pub fn segment_with_heights(
    xyz: &[[f32; 3]],
    heights: Option<&[f32]>,
    scorer: &mut dyn Objectness,
    options: &SegmentOptions,
) -> Result<(Segmentation, Hierarchy)> {
    options.validate(scorer)?;
    if let Some(h) = heights {
        if h.len() != xyz.len() {
            return Err(Error::invalid(
                "heights",
                format!("expected one height per point, got {} heights for {} points", h.len(), xyz.len()),
            ));
        }
        if let Some(i) = h.iter().position(|v| !v.is_finite()) {
            return Err(Error::invalid("heights", format!("expected finite heights, got {} at point {i}", h[i])));
        }
    }
    let t0 = Instant::now();
    let builder = HierarchyBuilder::new().eps(&options.eps).z_scale(options.z_scale);
    let hierarchy = match heights {
        Some(h) if options.uses_bases() => {
            let bases: Vec<bool> = h.iter().map(|&v| v < options.base_height).collect();
            builder.build_with_bases(xyz, &bases, options.base_radius, options.base_glue)?
        }
        _ => builder.build(xyz)?,
    };
    let hierarchy_s = t0.elapsed().as_secs_f64();
    crate::interrupt::check()?;
    let mut seg = segment_tree(xyz, hierarchy.tree(), scorer, options)?;
    seg.stats.hierarchy_s = hierarchy_s;
    seg.stats.total_s += hierarchy_s;
    Ok((seg, hierarchy))
}

/// Scores and searches a given hierarchy `tree` over `xyz`.
pub fn segment_tree(
    xyz: &[[f32; 3]],
    tree: &Tree,
    scorer: &mut dyn Objectness,
    options: &SegmentOptions,
) -> Result<Segmentation> {
    options.validate(scorer)?;
    if tree.num_points() != xyz.len() {
        return Err(Error::invalid(
            "tree",
            format!("the tree covers {} points but the cloud has {}", tree.num_points(), xyz.len()),
        ));
    }
    let t0 = Instant::now();
    let (stree, original) = searchable(tree, options.min_points)?;
    let mut stats = SearchStats { nodes: tree.len(), nodes_searched: stree.len(), ..SearchStats::default() };
    let mut known = vec![f32::NAN; stree.len()];
    let mut ctx = Scoring {
        xyz,
        tree: &stree,
        original: &original,
        scorer,
        options,
        stats: &mut stats,
        seen: vec![u32::MAX; stree.len()],
        model_scores: vec![f32::NAN; stree.len()],
    };
    let objective = options.objective;
    let (cut, exact) = match objective {
        Objective::Min if options.prune => {
            let (cut, scores, _) = search_min_lazy(&stree, &mut |ids: &[NodeId]| ctx.score(ids))?;
            known = scores;
            (cut, None)
        }
        _ => {
            let all: Vec<NodeId> = stree.ids().collect();
            let scores = if all.is_empty() { Vec::new() } else { ctx.score(&all)? };
            crate::interrupt::check()?;
            let cut = match objective {
                Objective::Min => search_min_unpruned(&stree, &scores)?,
                Objective::Sum => search_sum_cost(&stree, &scores, options.segment_cost)?,
                Objective::Avg => search_avg(&stree, &scores)?,
                Objective::AvgExact => search_avg_exact(&stree, &scores)?,
            };
            let exact = match objective {
                Objective::Avg if options.compare_exact => Some(search_avg_exact(&stree, &scores)?.value),
                Objective::AvgExact if options.compare_exact => Some(cut.value),
                _ => None,
            };
            let greedy = match objective {
                Objective::AvgExact if options.compare_exact => Some(search_avg(&stree, &scores)?.value),
                Objective::Avg => Some(cut.value),
                _ => None,
            };
            known = scores;
            (cut, exact.zip(greedy))
        }
    };
    let mut seg = Segmentation::from_cut(&stree, &cut, &known, objective);
    seg.nodes = seg.nodes.iter().map(|c| original[c.index()]).collect();
    if let Some((exact, greedy)) = exact {
        seg.exact_value = Some(exact);
        seg.greedy_optimal = Some(greedy >= exact - 1e-9);
    }
    stats.nodes_scored = known.iter().filter(|s| !s.is_nan()).count();
    stats.nodes_pruned = stats.nodes_searched - stats.nodes_scored;
    seg.stats = stats;
    seg.absorb_fragments(xyz, options.min_points, options.fragment_radius);
    seg.drop_small(options.min_segment_points);
    // The search's time includes what follows the cut: fragments, noise.
    let s = &mut seg.stats;
    s.total_s = t0.elapsed().as_secs_f64();
    s.search_s = (s.total_s - s.scoring_s - s.preprocess_s).max(0.0);
    Ok(seg)
}

/// The tree the search runs on: nodes under a parent smaller than
/// `min_points` removed (that parent becomes a leaf), and for each kept node
/// its id in `tree`.
fn searchable(tree: &Tree, min_points: usize) -> Result<(Tree, Vec<NodeId>)> {
    if min_points <= 1 {
        return Ok((tree.clone(), tree.ids().collect()));
    }
    let mut new_id = vec![u32::MAX; tree.len()];
    let mut nodes: Vec<Node> = Vec::new();
    let mut original = Vec::new();
    for c in tree.ids() {
        let n = *tree.node(c);
        let parent = match n.parent {
            None => None,
            Some(p) if tree.node(p).len() >= min_points && new_id[p.index()] != u32::MAX => {
                Some(NodeId(new_id[p.index()]))
            }
            Some(_) => continue,
        };
        new_id[c.index()] = nodes.len() as u32;
        nodes.push(Node { parent, ..n });
        original.push(c);
    }
    Ok((Tree::from_parts(tree.order().to_vec(), nodes)?, original))
}

/// The scoring callback shared by all objectives.
struct Scoring<'a> {
    xyz: &'a [[f32; 3]],
    tree: &'a Tree,
    original: &'a [NodeId],
    scorer: &'a mut dyn Objectness,
    options: &'a SegmentOptions,
    stats: &'a mut SearchStats,
    /// Per node, the node whose model score it has or would share (itself
    /// when the model scored it), `u32::MAX` when none (not scored yet,
    /// small, gated).
    seen: Vec<u32>,
    /// Per node, the model's score (NaN when the model did not score it).
    model_scores: Vec<f32>,
}

impl Scoring<'_> {
    fn score(&mut self, ids: &[NodeId]) -> Result<Vec<f32>> {
        let mut out = vec![self.options.small_score; ids.len()];
        let big: Vec<usize> =
            (0..ids.len()).filter(|&k| self.tree.node(ids[k]).len() >= self.options.min_points).collect();
        self.stats.nodes_small += ids.len() - big.len();
        let (max_extent, max_height) = (self.options.max_extent, self.options.max_height);
        let gated = |pts: &[u32]| {
            let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
            for &i in pts {
                let p = &self.xyz[i as usize];
                for a in 0..3 {
                    lo[a] = if p[a] < lo[a] { p[a] } else { lo[a] };
                    hi[a] = if p[a] > hi[a] { p[a] } else { hi[a] };
                }
            }
            let (dx, dy) = ((hi[0] - lo[0]) as f64, (hi[1] - lo[1]) as f64);
            (dx * dx + dy * dy).sqrt() > max_extent as f64 || hi[2] - lo[2] > max_height
        };
        let candidates: Vec<usize> = if max_extent.is_finite() || max_height.is_finite() {
            let keep: Vec<usize> = big.iter().copied().filter(|&k| !gated(self.tree.points(ids[k]))).collect();
            for &k in &big {
                out[k] = 0.0;
            }
            self.stats.nodes_gated += big.len() - keep.len();
            keep
        } else {
            big
        };
        // Score sharing: parents come before their children (in `ids` and
        // in the tree), so a node's nearest scored ancestor is settled
        // before it is.
        let ratio = self.options.share_ratio as f64;
        let mut model = Vec::with_capacity(candidates.len());
        let mut shared = Vec::new();
        for k in candidates {
            let id = ids[k];
            let rep = self.tree.node(id).parent.map_or(u32::MAX, |p| self.seen[p.index()]);
            let len = self.tree.node(id).len() as f64;
            if ratio > 0.0 && rep != u32::MAX && len >= ratio * self.tree.node(NodeId(rep)).len() as f64 {
                self.seen[id.index()] = rep;
                shared.push(k);
            } else {
                self.seen[id.index()] = id.0;
                model.push(k);
            }
        }
        let votes = self.options.features.votes;
        // Calls stay under the batch size asked for and under the floats of
        // one scorer call.
        let fit = (crate::limits::SCORER_BATCH_FLOATS / self.options.features.segment_floats()).max(1);
        let chunk = self.options.batch_size.unwrap_or(usize::MAX).clamp(1, fit);
        for part in model.chunks(chunk) {
            crate::interrupt::check()?;
            let t = Instant::now();
            let segments: Vec<&[u32]> = part.iter().map(|&k| self.tree.points(ids[k])).collect();
            // Keyed by the hierarchy's node id: a node's sample does not
            // depend on the batch it lands in or on min_points.
            let keys: Vec<u64> = part.iter().map(|&k| self.original[ids[k].index()].0 as u64).collect();
            let features = preprocess(self.xyz, &segments, &keys, &self.options.features)?;
            self.stats.preprocess_s += t.elapsed().as_secs_f64();
            crate::interrupt::check()?;
            let t = Instant::now();
            let mut scores = self.scorer.score(&features)?;
            self.stats.scoring_s += t.elapsed().as_secs_f64();
            self.stats.scorer_calls += 1;
            self.stats.scorer_items += features.num_items();
            check_scores(&mut scores, features.num_items(), self.options.clip_scores)?;
            for (j, &k) in part.iter().enumerate() {
                let v = &scores[j * votes..(j + 1) * votes];
                out[k] = (v.iter().map(|&s| s as f64).sum::<f64>() / votes as f64) as f32;
                self.model_scores[ids[k].index()] = out[k];
            }
        }
        for &k in &shared {
            out[k] = self.model_scores[self.seen[ids[k].index()] as usize];
        }
        self.stats.nodes_shared += shared.len();
        Ok(out)
    }
}
