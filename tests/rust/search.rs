//! Property tests of the searches against brute force and independent
//! re-implementations, on random trees with random (often tied) scores.

use ptseg_rs::Segmentation;
use ptseg_rs::{
    search, search_avg, search_avg_exact, search_min, search_min_lazy, search_min_unpruned, search_sum,
    search_sum_cost, search_with_cost, Objective,
};
use ptseg_rs::{Node, NodeId, Rng, Tree};

/// A random forest over `n` points, one point per leaf at most, depth <= 5.
fn random_tree(rng: &mut Rng, max_leaves: u32) -> Tree {
    let n = 1 + rng.below(max_leaves);
    let mut nodes = Vec::new();
    let roots = 1 + rng.below(n.min(3));
    let cuts = split_points(rng, 0, n, roots);
    for w in cuts.windows(2) {
        grow(rng, &mut nodes, w[0], w[1], None, 0, 0);
    }
    let mut order: Vec<u32> = (0..n).collect();
    for i in (1..order.len()).rev() {
        let j = rng.below(i as u32 + 1) as usize;
        order.swap(i, j);
    }
    Tree::from_parts(order, nodes).expect("random tree is valid")
}

/// `k` sorted boundaries from `a` to `b` (k+1 values, distinct).
fn split_points(rng: &mut Rng, a: u32, b: u32, k: u32) -> Vec<u32> {
    let mut inner: Vec<u32> = Vec::new();
    while inner.len() < (k - 1) as usize {
        let c = a + 1 + rng.below(b - a - 1);
        if !inner.contains(&c) {
            inner.push(c);
        }
    }
    inner.sort();
    let mut out = vec![a];
    out.extend(inner);
    out.push(b);
    out
}

fn grow(rng: &mut Rng, nodes: &mut Vec<Node>, a: u32, b: u32, parent: Option<NodeId>, level: u8, depth: u32) {
    let last = level + rng.below(2) as u8;
    nodes.push(Node { start: a, end: b, parent, first_level: level, last_level: last });
    let id = NodeId(nodes.len() as u32 - 1);
    if b - a >= 2 && depth < 5 && rng.below(10) < 8 {
        let k = 2 + rng.below((b - a - 1).min(3));
        for w in split_points(rng, a, b, k).windows(2) {
            grow(rng, nodes, w[0], w[1], Some(id), last + 1, depth + 1);
        }
    }
}

/// Scores on a coarse grid half the time, so ties are frequent.
fn random_scores(rng: &mut Rng, n: usize) -> Vec<f32> {
    let coarse = rng.below(2) == 0;
    (0..n).map(|_| if coarse { rng.below(5) as f32 / 4.0 } else { rng.uniform(0.0, 1.0) }).collect()
}

/// Every vertex cut of the subtree at `c`.
fn cuts_of(t: &Tree, c: NodeId) -> Vec<Vec<NodeId>> {
    let mut out = vec![vec![c]];
    if !t.is_leaf(c) {
        out.extend(product(t, t.children(c)));
    }
    out
}

fn product(t: &Tree, ids: &[NodeId]) -> Vec<Vec<NodeId>> {
    let mut acc: Vec<Vec<NodeId>> = vec![vec![]];
    for &k in ids {
        let sub = cuts_of(t, k);
        acc = acc.iter().flat_map(|a| sub.iter().map(move |s| [a.clone(), s.clone()].concat())).collect();
    }
    acc
}

fn all_cuts(t: &Tree) -> Vec<Vec<NodeId>> {
    product(t, t.roots())
}

fn vals<'a>(cut: &'a [NodeId], s: &'a [f32]) -> impl Iterator<Item = f64> + 'a {
    cut.iter().map(move |c| s[c.index()] as f64)
}

