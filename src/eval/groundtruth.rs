//! Ground truth as the paper evaluates it: points inside each 3D box.
//!
//! Velodyne points are moved into rectified camera coordinates with
//! `R0_rect * Tr_velo_to_cam` (the authors' scripts skip `R0_rect`; we do
//! not), then into each box's frame: translate by the box's bottom centre,
//! rotate by `-rotation_y` about the camera y axis. A point is inside when
//! `|x| <= l/2`, `|z| <= w/2` and `-h <= y <= 0` (y points down, so the box
//! spans from its bottom face up). All of it is computed in `f64`.

use crate::cloud::PointCloud;
use crate::error::{Error, Result};
use crate::io::kitti::{Calib, Label};

/// Per-box point sets of one cloud, and what follows from them.
///
/// Boxes are the labels that are not DontCare, in label order; box `k`'s
/// points are `box_points[k]`, ascending indices into the cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundTruth {
    /// The boxes (class name, geometry), DontCare removed.
    pub boxes: Vec<Label>,
    /// For each box, its position in the label list it came from.
    pub label_index: Vec<u32>,
    /// For each box, the indices of the points inside it, ascending.
    pub box_points: Vec<Vec<u32>>,
    /// For each point, the box it belongs to, or -1 for background. A point
    /// inside several boxes gets the lowest box index; [`Self::shared`] lists
    /// such points and [`Self::box_points`] keeps every membership.
    pub point_instance: Vec<i32>,
    /// Indices of the points inside two or more boxes, ascending.
    pub shared: Vec<u32>,
    /// For each box, whether it shares a point with another box. The paper
    /// protocol skips such objects.
    pub overlapping: Vec<bool>,
    /// For each box, whether it holds no point. The protocol skips these.
    pub empty: Vec<bool>,
}

/// The foreground of a cloud: the points inside any box, with the ground
/// truth re-indexed onto it.
#[derive(Debug, Clone, PartialEq)]
pub struct Foreground {
    /// The foreground points, in their original order.
    pub cloud: PointCloud,
    /// The ground truth with indices into [`Foreground::cloud`].
    pub truth: GroundTruth,
    /// For each foreground point, its index in the original cloud.
    pub indices: Vec<u32>,
}

/// True when `p` (rectified camera coordinates) is inside `label`'s 3D box.
pub fn in_box(p: [f64; 3], label: &Label) -> bool {
    let frame = BoxFrame::new(label);
    frame.contains(p)
}

/// Indices of the points of `rect` (rectified camera coordinates) inside
/// `label`'s 3D box, ascending.
pub fn points_in_box(rect: &[[f64; 3]], label: &Label) -> Vec<u32> {
    let frame = BoxFrame::new(label);
    (0..rect.len()).filter(|&i| frame.contains(rect[i])).map(|i| i as u32).collect()
}

/// The cloud in rectified camera coordinates (`f64`).
pub fn rectified(cloud: &PointCloud, calib: &Calib) -> Vec<[f64; 3]> {
    let m = calib.velo_to_rect_matrix();
    crate::parallel::map(cloud.points(), |p| {
        crate::io::kitti::apply_transform(&m, [p[0] as f64, p[1] as f64, p[2] as f64])
    })
}

/// A box's pose, precomputed once for all points.
struct BoxFrame {
    loc: [f64; 3],
    cos: f64,
    sin: f64,
    half_l: f64,
    half_w: f64,
    h: f64,
}

impl BoxFrame {
    fn new(label: &Label) -> Self {
        let [h, w, l] = label.dimensions;
        BoxFrame {
            loc: label.location,
            cos: label.rotation_y.cos(),
            sin: label.rotation_y.sin(),
            half_l: l / 2.0,
            half_w: w / 2.0,
            h,
        }
    }

    fn contains(&self, p: [f64; 3]) -> bool {
        let dx = p[0] - self.loc[0];
        let dy = p[1] - self.loc[1];
        let dz = p[2] - self.loc[2];
        // The transpose of R_y(rotation_y), which maps the box frame to camera.
        let x = self.cos * dx - self.sin * dz;
        let z = self.sin * dx + self.cos * dz;
        x.abs() <= self.half_l && z.abs() <= self.half_w && -self.h <= dy && dy <= 0.0
    }
}

