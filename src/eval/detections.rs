//! Detections as segmentations: the paper's "Detector" and "Detector++"
//! baselines, which turn a 3D detector's boxes into a point segmentation.

use std::collections::HashMap;

use crate::cloud::PointCloud;
use crate::error::{Error, Result};
use crate::eval::{in_box, rectified};
use crate::io::kitti::{Calib, Label};
use crate::segment::cluster::euclidean_clusters;

/// How leftover points (inside no detection) are segmented.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Leftovers {
    /// "Detector": all leftover points form one segment.
    OneSegment,
    /// "Detector++": leftovers are clustered by Euclidean clustering at
    /// `eps`; a cluster within `eps` of a detection's points joins the
    /// nearest such detection, the others stay segments of their own.
    Cluster {
        /// The clustering and merging distance (m).
        eps: f32,
    },
}

/// Per-point segment labels from `detections` (KITTI result boxes, the
/// 16th field being the score; DontCare ignored): boxes claim their points
/// in descending score order, so a point inside two boxes goes to the more
/// confident one; leftovers are handled per `leftovers`. Labels are dense:
/// detection segments first (in score order, empty ones skipped), then the
/// leftover segments.
pub fn detection_labels(
    cloud: &PointCloud,
    detections: &[Label],
    calib: &Calib,
    leftovers: Leftovers,
) -> Result<Vec<u32>> {
    if let Leftovers::Cluster { eps } = leftovers {
        if !(eps.is_finite() && eps > 0.0) {
            return Err(Error::invalid("eps", format!("expected a positive distance, got {eps}")));
        }
    }
    let rect = rectified(cloud, calib);
    let mut order: Vec<&Label> = detections.iter().filter(|d| !d.is_dontcare()).collect();
    order.sort_by(|a, b| b.score.unwrap_or(0.0).total_cmp(&a.score.unwrap_or(0.0)));
    let n = cloud.len();
    let mut labels = vec![u32::MAX; n];
    let mut next = 0u32;
    for det in order {
        let mut any = false;
        for (i, p) in rect.iter().enumerate() {
            if labels[i] == u32::MAX && in_box(*p, det) {
                labels[i] = next;
                any = true;
            }
        }
        next += any as u32;
    }
    let rest: Vec<u32> = (0..n as u32).filter(|&i| labels[i as usize] == u32::MAX).collect();
    if rest.is_empty() {
        return Ok(labels);
    }
    match leftovers {
        Leftovers::OneSegment => {
            for &i in &rest {
                labels[i as usize] = next;
            }
        }
        Leftovers::Cluster { eps } => {
            let xyz = cloud.xyz_vec();
            let rest_xyz: Vec<[f32; 3]> = rest.iter().map(|&i| xyz[i as usize]).collect();
            let clusters = euclidean_clusters(&rest_xyz, eps)?;
            let k = clusters.iter().max().map_or(0, |m| m + 1) as usize;
            // Nearest detected point within eps for each cluster, through a
            // grid of cell side eps over the detected points.
            let cell = |p: &[f32; 3]| p.map(|v| (v / eps).floor() as i64);
            let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
            for (i, p) in xyz.iter().enumerate().filter(|(i, _)| labels[*i] != u32::MAX) {
                grid.entry(cell(p)).or_default().push(i as u32);
            }
            let eps2 = (eps as f64) * (eps as f64);
            let mut target: Vec<Option<(f64, u32)>> = vec![None; k];
            for (j, p) in rest_xyz.iter().enumerate() {
                let c = cell(p);
                for d in 0..27i64 {
                    let key = [c[0] + d % 3 - 1, c[1] + (d / 3) % 3 - 1, c[2] + d / 9 - 1];
                    for &q in grid.get(&key).into_iter().flatten() {
                        let d2 = crate::segment::cluster::dist2(p, &xyz[q as usize]);
                        let t = &mut target[clusters[j] as usize];
                        if d2 <= eps2 && t.is_none_or(|(best, _)| d2 < best) {
                            *t = Some((d2, labels[q as usize]));
                        }
                    }
                }
            }
            let mut own = vec![u32::MAX; k];
            for (j, &i) in rest.iter().enumerate() {
                let c = clusters[j] as usize;
                labels[i as usize] = match target[c] {
                    Some((_, det)) => det,
                    None => {
                        if own[c] == u32::MAX {
                            own[c] = next;
                            next += 1;
                        }
                        own[c]
                    }
                };
            }
        }
    }
    Ok(labels)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{nominal_calib, object_label, ObjectClass, SimObject};

    fn scene() -> (PointCloud, Vec<Label>, Calib) {
        let mut rng = crate::Rng::new(3);
        let calib = nominal_calib();
        let objs = [
            SimObject::new(ObjectClass::Car, [10.0, 0.0, -1.7], [4.0, 2.0, 1.5], 0.0, &mut rng),
            SimObject::new(ObjectClass::Car, [20.0, 5.0, -1.7], [4.0, 2.0, 1.5], 0.0, &mut rng),
        ];
        let labels: Vec<Label> = objs.iter().map(|o| object_label(o, &calib)).collect();
        // Points: inside each box, and a stray pair far away.
        let pts = [
            [10.0, 0.0, -1.0],
            [11.0, 0.5, -1.0],
            [20.0, 5.0, -1.0],
            [21.9, 5.0, -1.0],
            [40.0, 0.0, -1.0],
            [40.5, 0.0, -1.0],
        ];
        (PointCloud::from_xyz(&pts, "test").unwrap(), labels, calib)
    }

    #[test]
    fn boxes_claim_points_in_score_order() {
        let (cloud, mut dets, calib) = scene();
        dets[0].score = Some(0.2);
        dets[1].score = Some(0.9);
        let l = detection_labels(&cloud, &dets, &calib, Leftovers::OneSegment).unwrap();
        assert_eq!(l, vec![1, 1, 0, 0, 2, 2]);
    }

    #[test]
    fn plus_merges_near_leftovers_and_keeps_far_ones() {
        let (cloud, mut dets, calib) = scene();
        // A detection too short for its car: the point at x = 21.9 escapes it
        // but lies within 2 m of the detected points, so Detector++ merges it.
        dets[1].dimensions[2] = 2.0;
        let plain = detection_labels(&cloud, &dets, &calib, Leftovers::OneSegment).unwrap();
        assert_eq!(plain[3], plain[4]);
        let plus = detection_labels(&cloud, &dets, &calib, Leftovers::Cluster { eps: 2.0 }).unwrap();
        assert_eq!(plus[3], plus[2]);
        assert_eq!(plus[4], plus[5]);
        assert_ne!(plus[4], plus[2]);
        assert!(detection_labels(&cloud, &dets, &calib, Leftovers::Cluster { eps: 0.0 }).is_err());
    }
}