/// Every point in exactly one chosen node, and the labels agree.
fn assert_partition(t: &Tree, nodes: &[NodeId]) {
    let mut hits = vec![0u32; t.num_points()];
    for &c in nodes {
        for &p in t.points(c) {
            hits[p as usize] += 1;
        }
    }
    assert!(hits.iter().all(|&h| h == 1), "not a partition: {hits:?}");
    let cut = ptseg_rs::Cut { nodes: nodes.to_vec(), value: 0.0 };
    let seg = Segmentation::from_cut(t, &cut, &vec![0.0; t.len()], Objective::Min);
    for k in 0..seg.len() {
        assert!(seg.segment(k).iter().all(|&p| seg.labels[p as usize] == k as u32));
    }
}

/// Algorithm 1 exactly as printed in the paper: position order, early exit.
fn paper_min(t: &Tree, s: &[f32], c: NodeId) -> (Vec<NodeId>, f32) {
    let fc = s[c.index()];
    if t.is_leaf(c) {
        return (vec![c], fc);
    }
    let mut fine = Vec::new();
    let mut worst = f32::INFINITY;
    for &k in t.children(c) {
        let (p, f) = paper_min(t, s, k);
        if f <= fc {
            return (vec![c], fc);
        }
        fine.extend(p);
        worst = worst.min(f);
    }
    if worst > fc {
        (fine, worst)
    } else {
        (vec![c], fc)
    }
}

/// The authors' greedy, written out plainly: returns the chosen segments.
fn plain_greedy(t: &Tree, s: &[f32], c: NodeId) -> Vec<NodeId> {
    if t.is_leaf(c) {
        return vec![c];
    }
    let below: Vec<NodeId> = t.children(c).iter().flat_map(|&k| plain_greedy(t, s, k)).collect();
    let mean = vals(&below, s).sum::<f64>() / below.len() as f64;
    if (s[c.index()] as f64) < mean {
        below
    } else {
        vec![c]
    }
}

#[test]
fn searches_match_brute_force_on_random_trees() {
    check_against_brute_force(0..1500);
}

/// The same with many more seeds; `cargo test --release -- --ignored`.
#[test]
#[ignore]
fn searches_match_brute_force_many_seeds() {
    check_against_brute_force(1500..40_000);
}

