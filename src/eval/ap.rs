//! Instance-segmentation average precision over IoU 0.5:0.05:0.95.

use std::collections::BTreeMap;

use super::{instance_of, GtObject, OverlapPolicy, SHARED};
use crate::error::{Error, Result};

/// IoU thresholds of the instance-segmentation AP: 0.50, 0.55, ..., 0.95.
pub fn ap_thresholds() -> Vec<f64> {
    (0..10).map(|k| 0.5 + 0.05 * k as f64).collect()
}

/// Instance-segmentation average precision over frames, as COCO computes
/// it for masks: predictions of all frames ranked by score; at each IoU
/// threshold a prediction is a true positive when it matches a still
/// unmatched object with IoU >= the threshold (the best such IoU), ignored
/// when it instead matches an object the protocol skips (empty, or sharing
/// points with another box), a false positive otherwise. AP is the 101-point
/// interpolated area under precision-recall, averaged over thresholds. Per
/// class, a prediction belongs to the class of the object it shares most
/// points with; predictions touching no object count against the overall
/// AP only.
#[derive(Debug, Clone)]
pub struct ApAccumulator {
    /// Per threshold: (score, outcome) of every prediction.
    records: Vec<Vec<(f32, ApMatch)>>,
    /// Objects that can be found, per class.
    objects: BTreeMap<String, usize>,
}

#[derive(Debug, Clone, PartialEq)]
enum ApMatch {
    Tp(String),
    Fp(Option<String>),
    Ignored,
}

/// One prediction as matching sees it.
struct Pred {
    score: f32,
    /// Points counted (shared ones left out under `IgnoreSharedPoints`).
    size: usize,
    /// (object, intersection) with the objects it touches.
    per: Vec<(usize, usize)>,
    /// Best IoU with a skipped object, on full point sets.
    ignorable: f64,
}

fn bump(per: &mut Vec<(usize, usize)>, k: usize) {
    match per.iter_mut().find(|e| e.0 == k) {
        Some(e) => e.1 += 1,
        None => per.push((k, 1)),
    }
}

/// [`ApAccumulator`] state as plain values: (objects per class, per
/// threshold (score, outcome, class) records).
pub type ApParts = (Vec<(String, usize)>, Vec<Vec<(f32, u8, Option<String>)>>);

/// AP overall and per class, in percent.
#[derive(Debug, Clone, PartialEq)]
pub struct ApResult {
    /// Mean over the thresholds.
    pub ap: f64,
    /// AP at each threshold, `(threshold, ap)`.
    pub per_threshold: Vec<(f64, f64)>,
    /// Mean-over-thresholds AP per class.
    pub per_class: BTreeMap<String, f64>,
}

impl Default for ApAccumulator {
    fn default() -> Self {
        ApAccumulator { records: vec![Vec::new(); ap_thresholds().len()], objects: BTreeMap::new() }
    }
}

impl ApAccumulator {
    /// An empty accumulator.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one frame: its predicted segments (point indices, score) and its
    /// objects, over `num_points` points.
    pub fn add_frame(
        &mut self,
        segments: &[(Vec<u32>, f32)],
        gt: &[GtObject],
        num_points: usize,
        policy: OverlapPolicy,
    ) -> Result<()> {
        let inst = instance_of(gt, num_points)?;
        let ignore_shared = policy == OverlapPolicy::IgnoreSharedPoints;
        let mut size = vec![0usize; gt.len()];
        let mut skipped = vec![false; gt.len()];
        for (k, g) in gt.iter().enumerate() {
            for &p in &g.points {
                match inst[p as usize] {
                    SHARED => skipped[k] |= !ignore_shared,
                    _ => size[k] += 1,
                }
            }
            skipped[k] |= size[k] == 0;
        }
        // Validate everything before recording anything, so a bad frame
        // leaves the accumulator as it was.
        // Every box a point lies in, for the IoU with skipped objects, which
        // keep their full point sets.
        let mut owners: Vec<Vec<u32>> = vec![Vec::new(); num_points];
        for (k, g) in gt.iter().enumerate().filter(|(k, _)| skipped[*k]) {
            for &p in &g.points {
                owners[p as usize].push(k as u32);
            }
        }
        let mut preds: Vec<Pred> = Vec::with_capacity(segments.len());
        for (pts, score) in segments {
            if !score.is_finite() {
                return Err(Error::invalid("scores", format!("expected finite segment scores, got {score}")));
            }
            let mut per: Vec<(usize, usize)> = Vec::new();
            let mut skipped_per: Vec<(usize, usize)> = Vec::new();
            let mut n = 0;
            for &p in pts {
                let i = *inst
                    .get(p as usize)
                    .ok_or_else(|| Error::invalid("segments", format!("point {p} outside 0..{num_points}")))?;
                for &k in &owners[p as usize] {
                    bump(&mut skipped_per, k as usize);
                }
                if i == SHARED && ignore_shared {
                    continue;
                }
                n += 1;
                if i >= 0 {
                    bump(&mut per, i as usize);
                }
            }
            let ignorable = skipped_per
                .iter()
                .map(|&(k, c)| c as f64 / (pts.len() + gt[k].points.len() - c) as f64)
                .fold(0.0, f64::max);
            preds.push(Pred { score: *score, size: n, per, ignorable });
        }
        for (k, g) in gt.iter().enumerate() {
            if !skipped[k] {
                *self.objects.entry(g.class.clone()).or_default() += 1;
            }
        }
        preds.sort_by(|a, b| b.score.total_cmp(&a.score));
        for (t, thr) in ap_thresholds().into_iter().enumerate() {
            let mut taken = vec![false; gt.len()];
            for p in &preds {
                let iou = |&(k, c): &(usize, usize)| c as f64 / (p.size + size[k] - c) as f64;
                let best_free = p
                    .per
                    .iter()
                    .filter(|e| !skipped[e.0] && !taken[e.0] && iou(e) >= thr)
                    .max_by(|a, b| iou(a).total_cmp(&iou(b)));
                let outcome = if let Some(&(k, _)) = best_free {
                    taken[k] = true;
                    ApMatch::Tp(gt[k].class.clone())
                } else if p.ignorable >= thr {
                    ApMatch::Ignored
                } else {
                    ApMatch::Fp(p.per.iter().max_by_key(|e| e.1).map(|e| gt[e.0].class.clone()))
                };
                self.records[t].push((p.score, outcome));
            }
        }
        Ok(())
    }

