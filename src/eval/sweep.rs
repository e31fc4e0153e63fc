//! The whole-sweep protocol (DESIGN.md, "Whole sweeps: the protocol beyond
//! the paper"): the paper's under/over-segmentation errors on a full sweep,
//! where a method must also tell the objects from the ground and the
//! background.
//!
//! * **Objects**: each KITTI box's points on the full sweep
//!   ([`SweepTruth::from_boxes`], boxes as [`GroundTruth`](super::GroundTruth)
//!   finds them), or each instance of a thing class of per-point labels in
//!   the SemanticKITTI layout ([`SweepTruth::from_instances`]).
//! * **Floor-trimmed** ([`SweepMode::Trimmed`], the main figure): every
//!   object point at most [`FLOOR_HEIGHT`] above the box's bottom face (or
//!   above the instance's lowest point) leaves the evaluation cloud, on both
//!   sides: it belongs to no object and counts in no segment's size. An
//!   object needs [`MIN_TRIMMED_POINTS`] points left. **Strict**
//!   ([`SweepMode::Strict`]) keeps every point and every object with one.
//! * Objects with no point, and objects one of whose (kept) points lies in
//!   another object, are skipped.
//! * **Not a segment**: any negative label ([`GROUND_LABEL`](crate::GROUND_LABEL),
//!   [`CROPPED_LABEL`](crate::CROPPED_LABEL), [`INVALID_LABEL`](crate::INVALID_LABEL),
//!   or whatever a method leaves unassigned) is never a segment: it is
//!   never an object's match and never merges two objects, and an object
//!   that loses a point to it is over-segmented (τO = 1).
//! * Matching and verdicts as the paper's [`evaluate`](super::evaluate):
//!   `C*` is the segment with the largest intersection (ties: the smaller
//!   segment, then the lower label); under when `|C* ∩ G| / |C*| < 2/3`, over
//!   when `|C* ∩ G| / |G| < 1`. An object none of whose points is in a
//!   segment is over-segmented and not under-segmented. The range of an
//!   object is that of its kept points' centroid.
//! * **The ceiling** of a candidate set ([`SweepTruth::ceiling`], a [`Tree`]
//!   over a subset of the sweep): an object is out of reach when no node
//!   holds all its kept points with at least 2/3 of the node's points (in
//!   the evaluation cloud) being its own. Every segmentation the tree can
//!   give then fails on it, so the share of such objects bounds any scorer
//!   and any search on that tree. Misses are told apart ([`CeilingMiss`]):
//!   points lost to the ground or the crop (outside the tree), split even at
//!   the roots, or no node pure enough.
//!
//! ```
//! use ptseg_rs::eval::{SweepMode, SweepObject, SweepOptions, SweepTruth};
//!
//! // One object of 3 points on a 5-point sweep; the method gives one of its
//! // points to the ground (-1): the object is over-segmented.
//! let xyz = [[5.0, 0.0, 0.5], [5.1, 0.0, 0.6], [5.2, 0.0, 0.7], [9.0, 0.0, 0.0], [9.5, 0.0, 0.0]];
//! let object = SweepObject { class: "car".into(), points: vec![0, 1, 2], heights: vec![0.5, 0.6, 0.7] };
//! let truth = SweepTruth::new(vec![object], &xyz, &SweepOptions { min_points: 1, ..SweepOptions::default() })?;
//! let out = truth.evaluate(&[3, 3, -1, 4, 4], SweepMode::Trimmed)?;
//! assert!(out[0].over && !out[0].under && out[0].lost == 1);
//! # Ok::<(), ptseg_rs::Error>(())
//! ```

use std::collections::{BTreeMap, HashMap};

use super::groundtruth::{points_in_box, rectified};
use super::{ErrorTable, NEAR_RANGE, TAU_OVER};
use crate::cloud::PointCloud;
use crate::error::{Error, Result};
use crate::io::kitti::{Calib, Label};
use crate::io::semantic::{thing_class, unknown_classes, unpack_semantic, THING_CLASSES};
use crate::segment::tree::{NodeId, Tree};

/// Object points at most this high (m) above the box's bottom face, or
/// above the instance's lowest point, leave the floor-trimmed evaluation.
pub const FLOOR_HEIGHT: f64 = 0.2;
/// Points an object needs left after the floor trim to be judged.
pub const MIN_TRIMMED_POINTS: usize = 10;

// The protocol's τO is 1: any lost point is an over-segmentation, which the
// integer comparisons below rely on.
const _: () = assert!(TAU_OVER == 1.0);

/// Which points of each object are judged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub enum SweepMode {
    /// Floor-trimmed: the main figure.
    #[default]
    Trimmed,
    /// Every point.
    Strict,
}

impl SweepMode {
    /// Both modes, the main one first.
    pub const ALL: [SweepMode; 2] = [SweepMode::Trimmed, SweepMode::Strict];

    /// `"trimmed"` or `"strict"`.
    pub fn name(self) -> &'static str {
        match self {
            SweepMode::Trimmed => "trimmed",
            SweepMode::Strict => "strict",
        }
    }
}

