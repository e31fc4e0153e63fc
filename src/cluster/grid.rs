//! The voxel-grid connectivity pass behind [`ClusterMethod::Grid`](super::ClusterMethod::Grid).
//!
//! Cell side `s = eps / sqrt(3)` (shrunk by 1e-6 so rounding in the cell
//! index can never put two points more than eps apart into one cell): every
//! cell is a clique, so union-find runs over cells. Two points within eps
//! are at most `ceil(sqrt(3)) = 2` cells apart per axis, so each cell looks
//! at the 62 "forward" cells of its 5x5x5 neighbourhood. Cells are found in
//! the key-sorted cell list with one monotone pointer per (dx, dy) column,
//! since the wanted keys grow with the current cell's key.

// Axis loops `for a in 0..3` index several arrays in step; clearer than zips.
#![allow(clippy::needless_range_loop)]

use super::{canonical_from_sets, dist2, UnionFind};

/// Keeps the cell diagonal strictly below eps despite rounding in
/// `floor((x - min) / s)`; the relative error there is ~1e-16 per unit of
/// cell index, and indices are capped at [`MAX_CELLS_PER_AXIS`].
const SHRINK: f64 = 1.0 - 1e-6;
const MAX_CELLS_PER_AXIS: f64 = (1u64 << 30) as f64;
/// Below this many point pairs a cell pair is tested directly, without the
/// bounding-box filters.
const DIRECT_PAIRS: usize = 64;
/// Below this many points a comparison sort beats the radix passes.
const RADIX_MIN: usize = 1024;
/// Grids with fewer cells scan on one thread: splitting costs O(cells).
const PARALLEL_MIN_CELLS: usize = 8192;

/// Canonical labels, or `None` when the packed cell key would not fit in
/// 64 bits (the caller then falls back to the BVH).
pub(super) fn grid_clusters(xyz: &[[f32; 3]], eps: f32) -> Option<Vec<u32>> {
    let n = xyz.len();
    if n == 0 {
        return Some(Vec::new());
    }
    let grid = Grid::new(xyz, eps)?;
    let mut keys: Vec<u64> = xyz.iter().map(|p| grid.key(p)).collect();
    let mut idx: Vec<u32> = (0..n as u32).collect();
    sort_by_key(&mut keys, &mut idx, grid.max_key);

    // One sentinel past the last cell (key u64::MAX) ends every column scan
    // without a bounds test.
    let mut cell_key: Vec<u64> = Vec::new();
    let mut cell_start: Vec<u32> = Vec::new();
    for (pos, &k) in keys.iter().enumerate() {
        if pos == 0 || k != keys[pos - 1] {
            cell_start.push(pos as u32);
            cell_key.push(k);
        }
    }
    let m = cell_key.len();
    cell_start.push(n as u32);
    cell_key.push(u64::MAX);
    drop(keys);

    let pts: Vec<[f32; 3]> = idx.iter().map(|&i| xyz[i as usize]).collect();
    let cell_pts = |c: usize| &pts[cell_start[c] as usize..cell_start[c + 1] as usize];
    let boxes: Vec<Bbox> = (0..m).map(|c| Bbox::of(cell_pts(c))).collect();
    let reps: Vec<[f32; 3]> = (0..m).map(|c| boxes[c].nearest_to_center(cell_pts(c))).collect();

    let eps2 = (eps as f64) * (eps as f64);
    let cols = grid.forward_columns();
    let scan = |range: std::ops::Range<usize>| {
        let mut uf = UnionFind::new(m);
        let mut scratch = Scratch::default();
        // Each column's first candidate only moves forward with the key.
        let mut ptr = [range.start; 13];
        for c in range {
            let k = cell_key[c];
            let mut rc = uf.find(c as u32);
            for (p, &(off, width)) in ptr.iter_mut().zip(cols.iter()) {
                let lo = k + off;
                let hi = lo + width;
                while cell_key[*p] < lo {
                    *p += 1;
                }
                let mut j = *p;
                while cell_key[j] < hi {
                    let rj = uf.find(j as u32);
                    if rc != rj
                        && touches(
                            [cell_pts(c), cell_pts(j)],
                            [&boxes[c], &boxes[j]],
                            [&reps[c], &reps[j]],
                            eps2,
                            &mut scratch,
                        )
                    {
                        uf.union_roots(rc, rj);
                        rc = uf.find(rc);
                    }
                    j += 1;
                }
            }
        }
        uf
    };
    // Large grids scan in chunks of cells, one union-find each (a chunk
    // skips only the pairs it joined itself), merged afterwards: the same
    // partition for any chunking, so labels never depend on threads.
    let chunks =
        if m < PARALLEL_MIN_CELLS { 1 } else { crate::parallel::num_threads().min(m / (PARALLEL_MIN_CELLS / 2)) };
    let mut uf = if chunks <= 1 {
        scan(0..m)
    } else {
        let per = m.div_ceil(chunks);
        let mut forests = crate::parallel::map_range(chunks, |t| scan(t * per..((t + 1) * per).min(m))).into_iter();
        let mut uf = forests.next().expect("one chunk");
        for mut other in forests {
            for c in 0..m as u32 {
                let r = other.find(c);
                if r != c {
                    uf.union(c, r);
                }
            }
        }
        uf
    };

    let mut cell_of_point = vec![0u32; n];
    for c in 0..m {
        for &i in &idx[cell_start[c] as usize..cell_start[c + 1] as usize] {
            cell_of_point[i as usize] = c as u32;
        }
    }
    let root_of_cell: Vec<u32> = (0..m as u32).map(|c| uf.find(c)).collect();
    Some(canonical_from_sets(cell_of_point.iter().map(|&c| root_of_cell[c as usize]), m, n))
}

