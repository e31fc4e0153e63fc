//! Under- and over-segmentation error, the paper's protocol (Sec. V).
//!
//! For each ground-truth object `G`, the segment `C*` with the largest
//! intersection is its match (ties go to the smaller segment). The object is
//! under-segmented when `|C* ∩ G| / |C*| < 2/3` (the segment swallowed
//! something else) and over-segmented when `|C* ∩ G| / |G| < 1` (the object
//! was split). Objects with no point, and objects whose box shares points
//! with another box, are skipped; [`OverlapPolicy::IgnoreSharedPoints`]
//! instead keeps them and ignores only the shared points.
//!
//! Beside the error table: the EC(all)* oracle and ground-truth objectness
//! ([`oracle_outcomes`], [`node_objectness`]), instance-segmentation AP
//! ([`ApAccumulator`]), the worst-case IoU ([`worst_case_iou`]) and the
//! detector baselines ([`detection_labels`]).
//!
//! Whole sweeps, where no box removes the background first, have a
//! protocol of their own ([`SweepTruth`]): objects from boxes or per-point
//! instances, floor-trimmed and strict, and points that a method leaves
//! out of every segment (ground, cropped, unassigned) as a label of their
//! own.

mod ap;
mod detections;
mod groundtruth;
mod nodes;
mod sweep;
mod worst;

pub use ap::{ap_thresholds, ApAccumulator, ApParts, ApResult};
pub use detections::{detection_labels, Leftovers};
pub use groundtruth::{in_box, points_in_box, rectified, Foreground, GroundTruth};
pub use nodes::{node_objectness, oracle_outcomes};
pub use sweep::{
    CeilingCounts, CeilingMiss, CeilingOutcome, EvalSet, JudgedObject, SweepMode, SweepObject, SweepOptions,
    SweepOutcome, SweepTruth, FLOOR_HEIGHT, MIN_TRIMMED_POINTS,
};
pub use worst::worst_case_iou;

use std::collections::{BTreeMap, HashMap};

use crate::error::{Error, Result};

/// Under-segmentation threshold on `|C ∩ G| / |C|`.
pub const TAU_UNDER: f64 = 2.0 / 3.0;
/// Over-segmentation threshold on `|C ∩ G| / |G|`.
pub const TAU_OVER: f64 = 1.0;
/// The paper's "near" range (m).
pub const NEAR_RANGE: f32 = 15.0;

/// One ground-truth object, in the same point index space as the labels.
#[derive(Debug, Clone, PartialEq)]
pub struct GtObject {
    /// Class name (KITTI spelling).
    pub class: String,
    /// Indices of its points.
    pub points: Vec<u32>,
}

impl GtObject {
    /// The objects of a frame's ground truth, one per box, in box order.
    pub fn from_truth(gt: &crate::eval::GroundTruth) -> Vec<GtObject> {
        gt.boxes
            .iter()
            .zip(&gt.box_points)
            .map(|(b, p)| GtObject { class: b.class.clone(), points: p.clone() })
            .collect()
    }
}

/// What to do with objects whose boxes share points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OverlapPolicy {
    /// Skip such objects (the paper's protocol).
    #[default]
    SkipObject,
    /// Keep them; the shared points count for no object and no segment.
    IgnoreSharedPoints,
}

/// The verdict on one ground-truth object.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Index of the object in the input list.
    pub object: usize,
    /// Class name.
    pub class: String,
    /// Range of the object's point centroid from the sensor (m, 3-D norm).
    pub range: f32,
    /// Label of the matched segment.
    pub segment: u32,
    /// `|C* ∩ G|`.
    pub intersection: usize,
    /// `|C*|` (shared points excluded under `IgnoreSharedPoints`).
    pub segment_size: usize,
    /// `|G|`.
    pub object_size: usize,
    /// `|C* ∩ G| / |C*| < 2/3`.
    pub under: bool,
    /// `|C* ∩ G| / |G| < 1`.
    pub over: bool,
}