/// The protocol's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepOptions {
    /// The floor trim (m), [`FLOOR_HEIGHT`] by default.
    pub floor: f64,
    /// Points an object needs after the trim, [`MIN_TRIMMED_POINTS`] by
    /// default (the strict mode needs one).
    pub min_points: usize,
}

impl Default for SweepOptions {
    fn default() -> Self {
        SweepOptions { floor: FLOOR_HEIGHT, min_points: MIN_TRIMMED_POINTS }
    }
}

/// One object of a sweep: its class, its points and how high each lies
/// above the object's floor (the box's bottom face, or the instance's
/// lowest point).
#[derive(Debug, Clone, PartialEq)]
pub struct SweepObject {
    /// Class name: KITTI's spelling for boxes, the learning map's thing
    /// class for instances.
    pub class: String,
    /// Indices of its points in the sweep, ascending.
    pub points: Vec<u32>,
    /// For each point, its height above the floor (m).
    pub heights: Vec<f64>,
}

/// An object as one mode judges it.
#[derive(Debug, Clone, PartialEq)]
pub struct JudgedObject {
    /// Index into [`SweepTruth::objects`].
    pub object: usize,
    /// The points judged (ascending): all of them (strict) or those above
    /// the floor and in no other object's floor (trimmed).
    pub points: Vec<u32>,
    /// Range of the judged points' centroid from the sensor (m, 3-D norm).
    pub range: f32,
}

/// What one mode evaluates: the cloud and the objects judged in it.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalSet {
    /// Per sweep point: whether it is in the evaluation cloud (counts in
    /// segment sizes). All true in the strict mode; in the trimmed mode,
    /// false for every object's floor points.
    pub in_cloud: Vec<bool>,
    /// The objects judged, in object order.
    pub judged: Vec<JudgedObject>,
    /// Objects skipped for too few points (none, in the strict mode).
    pub too_small: usize,
    /// Objects skipped because a judged point lies in another object too.
    pub overlapping: usize,
}

/// The verdict on one object of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepOutcome {
    /// Index into [`SweepTruth::objects`].
    pub object: usize,
    /// Class name.
    pub class: String,
    /// Range of the judged points' centroid (m).
    pub range: f32,
    /// The matched segment `C*`; `None` when no judged point is in a
    /// segment.
    pub segment: Option<i64>,
    /// `|C* ∩ G|`.
    pub intersection: usize,
    /// `|C*|` in the evaluation cloud.
    pub segment_size: usize,
    /// `|G|`: the points judged.
    pub object_size: usize,
    /// Judged points labelled as no segment (ground, cropped, unassigned).
    pub lost: usize,
    /// `|C* ∩ G| / |C*| < 2/3`.
    pub under: bool,
    /// `|C* ∩ G| / |G| < 1`.
    pub over: bool,
}

/// Why no node of a candidate set can be an object's segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CeilingMiss {
    /// Some of its points are in no node: the ground removal or the crop
    /// took them.
    Lost,
    /// Its points lie under several roots: split by the coarsest level.
    Split,
    /// The smallest node holding it is less than 2/3 its own.
    Impure,
}

impl CeilingMiss {
    /// `"lost"`, `"split"` or `"impure"`.
    pub fn name(self) -> &'static str {
        match self {
            CeilingMiss::Lost => "lost",
            CeilingMiss::Split => "split",
            CeilingMiss::Impure => "impure",
        }
    }
}

/// Whether a candidate set can give one object its segment.
#[derive(Debug, Clone, PartialEq)]
pub struct CeilingOutcome {
    /// Index into [`SweepTruth::objects`].
    pub object: usize,
    /// Class name.
    pub class: String,
    /// Range of the judged points' centroid (m).
    pub range: f32,
    /// `|G|`: the points judged.
    pub object_size: usize,
    /// Judged points in no node.
    pub lost: usize,
    /// The smallest node holding every judged point, if one does.
    pub node: Option<NodeId>,
    /// That node's points in the evaluation cloud (0 without a node).
    pub node_size: usize,
    /// `None` when the object is reachable, else why not.
    pub miss: Option<CeilingMiss>,
}

impl CeilingOutcome {
    /// True when some node holds the object at purity >= 2/3.
    pub fn reachable(&self) -> bool {
        self.miss.is_none()
    }
}

/// The ceiling's misses by cause, for one set of objects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CeilingCounts {
    /// Objects judged.
    pub objects: usize,
    /// Out of reach: lost points to the ground or the crop.
    pub lost: usize,
    /// Out of reach: split at the roots.
    pub split: usize,
    /// Out of reach: no node pure enough.
    pub impure: usize,
}