/// The grid geometry: origin, inverse side and the key strides.
struct Grid {
    lo: [f64; 3],
    inv: f64,
    /// Key stride of y and of x (z has stride 1).
    sy: u64,
    sx: u64,
    max_key: u64,
}

impl Grid {
    fn new(xyz: &[[f32; 3]], eps: f32) -> Option<Grid> {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for p in xyz {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        let side = eps as f64 / 3f64.sqrt() * SHRINK;
        let inv = 1.0 / side;
        // 2.5 cells, so rounding cannot lose a padding cell below.
        let lo = lo.map(|v| v as f64 - 2.5 * side);
        // Two empty cells of padding on each side: neighbour keys never
        // wrap into another row, so no bounds checks in the scan.
        let mut dims = [0u64; 3];
        for a in 0..3 {
            // The highest cell index of the data, plus two padding cells.
            let cells = ((hi[a] as f64 - lo[a]) * inv).floor();
            if cells.is_nan() || cells >= MAX_CELLS_PER_AXIS {
                return None;
            }
            dims[a] = cells as u64 + 3;
        }
        let sy = dims[2];
        let sx = dims[1].checked_mul(sy)?;
        let total = dims[0].checked_mul(sx)?;
        if total > 1 << 62 {
            return None;
        }
        Some(Grid { lo, inv, sy, sx, max_key: total - 1 })
    }

    #[inline]
    fn key(&self, p: &[f32; 3]) -> u64 {
        // `lo` sits 2.5 cells below the data, so the products are positive
        // and truncation is floor; through i64 because f64 -> u64 needs a
        // slower saturating sequence on x86.
        let c = |a: usize| ((p[a] as f64 - self.lo[a]) * self.inv) as i64 as u64;
        c(0) * self.sx + c(1) * self.sy + c(2)
    }

    /// `(key offset of the lowest cell, number of consecutive keys)` for
    /// each forward column: cells later in key order, so each pair is seen
    /// once. All offsets are positive because `dims >= 5`.
    fn forward_columns(&self) -> Vec<(u64, u64)> {
        let mut cols = Vec::with_capacity(13);
        for dx in 0i64..=2 {
            for dy in -2i64..=2 {
                if dx == 0 && dy < 0 {
                    continue;
                }
                if dx == 0 && dy == 0 {
                    cols.push((1, 2));
                } else {
                    let off = dx * self.sx as i64 + dy * self.sy as i64 - 2;
                    cols.push((off as u64, 5));
                }
            }
        }
        cols
    }
}

/// Axis-aligned bounds of a point set, in f32 (the coordinates' own values).
#[derive(Clone, Copy)]
struct Bbox {
    lo: [f32; 3],
    hi: [f32; 3],
}

impl Bbox {
    fn of(pts: &[[f32; 3]]) -> Bbox {
        let mut b = Bbox { lo: [f32::INFINITY; 3], hi: [f32::NEG_INFINITY; 3] };
        for p in pts {
            for a in 0..3 {
                b.lo[a] = b.lo[a].min(p[a]);
                b.hi[a] = b.hi[a].max(p[a]);
            }
        }
        b
    }