/// Matches every ground-truth object to a segment of `labels` (one label per
/// point) and judges it. Skipped objects yield no outcome.
pub fn evaluate(labels: &[u32], xyz: &[[f32; 3]], gt: &[GtObject], policy: OverlapPolicy) -> Result<Vec<Outcome>> {
    if labels.len() != xyz.len() {
        return Err(Error::invalid(
            "labels",
            format!("expected one label per point ({}), got {}", xyz.len(), labels.len()),
        ));
    }
    let n = labels.len();
    let mut owners = vec![0u8; n];
    for (k, g) in gt.iter().enumerate() {
        for &p in &g.points {
            let slot = owners
                .get_mut(p as usize)
                .ok_or_else(|| Error::invalid("ground truth", format!("object {k} has point {p} outside 0..{n}")))?;
            *slot = slot.saturating_add(1);
        }
    }
    let shared = |p: u32| owners[p as usize] > 1;
    let mut seg_size: HashMap<u32, usize> = HashMap::new();
    for (i, &l) in labels.iter().enumerate() {
        if policy == OverlapPolicy::SkipObject || owners[i] <= 1 {
            *seg_size.entry(l).or_default() += 1;
        }
    }
    let mut out = Vec::new();
    for (k, g) in gt.iter().enumerate() {
        let has_shared = g.points.iter().any(|&p| shared(p));
        if has_shared && policy == OverlapPolicy::SkipObject {
            continue;
        }
        let pts: Vec<u32> = g.points.iter().copied().filter(|&p| !shared(p)).collect();
        if pts.is_empty() {
            continue;
        }
        let mut inter: HashMap<u32, usize> = HashMap::new();
        let mut c = [0f64; 3];
        for &p in &pts {
            *inter.entry(labels[p as usize]).or_default() += 1;
            for (a, v) in c.iter_mut().zip(xyz[p as usize]) {
                *a += v as f64;
            }
        }
        let (segment, intersection) = inter
            .iter()
            .map(|(&l, &i)| (l, i))
            .max_by(|a, b| a.1.cmp(&b.1).then(seg_size[&b.0].cmp(&seg_size[&a.0])).then(b.0.cmp(&a.0)))
            .unwrap_or((0, 0));
        let segment_size = seg_size[&segment];
        let m = pts.len() as f64;
        let range = ((c[0] / m).powi(2) + (c[1] / m).powi(2) + (c[2] / m).powi(2)).sqrt() as f32;
        out.push(Outcome {
            object: k,
            class: g.class.clone(),
            range,
            segment,
            intersection,
            segment_size,
            object_size: pts.len(),
            under: (intersection as f64) < TAU_UNDER * segment_size as f64,
            over: (intersection as f64) < TAU_OVER * pts.len() as f64,
        });
    }
    Ok(out)
}

/// Counts behind one row of the error table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counts {
    /// Objects judged.
    pub objects: usize,
    /// Under-segmented objects.
    pub under: usize,
    /// Over-segmented objects.
    pub over: usize,
}

impl Counts {
    fn add(&mut self, under: bool, over: bool) {
        self.objects += 1;
        self.under += under as usize;
        self.over += over as usize;
    }

    /// Under-segmentation error in percent.
    pub fn under_pct(&self) -> f64 {
        pct(self.under, self.objects)
    }

    /// Over-segmentation error in percent.
    pub fn over_pct(&self) -> f64 {
        pct(self.over, self.objects)
    }

    /// Total error (under + over) in percent.
    pub fn total_pct(&self) -> f64 {
        self.under_pct() + self.over_pct()
    }

    /// Adds another count (frames are summed, never averaged).
    pub fn merge(&mut self, other: &Counts) {
        self.objects += other.objects;
        self.under += other.under;
        self.over += other.over;
    }
}

fn pct(k: usize, n: usize) -> f64 {
    if n == 0 {
        0.0
    } else {
        100.0 * k as f64 / n as f64
    }
}

/// The paper's Table I for one method: all objects and those within
/// [`NEAR_RANGE`], overall and per class.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ErrorTable {
    /// All objects.
    pub all: Counts,
    /// Objects within 15 m.
    pub near: Counts,
    /// Per class: (all, near).
    pub per_class: BTreeMap<String, (Counts, Counts)>,
}

