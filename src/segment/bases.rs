//! A hierarchy in which ground-level points link only through raised ones.
//!
//! On a whole sweep, what the ground model leaves at ground level (curbs,
//! grass, the object bases re-attachment gives back) joins things that
//! stand apart: a parked car and a tree trunk 2 m from it are one component
//! at every threshold through a strip of points 0.1-0.3 m above the road.
//! No threshold separates them, so no node of the tree is the car alone.
//!
//! Here the *base* points take no part in the clustering. The hierarchy is
//! built over the raised points alone; each base point follows its nearest
//! raised point within a radius into every node of that point, so a car's
//! base stays with the car; the base points with no raised point in reach
//! (a curb far from anything) get a hierarchy of their own beside it. A
//! base strip can then no longer join two objects, and a base point never
//! splits from the raised point it follows.

use crate::error::{Error, Result};
use crate::grid::Columns;
use crate::segment::cluster::{check_points, UnionFind};
use crate::segment::hierarchy::{Hierarchy, HierarchyBuilder};
use crate::segment::tree::Tree;

impl HierarchyBuilder {
    /// Builds the hierarchy of `xyz` in which the points flagged in `bases`
    /// link only through the others: the levels are those of the raised
    /// points, each base point joins the components of its nearest raised
    /// point within `radius` (m, on `(x, y, z_scale * z)`; ties to the
    /// lower index), and the base points with none in reach are clustered
    /// among themselves with the same thresholds. A base also joins, at
    /// every level, the components of all raised points within `glue` (at
    /// most `radius`): two pieces of one object that touch through its
    /// base stay one, while a strip of bases still cannot chain. `radius`
    /// 0, or no base point, gives [`HierarchyBuilder::build`]'s hierarchy.
    ///
    /// Fails as [`HierarchyBuilder::build`] does, and when `bases` does not
    /// hold one flag per point, `radius` is negative or not finite, or
    /// `glue` is negative or above `radius`.
    pub fn build_with_bases(&self, xyz: &[[f32; 3]], bases: &[bool], radius: f32, glue: f32) -> Result<Hierarchy> {
        if bases.len() != xyz.len() {
            return Err(Error::invalid(
                "bases",
                format!("expected one flag per point, got {} flags for {} points", bases.len(), xyz.len()),
            ));
        }
        if !(radius.is_finite() && radius >= 0.0) {
            return Err(Error::invalid(
                "base_radius",
                format!("expected a finite distance >= 0 (0 turns bases off), got {radius}"),
            ));
        }
        if !(glue >= 0.0 && glue <= radius) {
            return Err(Error::invalid(
                "base_glue",
                format!("expected a distance from 0 to base_radius ({radius}), got {glue}"),
            ));
        }
        let raised: Vec<u32> = (0..xyz.len() as u32).filter(|&i| !bases[i as usize]).collect();
        if radius == 0.0 || raised.len() == xyz.len() || raised.is_empty() {
            return self.build(xyz);
        }
        check_points(xyz, "points")?;
        let low: Vec<u32> = (0..xyz.len() as u32).filter(|&i| bases[i as usize]).collect();
        let pick = |ids: &[u32]| ids.iter().map(|&i| xyz[i as usize]).collect::<Vec<_>>();
        let upper = self.build(&pick(&raised))?;
        let num_levels = self.eps_of().len() as u8;
        let fine = dense(&upper.tree().labels_at_level(num_levels - 1));
        let near = nearest_within(xyz, &raised, &low, radius, self.z_scale_of(), &fine, glue);
        crate::interrupt::check()?;
        let alone: Vec<u32> = low.iter().zip(&near).filter(|(_, f)| f.0.is_none()).map(|(&i, _)| i).collect();
        let lower = if alone.is_empty() { None } else { Some(self.build(&pick(&alone))?) };
        let levels: Vec<Vec<u32>> = (0..num_levels)
            .map(|level| {
                let mut labels = vec![0u32; xyz.len()];
                let up = glued(&dense(&upper.tree().labels_at_level(level)), &fine, &near);
                for (&i, &l) in raised.iter().zip(&up) {
                    labels[i as usize] = l;
                }
                for (&i, (f, _)) in low.iter().zip(&near) {
                    if let Some(j) = f {
                        labels[i as usize] = up[*j as usize];
                    }
                }
                if let Some(lower) = &lower {
                    let offset = up.iter().max().map_or(0, |&m| m + 1);
                    for (&i, l) in alone.iter().zip(dense(&lower.tree().labels_at_level(level))) {
                        labels[i as usize] = offset + l;
                    }
                }
                labels
            })
            .collect();
        let tree = Tree::from_partitions(xyz.len(), &levels)?;
        Ok(Hierarchy::from_tree(tree, self.eps_of().to_vec(), self.z_scale_of()))
    }
}