impl GroundTruth {
    /// The ground truth of `cloud` (velodyne coordinates) for `labels`;
    /// DontCare labels are left out.
    pub fn compute(cloud: &PointCloud, labels: &[Label], calib: &Calib) -> Self {
        let rect = rectified(cloud, calib);
        let (label_index, boxes): (Vec<u32>, Vec<Label>) =
            labels.iter().enumerate().filter(|(_, l)| !l.is_dontcare()).map(|(i, l)| (i as u32, l.clone())).unzip();
        let box_points = crate::parallel::map(&boxes, |b| points_in_box(&rect, b));
        Self::from_box_points(boxes, label_index, box_points, cloud.len())
    }

    /// Assembles the ground truth from per-box point sets (ascending indices
    /// below `num_points`), deriving the per-point ids and the flags.
    ///
    /// # Panics
    /// When a point index is `num_points` or more: callers build the sets
    /// from the cloud itself, so such an index is a bug, not bad input.
    pub fn from_box_points(
        boxes: Vec<Label>,
        label_index: Vec<u32>,
        box_points: Vec<Vec<u32>>,
        num_points: usize,
    ) -> Self {
        let mut point_instance = vec![-1i32; num_points];
        let mut count = vec![0u8; num_points];
        for (k, pts) in box_points.iter().enumerate() {
            for &i in pts {
                let i = i as usize;
                if point_instance[i] < 0 {
                    point_instance[i] = k as i32;
                }
                count[i] = count[i].saturating_add(1);
            }
        }
        let shared: Vec<u32> = (0..num_points).filter(|&i| count[i] > 1).map(|i| i as u32).collect();
        let overlapping = box_points.iter().map(|pts| pts.iter().any(|&i| count[i as usize] > 1)).collect();
        let empty = box_points.iter().map(|pts| pts.is_empty()).collect();
        GroundTruth { boxes, label_index, box_points, point_instance, shared, overlapping, empty }
    }

    /// Number of points of the cloud this ground truth describes.
    pub fn num_points(&self) -> usize {
        self.point_instance.len()
    }

    /// Number of boxes.
    pub fn num_boxes(&self) -> usize {
        self.boxes.len()
    }

    /// True for a box the paper protocol evaluates: it holds points and
    /// shares none with another box.
    pub fn is_evaluable(&self, k: usize) -> bool {
        !self.empty[k] && !self.overlapping[k]
    }

    /// The boxes [`Self::is_evaluable`] accepts.
    pub fn evaluable(&self) -> Vec<usize> {
        (0..self.num_boxes()).filter(|&k| self.is_evaluable(k)).collect()
    }

    /// The number of points in foreground (inside any box).
    pub fn num_foreground(&self) -> usize {
        self.point_instance.iter().filter(|&&b| b >= 0).count()
    }

    /// The points inside any box and the ground truth re-indexed onto them
    /// (the paper's "background removed" input).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] when `cloud` is not the cloud this ground
    /// truth was computed for (its size differs).
    pub fn foreground(&self, cloud: &PointCloud) -> Result<Foreground> {
        self.check_cloud(cloud)?;
        let indices: Vec<u32> =
            (0..self.num_points()).filter(|&i| self.point_instance[i] >= 0).map(|i| i as u32).collect();
        let truth = self.subset(&indices)?;
        Ok(Foreground { cloud: cloud.select(&indices), truth, indices })
    }

    /// The ground truth of the sub-cloud made of the points at `indices` (in
    /// that order; point `j` of the sub-cloud is point `indices[j]`). Flags
    /// are recomputed: a box cut off by the subset may become empty.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] when an index is out of range.
    pub fn subset(&self, indices: &[u32]) -> Result<GroundTruth> {
        let n = self.num_points();
        if let Some(&bad) = indices.iter().find(|&&i| i as usize >= n) {
            return Err(Error::invalid("indices", format!("index {bad} is out of range for {n} points")));
        }
        let box_points = crate::parallel::map(&self.box_points, |pts| {
            (0..indices.len()).filter(|&j| pts.binary_search(&indices[j]).is_ok()).map(|j| j as u32).collect()
        });
        Ok(Self::from_box_points(self.boxes.clone(), self.label_index.clone(), box_points, indices.len()))
    }

