//! Search, preprocessing and end-to-end timings.
//!
//! `cargo bench --bench search`; sizes from `PTSEG_BENCH_NODES` (default
//! 10000) and fixed seeds, so runs compare.

use std::collections::VecDeque;
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use ptseg_rs::HierarchyBuilder;
use ptseg_rs::{preprocess, FeatureConfig};
use ptseg_rs::{search_avg, search_avg_exact, search_min, search_min_unpruned, search_sum};
use ptseg_rs::{segment, SegmentOptions};
use ptseg_rs::{GeometricScorer, Objectness};
use ptseg_rs::{Node, NodeId, Rng, Tree};

/// A random tree of about `target` nodes, split breadth first into 2-4
/// children, over twice as many points.
fn random_tree(target: usize, seed: u64) -> (Tree, Vec<f32>) {
    let mut rng = Rng::new(seed);
    let n = (target * 2) as u32;
    let mut nodes = vec![Node { start: 0, end: n, parent: None, first_level: 0, last_level: 0 }];
    let mut queue = VecDeque::from([0u32]);
    while nodes.len() < target {
        let Some(id) = queue.pop_front() else { break };
        let p = nodes[id as usize];
        let len = p.end - p.start;
        if len < 2 {
            continue;
        }
        let k = (2 + rng.below(3)).min(len);
        let mut cuts: Vec<u32> = (0..k - 1).map(|_| p.start + 1 + rng.below(len - 1)).collect();
        cuts.sort();
        cuts.dedup();
        let mut at = p.start;
        for end in cuts.into_iter().chain([p.end]) {
            let lv = p.last_level + 1;
            nodes.push(Node { start: at, end, parent: Some(NodeId(id)), first_level: lv, last_level: lv });
            queue.push_back(nodes.len() as u32 - 1);
            at = end;
        }
    }
    let scores = (0..nodes.len()).map(|_| rng.uniform(0.0, 1.0)).collect();
    (Tree::from_parts((0..n).collect(), nodes).expect("valid tree"), scores)
}

/// About 4000 points in car- and pedestrian-sized clusters, the size of a
/// KITTI foreground.
fn foreground(seed: u64) -> Vec<[f32; 3]> {
    let mut r = Rng::new(seed);
    let mut pts = Vec::new();
    for k in 0..14 {
        let (cx, cy) = (5.0 + 3.0 * k as f32, if k % 2 == 0 { -4.0 } else { 3.5 } + r.uniform(-1.0, 1.0));
        let (l, w, h, n) = if k % 3 == 0 { (0.6, 0.6, 1.7, 120) } else { (4.2, 1.7, 1.5, 400) };
        for _ in 0..n {
            pts.push([cx + r.uniform(-l / 2.0, l / 2.0), cy + r.uniform(-w / 2.0, w / 2.0), r.uniform(-1.7, -1.7 + h)]);
        }
    }
    pts
}

fn bench_search(c: &mut Criterion) {
    let target = std::env::var("PTSEG_BENCH_NODES").ok().and_then(|v| v.parse().ok()).unwrap_or(10_000);
    let (tree, scores) = random_tree(target, 7);
    let mut g = c.benchmark_group(format!("search/{}_nodes", tree.len()));
    g.bench_function("min", |b| b.iter(|| search_min(black_box(&tree), black_box(&scores)).unwrap()));
    // Scores rising with depth: no early exit ever fires, the worst case.
    let levels = tree.num_levels() as f32;
    let mut r = Rng::new(8);
    let rising: Vec<f32> = tree.nodes().iter().map(|n| (n.first_level as f32 + r.uniform(0.0, 0.5)) / levels).collect();
    g.bench_function("min_no_exit", |b| b.iter(|| search_min(black_box(&tree), black_box(&rising)).unwrap()));
    g.bench_function("min_unpruned", |b| b.iter(|| search_min_unpruned(black_box(&tree), &scores).unwrap()));
    g.bench_function("avg", |b| b.iter(|| search_avg(black_box(&tree), &scores).unwrap()));
    g.bench_function("sum", |b| b.iter(|| search_sum(black_box(&tree), &scores).unwrap()));
    g.bench_function("avg_exact", |b| b.iter(|| search_avg_exact(black_box(&tree), &scores).unwrap()));
    g.finish();
}

fn bench_preprocess(c: &mut Criterion) {
    let xyz = foreground(1);
    let segs: Vec<Vec<u32>> =
        (0..100u32).map(|k| (k * 35..k * 35 + 200).map(|i| i % xyz.len() as u32).collect()).collect();
    let refs: Vec<&[u32]> = segs.iter().map(|s| s.as_slice()).collect();
    let keys: Vec<u64> = (0..100).collect();
    let cfg = FeatureConfig::default();
    let mut g = c.benchmark_group("preprocess");
    g.throughput(Throughput::Elements(refs.len() as u64));
    g.bench_function("100_segments_P1024", |b| b.iter(|| preprocess(&xyz, &refs, &keys, &cfg).unwrap()));
    g.finish();
}

fn bench_end_to_end(c: &mut Criterion) {
    let xyz = foreground(2);
    let opts = SegmentOptions::default();
    let tree = HierarchyBuilder::new().build(&xyz).unwrap().into_tree();
    let ids: Vec<NodeId> = tree.ids().filter(|&i| tree.node(i).len() >= opts.min_points).collect();
    let segs: Vec<&[u32]> = ids.iter().map(|&i| tree.points(i)).collect();
    let keys: Vec<u64> = ids.iter().map(|i| i.0 as u64).collect();
    let features = preprocess(&xyz, &segs, &keys, &opts.features).unwrap();
    let mut g = c.benchmark_group(format!("end_to_end/{}_points_{}_nodes", xyz.len(), tree.len()));
    g.bench_function("hierarchy", |b| b.iter(|| HierarchyBuilder::new().build(black_box(&xyz)).unwrap()));
    g.bench_function("preprocess", |b| b.iter(|| preprocess(&xyz, &segs, &keys, &opts.features).unwrap()));
    g.bench_function("score_geometric", |b| b.iter(|| GeometricScorer::default().score(black_box(&features)).unwrap()));
    let scores: Vec<f32> = (0..tree.len()).map(|i| (i as f32 * 0.37).fract()).collect();
    g.bench_function("search_avg", |b| b.iter(|| search_avg(black_box(&tree), &scores).unwrap()));
    g.bench_function("segment_avg", |b| b.iter(|| segment(&xyz, &mut GeometricScorer::default(), &opts).unwrap()));
    g.finish();
}

criterion_group!(benches, bench_search, bench_preprocess, bench_end_to_end);
criterion_main!(benches);