/// Node ids relabelled `0..k` in order of first appearance: the ids of a
/// tree may exceed its point count, the labels of a partition may not.
fn dense(labels: &[u32]) -> Vec<u32> {
    let mut map = std::collections::HashMap::new();
    labels
        .iter()
        .map(|&l| {
            let next = map.len() as u32;
            *map.entry(l).or_insert(next)
        })
        .collect()
}

/// One level's labels of the raised points (`level`), with the components
/// each base touches (`near[b].1`, labels of the finest level `fine`)
/// joined; relabelled `0..k`.
fn glued(level: &[u32], fine: &[u32], near: &[(Option<u32>, Vec<u32>)]) -> Vec<u32> {
    if near.iter().all(|(_, t)| t.len() < 2) {
        return level.to_vec();
    }
    let mut fine_to_level = vec![0u32; fine.iter().max().map_or(0, |&m| m as usize + 1)];
    for (&f, &l) in fine.iter().zip(level) {
        fine_to_level[f as usize] = l;
    }
    let mut uf = UnionFind::new(level.iter().max().map_or(0, |&m| m as usize + 1));
    for (_, touched) in near {
        for w in touched.windows(2) {
            uf.union(fine_to_level[w[0] as usize], fine_to_level[w[1] as usize]);
        }
    }
    dense(&level.iter().map(|&l| uf.find(l)).collect::<Vec<_>>())
}

