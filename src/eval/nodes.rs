//! Node-level measures over a hierarchy: the EC(all)* oracle and the
//! ground-truth objectness of every node.

use super::{instance_of, GtObject, Outcome, OverlapPolicy, SHARED, TAU_OVER, TAU_UNDER};
use crate::error::{Error, Result};
use crate::segment::tree::{NodeId, Tree};

/// For every node: its weight (shared points left out when `skip_shared`)
/// and its weight of intersection with each object it touches.
fn node_overlaps(
    tree: &Tree,
    inst: &[i32],
    weight: &(dyn Fn(u32) -> f64 + Sync),
    skip_shared: bool,
) -> Vec<(f64, Vec<(u32, f64)>)> {
    crate::parallel::map_range(tree.len(), |k| {
        let mut total = 0.0;
        let mut per: Vec<(u32, f64)> = Vec::new();
        for &p in tree.points(NodeId(k as u32)) {
            let i = inst[p as usize];
            if i == SHARED && skip_shared {
                continue;
            }
            let w = weight(p);
            total += w;
            if i >= 0 {
                match per.iter_mut().find(|e| e.0 == i as u32) {
                    Some(e) => e.1 += w,
                    None => per.push((i as u32, w)),
                }
            }
        }
        (total, per)
    })
}

fn check_tree(tree: &Tree, n: usize) -> Result<()> {
    if tree.num_points() != n {
        return Err(Error::invalid("tree", format!("expected a tree over {n} points, got {}", tree.num_points())));
    }
    Ok(())
}

/// The "EC(all)*" oracle of the paper: the protocol's matching applied to
/// the pool of every node of the hierarchy, so each object takes the node
/// with the largest intersection (ties: the smaller node, i.e. the smallest
/// node holding all of it when one does). The chosen nodes may overlap:
/// this bounds what a tree cut can reach, it is no partition.
pub fn oracle_outcomes(tree: &Tree, xyz: &[[f32; 3]], gt: &[GtObject], policy: OverlapPolicy) -> Result<Vec<Outcome>> {
    let n = xyz.len();
    check_tree(tree, n)?;
    let inst = instance_of(gt, n)?;
    let ignore = policy == OverlapPolicy::IgnoreSharedPoints;
    let stats = node_overlaps(tree, &inst, &|_| 1.0, ignore);
    let mut object_size = vec![0usize; gt.len()];
    let mut has_shared = vec![false; gt.len()];
    for (k, g) in gt.iter().enumerate() {
        for &p in &g.points {
            match inst[p as usize] {
                SHARED => has_shared[k] = true,
                _ => object_size[k] += 1,
            }
        }
    }
    // best[k] = (intersection, node size, node); nodes come in id order, so
    // the strict comparisons keep the lower id on a full tie.
    let mut best: Vec<Option<(usize, usize, u32)>> = vec![None; gt.len()];
    for (node, (size, per)) in stats.iter().enumerate() {
        for &(k, inter) in per {
            let (size, inter) = (*size as usize, inter as usize);
            let better = match best[k as usize] {
                None => true,
                Some((bi, bs, _)) => inter > bi || (inter == bi && size < bs),
            };
            if better {
                best[k as usize] = Some((inter, size, node as u32));
            }
        }
    }
    let mut out = Vec::new();
    for (k, g) in gt.iter().enumerate() {
        if has_shared[k] && !ignore {
            continue;
        }
        let Some((intersection, segment_size, node)) = best[k] else { continue };
        let m = object_size[k];
        let mut c = [0f64; 3];
        for &p in g.points.iter().filter(|&&p| inst[p as usize] != SHARED) {
            for (a, v) in c.iter_mut().zip(xyz[p as usize]) {
                *a += v as f64;
            }
        }
        let range = c.iter().map(|v| (v / m as f64).powi(2)).sum::<f64>().sqrt() as f32;
        out.push(Outcome {
            object: k,
            class: g.class.clone(),
            range,
            segment: node,
            intersection,
            segment_size,
            object_size: m,
            under: (intersection as f64) < TAU_UNDER * segment_size as f64,
            over: (intersection as f64) < TAU_OVER * m as f64,
        });
    }
    Ok(out)
}