fn check_against_brute_force(seeds: std::ops::Range<u64>) {
    let n = seeds.end - seeds.start;
    let mut greedy_misses = 0;
    for seed in seeds {
        let mut rng = Rng::new(seed);
        let t = random_tree(&mut rng, 12);
        let s = random_scores(&mut rng, t.len());
        let cuts = all_cuts(&t);
        let mean = |c: &Vec<NodeId>| vals(c, &s).sum::<f64>() / c.len() as f64;

        let (min, stats) = search_min(&t, &s).unwrap();
        let best_min = cuts.iter().map(|c| vals(c, &s).fold(f64::INFINITY, f64::min)).fold(f64::MIN, f64::max);
        assert_eq!(min.value, best_min, "seed {seed}: min");
        assert_eq!(min.value, vals(&min.nodes, &s).fold(f64::INFINITY, f64::min), "seed {seed}");
        let unpruned = search_min_unpruned(&t, &s).unwrap();
        assert_eq!(min, unpruned, "seed {seed}: pruned != unpruned");
        let mut paper: Vec<NodeId> = t.roots().iter().flat_map(|&r| paper_min(&t, &s, r).0).collect();
        paper.sort();
        let mut ours = min.nodes.clone();
        ours.sort();
        assert_eq!(ours, paper, "seed {seed}: min differs from the paper's Algorithm 1");
        assert_eq!(stats.scored + stats.pruned, t.len());

        let sum = search_sum(&t, &s).unwrap();
        let best_sum = cuts.iter().map(|c| vals(c, &s).sum::<f64>()).fold(f64::MIN, f64::max);
        assert!((sum.value - best_sum).abs() < 1e-9, "seed {seed}: sum {} vs {best_sum}", sum.value);
        for cost in [0.05f32, 0.25, 1.0] {
            let costed = search_sum_cost(&t, &s, cost).unwrap();
            let value = |c: &Vec<NodeId>| vals(c, &s).map(|v| v - cost as f64).sum::<f64>();
            let best = cuts.iter().map(value).fold(f64::MIN, f64::max);
            assert!((costed.value - best).abs() < 1e-9, "seed {seed}: sum less {cost}: {} vs {best}", costed.value);
            assert!((costed.value - value(&costed.nodes)).abs() < 1e-9);
            assert_partition(&t, &costed.nodes);
            let via = search_with_cost(&t, &s, Objective::Sum, cost).unwrap();
            assert_eq!(via, costed);
            // The other objectives ignore the cost.
            assert_eq!(
                search_with_cost(&t, &s, Objective::Min, cost).unwrap(),
                search(&t, &s, Objective::Min).unwrap()
            );
        }

        let avg = search_avg(&t, &s).unwrap();
        let plain: Vec<NodeId> = t.roots().iter().flat_map(|&r| plain_greedy(&t, &s, r)).collect();
        assert_eq!(avg.nodes, plain, "seed {seed}: greedy");
        assert!((avg.value - mean(&plain)).abs() < 1e-12);

        let exact = search_avg_exact(&t, &s).unwrap();
        let best_avg = cuts.iter().map(mean).fold(f64::MIN, f64::max);
        assert!((exact.value - best_avg).abs() < 1e-9, "seed {seed}: avg-exact {} vs {best_avg}", exact.value);
        assert!((exact.value - mean(&exact.nodes)).abs() < 1e-12);
        assert!(exact.value >= avg.value - 1e-12, "seed {seed}");
        // Dinkelbach: at a cost equal to the best mean, no cut beats 0.
        if exact.value <= 1.0 {
            let at = search_sum_cost(&t, &s, exact.value as f32).unwrap();
            assert!(at.value.abs() < 1e-5, "seed {seed}: sum less the best mean is {}", at.value);
        }
        greedy_misses += (exact.value > avg.value + 1e-9) as u32;

        for cut in [&min, &sum, &avg, &exact] {
            assert_partition(&t, &cut.nodes);
        }
    }
    // The greedy is not optimal (paper Fig. 4): random trees must show it,
    // or the exact search is not being exercised.
    eprintln!("greedy missed the exact mean on {greedy_misses} of {n} random trees");
    assert!(greedy_misses > 0);
}

#[test]
fn lazy_min_scores_each_node_once_and_matches() {
    for seed in 0..500u64 {
        let mut rng = Rng::new(seed);
        let t = random_tree(&mut rng, 12);
        let s = random_scores(&mut rng, t.len());
        let mut asked = vec![0u32; t.len()];
        let mut calls = 0;
        let (cut, got, stats) = search_min_lazy(&t, &mut |ids: &[NodeId]| {
            calls += 1;
            assert!(!ids.is_empty());
            Ok(ids
                .iter()
                .map(|c| {
                    asked[c.index()] += 1;
                    s[c.index()]
                })
                .collect())
        })
        .unwrap();
        assert!(asked.iter().all(|&a| a <= 1), "seed {seed}: a node was scored twice");
        let (eager, eager_stats) = search_min(&t, &s).unwrap();
        assert_eq!(cut, eager, "seed {seed}");
        assert_eq!(stats.scored, asked.iter().filter(|&&a| a == 1).count());
        assert_eq!(stats.scored, eager_stats.scored, "seed {seed}: lazy and eager visit the same nodes");
        assert_eq!(stats.batches, calls);
        for (i, g) in got.iter().enumerate() {
            assert_eq!(g.is_nan(), asked[i] == 0);
        }
    }
}

fn node(start: u32, end: u32, parent: Option<u32>, level: u8) -> Node {
    Node { start, end, parent: parent.map(NodeId), first_level: level, last_level: level }
}