impl CeilingCounts {
    /// Counts the outcomes (all of them: filter for "near" first).
    pub fn from_outcomes<'a>(outcomes: impl IntoIterator<Item = &'a CeilingOutcome>) -> Self {
        let mut c = CeilingCounts::default();
        for o in outcomes {
            c.objects += 1;
            match o.miss {
                Some(CeilingMiss::Lost) => c.lost += 1,
                Some(CeilingMiss::Split) => c.split += 1,
                Some(CeilingMiss::Impure) => c.impure += 1,
                None => {}
            }
        }
        c
    }

    /// Objects out of reach.
    pub fn missed(&self) -> usize {
        self.lost + self.split + self.impure
    }

    /// The ceiling: objects out of reach, in percent.
    pub fn ceiling_pct(&self) -> f64 {
        if self.objects == 0 {
            0.0
        } else {
            100.0 * self.missed() as f64 / self.objects as f64
        }
    }

    /// Adds another count (frames are summed).
    pub fn merge(&mut self, other: &CeilingCounts) {
        self.objects += other.objects;
        self.lost += other.lost;
        self.split += other.split;
        self.impure += other.impure;
    }
}

/// The ground truth of one sweep under the whole-sweep protocol: the
/// objects, and for each [`SweepMode`] the evaluation cloud and the objects
/// it judges.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepTruth {
    objects: Vec<SweepObject>,
    num_points: usize,
    options: SweepOptions,
    trimmed: EvalSet,
    strict: EvalSet,
}

impl SweepTruth {
    /// The protocol on `objects` over a sweep of `xyz` (used for the ranges).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] when an object's point is outside the
    /// sweep, its points and heights differ in number, or an option is out
    /// of range (a floor that is negative or not finite).
    pub fn new(objects: Vec<SweepObject>, xyz: &[[f32; 3]], options: &SweepOptions) -> Result<SweepTruth> {
        if !(options.floor.is_finite() && options.floor >= 0.0) {
            return Err(Error::invalid("floor", format!("expected a height >= 0 m, got {}", options.floor)));
        }
        let n = xyz.len();
        if u32::try_from(n).is_err() {
            return Err(Error::invalid("points", format!("at most 2^32 points, got {n}")));
        }
        for (k, o) in objects.iter().enumerate() {
            if o.points.len() != o.heights.len() {
                return Err(Error::invalid(
                    "objects",
                    format!("object {k} has {} points but {} heights", o.points.len(), o.heights.len()),
                ));
            }
            if let Some(&p) = o.points.iter().find(|&&p| p as usize >= n) {
                return Err(Error::invalid("objects", format!("object {k} has point {p} outside 0..{n}")));
            }
            if o.heights.iter().any(|h| h.is_nan()) {
                return Err(Error::invalid("objects", format!("object {k} has a NaN height")));
            }
        }
        let mut member = vec![0u8; n];
        let mut floor = vec![false; n];
        for o in &objects {
            for (&p, &h) in o.points.iter().zip(&o.heights) {
                member[p as usize] = member[p as usize].saturating_add(1);
                if h <= options.floor {
                    floor[p as usize] = true;
                }
            }
        }
        let in_cloud: Vec<bool> = floor.iter().map(|&f| !f).collect();
        let trimmed = Self::judge(
            &objects,
            xyz,
            &member,
            in_cloud,
            |o, k, cloud| o.heights[k] > options.floor && cloud[o.points[k] as usize],
            options.min_points.max(1),
        );
        let strict = Self::judge(&objects, xyz, &member, vec![true; n], |_, _, _| true, 1);
        Ok(SweepTruth { objects, num_points: n, options: *options, trimmed, strict })
    }

    fn judge(
        objects: &[SweepObject],
        xyz: &[[f32; 3]],
        member: &[u8],
        in_cloud: Vec<bool>,
        keep: impl Fn(&SweepObject, usize, &[bool]) -> bool,
        min_points: usize,
    ) -> EvalSet {
        let mut set = EvalSet { in_cloud, judged: Vec::new(), too_small: 0, overlapping: 0 };
        for (k, o) in objects.iter().enumerate() {
            let points: Vec<u32> =
                (0..o.points.len()).filter(|&j| keep(o, j, &set.in_cloud)).map(|j| o.points[j]).collect();
            if points.len() < min_points {
                set.too_small += 1;
                continue;
            }
            if points.iter().any(|&p| member[p as usize] > 1) {
                set.overlapping += 1;
                continue;
            }
            let mut c = [0f64; 3];
            for &p in &points {
                for (a, v) in c.iter_mut().zip(xyz[p as usize]) {
                    *a += v as f64;
                }
            }
            let m = points.len() as f64;
            let range = c.iter().map(|v| (v / m).powi(2)).sum::<f64>().sqrt() as f32;
            set.judged.push(JudgedObject { object: k, points, range });
        }
        set
    }

    /// The objects of KITTI boxes on a full sweep: every box that is not
    /// DontCare, in label order, with the points inside it (as
    /// [`GroundTruth::compute`](super::GroundTruth::compute) finds them) and
    /// their heights above its bottom face.
    pub fn from_boxes(cloud: &PointCloud, labels: &[Label], calib: &Calib, options: &SweepOptions) -> Result<Self> {
        let rect = rectified(cloud, calib);
        let boxes: Vec<&Label> = labels.iter().filter(|l| !l.is_dontcare()).collect();
        let objects = crate::parallel::map(&boxes, |b| {
            let points = points_in_box(&rect, b);
            // Camera y points down and the box spans y in [loc_y - h, loc_y]
            // (rotation_y turns about y): the height above the bottom face.
            let heights = points.iter().map(|&p| b.location[1] - rect[p as usize][1]).collect();
            SweepObject { class: b.class.clone(), points, heights }
        });
        SweepTruth::new(objects, &cloud.xyz_vec(), options)
    }