    /// Appends another accumulator's frames after this one's, as if they
    /// had been added here in that order: frames evaluated apart (other
    /// processes, other machines) merge into the AP of the whole set.
    pub fn merge(&mut self, other: &ApAccumulator) {
        for (mine, theirs) in self.records.iter_mut().zip(&other.records) {
            mine.extend(theirs.iter().cloned());
        }
        for (class, n) in &other.objects {
            *self.objects.entry(class.clone()).or_default() += n;
        }
    }

    /// The state as plain values, to store it or send it to another process
    /// (Python pickles it): the countable objects per class, and per
    /// threshold every prediction's (score, outcome, class), the outcome 0
    /// for a true positive, 1 a false positive, 2 ignored.
    pub fn to_parts(&self) -> ApParts {
        let records = self
            .records
            .iter()
            .map(|rec| {
                rec.iter()
                    .map(|(score, m)| match m {
                        ApMatch::Tp(c) => (*score, 0, Some(c.clone())),
                        ApMatch::Fp(c) => (*score, 1, c.clone()),
                        ApMatch::Ignored => (*score, 2, None),
                    })
                    .collect()
            })
            .collect();
        (self.objects.iter().map(|(c, &n)| (c.clone(), n)).collect(), records)
    }

    /// The inverse of [`ApAccumulator::to_parts`]; rejects a state of the
    /// wrong shape rather than guessing.
    pub fn from_parts(parts: ApParts) -> Result<Self> {
        let (objects, records) = parts;
        if records.len() != ap_thresholds().len() {
            return Err(Error::invalid(
                "state",
                format!("expected records for {} thresholds, got {}", ap_thresholds().len(), records.len()),
            ));
        }
        let records = records
            .into_iter()
            .map(|rec| {
                rec.into_iter()
                    .map(|(score, kind, class)| match (kind, class) {
                        (0, Some(c)) => Ok((score, ApMatch::Tp(c))),
                        (1, c) => Ok((score, ApMatch::Fp(c))),
                        (2, None) => Ok((score, ApMatch::Ignored)),
                        (k, c) => Err(Error::invalid("state", format!("bad record outcome {k} with class {c:?}"))),
                    })
                    .collect::<Result<Vec<_>>>()
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(ApAccumulator { records, objects: objects.into_iter().collect() })
    }

    /// The AP of everything added so far.
    pub fn result(&self) -> ApResult {
        let thresholds = ap_thresholds();
        let total: usize = self.objects.values().sum();
        let per_threshold: Vec<(f64, f64)> = thresholds
            .iter()
            .zip(&self.records)
            .map(|(&thr, rec)| (thr, interpolated_ap(rec, total, |_| true)))
            .collect();
        let ap = per_threshold.iter().map(|x| x.1).sum::<f64>() / thresholds.len() as f64;
        let per_class = self
            .objects
            .iter()
            .map(|(class, &count)| {
                let in_class = |m: &ApMatch| matches!(m, ApMatch::Tp(c) | ApMatch::Fp(Some(c)) if c == class);
                let sum: f64 = self.records.iter().map(|rec| interpolated_ap(rec, count, in_class)).sum();
                (class.clone(), sum / thresholds.len() as f64)
            })
            .collect();
        ApResult { ap, per_threshold, per_class }
    }
}

/// 101-point interpolated AP (percent) of the records `keep` selects,
/// ranked by score (stable: equal scores keep their order).
fn interpolated_ap(records: &[(f32, ApMatch)], positives: usize, keep: impl Fn(&ApMatch) -> bool) -> f64 {
    if positives == 0 {
        return 0.0;
    }
    let mut rec: Vec<&(f32, ApMatch)> = records.iter().filter(|r| r.1 != ApMatch::Ignored && keep(&r.1)).collect();
    rec.sort_by(|a, b| b.0.total_cmp(&a.0));
    let (mut tp, mut fp) = (0usize, 0usize);
    let mut curve: Vec<(f64, f64)> = Vec::with_capacity(rec.len());
    for r in rec {
        match r.1 {
            ApMatch::Tp(_) => tp += 1,
            _ => fp += 1,
        }
        curve.push((tp as f64 / positives as f64, tp as f64 / (tp + fp) as f64));
    }
    // Precision made monotone from the right, then read at 101 recalls.
    for k in (0..curve.len().saturating_sub(1)).rev() {
        curve[k].1 = curve[k].1.max(curve[k + 1].1);
    }
    let mut sum = 0.0;
    let mut j = 0;
    for step in 0..=100 {
        let r = step as f64 / 100.0;
        while j < curve.len() && curve[j].0 < r - 1e-12 {
            j += 1;
        }
        if j < curve.len() {
            sum += curve[j].1;
        }
    }
    100.0 * sum / 101.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::tests::gt;

    #[test]
    fn merge_equals_adding_in_order_and_parts_round_trip() {
        let a = [gt("Car", &[0, 1, 2, 3]), gt("Pedestrian", &[4, 5])];
        let b = [gt("Car", &[0, 1, 2])];
        let fa: [(Vec<u32>, f32); 2] = [(vec![0, 1, 2], 0.7), (vec![3, 4, 5], 0.4)];
        let fb: [(Vec<u32>, f32); 2] = [(vec![0, 1, 2], 0.7), (vec![3], 0.9)];
        let mut whole = ApAccumulator::new();
        whole.add_frame(&fa, &a, 6, OverlapPolicy::SkipObject).unwrap();
        whole.add_frame(&fb, &b, 4, OverlapPolicy::SkipObject).unwrap();
        let (mut first, mut second) = (ApAccumulator::new(), ApAccumulator::new());
        first.add_frame(&fa, &a, 6, OverlapPolicy::SkipObject).unwrap();
        second.add_frame(&fb, &b, 4, OverlapPolicy::SkipObject).unwrap();
        first.merge(&second);
        assert_eq!(first.records, whole.records);
        assert_eq!(first.objects, whole.objects);
        assert_eq!(first.result(), whole.result());
        let back = ApAccumulator::from_parts(whole.to_parts()).unwrap();
        assert_eq!(back.records, whole.records);
        assert_eq!(back.objects, whole.objects);
        assert!(ApAccumulator::from_parts((vec![], vec![])).is_err());
    }

    #[test]
    fn perfect_ranked_and_partial_predictions() {
        let objs = [gt("Car", &[0, 1, 2, 3]), gt("Pedestrian", &[4, 5])];
        let mut perfect = ApAccumulator::new();
        perfect.add_frame(&[(vec![0, 1, 2, 3], 0.9), (vec![4, 5], 0.8)], &objs, 6, OverlapPolicy::SkipObject).unwrap();
        let r = perfect.result();
        assert!((r.ap - 100.0).abs() < 1e-9, "{r:?}");
        assert!((r.per_class["Pedestrian"] - 100.0).abs() < 1e-9);
        // A false positive ranked above the only true positive: precision
        // 1/2 at full recall, at every threshold.
        let mut ranked = ApAccumulator::new();
        ranked.add_frame(&[(vec![0], 0.9), (vec![0, 1, 2, 3], 0.5)], &objs[..1], 6, OverlapPolicy::SkipObject).unwrap();
        assert!((ranked.result().ap - 50.0).abs() < 1e-9);
        // IoU 3/4 counts up to the 0.75 threshold: 6 of 10 thresholds.
        let mut partial = ApAccumulator::new();
        partial.add_frame(&[(vec![0, 1, 2], 0.9)], &objs[..1], 6, OverlapPolicy::SkipObject).unwrap();
        assert!((partial.result().ap - 60.0).abs() < 1e-9);
        // A bad frame is refused whole.
        assert!(partial.add_frame(&[(vec![9], 0.5)], &objs[..1], 6, OverlapPolicy::SkipObject).is_err());
        assert!((partial.result().ap - 60.0).abs() < 1e-9);
    }

    #[test]
    fn skipped_objects_neither_count_nor_penalise() {
        // Two boxes sharing point 2: both skipped under the paper protocol.
        let objs = [gt("Car", &[0, 1, 2]), gt("Car", &[2, 3]), gt("Van", &[4, 5])];
        let mut acc = ApAccumulator::new();
        acc.add_frame(&[(vec![0, 1, 2], 0.9), (vec![4, 5], 0.5)], &objs, 6, OverlapPolicy::SkipObject).unwrap();
        let r = acc.result();
        assert!((r.ap - 100.0).abs() < 1e-9, "{r:?}");
        assert_eq!(r.per_class.keys().collect::<Vec<_>>(), ["Van"]);
    }
}
