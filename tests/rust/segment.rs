//! The pipeline end to end: synthetic scenes and the shared KITTI frames.

use ptseg_rs::Features;
use ptseg_rs::GeometricScorer;
use ptseg_rs::Objective;
use ptseg_rs::Segmentation;
use ptseg_rs::{segment, SegmentOptions};
use ptseg_rs::{Error, Rng};

use ptseg_rs::testing as common;

/// Two car-sized boxes 1.5 m apart (merged at eps 2, apart at eps 1) and a
/// pedestrian-sized column, sampled on their surfaces.
fn scene(seed: u64) -> Vec<[f32; 3]> {
    let mut r = Rng::new(seed);
    let mut pts = Vec::new();
    let mut bx = |cx: f32, cy: f32, l: f32, w: f32, h: f32, n: usize| {
        for _ in 0..n {
            pts.push([cx + r.uniform(-l / 2.0, l / 2.0), cy + r.uniform(-w / 2.0, w / 2.0), r.uniform(-1.7, -1.7 + h)]);
        }
    };
    bx(10.0, 0.0, 4.2, 1.7, 1.5, 600);
    bx(10.0, 3.2, 4.2, 1.7, 1.5, 600);
    bx(15.0, -6.0, 0.6, 0.6, 1.7, 150);
    pts
}

fn assert_valid(seg: &Segmentation, n: usize) {
    assert_eq!(seg.labels.len(), n);
    let mut seen = vec![0u32; n];
    for k in 0..seg.len() {
        for &p in seg.segment(k) {
            seen[p as usize] += 1;
            assert_eq!(seg.labels[p as usize], k as u32);
        }
    }
    assert!(seen.iter().all(|&s| s == 1), "not a partition");
    assert_eq!(seg.scores.len(), seg.len());
}

#[test]
fn geometric_scorer_separates_the_scene() {
    let xyz = scene(1);
    for o in Objective::ALL {
        let opts = SegmentOptions { objective: o, ..SegmentOptions::default() };
        let seg = segment(&xyz, &mut GeometricScorer::default(), &opts).unwrap();
        assert_valid(&seg, xyz.len());
        if o != Objective::Sum {
            assert_eq!(seg.len(), 3, "{o}: the two cars and the pedestrian");
        }
        assert_eq!(seg.stats.nodes_scored + seg.stats.nodes_pruned, seg.stats.nodes_searched);
    }
}

#[test]
fn scorer_contract_is_checked() {
    let xyz = scene(2);
    let opts = SegmentOptions::default();
    let mut short = |b: &Features| Ok(vec![0.5; b.num_items() - 1]);
    assert!(matches!(segment(&xyz, &mut short, &opts), Err(Error::Scorer(_))));
    let mut nan = |b: &Features| Ok(vec![f32::NAN; b.num_items()]);
    assert!(matches!(segment(&xyz, &mut nan, &opts), Err(Error::Scorer(_))));
    let mut big = |b: &Features| Ok(vec![1.5; b.num_items()]);
    assert!(matches!(segment(&xyz, &mut big, &opts), Err(Error::Scorer(_))));
    let clip = SegmentOptions { clip_scores: true, ..SegmentOptions::default() };
    let seg = segment(&xyz, &mut big, &clip).unwrap();
    assert!(seg.scores.iter().all(|&s| s <= 1.0));
    let mut failing = |_: &Features| Err(Error::Scorer("boom".into()));
    assert!(segment(&xyz, &mut failing, &opts).unwrap_err().to_string().contains("boom"));
}

#[test]
fn empty_cloud_gives_empty_result_without_scoring() {
    let mut calls = 0;
    let mut counting = |b: &Features| {
        calls += 1;
        Ok(vec![0.5; b.num_items()])
    };
    for o in Objective::ALL {
        let seg = segment(&[], &mut counting, &SegmentOptions { objective: o, ..SegmentOptions::default() }).unwrap();
        assert!(seg.is_empty() && seg.labels.is_empty());
        assert_eq!(seg.objective_value, 0.0);
    }
    assert_eq!(calls, 0);
}

#[test]
fn votes_and_batches_do_not_change_single_vote_scores() {
    let xyz = scene(3);
    let base = SegmentOptions { objective: Objective::Sum, ..SegmentOptions::default() };
    let a = segment(&xyz, &mut GeometricScorer::default(), &base).unwrap();
    let b = segment(&xyz, &mut GeometricScorer::default(), &SegmentOptions { batch_size: Some(2), ..base.clone() })
        .unwrap();
    assert_eq!(a.nodes, b.nodes);
    assert_eq!(a.scores, b.scores);
    assert!(b.stats.scorer_calls > 1);
    let v = segment(
        &xyz,
        &mut GeometricScorer::default(),
        &SegmentOptions { features: ptseg_rs::FeatureConfig { votes: 3, ..base.features }, ..base.clone() },
    )
    .unwrap();
    assert_eq!(v.stats.scorer_items, 3 * a.stats.scorer_items);
}

/// Points inside a crude box around the sensor: a stand-in for the
/// foreground, enough to exercise the pipeline on real geometry.
fn crop(path: &std::path::Path) -> Vec<[f32; 3]> {
    let bytes = std::fs::read(path).unwrap();
    let vals: Vec<f32> = bytes.as_chunks::<4>().0.iter().map(|b| f32::from_le_bytes(*b)).collect();
    vals.as_chunks::<4>()
        .0
        .iter()
        .filter(|p| p[0] > 0.0 && p[0] < 20.0 && p[1].abs() < 8.0 && p[2] > -1.3)
        .map(|p| [p[0], p[1], p[2]])
        .collect()
}

#[test]
fn real_frames_give_valid_partitions_and_min_prunes() {
    let Some(dir) = common::kitti_training() else { return };
    let mut pruned = 0;
    for frame in ["000000", "000021"] {
        let xyz = crop(&dir.join("velodyne").join(format!("{frame}.bin")));
        for o in Objective::ALL {
            let opts = SegmentOptions { objective: o, ..SegmentOptions::default() };
            let seg = segment(&xyz, &mut GeometricScorer::default(), &opts).unwrap();
            assert_valid(&seg, xyz.len());
            if o == Objective::Min {
                pruned += seg.stats.nodes_pruned;
                let full =
                    segment(&xyz, &mut GeometricScorer::default(), &SegmentOptions { prune: false, ..opts }).unwrap();
                assert_eq!(seg.nodes, full.nodes);
                assert_eq!(seg.objective_value, full.objective_value);
            }
            if o == Objective::Avg {
                assert!(seg.greedy_optimal.is_some());
                assert!(seg.exact_value.unwrap() >= seg.objective_value - 1e-9);
            }
        }
    }
    assert!(pruned > 0, "the early exit never fired on real frames");
}