/// Ground-truth objectness of every node: its best IoU with any object,
/// weighted by each point's squared range `x^T x` when `weighted` (the
/// paper's Eq. 9) or counting points (Eq. 8). This is the regression target
/// of the objectness model and, used as scores, the ceiling of any model.
/// Points inside several boxes belong to no object here.
pub fn node_objectness(tree: &Tree, xyz: &[[f32; 3]], gt: &[GtObject], weighted: bool) -> Result<Vec<f32>> {
    let n = xyz.len();
    check_tree(tree, n)?;
    let inst = instance_of(gt, n)?;
    let w = |p: u32| {
        if weighted {
            xyz[p as usize].iter().map(|&v| v as f64 * v as f64).sum()
        } else {
            1.0
        }
    };
    let mut object_w = vec![0f64; gt.len()];
    for (p, &i) in inst.iter().enumerate() {
        if i >= 0 {
            object_w[i as usize] += w(p as u32);
        }
    }
    let stats = node_overlaps(tree, &inst, &w, false);
    Ok(stats
        .iter()
        .map(|(size, per)| {
            per.iter().map(|&(k, inter)| inter / (size + object_w[k as usize] - inter)).fold(0.0f64, f64::max) as f32
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::tests::gt;
    use crate::segment::hierarchy::HierarchyBuilder;

    #[test]
    fn node_objectness_is_the_best_weighted_iou() {
        // Two objects 0.8 m apart: one node at 1 m, split at 0.5 m.
        let xyz = [[10.0, 0.0, 0.0], [10.2, 0.0, 0.0], [11.0, 0.0, 0.0], [20.0, 0.0, 0.0]];
        let h = HierarchyBuilder::new().eps(&[1.0, 0.5]).build(&xyz).unwrap();
        let objs = [gt("Car", &[0, 1]), gt("Car", &[2])];
        let plain = node_objectness(h.tree(), &xyz, &objs, false).unwrap();
        let weighted = node_objectness(h.tree(), &xyz, &objs, true).unwrap();
        for id in h.tree().ids() {
            let pts = h.tree().points(id);
            let best = |wf: &dyn Fn(&u32) -> f64| {
                objs.iter()
                    .map(|o| {
                        let inter: f64 = pts.iter().filter(|p| o.points.contains(p)).map(wf).sum();
                        let union: f64 = pts.iter().chain(o.points.iter().filter(|p| !pts.contains(p))).map(wf).sum();
                        inter / union
                    })
                    .fold(0.0, f64::max)
            };
            assert!((plain[id.index()] as f64 - best(&|_| 1.0)).abs() < 1e-6);
            assert!((weighted[id.index()] as f64 - best(&|p| (xyz[*p as usize][0] as f64).powi(2))).abs() < 1e-6);
        }
        // The merged node {0, 1, 2}: IoU 2/3 plain, (100 + 104.04) / 325.04 weighted.
        let merged = h.tree().ids().find(|&id| h.tree().points(id).len() == 3).unwrap();
        assert!((plain[merged.index()] - 2.0 / 3.0).abs() < 1e-6);
        assert!((weighted[merged.index()] as f64 - 204.04 / 325.04).abs() < 1e-6);
    }

    #[test]
    fn oracle_takes_the_smallest_node_holding_the_object() {
        let xyz = [[10.0, 0.0, 0.0], [10.2, 0.0, 0.0], [11.0, 0.0, 0.0], [20.0, 0.0, 0.0]];
        let h = HierarchyBuilder::new().eps(&[1.0, 0.5]).build(&xyz).unwrap();
        // Object {0, 1, 2} is whole only at 1 m; {3} is a node at both levels.
        let objs = [gt("Car", &[0, 1, 2]), gt("Misc", &[3])];
        let out = oracle_outcomes(h.tree(), &xyz, &objs, OverlapPolicy::SkipObject).unwrap();
        assert!(out.iter().all(|o| !o.under && !o.over), "{out:?}");
        assert_eq!(out[0].segment_size, 3);
    }
}