/// Root 0 over 4 points with children 1 (0..2) and 2 (2..4); 1 has leaves 3, 4.
fn small_tree() -> Tree {
    Tree::from_parts(
        vec![0, 1, 2, 3],
        vec![
            node(0, 4, None, 0),
            node(0, 2, Some(0), 1),
            node(2, 4, Some(0), 1),
            node(0, 1, Some(1), 2),
            node(1, 2, Some(1), 2),
        ],
    )
    .unwrap()
}

#[test]
fn ties_keep_the_coarse_node() {
    let t = small_tree();
    let flat = vec![0.5; 5];
    for o in Objective::ALL {
        let cut = search(&t, &flat, o).unwrap();
        // Sum is the exception by nature: two children at 0.5 sum to 1 > 0.5.
        if o != Objective::Sum {
            assert_eq!(cut.nodes, vec![NodeId(0)], "{o}");
        }
    }
    // Children exactly tying the parent's score in their min or mean.
    let s = [0.5, 0.5, 0.9, 0.4, 0.4];
    assert_eq!(search_min(&t, &s).unwrap().0.nodes, vec![NodeId(0)]);
    let s = [0.75, 0.5, 1.0, 0.25, 0.25];
    assert_eq!(search_avg(&t, &s).unwrap().nodes, vec![NodeId(0)]);
    assert_eq!(search_sum(&t, &[1.0, 0.5, 0.5, 0.25, 0.25]).unwrap().nodes, vec![NodeId(0)]);
}

#[test]
fn min_early_exit_skips_subtrees() {
    let t = small_tree();
    // Node 2 scores below the root: the exit fires before node 1's leaves.
    let (cut, stats) = search_min(&t, &[0.6, 0.9, 0.3, 0.1, 0.1]).unwrap();
    assert_eq!(cut.nodes, vec![NodeId(0)]);
    assert_eq!((stats.scored, stats.pruned), (3, 2));
    let (cut, stats) = search_min(&t, &[0.2, 0.3, 0.7, 0.8, 0.9]).unwrap();
    assert_eq!(cut.nodes, vec![NodeId(3), NodeId(4), NodeId(2)]);
    assert_eq!(cut.value, 0.7f32 as f64);
    assert_eq!(stats.pruned, 0);
}

#[test]
fn objectives_parse_and_reject_unknown_names() {
    for o in Objective::ALL {
        assert_eq!(o.name().parse::<Objective>().unwrap(), o);
    }
    let err = "mean".parse::<Objective>().unwrap_err().to_string();
    assert!(err.contains("'min', 'avg', 'avg-exact', 'sum'") && err.contains("'mean'"), "{err}");
}

#[test]
fn empty_tree_and_bad_scores() {
    let t = Tree::from_parts(vec![], vec![]).unwrap();
    for o in Objective::ALL {
        let cut = search(&t, &[], o).unwrap();
        assert!(cut.nodes.is_empty());
        assert_eq!(cut.value, 0.0);
    }
    let t = small_tree();
    assert!(search(&t, &[0.5; 4], Objective::Avg).is_err());
    assert!(search(&t, &[0.5, 0.5, f32::NAN, 0.5, 0.5], Objective::Min).is_err());
    for bad in [-0.1, 1.5, f32::NAN, f32::INFINITY] {
        let e = search_sum_cost(&t, &[0.5; 5], bad).unwrap_err().to_string();
        assert!(e.contains("segment_cost"), "{e}");
        assert!(search_with_cost(&t, &[0.5; 5], Objective::Avg, bad).is_err());
    }
}

#[test]
fn a_segment_cost_buys_the_merge() {
    // Two children at 0.5 beat their parent at 0.9 on the plain sum (1.0),
    // not once each segment costs 0.2 (0.6 against 0.7).
    let t = small_tree();
    let s = [0.9, 0.5, 0.5, 0.0, 0.0];
    assert_eq!(search_sum(&t, &s).unwrap().nodes, vec![NodeId(1), NodeId(2)]);
    let costed = search_sum_cost(&t, &s, 0.2).unwrap();
    assert_eq!(costed.nodes, vec![NodeId(0)]);
    assert!((costed.value - 0.7).abs() < 1e-6);
}