    /// The objects of per-point SemanticKITTI labels (`class | instance <<
    /// 16`): each instance id above 0 of each thing class (the learning
    /// map's eight, moving variants with their static class), ordered by
    /// class then instance id. Heights are above the instance's lowest
    /// point. Thing points with instance 0, and every stuff point, belong to
    /// no object.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] when `labels` is not one per point or
    /// holds class ids SemanticKITTI does not define.
    pub fn from_instances(xyz: &[[f32; 3]], labels: &[u32], options: &SweepOptions) -> Result<Self> {
        if labels.len() != xyz.len() {
            return Err(Error::invalid(
                "labels",
                format!("expected one label per point ({}), got {}", xyz.len(), labels.len()),
            ));
        }
        if let Some(message) = unknown_classes(labels) {
            return Err(Error::invalid("labels", message));
        }
        let mut groups: BTreeMap<(usize, u16), Vec<u32>> = BTreeMap::new();
        for (i, &l) in labels.iter().enumerate() {
            let (class, instance) = unpack_semantic(l);
            if instance == 0 {
                continue;
            }
            if let Some(name) = thing_class(class) {
                let k = THING_CLASSES.iter().position(|&c| c == name).unwrap_or_default();
                groups.entry((k, instance)).or_default().push(i as u32);
            }
        }
        let objects = groups
            .into_iter()
            .map(|((k, _), points)| {
                let low = points.iter().map(|&p| xyz[p as usize][2] as f64).fold(f64::INFINITY, f64::min);
                let heights = points.iter().map(|&p| xyz[p as usize][2] as f64 - low).collect();
                SweepObject { class: THING_CLASSES[k].to_string(), points, heights }
            })
            .collect();
        SweepTruth::new(objects, xyz, options)
    }

    /// The objects, judged or not.
    pub fn objects(&self) -> &[SweepObject] {
        &self.objects
    }

    /// Number of points of the sweep.
    pub fn num_points(&self) -> usize {
        self.num_points
    }

    /// The parameters this truth was computed with.
    pub fn options(&self) -> &SweepOptions {
        &self.options
    }

    /// The evaluation cloud and judged objects of `mode`.
    pub fn set(&self, mode: SweepMode) -> &EvalSet {
        match mode {
            SweepMode::Trimmed => &self.trimmed,
            SweepMode::Strict => &self.strict,
        }
    }

    /// Judges every object of `mode` against `labels`, one per sweep point:
    /// `k >= 0` is segment `k`, any negative label no segment at all.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] when `labels` is not one per point.
    pub fn evaluate(&self, labels: &[i64], mode: SweepMode) -> Result<Vec<SweepOutcome>> {
        if labels.len() != self.num_points {
            return Err(Error::invalid(
                "labels",
                format!("expected one label per point ({}), got {}", self.num_points, labels.len()),
            ));
        }
        let set = self.set(mode);
        let sizes = SegmentSizes::new(labels, &set.in_cloud);
        let mut out = Vec::with_capacity(set.judged.len());
        for j in &set.judged {
            let mut inter: HashMap<i64, usize> = HashMap::new();
            let mut lost = 0;
            for &p in &j.points {
                let l = labels[p as usize];
                if l < 0 {
                    lost += 1;
                } else {
                    *inter.entry(l).or_default() += 1;
                }
            }
            let best = inter
                .iter()
                .map(|(&l, &i)| (l, i, sizes.get(l)))
                .max_by(|a, b| a.1.cmp(&b.1).then(b.2.cmp(&a.2)).then(b.0.cmp(&a.0)));
            let m = j.points.len();
            let (segment, intersection, segment_size, under, over) = match best {
                // τU = 2/3 and τO = 1 in integers.
                Some((l, i, s)) => (Some(l), i, s, 3 * i < 2 * s, i < m),
                None => (None, 0, 0, false, true),
            };
            out.push(SweepOutcome {
                object: j.object,
                class: self.objects[j.object].class.clone(),
                range: j.range,
                segment,
                intersection,
                segment_size,
                object_size: m,
                lost,
                under,
                over,
            });
        }
        Ok(out)
    }

    /// The error table of `labels` in `mode` (see [`Self::evaluate`]).
    pub fn error_table(&self, labels: &[i64], mode: SweepMode) -> Result<ErrorTable> {
        Ok(error_table_of(&self.evaluate(labels, mode)?))
    }

