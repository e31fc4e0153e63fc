//! The evaluation protocol reproduces the independent reference table in
//! DESIGN.md on the 8 shared KITTI frames.

use ptseg_rs::eval::GroundTruth;
use ptseg_rs::eval::{evaluate, node_objectness, oracle_outcomes, ErrorTable, GtObject, OverlapPolicy};
use ptseg_rs::HierarchyBuilder;
use ptseg_rs::KittiDataset;
use ptseg_rs::Segmentation;
use ptseg_rs::{search, Objective};

use ptseg_rs::testing as common;

#[test]
fn baselines_match_the_reference_table() {
    let Some(dir) = common::kitti_training() else { return };
    let ds = KittiDataset::open(&dir).unwrap();
    assert_eq!(ds.len(), 8);
    let mut tables = vec![ErrorTable::default(); 4];
    let mut oracle = ErrorTable::default();
    let mut gt_min = ErrorTable::default();
    let mut gt_avg = ErrorTable::default();
    for frame in ds.iter() {
        let frame = frame.unwrap();
        let gt = GroundTruth::compute(&frame.points, &frame.labels.unwrap(), &frame.calib);
        let fg = gt.foreground(&frame.points).unwrap();
        let xyz = fg.cloud.xyz_vec();
        let objects = GtObject::from_truth(&fg.truth);
        let h = HierarchyBuilder::new().build(&xyz).unwrap();
        // "GT objectness": every node scored by its true weighted IoU.
        let scores = node_objectness(h.tree(), &xyz, &objects, true).unwrap();
        for (objective, table) in [(Objective::Min, &mut gt_min), (Objective::Avg, &mut gt_avg)] {
            let cut = search(h.tree(), &scores, objective).unwrap();
            let labels = Segmentation::from_cut(h.tree(), &cut, &scores, objective).labels;
            table.merge(&ErrorTable::from_outcomes(
                &evaluate(&labels, &xyz, &objects, OverlapPolicy::SkipObject).unwrap(),
            ));
        }
        oracle.merge(&ErrorTable::from_outcomes(
            &oracle_outcomes(h.tree(), &xyz, &objects, OverlapPolicy::SkipObject).unwrap(),
        ));
        for (level, table) in tables.iter_mut().enumerate() {
            let labels = h.tree().labels_at_level(level as u8);
            table.merge(&ErrorTable::from_outcomes(
                &evaluate(&labels, &xyz, &objects, OverlapPolicy::SkipObject).unwrap(),
            ));
        }
    }
    // DESIGN.md: min (GT objectness) 13.8 / 3.4, avg (GT objectness) 0.0 / 12.1.
    for (t, (under, over), name) in [(&gt_min, (13.8, 3.4), "min"), (&gt_avg, (0.0, 12.1), "avg")] {
        assert_eq!(t.all.objects, 58);
        assert!((t.all.under_pct() - under).abs() < 0.05, "{name} under {}", t.all.under_pct());
        assert!((t.all.over_pct() - over).abs() < 0.05, "{name} over {}", t.all.over_pct());
    }
    // DESIGN.md: EC(all)* oracle 8.6 under, 3.4 over.
    assert_eq!(oracle.all.objects, 58);
    assert!((oracle.all.under_pct() - 8.6).abs() < 0.05, "oracle under {}", oracle.all.under_pct());
    assert!((oracle.all.over_pct() - 3.4).abs() < 0.05, "oracle over {}", oracle.all.over_pct());
    // DESIGN.md, "Reference on the 8 frames": (under, over) in percent, 58 objects.
    let reference = [(25.9, 3.4), (12.1, 17.2), (3.4, 53.4), (0.0, 84.5)];
    for (t, (under, over)) in tables.iter().zip(reference) {
        assert_eq!(t.all.objects, 58);
        assert!((t.all.under_pct() - under).abs() < 0.05, "under {} vs {under}", t.all.under_pct());
        assert!((t.all.over_pct() - over).abs() < 0.05, "over {} vs {over}", t.all.over_pct());
    }
}