/// For each of `queries`: the position in `targets` of its nearest target
/// within `radius` on `(x, y, z_scale * z)`, ties to the lower position
/// (`None` when none is in reach), and the distinct labels `fine` of the
/// targets within `glue`, ascending.
fn nearest_within(
    xyz: &[[f32; 3]],
    targets: &[u32],
    queries: &[u32],
    radius: f32,
    z_scale: f32,
    fine: &[u32],
    glue: f32,
) -> Vec<(Option<u32>, Vec<u32>)> {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for &i in targets {
        for a in 0..2 {
            lo[a] = lo[a].min(xyz[i as usize][a] as f64);
            hi[a] = hi[a].max(xyz[i as usize][a] as f64);
        }
    }
    let columns = Columns::new(lo, hi, radius as f64);
    let positions: Vec<u32> = (0..targets.len() as u32).collect();
    let (start, sorted) = columns.sort(&positions, |&j| xyz[targets[j as usize] as usize]);
    let (r2, g2) = (radius * radius, glue * glue);
    use crate::parallel::CHUNK_POINTS as CHUNK;
    let parts = crate::parallel::map_range(queries.len().div_ceil(CHUNK), |c| {
        queries[c * CHUNK..queries.len().min((c + 1) * CHUNK)]
            .iter()
            .map(|&q| {
                let o = xyz[q as usize];
                let mut best: Option<(f32, u32)> = None;
                let mut touched = Vec::new();
                for (a, b) in columns.neighbourhood(&o) {
                    for &j in &sorted[start[a] as usize..start[b + 1] as usize] {
                        let p = xyz[targets[j as usize] as usize];
                        let dz = p[2] * z_scale - o[2] * z_scale;
                        let d = (p[0] - o[0]).powi(2) + (p[1] - o[1]).powi(2) + dz * dz;
                        if d <= r2 && best.is_none_or(|(bd, bj)| d < bd || (d == bd && j < bj)) {
                            best = Some((d, j));
                        }
                        if glue > 0.0 && d <= g2 {
                            touched.push(fine[j as usize]);
                        }
                    }
                }
                touched.sort_unstable();
                touched.dedup();
                (best.map(|(_, j)| j), touched)
            })
            .collect::<Vec<_>>()
    });
    parts.into_iter().flatten().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn partition_of(tree: &Tree, level: u8) -> Vec<u32> {
        dense(&tree.labels_at_level(level))
    }

    /// Two boxes 2 m apart joined by a dense strip at ground level.
    fn bridged() -> (Vec<[f32; 3]>, Vec<bool>) {
        let mut xyz = Vec::new();
        let mut bases = Vec::new();
        for (x0, z0) in [(0.0f32, 0.5f32), (3.0, 0.5)] {
            for i in 0..5 {
                for k in 0..5 {
                    xyz.push([x0 + 0.1 * i as f32, 0.1 * k as f32, z0 + 0.1 * k as f32]);
                    bases.push(false);
                }
            }
        }
        for i in 0..40 {
            xyz.push([0.4 + 0.065 * i as f32, 0.0, 0.05]);
            bases.push(true);
        }
        (xyz, bases)
    }

    #[test]
    fn a_base_strip_no_longer_joins_what_it_touches() {
        let (xyz, bases) = bridged();
        let b = HierarchyBuilder::new().eps(&[1.0, 0.5, 0.2]);
        let plain = b.build(&xyz).unwrap();
        assert_eq!(plain.tree().roots().len(), 1, "the strip joins the boxes at every level");
        let based = b.build_with_bases(&xyz, &bases, 0.5, 0.0).unwrap();
        let fine = partition_of(based.tree(), 2);
        assert_ne!(fine[0], fine[25], "the boxes stay apart");
        assert_eq!(based.eps(), plain.eps());
        // Each strip point within 0.5 m of a box follows its nearest box point.
        for (k, p) in xyz.iter().enumerate().skip(50) {
            let d0 = (0..25).map(|j| dist2(p, &xyz[j])).fold(f32::INFINITY, f32::min);
            let d1 = (25..50).map(|j| dist2(p, &xyz[j])).fold(f32::INFINITY, f32::min);
            if d0.min(d1) <= 0.25 {
                assert_eq!(fine[k], if d0 <= d1 { fine[0] } else { fine[25] }, "point {k}");
            } else {
                assert_ne!(fine[k], fine[0]);
                assert_ne!(fine[k], fine[25]);
            }
        }
    }

    fn dist2(a: &[f32; 3], b: &[f32; 3]) -> f32 {
        (0..3).map(|i| (a[i] - b[i]).powi(2)).sum()
    }

    #[test]
    fn no_bases_or_radius_zero_is_the_plain_hierarchy() {
        let (xyz, bases) = bridged();
        let b = HierarchyBuilder::new().eps(&[1.0, 0.5, 0.2]).z_scale(0.5);
        let plain = b.build(&xyz).unwrap();
        assert_eq!(b.build_with_bases(&xyz, &vec![false; xyz.len()], 0.5, 0.2).unwrap(), plain);
        assert_eq!(b.build_with_bases(&xyz, &vec![true; xyz.len()], 0.5, 0.2).unwrap(), plain);
        assert_eq!(b.build_with_bases(&xyz, &bases, 0.0, 0.0).unwrap(), plain);
    }

    #[test]
    fn bad_bases_and_radius_are_named() {
        let (xyz, bases) = bridged();
        let b = HierarchyBuilder::new();
        let e = b.build_with_bases(&xyz, &bases[1..], 0.5, 0.0).unwrap_err().to_string();
        assert!(e.contains("bases") && e.contains("89 flags for 90 points"), "{e}");
        for r in [-1.0, f32::NAN, f32::INFINITY] {
            let e = b.build_with_bases(&xyz, &bases, r, 0.0).unwrap_err().to_string();
            assert!(e.contains("base_radius"), "{e}");
        }
        for g in [-0.1, 0.6, f32::NAN] {
            let e = b.build_with_bases(&xyz, &bases, 0.5, g).unwrap_err().to_string();
            assert!(e.contains("base_glue"), "{e}");
        }
    }

    /// Brute force: union-find over the raised pairs within each threshold,
    /// base points following their nearest raised point, the rest among
    /// themselves.
    fn reference(xyz: &[[f32; 3]], bases: &[bool], eps: &[f32], radius: f32, glue: f32, zs: f32) -> Vec<Vec<u32>> {
        let s = |p: &[f32; 3]| [p[0], p[1], p[2] * zs];
        let d2 = |a: usize, b: usize| dist2(&s(&xyz[a]), &s(&xyz[b]));
        let n = xyz.len();
        let follow: Vec<Option<usize>> = (0..n)
            .map(|i| {
                if !bases[i] {
                    return None;
                }
                (0..n)
                    .filter(|&j| !bases[j] && d2(i, j) <= radius * radius)
                    .min_by(|&a, &b| d2(i, a).partial_cmp(&d2(i, b)).unwrap().then(a.cmp(&b)))
            })
            .collect();
        eps.iter()
            .map(|&e| {
                let mut parent: Vec<usize> = (0..n).collect();
                fn find(p: &mut [usize], mut i: usize) -> usize {
                    while p[i] != i {
                        p[i] = p[p[i]];
                        i = p[i];
                    }
                    i
                }
                for a in 0..n {
                    for b in a + 1..n {
                        let same_kind = bases[a] == bases[b];
                        let alone = |i: usize| bases[i] && follow[i].is_none();
                        let linked = (same_kind && (!bases[a] || (alone(a) && alone(b))) && d2(a, b) <= e * e)
                            || (!same_kind && d2(a, b) <= glue * glue);
                        if linked {
                            let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                            parent[ra] = rb;
                        }
                    }
                }
                for (i, f) in follow.iter().enumerate() {
                    if let Some(j) = *f {
                        let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
                        parent[ri] = rj;
                    }
                }
                dense(&(0..n).map(|i| find(&mut parent, i) as u32).collect::<Vec<_>>())
            })
            .collect()
    }

    #[test]
    fn levels_match_brute_force_on_random_clouds() {
        let mut rng = crate::rng::Rng::new(7);
        let eps = [1.5f32, 0.8, 0.4, 0.2];
        for trial in 0..40 {
            let n = 20 + rng.below(80) as usize;
            let xyz: Vec<[f32; 3]> =
                (0..n).map(|_| [rng.uniform(0.0, 4.0), rng.uniform(0.0, 4.0), rng.uniform(0.0, 1.5)]).collect();
            let bases: Vec<bool> = xyz.iter().map(|p| p[2] < 0.4).collect();
            let (radius, zs) = ([0.3f32, 0.6, 1.0][trial % 3], [1.0f32, 0.5][trial % 2]);
            let glue = [0.0f32, 0.25, radius][trial % 4 % 3];
            let h = HierarchyBuilder::new().eps(&eps).z_scale(zs).build_with_bases(&xyz, &bases, radius, glue).unwrap();
            let want = reference(&xyz, &bases, &eps, radius, glue, zs);
            for (level, w) in want.iter().enumerate() {
                assert_eq!(&partition_of(h.tree(), level as u8), w, "trial {trial}, level {level}");
            }
        }
    }
}