    /// Which objects of `mode` a candidate set can reach: `tree` is a tree
    /// over the sweep points `indices` (tree point `j` is sweep point
    /// `indices[j]`; the points left out, such as ground, are in no node).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] when `tree` does not cover
    /// `indices.len()` points, or an index is out of range or repeated.
    pub fn ceiling(&self, tree: &Tree, indices: &[u32], mode: SweepMode) -> Result<Vec<CeilingOutcome>> {
        let n = self.num_points;
        if tree.num_points() != indices.len() {
            return Err(Error::invalid(
                "tree",
                format!("the tree covers {} points but {} indices were given", tree.num_points(), indices.len()),
            ));
        }
        // Position in the tree's order of each sweep point (MAX: in no node).
        let mut pos = vec![u32::MAX; n];
        for (at, &j) in tree.order().iter().enumerate() {
            let i = indices[j as usize];
            let slot = pos
                .get_mut(i as usize)
                .ok_or_else(|| Error::invalid("indices", format!("index {i} is out of range for {n} points")))?;
            if *slot != u32::MAX {
                return Err(Error::invalid("indices", format!("index {i} is given twice")));
            }
            *slot = at as u32;
        }
        let set = self.set(mode);
        // Points of the evaluation cloud before each position of the order.
        let mut before = Vec::with_capacity(tree.num_points() + 1);
        before.push(0u32);
        let mut acc = 0u32;
        for &j in tree.order() {
            acc += set.in_cloud[indices[j as usize] as usize] as u32;
            before.push(acc);
        }
        // The deepest node at each position: parents come before children.
        let mut deepest = vec![0u32; tree.num_points()];
        for id in tree.ids() {
            let node = tree.node(id);
            deepest[node.start as usize..node.end as usize].fill(id.0);
        }
        let mut out = Vec::with_capacity(set.judged.len());
        for j in &set.judged {
            let lost = j.points.iter().filter(|&&p| pos[p as usize] == u32::MAX).count();
            let (mut node, mut node_size, mut miss) = (None, 0, None);
            if lost > 0 {
                miss = Some(CeilingMiss::Lost);
            } else {
                let lo = j.points.iter().map(|&p| pos[p as usize]).min().unwrap_or(0);
                let hi = j.points.iter().map(|&p| pos[p as usize]).max().unwrap_or(0);
                // Nodes are ranges of the order: the one holding positions
                // lo..=hi holds every point, and the deepest such is the
                // purest (its ancestors only add points).
                let mut at = Some(NodeId(deepest[lo as usize]));
                while let Some(id) = at {
                    if tree.node(id).end > hi {
                        break;
                    }
                    at = tree.node(id).parent;
                }
                match at {
                    None => miss = Some(CeilingMiss::Split),
                    Some(id) => {
                        let nd = tree.node(id);
                        node_size = (before[nd.end as usize] - before[nd.start as usize]) as usize;
                        node = Some(id);
                        if 3 * j.points.len() < 2 * node_size {
                            miss = Some(CeilingMiss::Impure);
                        }
                    }
                }
            }
            out.push(CeilingOutcome {
                object: j.object,
                class: self.objects[j.object].class.clone(),
                range: j.range,
                object_size: j.points.len(),
                lost,
                node,
                node_size,
                miss,
            });
        }
        Ok(out)
    }
}

/// The error table of sweep outcomes.
pub fn error_table_of(outcomes: &[SweepOutcome]) -> ErrorTable {
    let mut t = ErrorTable::default();
    for o in outcomes {
        t.add(&o.class, o.range, o.under, o.over);
    }
    t
}

impl CeilingOutcome {
    /// The ceiling outcomes as an error table, so that a candidate set sits
    /// in the same table as the methods: "under" for no node pure enough,
    /// "over" for no node holding the object (lost or split); the total is
    /// the ceiling.
    pub fn table(outcomes: &[CeilingOutcome]) -> ErrorTable {
        let mut t = ErrorTable::default();
        for o in outcomes {
            let under = o.miss == Some(CeilingMiss::Impure);
            let over = matches!(o.miss, Some(CeilingMiss::Lost | CeilingMiss::Split));
            t.add(&o.class, o.range, under, over);
        }
        t
    }

    /// The misses by cause over all objects and within [`NEAR_RANGE`].
    pub fn counts(outcomes: &[CeilingOutcome]) -> (CeilingCounts, CeilingCounts) {
        (
            CeilingCounts::from_outcomes(outcomes),
            CeilingCounts::from_outcomes(outcomes.iter().filter(|o| o.range <= NEAR_RANGE)),
        )
    }
}

/// Each segment's points in the evaluation cloud.
enum SegmentSizes {
    Dense(Vec<usize>),
    Sparse(HashMap<i64, usize>),
}

impl SegmentSizes {
    fn new(labels: &[i64], in_cloud: &[bool]) -> Self {
        let top = labels.iter().copied().max().unwrap_or(-1);
        let counted = labels.iter().zip(in_cloud).filter(|(&l, &c)| c && l >= 0).map(|(&l, _)| l);
        // Labels are segment indices in practice: a vector, unless a
        // caller's labels are sparse enough to make it wasteful.
        if top < 4 * labels.len() as i64 + 64 {
            let mut v = vec![0usize; (top + 1).max(0) as usize];
            for l in counted {
                v[l as usize] += 1;
            }
            SegmentSizes::Dense(v)
        } else {
            let mut m = HashMap::new();
            for l in counted {
                *m.entry(l).or_default() += 1;
            }
            SegmentSizes::Sparse(m)
        }
    }