impl ErrorTable {
    /// The table of a set of outcomes (one frame or many).
    pub fn from_outcomes<'a>(outcomes: impl IntoIterator<Item = &'a Outcome>) -> Self {
        let mut t = ErrorTable::default();
        for o in outcomes {
            t.add(&o.class, o.range, o.under, o.over);
        }
        t
    }

    /// Counts one judged object of class `class` whose points' centroid is
    /// `range` from the sensor.
    pub fn add(&mut self, class: &str, range: f32, under: bool, over: bool) {
        let near = range <= NEAR_RANGE;
        self.all.add(under, over);
        let e = self.per_class.entry(class.to_string()).or_default();
        e.0.add(under, over);
        if near {
            self.near.add(under, over);
            e.1.add(under, over);
        }
    }

    /// Adds another table (another frame).
    pub fn merge(&mut self, other: &ErrorTable) {
        self.all.merge(&other.all);
        self.near.merge(&other.near);
        for (k, v) in &other.per_class {
            let e = self.per_class.entry(k.clone()).or_default();
            e.0.merge(&v.0);
            e.1.merge(&v.1);
        }
    }

    /// Mean total error over the classes that have objects (all, near).
    pub fn class_mean_total(&self) -> (f64, f64) {
        let mean = |pick: fn(&(Counts, Counts)) -> Counts| {
            let v: Vec<f64> =
                self.per_class.values().map(pick).filter(|c| c.objects > 0).map(|c| c.total_pct()).collect();
            if v.is_empty() {
                0.0
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        };
        (mean(|c| c.0), mean(|c| c.1))
    }
}

/// Marks a point inside several ground-truth boxes.
pub(crate) const SHARED: i32 = -2;

/// Per-point object index for node and segment statistics: the object when
/// the point belongs to exactly one, [`SHARED`] when to several, -1 when to
/// none.
pub(crate) fn instance_of(gt: &[GtObject], n: usize) -> Result<Vec<i32>> {
    let mut inst = vec![-1i32; n];
    for (k, g) in gt.iter().enumerate() {
        for &p in &g.points {
            let slot = inst
                .get_mut(p as usize)
                .ok_or_else(|| Error::invalid("ground truth", format!("object {k} has point {p} outside 0..{n}")))?;
            *slot = if *slot == -1 { k as i32 } else { SHARED };
        }
    }
    Ok(inst)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn gt(class: &str, pts: &[u32]) -> GtObject {
        GtObject { class: class.into(), points: pts.to_vec() }
    }

    #[test]
    fn under_over_and_ties() {
        let xyz = vec![[1.0, 0.0, 0.0]; 10];
        // Object A = {0,1,2}, B = {3,4}; segment 7 = {0,1,2,3,4}: both
        // under-segmented; C = {5,6} split over segments 8 and 9 evenly,
        // the tie goes to the smaller segment (9 = {6}).
        let labels = [7, 7, 7, 7, 7, 8, 9, 8, 8, 8];
        let objs = [gt("Car", &[0, 1, 2]), gt("Car", &[3, 4]), gt("Pedestrian", &[5, 6])];
        let out = evaluate(&labels, &xyz, &objs, OverlapPolicy::SkipObject).unwrap();
        assert!(out[0].under && !out[0].over);
        assert!(out[1].under && !out[1].over);
        assert_eq!(out[2].segment, 9);
        assert!(!out[2].under && out[2].over);
        let t = ErrorTable::from_outcomes(&out);
        assert_eq!(t.all, Counts { objects: 3, under: 2, over: 1 });
        assert_eq!(t.near.objects, 3);
        assert!((t.class_mean_total().0 - (100.0 + 100.0) / 2.0).abs() < 1e-9);
    }

    #[test]
    fn exact_two_thirds_is_not_under() {
        let xyz = vec![[20.0, 0.0, 0.0]; 3];
        let out = evaluate(&[0, 0, 0], &xyz, &[gt("Car", &[0, 1])], OverlapPolicy::SkipObject).unwrap();
        assert!(!out[0].under && !out[0].over);
        let t = ErrorTable::from_outcomes(&out);
        assert_eq!(t.near.objects, 0);
    }

    #[test]
    fn overlapping_boxes() {
        let xyz = vec![[1.0, 0.0, 0.0]; 4];
        let objs = [gt("Car", &[0, 1, 2]), gt("Car", &[2, 3]), gt("Van", &[])];
        let labels = [0, 0, 1, 1];
        assert!(evaluate(&labels, &xyz, &objs, OverlapPolicy::SkipObject).unwrap().is_empty());
        let out = evaluate(&labels, &xyz, &objs, OverlapPolicy::IgnoreSharedPoints).unwrap();
        assert_eq!(out.len(), 2);
        assert!(out.iter().all(|o| !o.under && !o.over), "{out:?}");
        assert!(evaluate(&labels[..3], &xyz, &objs, OverlapPolicy::SkipObject).is_err());
    }
}
