//! Clouds too spread out for one voxel grid, split where no component can
//! cross.
//!
//! A single point far out is enough to overflow the grid's packed cell key
//! (1e9 m at eps 0.25 m is 7e9 cells along one axis). Sorted along an axis,
//! two consecutive coordinates more than eps apart are a gap that every
//! point pair across it spans by more than eps (the differences are exact
//! in f64), so no component crosses it: the cloud is cut at every such gap,
//! each part is clustered on its own grid, and a part whose grid would still
//! overflow is cut along the next axis. Only a part that no gap divides on
//! any axis (a chain of points closer than eps over ~10^8 cells) goes to
//! the BVH. Far outliers then cost a few sorts, not a BVH pass over the
//! whole cloud.

use super::{bvh, grid};

/// Canonical labels of `xyz` (validated input) at `eps`, for a cloud whose
/// grid overflowed. `seed`, when given, is a partition the result coarsens
/// (see `clusters_seeded`); it is handed to each part's grid.
pub(super) fn split_clusters(xyz: &[[f32; 3]], eps: f32, seed: Option<&[u32]>) -> Vec<u32> {
    let n = xyz.len();
    let mut comp = vec![0u32; n];
    let mut next = 0u32;
    // Seed labels are below n: a scratch map renumbers each part's.
    let mut remap = seed.map(|_| vec![u32::MAX; n]);
    let mut parts = cut(xyz, (0..n as u32).collect(), eps).unwrap_or_default();
    if parts.is_empty() {
        // No gap anywhere: the one part is the whole cloud.
        return bvh::bvh_clusters(xyz, eps);
    }
    while let Some(idx) = parts.pop() {
        let sub: Vec<[f32; 3]> = idx.iter().map(|&i| xyz[i as usize]).collect();
        let sub_seed = seed.zip(remap.as_mut()).map(|(s, map)| renumber(s, &idx, map));
        let labels = match grid::grid_clusters(&sub, eps, sub_seed.as_deref()) {
            Some(labels) => labels,
            None => match cut(xyz, idx.clone(), eps) {
                Some(more) => {
                    parts.extend(more);
                    continue;
                }
                None => bvh::bvh_clusters(&sub, eps),
            },
        };
        let count = labels.iter().max().map_or(0, |&m| m + 1);
        for (&i, &l) in idx.iter().zip(&labels) {
            comp[i as usize] = next + l;
        }
        next += count;
    }
    canonical(&comp, next as usize)
}

/// `idx` cut at every gap wider than eps along the first axis (widest
/// extent first) that has one; `None` when no axis has a gap.
fn cut(xyz: &[[f32; 3]], mut idx: Vec<u32>, eps: f32) -> Option<Vec<Vec<u32>>> {
    let extent = |a: usize| {
        let (lo, hi) = idx.iter().fold((f32::MAX, f32::MIN), |(lo, hi), &i| {
            let v = xyz[i as usize][a];
            (lo.min(v), hi.max(v))
        });
        hi as f64 - lo as f64
    };
    let mut axes = [0usize, 1, 2];
    let extents = [extent(0), extent(1), extent(2)];
    axes.sort_by(|&a, &b| extents[b].total_cmp(&extents[a]));
    for a in axes {
        idx.sort_unstable_by(|&i, &j| xyz[i as usize][a].total_cmp(&xyz[j as usize][a]));
        let mut out = Vec::new();
        let mut start = 0;
        for k in 1..idx.len() {
            if xyz[idx[k] as usize][a] as f64 - xyz[idx[k - 1] as usize][a] as f64 > eps as f64 {
                out.push(idx[start..k].to_vec());
                start = k;
            }
        }
        if !out.is_empty() {
            out.push(idx[start..].to_vec());
            return Some(out);
        }
    }
    None
}

/// The seed labels of the points `idx`, renumbered `0..k` through `map`
/// (all `u32::MAX` on entry and on return).
fn renumber(seed: &[u32], idx: &[u32], map: &mut [u32]) -> Vec<u32> {
    let mut k = 0;
    let out = idx
        .iter()
        .map(|&i| {
            let m = &mut map[seed[i as usize] as usize];
            if *m == u32::MAX {
                *m = k;
                k += 1;
            }
            *m
        })
        .collect();
    for &i in idx {
        map[seed[i as usize] as usize] = u32::MAX;
    }
    out
}

/// `comp` (ids below `count`) renumbered in order of each one's first point.
fn canonical(comp: &[u32], count: usize) -> Vec<u32> {
    let mut label = vec![u32::MAX; count];
    let mut next = 0;
    comp.iter()
        .map(|&c| {
            let l = &mut label[c as usize];
            if *l == u32::MAX {
                *l = next;
                next += 1;
            }
            *l
        })
        .collect()
}