    fn get(&self, l: i64) -> usize {
        match self {
            SegmentSizes::Dense(v) => v.get(l as usize).copied().unwrap_or(0),
            SegmentSizes::Sparse(m) => m.get(&l).copied().unwrap_or(0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::semantic::pack_semantic;
    use crate::segment::hierarchy::HierarchyBuilder;

    fn obj(class: &str, points: &[u32], heights: &[f64]) -> SweepObject {
        SweepObject { class: class.into(), points: points.to_vec(), heights: heights.to_vec() }
    }

    fn opts(min_points: usize) -> SweepOptions {
        SweepOptions { min_points, ..SweepOptions::default() }
    }

    fn line(n: usize, x: f32) -> Vec<[f32; 3]> {
        (0..n).map(|i| [x + 0.1 * i as f32, 0.0, 1.0]).collect()
    }

    #[test]
    fn ground_labelled_object_points_over_segment() {
        let xyz = line(8, 5.0);
        let truth = SweepTruth::new(vec![obj("Car", &[0, 1, 2, 3], &[1.0; 4])], &xyz, &opts(1)).unwrap();
        // Whole: fine. One point to the ground, cropped or unassigned: over.
        let whole = truth.evaluate(&[0, 0, 0, 0, 1, 1, 1, 1], SweepMode::Strict).unwrap();
        assert!(!whole[0].over && !whole[0].under && whole[0].lost == 0);
        for bad in [-1, -2, -3, -7] {
            let out = truth.evaluate(&[0, 0, bad, 0, 1, 1, 1, 1], SweepMode::Strict).unwrap();
            assert!(out[0].over && !out[0].under, "{bad}: {out:?}");
            assert_eq!((out[0].lost, out[0].intersection, out[0].segment_size), (1, 3, 3));
        }
        // Every point to the ground: no match at all, over and not under.
        let out = truth.evaluate(&[-1, -1, -1, -1, 1, 1, 1, 1], SweepMode::Strict).unwrap();
        assert_eq!(out[0].segment, None);
        assert!(out[0].over && !out[0].under && out[0].lost == 4);
    }

    #[test]
    fn unassigned_never_merges_and_never_matches() {
        let xyz = line(10, 5.0);
        let objects = vec![obj("Car", &[0, 1, 2], &[1.0; 3]), obj("Pedestrian", &[3, 4, 5], &[1.0; 3])];
        let truth = SweepTruth::new(objects, &xyz, &opts(1)).unwrap();
        // Both objects and the background all unassigned (-1), one object
        // point in a real segment each: no under-segmentation anywhere.
        let labels = [-1, -1, 7, 8, -1, -1, -1, -1, -1, -1];
        let out = truth.evaluate(&labels, SweepMode::Strict).unwrap();
        assert!(out.iter().all(|o| !o.under && o.over), "{out:?}");
        assert_eq!((out[0].segment, out[1].segment), (Some(7), Some(8)));
        // The tie between a large -1 group and one real point goes to the
        // real segment: -1 is no candidate at all.
        assert_eq!(out[0].intersection, 1);
        // The same objects in one real segment merge.
        let merged = truth.evaluate(&[9, 9, 9, 9, 9, 9, -1, -1, -1, -1], SweepMode::Strict).unwrap();
        assert!(merged.iter().all(|o| o.under && !o.over));
        // Ties between real segments: the smaller, then the lower label.
        let tie = truth.evaluate(&[4, 4, 2, 2, 2, 2, 3, 0, 0, 0], SweepMode::Strict).unwrap();
        assert_eq!(tie[0].segment, Some(4));
        let tie = truth.evaluate(&[5, 3, 0, -1, -1, -1, 0, 0, 3, 5], SweepMode::Strict).unwrap();
        assert_eq!(tie[0].segment, Some(3));
        assert!(truth.evaluate(&[0; 3], SweepMode::Strict).is_err());
    }

    #[test]
    fn floor_trim_drops_low_points_on_both_sides() {
        let xyz = line(15, 5.0);
        // Object A: points 0..=12, two of them on its floor (heights 0.05
        // and exactly 0.2); B: a box whose only points are floor points,
        // one of them (12) inside A's box too.
        let mut ha = vec![1.0; 13];
        ha[0] = 0.05;
        ha[1] = 0.2;
        let objects = vec![obj("Car", &(0..13).collect::<Vec<_>>(), &ha), obj("Van", &[12, 13], &[0.1, 0.0])];
        let truth = SweepTruth::new(objects, &xyz, &SweepOptions::default()).unwrap();
        let trimmed = truth.set(SweepMode::Trimmed);
        // A keeps 2..=11, ten points: 0 and 1 are its floor, 12 is B's.
        assert_eq!(trimmed.judged.len(), 1);
        assert_eq!(trimmed.judged[0].points, (2..12).collect::<Vec<_>>());
        assert_eq!((trimmed.too_small, trimmed.overlapping), (1, 0));
        assert_eq!(trimmed.in_cloud.iter().filter(|&&c| !c).count(), 4);
        // Strict: A and B share point 12, both skipped.
        assert_eq!(truth.set(SweepMode::Strict).judged.len(), 0);
        assert_eq!(truth.set(SweepMode::Strict).overlapping, 2);
        // Floor points leave the segment sizes: one segment holding A, its
        // floor and B's (14 points) is 10 of 10 in the evaluation cloud.
        let labels = [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1];
        let out = truth.evaluate(&labels, SweepMode::Trimmed).unwrap();
        assert_eq!((out[0].segment_size, out[0].under, out[0].over), (10, false, false));
        // The ground under the wheels labelled ground costs nothing ...
        let labels = [-1, -1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, -1, -1, 1];
        let out = truth.evaluate(&labels, SweepMode::Trimmed).unwrap();
        assert!(!out[0].under && !out[0].over);
        // ... but a point above the floor labelled ground is over.
        let labels = [-1, -1, -1, 0, 0, 0, 0, 0, 0, 0, 0, 0, -1, -1, 1];
        assert!(truth.evaluate(&labels, SweepMode::Trimmed).unwrap()[0].over);
        // With an 11-point minimum A is too small as well.
        let nine = SweepTruth::new(truth.objects().to_vec(), &xyz, &opts(11)).unwrap();
        assert_eq!(nine.set(SweepMode::Trimmed).too_small, 2);
    }

    #[test]
    fn min_points_and_bad_input() {
        let xyz = line(12, 5.0);
        let truth = SweepTruth::new(vec![obj("Car", &(0..10).collect::<Vec<_>>(), &[0.5; 10])], &xyz, &opts(10));
        assert_eq!(truth.unwrap().set(SweepMode::Trimmed).judged.len(), 1);
        let truth = SweepTruth::new(vec![obj("Car", &(0..10).collect::<Vec<_>>(), &[0.5; 10])], &xyz, &opts(11));
        assert_eq!(truth.unwrap().set(SweepMode::Trimmed).too_small, 1);
        assert!(SweepTruth::new(vec![obj("Car", &[12], &[0.5])], &xyz, &opts(1)).is_err());
        assert!(SweepTruth::new(vec![obj("Car", &[1], &[])], &xyz, &opts(1)).is_err());
        let floor = SweepOptions { floor: f64::NAN, min_points: 1 };
        assert!(SweepTruth::new(vec![], &xyz, &floor).is_err());
    }

    #[test]
    fn per_class_and_near() {
        let mut xyz = line(6, 5.0);
        xyz.extend(line(3, 40.0));
        let objects =
            vec![obj("car", &[0, 1], &[1.0; 2]), obj("person", &[2, 3], &[1.0; 2]), obj("car", &[6, 7, 8], &[1.0; 3])];
        let truth = SweepTruth::new(objects, &xyz, &opts(1)).unwrap();
        let labels = [0, 0, 1, 2, 3, 3, 4, 4, 4];
        let t = truth.error_table(&labels, SweepMode::Strict).unwrap();
        assert_eq!((t.all.objects, t.all.over, t.near.objects), (3, 1, 2));
        assert_eq!(t.per_class["car"].0.objects, 2);
        assert_eq!(t.per_class["car"].1.objects, 1);
        assert_eq!(t.per_class["person"].0.over, 1);
    }

    #[test]
    fn instances_of_thing_classes() {
        let xyz: Vec<[f32; 3]> = (0..8).map(|i| [5.0, i as f32, 0.1 * i as f32]).collect();
        let labels = [
            pack_semantic(10, 1),
            pack_semantic(252, 1), // moving-car, same instance: the same car
            pack_semantic(30, 1),  // person 1: another object
            pack_semantic(40, 0),  // road
            pack_semantic(10, 0),  // a car point without instance: no object
            pack_semantic(50, 3),  // building with an id: stuff, no object
            pack_semantic(13, 2),  // bus: other-vehicle
            pack_semantic(30, 1),
        ];
        let truth = SweepTruth::from_instances(&xyz, &labels, &opts(1)).unwrap();
        let got: Vec<(&str, &[u32])> = truth.objects().iter().map(|o| (o.class.as_str(), &o.points[..])).collect();
        assert_eq!(got, [("car", &[0, 1][..]), ("other-vehicle", &[6][..]), ("person", &[2, 7][..])]);
        assert!((truth.objects()[2].heights[1] - (0.7f32 as f64 - 0.2f32 as f64)).abs() < 1e-12);
        assert_eq!(truth.objects()[2].heights[0], 0.0);
        let err = SweepTruth::from_instances(&xyz, &[pack_semantic(17, 0); 8], &opts(1)).unwrap_err();
        assert!(err.to_string().contains("17") && err.to_string().contains("known ids"), "{err}");
        assert!(SweepTruth::from_instances(&xyz, &labels[..3], &opts(1)).is_err());
    }

    #[test]
    fn ceiling_on_a_hand_tree() {
        // Sweep: 0..=3 object A, 4..=5 object B, 6 background next to B, 7
        // ground (not in the tree), 8..=9 object C split across roots, 10..=11
        // object D partly ground.
        let xyz: Vec<[f32; 3]> = vec![
            [10.0, 0.0, 1.0],
            [10.1, 0.0, 1.0],
            [10.2, 0.0, 1.0],
            [10.3, 0.0, 1.0],
            [20.0, 0.0, 1.0],
            [20.1, 0.0, 1.0],
            [20.2, 0.0, 1.0],
            [0.0, 0.0, -1.7],
            [30.0, 0.0, 1.0],
            [35.0, 0.0, 1.0],
            [40.0, 0.0, 1.0],
            [40.0, 0.0, 0.9],
        ];
        let objects = vec![
            obj("A", &[0, 1, 2, 3], &[1.0; 4]),
            obj("B", &[4, 5], &[1.0; 2]),
            obj("C", &[8, 9], &[1.0; 2]),
            obj("D", &[10, 11], &[1.0; 2]),
        ];
        let truth = SweepTruth::new(objects, &xyz, &opts(1)).unwrap();
        let kept: Vec<u32> = vec![0, 1, 2, 3, 4, 5, 6, 8, 9, 10];
        let kept_xyz: Vec<[f32; 3]> = kept.iter().map(|&i| xyz[i as usize]).collect();
        // Roots at 2 m: {A}, {B + 6}, {8}, {9}, {10}; at 0.05 m: every point alone.
        let h = HierarchyBuilder::new().eps(&[2.0, 0.05]).build(&kept_xyz).unwrap();
        let out = truth.ceiling(h.tree(), &kept, SweepMode::Strict).unwrap();
        let misses: Vec<Option<CeilingMiss>> = out.iter().map(|o| o.miss).collect();
        // B is 2 of 3 in its node: exactly 2/3 is pure enough.
        assert_eq!(misses, [None, None, Some(CeilingMiss::Split), Some(CeilingMiss::Lost)]);
        assert_eq!((out[0].node_size, out[1].node_size, out[3].lost), (4, 3, 1));
        let (all, near) = CeilingOutcome::counts(&out);
        assert_eq!((all.objects, all.lost, all.split, all.impure), (4, 1, 1, 0));
        assert_eq!(near.objects, 1);
        assert!((all.ceiling_pct() - 50.0).abs() < 1e-9);
        let t = CeilingOutcome::table(&out);
        assert_eq!((t.all.under, t.all.over), (0, 2));
        // One more background point in B's node: 2 of 4, impure.
        let mut more = xyz.clone();
        more.push([20.3, 0.0, 1.0]);
        let objects = truth.objects().to_vec();
        let truth2 = SweepTruth::new(objects, &more, &opts(1)).unwrap();
        let kept2: Vec<u32> = [0, 1, 2, 3, 4, 5, 6, 12, 8, 9, 10].to_vec();
        let kx: Vec<[f32; 3]> = kept2.iter().map(|&i| more[i as usize]).collect();
        let h2 = HierarchyBuilder::new().eps(&[2.0, 0.05]).build(&kx).unwrap();
        let out = truth2.ceiling(h2.tree(), &kept2, SweepMode::Strict).unwrap();
        assert_eq!(out[1].miss, Some(CeilingMiss::Impure));
        assert_eq!(out[1].node_size, 4);
        assert!(truth.ceiling(h.tree(), &kept[..3], SweepMode::Strict).is_err());
        assert!(truth.ceiling(h.tree(), &[0, 1, 2, 3, 4, 5, 6, 8, 9, 99], SweepMode::Strict).is_err());
        assert!(truth.ceiling(h.tree(), &[0, 1, 2, 3, 4, 5, 6, 8, 9, 9], SweepMode::Strict).is_err());
    }

    #[test]
    fn ceiling_counts_only_the_evaluation_cloud() {
        // B = {0, 1} and a floor point 2 of another object D in B's node:
        // strict sees 2 of 3 (fine) plus D's other point; trimmed drops it.
        let xyz: Vec<[f32; 3]> = vec![[10.0, 0.0, 1.0], [10.1, 0.0, 1.0], [10.2, 0.0, 0.5], [10.3, 0.0, 1.0]];
        let objects = vec![obj("B", &[0, 1], &[1.0; 2]), obj("D", &[2, 3], &[0.0, 1.0])];
        let truth = SweepTruth::new(objects, &xyz, &opts(1)).unwrap();
        let kept: Vec<u32> = vec![0, 1, 2, 3];
        let h = HierarchyBuilder::new().eps(&[1.0]).build(&xyz).unwrap();
        let strict = truth.ceiling(h.tree(), &kept, SweepMode::Strict).unwrap();
        assert_eq!(strict[0].miss, Some(CeilingMiss::Impure));
        let trimmed = truth.ceiling(h.tree(), &kept, SweepMode::Trimmed).unwrap();
        assert_eq!(trimmed[0].miss, None);
        assert_eq!(trimmed[0].node_size, 3);
    }
}
