//! Ground truth on the shared frames: per-box counts (cross-checked against
//! an independent numpy implementation in tests/python/test_groundtruth.py),
//! the tracking totals SOURCES.md lists, and a consistent foreground.

use ptseg_rs::eval::GroundTruth;
use ptseg_rs::{KittiDataset, KittiTrackingDataset, PointCloud};

use ptseg_rs::testing::{kitti_tracking, kitti_training};

/// Points per non-DontCare box, in label order. SOURCES.md's own per-box
/// counts are larger (its check was looser than the paper's box test); these
/// are the protocol's, which numpy reproduces exactly.
const COUNTS: [(&str, &[usize]); 8] = [
    ("000000", &[376]),
    ("000001", &[70, 9, 18]),
    ("000002", &[1351, 67]),
    ("000007", &[191, 19, 5, 25]),
    ("000010", &[1645, 1016, 23, 340, 48, 246, 55, 33, 20]),
    ("000021", &[1484, 850, 238, 964, 176, 113, 50, 28]),
    ("000114", &[354, 178, 233, 405, 120, 134, 152, 42, 31, 20, 48, 0]),
    ("004139", &[66, 27, 105, 10, 3, 85, 122, 63, 85, 26, 22, 86, 64, 372, 293, 40, 43, 80, 23, 11, 14, 8]),
];

fn check_consistent(gt: &GroundTruth, cloud: &PointCloud) {
    assert_eq!(gt.num_points(), cloud.len());
    for (k, pts) in gt.box_points.iter().enumerate() {
        assert!(pts.windows(2).all(|w| w[0] < w[1]), "box {k}: not ascending");
        assert_eq!(gt.empty[k], pts.is_empty());
        for &i in pts {
            assert!(gt.point_instance[i as usize] >= 0 && gt.point_instance[i as usize] as usize <= k);
        }
    }
    let fg = gt.foreground(cloud).unwrap();
    assert_eq!(fg.cloud.len(), gt.num_foreground());
    assert_eq!(fg.indices.len(), fg.cloud.len());
    assert!(fg.indices.windows(2).all(|w| w[0] < w[1]));
    for (j, &i) in fg.indices.iter().enumerate() {
        assert_eq!(fg.cloud.points()[j], cloud.points()[i as usize]);
        assert_eq!(fg.truth.point_instance[j], gt.point_instance[i as usize]);
        assert!(fg.truth.point_instance[j] >= 0, "a foreground point is in a box");
    }
    for (k, pts) in fg.truth.box_points.iter().enumerate() {
        let back: Vec<u32> = pts.iter().map(|&j| fg.indices[j as usize]).collect();
        assert_eq!(back, gt.box_points[k], "box {k}: re-indexing");
    }
    let shared_back: Vec<u32> = fg.truth.shared.iter().map(|&j| fg.indices[j as usize]).collect();
    assert_eq!(shared_back, gt.shared);
    assert_eq!(fg.truth.overlapping, gt.overlapping);
    assert_eq!(fg.truth.empty, gt.empty);
    assert_eq!(fg.truth.boxes, gt.boxes);
}

#[test]
fn counts_on_shared_frames() {
    let Some(root) = kitti_training() else { return };
    let ds = KittiDataset::open(&root).unwrap();
    for (id, expected) in COUNTS {
        let frame = ds.frame(id).unwrap();
        let labels = frame.labels.unwrap();
        let gt = GroundTruth::compute(&frame.points, &labels, &frame.calib);
        let counts: Vec<usize> = gt.box_points.iter().map(|p| p.len()).collect();
        assert_eq!(counts, expected, "{id}");
        assert_eq!(gt.boxes.len(), labels.iter().filter(|l| !l.is_dontcare()).count());
        for (k, &li) in gt.label_index.iter().enumerate() {
            assert_eq!(labels[li as usize], gt.boxes[k]);
        }
        check_consistent(&gt, &frame.points);
    }
}

#[test]
fn tracking_totals() {
    let Some(root) = kitti_tracking() else { return };
    let ds = KittiTrackingDataset::open(&root, "0001").unwrap();
    let (mut boxes, mut non_empty, mut in_boxes) = (0, 0, 0);
    for frame in ds.iter() {
        let frame = frame.unwrap();
        let gt = GroundTruth::compute(&frame.points, &frame.labels.unwrap(), &frame.calib);
        boxes += gt.num_boxes();
        non_empty += gt.empty.iter().filter(|e| !**e).count();
        in_boxes += gt.box_points.iter().map(Vec::len).sum::<usize>();
        check_consistent(&gt, &frame.points);
    }
    // SOURCES.md: 247 objects, 246 with points, 78,108 points in boxes.
    assert_eq!((boxes, non_empty, in_boxes), (247, 246, 78_108));
}
