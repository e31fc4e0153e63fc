//! The parry3d-BVH connectivity pass behind [`ClusterMethod::ParryBvh`](super::ClusterMethod::ParryBvh).
//!
//! One BVH over the points (degenerate AABBs); each point queries the box of
//! half-side eps around it and unions with every candidate within eps. The
//! points are split into one chunk per thread, each with its own union-find
//! over all points (so a chunk skips pairs it already joined); the chunks'
//! forests are then merged, which gives the same partition as a serial run.

use parry3d::bounding_volume::Aabb;
use parry3d::math::Vector;
use parry3d::partitioning::{Bvh, BvhBuildStrategy};

use super::{dist2, UnionFind};

pub(super) fn bvh_clusters(xyz: &[[f32; 3]], eps: f32) -> Vec<u32> {
    let n = xyz.len();
    if n == 0 {
        return Vec::new();
    }
    let v = |p: &[f32; 3]| Vector::new(p[0], p[1], p[2]);
    let bvh = Bvh::from_iter(BvhBuildStrategy::Binned, xyz.iter().enumerate().map(|(i, p)| (i, Aabb::new(v(p), v(p)))));
    let eps2 = (eps as f64) * (eps as f64);

    let chunks = crate::parallel::num_threads().clamp(1, n.div_ceil(1024));
    let per = n.div_ceil(chunks);
    let forests = crate::parallel::map_range(chunks, |c| {
        let mut uf = UnionFind::new(n);
        for i in c * per..((c + 1) * per).min(n) {
            let p = &xyz[i];
            let r = reach(p, eps);
            let q = Aabb::new(v(p) - Vector::splat(r), v(p) + Vector::splat(r));
            for j in bvh.intersect_aabb(&q) {
                if j as usize != i && dist2(p, &xyz[j as usize]) <= eps2 {
                    uf.union(i as u32, j);
                }
            }
        }
        uf
    });
    let mut iter = forests.into_iter();
    let mut uf = iter.next().expect("at least one chunk");
    for mut other in iter {
        for i in 0..n as u32 {
            let r = other.find(i);
            if r != i {
                uf.union(i, r);
            }
        }
    }
    uf.labels()
}

/// Half-side of the query box around `p`. The box is built in f32, so it is
/// widened past any rounding of `p +- eps`: a few ulps of `p`'s own largest
/// coordinate (1e-5 relative is ~100 ulps), so no pair within eps is missed
/// and the exact f64 test decides. Per point, not per cloud: one far point
/// must not widen every other point's box (at 1e9 m that was ~10 km, and
/// the pass turned quadratic).
#[inline]
fn reach(p: &[f32; 3], eps: f32) -> f32 {
    let own = p.iter().fold(0f32, |m, v| m.max(v.abs()));
    eps + 1e-5 * (eps + own)
}