    fn check_cloud(&self, cloud: &PointCloud) -> Result<()> {
        if cloud.len() != self.num_points() {
            return Err(Error::invalid(
                "cloud",
                format!("the ground truth is for {} points, the cloud has {}", self.num_points(), cloud.len()),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::kitti::parse_calib;
    use std::path::Path;

    fn identity_calib() -> Calib {
        // Velodyne and camera frames equal, so boxes can be written directly.
        let eye34 = "1 0 0 0 0 1 0 0 0 0 1 0";
        let text = format!(
            "P0: {eye34}\nP1: {eye34}\nP2: {eye34}\nP3: {eye34}\nR0_rect: 1 0 0 0 1 0 0 0 1\n\
             Tr_velo_to_cam: {eye34}\nTr_imu_to_velo: {eye34}\n"
        );
        parse_calib(&text, Path::new("identity")).unwrap()
    }

    fn cube(class: &str, x: f64, ry: f64) -> Label {
        Label {
            class: class.into(),
            truncated: 0.0,
            occluded: 0,
            alpha: 0.0,
            bbox: [0.0; 4],
            dimensions: [2.0, 2.0, 4.0],
            location: [x, 0.0, 0.0],
            rotation_y: ry,
            score: None,
            track_id: None,
        }
    }

    #[test]
    fn faces_and_rotation() {
        let l = cube("Car", 0.0, 0.0);
        assert!(in_box([2.0, 0.0, 1.0], &l));
        assert!(in_box([-2.0, -2.0, -1.0], &l));
        assert!(!in_box([2.01, -1.0, 0.0], &l));
        assert!(!in_box([0.0, 0.01, 0.0], &l), "y points down: below the bottom face");
        assert!(!in_box([0.0, -2.01, 0.0], &l));
        let turned = cube("Car", 0.0, std::f64::consts::FRAC_PI_2);
        assert!(in_box([0.0, -1.0, 1.9], &turned) && !in_box([1.9, -1.0, 0.0], &turned));
    }

    #[test]
    fn overlap_dontcare_and_foreground() {
        let cloud = PointCloud::from_xyz(
            &[[0.0, -1.0, 0.0], [1.5, -1.0, 0.0], [10.0, 0.0, 0.0], [3.5, -1.0, 0.0], [50.0, -1.0, 0.0]],
            "c",
        )
        .unwrap();
        let labels =
            vec![cube("Car", 0.0, 0.0), cube("DontCare", 0.0, 0.0), cube("Van", 3.0, 0.0), cube("Car", 30.0, 0.0)];
        let gt = GroundTruth::compute(&cloud, &labels, &identity_calib());
        assert_eq!(gt.label_index, [0, 2, 3]);
        assert_eq!(gt.box_points, [vec![0, 1], vec![1, 3], vec![]]);
        assert_eq!(gt.point_instance, [0, 0, -1, 1, -1]);
        assert_eq!(gt.shared, [1]);
        assert_eq!(gt.overlapping, [true, true, false]);
        assert_eq!(gt.empty, [false, false, true]);
        assert!(gt.evaluable().is_empty());
        let fg = gt.foreground(&cloud).unwrap();
        assert_eq!(fg.indices, [0, 1, 3]);
        assert_eq!(fg.truth.box_points, [vec![0, 1], vec![1, 2], vec![]]);
        assert_eq!(fg.truth.point_instance, [0, 0, 1]);
        assert_eq!(fg.truth.shared, [1]);
        assert_eq!(fg.cloud.xyz(2), [3.5, -1.0, 0.0]);
        assert!(gt.foreground(&fg.cloud).is_err());
        assert!(gt.subset(&[5]).is_err());
    }
}