    /// The point of `pts` nearest the box centre (in f32: any point is a
    /// valid representative, this one is just the most useful).
    fn nearest_to_center(&self, pts: &[[f32; 3]]) -> [f32; 3] {
        if pts.len() == 1 {
            return pts[0];
        }
        let mid = [0, 1, 2].map(|a| 0.5 * (self.lo[a] + self.hi[a]));
        let d = |p: &[f32; 3]| (0..3).map(|a| (p[a] - mid[a]) * (p[a] - mid[a])).sum::<f32>();
        *pts.iter().min_by(|p, q| d(p).total_cmp(&d(q))).expect("a cell has points")
    }

    /// Squared distance from `p` to the box, in f32: never more than 1e-5
    /// (relative) above the exact distance, since each rounding is relative
    /// to its result; filters add that slack.
    #[inline]
    fn dist2_point_f32(&self, p: &[f32; 3]) -> f32 {
        let mut d = 0.0;
        for a in 0..3 {
            let g = (self.lo[a] - p[a]).max(p[a] - self.hi[a]).max(0.0);
            d += g * g;
        }
        d
    }

    /// Squared distance between two boxes. Each axis gap is a difference
    /// of f32 values, exact in f64 like in [`dist2`], and rounding is
    /// monotone, so this never exceeds the distance of any pair of points
    /// inside: rejecting with it cannot drop a pair within eps.
    #[inline]
    fn dist2_box(&self, o: &Bbox) -> f64 {
        let mut d = 0.0;
        for a in 0..3 {
            let g = (self.lo[a] as f64 - o.hi[a] as f64).max(o.lo[a] as f64 - self.hi[a] as f64).max(0.0);
            d += g * g;
        }
        d
    }
}

#[derive(Default)]
struct Scratch {
    a: Vec<[f32; 3]>,
    b: Vec<[f32; 3]>,
}

/// True when some point of cell `a` is within eps of some point of cell
/// `b`, given their points, bounding boxes and representative points.
fn touches(pts: [&[[f32; 3]]; 2], boxes: [&Bbox; 2], reps: [&[f32; 3]; 2], eps2: f64, s: &mut Scratch) -> bool {
    let ([a, b], [ba, bb]) = (pts, boxes);
    // The representatives are real points near each cell's middle: in dense
    // regions they settle most neighbouring pairs in O(1).
    if dist2(reps[0], reps[1]) <= eps2 {
        return true;
    }
    if a.len() == 1 && b.len() == 1 {
        return false;
    }
    if ba.dist2_box(bb) > eps2 {
        return false;
    }
    if a.len() * b.len() <= DIRECT_PAIRS {
        return any_pair(a, b, eps2);
    }
    // Only points near the other cell can have a partner there. The filter
    // runs in f32: each rounding is relative to its result, so the f32
    // distance is within 1e-5 (relative) of the exact one and this slack
    // keeps every point that has a partner.
    let reach2 = (eps2 * (1.0 + 1e-5)) as f32 + f32::MIN_POSITIVE;
    s.a.clear();
    s.a.extend(a.iter().filter(|p| bb.dist2_point_f32(p) <= reach2));
    if s.a.is_empty() {
        return false;
    }
    let near_a = Bbox::of(&s.a);
    s.b.clear();
    s.b.extend(b.iter().filter(|p| near_a.dist2_point_f32(p) <= reach2));
    any_pair(&s.a, &s.b, eps2)
}

#[inline]
fn any_pair(a: &[[f32; 3]], b: &[[f32; 3]], eps2: f64) -> bool {
    a.iter().any(|p| b.iter().any(|q| dist2(p, q) <= eps2))
}

/// Sorts `idx` by `keys` (both permuted), stably, so points of one cell
/// stay in index order: LSD radix with as few passes as the key range
/// needs, each digit at most 14 bits (a 64 KiB histogram stays in L2).
fn sort_by_key(keys: &mut Vec<u64>, idx: &mut Vec<u32>, max_key: u64) {
    let n = keys.len();
    if n < RADIX_MIN {
        let mut pairs: Vec<(u64, u32)> = keys.iter().copied().zip(idx.iter().copied()).collect();
        pairs.sort_unstable();
        for (k, (key, i)) in pairs.into_iter().enumerate() {
            keys[k] = key;
            idx[k] = i;
        }
        return;
    }
    let bits = 64 - max_key.leading_zeros();
    let passes = bits.div_ceil(14).max(1);
    let digit = bits.div_ceil(passes);
    let mask = (1u64 << digit) - 1;
    let mut k2 = vec![0u64; n];
    let mut i2 = vec![0u32; n];
    let mut count = vec![0u32; 1 << digit];
    for pass in 0..passes {
        let shift = pass * digit;
        count.iter_mut().for_each(|c| *c = 0);
        for &k in keys.iter() {
            count[((k >> shift) & mask) as usize] += 1;
        }
        if count.iter().any(|&c| c as usize == n) {
            continue; // every key has the same digit: nothing moves
        }
        let mut acc = 0u32;
        for c in count.iter_mut() {
            let v = *c;
            *c = acc;
            acc += v;
        }
        for (&k, &i) in keys.iter().zip(idx.iter()) {
            let d = ((k >> shift) & mask) as usize;
            let at = count[d] as usize;
            k2[at] = k;
            i2[at] = i;
            count[d] += 1;
        }
        std::mem::swap(keys, &mut k2);
        std::mem::swap(idx, &mut i2);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radix_sort_is_stable_and_sorted() {
        let mut rng = crate::Rng::new(9);
        for (n, range) in [(10usize, 7u32), (5000, 3), (5000, 1 << 20), (5000, u32::MAX)] {
            let mut keys: Vec<u64> = (0..n).map(|_| rng.below(range) as u64 * 977).collect();
            let max = *keys.iter().max().unwrap();
            let mut want: Vec<(u64, u32)> = keys.iter().copied().zip(0..).collect();
            want.sort();
            let mut idx: Vec<u32> = (0..n as u32).collect();
            sort_by_key(&mut keys, &mut idx, max);
            let got: Vec<(u64, u32)> = keys.into_iter().zip(idx).collect();
            assert_eq!(got, want, "n {n} range {range}");
        }
    }

    #[test]
    fn same_cell_points_are_within_eps() {
        // Dense points, many near cell corners: every pair sharing a key
        // must be within eps (the clique property the union relies on).
        let eps = 0.25f32;
        let mut rng = crate::Rng::new(5);
        let pts: Vec<[f32; 3]> = (0..4000).map(|_| [0.0; 3].map(|_: f32| rng.uniform(-0.3, 0.3))).collect();
        let g = Grid::new(&pts, eps).unwrap();
        let mut by_key: std::collections::HashMap<u64, Vec<[f32; 3]>> = Default::default();
        for p in &pts {
            by_key.entry(g.key(p)).or_default().push(*p);
        }
        let eps2 = (eps as f64).powi(2);
        let worst =
            by_key.values().flat_map(|c| c.iter().flat_map(|a| c.iter().map(|b| dist2(a, b)))).fold(0.0, f64::max);
        assert!(worst <= eps2 && worst > 0.6 * eps2, "worst same-cell distance² {worst}");
    }

    #[test]
    fn falls_back_when_the_key_overflows() {
        assert!(grid_clusters(&[[0.0; 3], [1e30, 1e30, 1e30]], 0.01).is_none());
        assert_eq!(super::super::euclidean_clusters(&[[0.0; 3], [1e30, 1e30, 1e30]], 0.01).unwrap(), vec![0, 1]);
    }
}
