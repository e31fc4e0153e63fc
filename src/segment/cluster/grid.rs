//! The voxel-grid connectivity pass behind [`ClusterMethod::Grid`](super::ClusterMethod::Grid).
//!
//! Cell side `s = eps / sqrt(3)` (shrunk by 1e-6 so rounding in the cell
//! index can never put two points more than eps apart into one cell): every
//! cell is a clique, so union-find runs over cells. Two points within eps
//! are at most `ceil(sqrt(3)) = 2` cells apart per axis, so each cell looks
//! at the 62 "forward" cells of its 5x5x5 neighbourhood. Cells are found in
//! the key-sorted cell list with one monotone pointer per x slab (dx = 0,
//! 1, 2; each slab a key range, filtered by z), since the wanted keys grow
//! with the current cell's key.
//!
//! For a hierarchy, [`grid_levels`] sorts the points once on the finest
//! grid; each coarser grid (an integer factor coarser) is a grid of blocks
//! of finest cells ([`Blocks`]) that holds no points of its own, and a block
//! pair that neither its representatives nor its boxes settle descends to
//! the finest cells near the other block. Coarser levels are seeded with
//! the finest components and labelled per finest component.
//!
//! Where the instructions go, and what was tried and dropped, is in
//! `benches/README.md`.

// Axis loops `for a in 0..3` index several arrays in step; clearer than zips.
#![allow(clippy::needless_range_loop)]

use super::{dist2, Levels, UnionFind};
use crate::segment::tree::Groups;

/// Keeps the cell diagonal strictly below eps despite rounding in
/// `floor((x - min) / s)`; the relative error there is ~1e-16 per unit of
/// cell index, and indices are capped at [`MAX_CELLS_PER_AXIS`].
const SHRINK: f64 = 1.0 - 1e-6;
const MAX_CELLS_PER_AXIS: f64 = (1u64 << 30) as f64;
/// Largest ratio of a hierarchy threshold to the finest one that shares
/// the finest grid; beyond it, levels are clustered one by one.
const MAX_FACTOR: u32 = 1 << 15;
/// Below this many point pairs a cell pair is tested directly, without the
/// bounding-box filters.
const DIRECT_PAIRS: usize = 64;
/// Below this many points a comparison sort beats the radix passes.
const RADIX_MIN: usize = 1024;
/// Grids with fewer cells scan on one thread: splitting costs O(cells).
const PARALLEL_MIN_CELLS: usize = 8192;

/// Canonical labels, or `None` when the packed cell key would not fit in
/// 64 bits (the caller then falls back to the BVH). `seed`, when given, is
/// a partition the result coarsens (see `clusters_seeded`).
pub(super) fn grid_clusters(xyz: &[[f32; 3]], eps: f32, seed: Option<&[u32]>) -> Option<Vec<u32>> {
    if xyz.is_empty() {
        return Some(Vec::new());
    }
    let grid = Grid::new(xyz, eps, 0)?;
    Some(Cells::sort(xyz, &grid).components(&grid, eps, seed))
}

/// All levels of a hierarchy (`eps` strictly descending) when every
/// threshold is the finest one times an integer, as the default
/// [2, 1, 0.5, 0.25] and the sweep ladder [3, 2, 1.5, 1, 0.5, 0.25] are;
/// `None` otherwise or when the key would overflow (the caller then
/// clusters level by level).
///
/// The finest grid is sorted once. A coarser grid whose side is `k` finest
/// sides, on the same origin, is exactly a grid of `k x k x k` blocks of
/// finest cells (`floor(floor(x) / k) = floor(x / k)`), so its cells ([`Blocks`]) are lists of finest
/// cells, built by sorting the finest cells (tens of thousands) by their
/// shifted coordinates: no point is sorted or copied again, and a block
/// pair descends to point pairs only between finest cells near the other
/// block. Each coarser level is then seeded with the finest level's
/// components, and labelled per finest component.
pub(super) fn grid_levels(xyz: &[[f32; 3]], eps: &[f32]) -> Option<Levels> {
    let finest = *eps.last()?;
    // Each threshold as `k` finest ones, `k` an integer (exactly, in f32).
    // A block of `k` finest cells of side `finest / sqrt(3)` (shrunk) then
    // has a diagonal below `k * finest`, so it is a clique at that
    // threshold, and blocks within it are at most two apart per axis.
    let factors: Vec<u32> = eps
        .iter()
        .map(|&e| {
            let k = (e / finest).round();
            (k >= 1.0 && k <= MAX_FACTOR as f32 && finest * k == e).then_some(k as u32)
        })
        .collect::<Option<_>>()?;
    let k = eps.len() - 1;
    if xyz.is_empty() {
        return Some(Levels { fine: Vec::new(), coarse: vec![Vec::new(); k], groups: Groups::new(&[]) });
    }
    let grid = Grid::new(xyz, finest, factors[0])?;
    let cells = Cells::sort(xyz, &grid);
    let m = cells.len();
    // The blocks depend on the finest cells only, not on their components:
    // they are built while the finest level scans.
    let (fine_roots, blocks) = crate::parallel::join(
        || cells.roots(&grid, finest, UnionFind::new(m)),
        || {
            crate::parallel::map(&factors[..k], |&f| {
                let grid_j = grid.coarsened(f);
                let (blocks, block_of) = Blocks::new(&cells, &grid_j, f);
                (grid_j, blocks, block_of)
            })
        },
    );
    let mut order: Vec<usize> = (0..k).collect();
    // Costliest first (the finest blocks, most of them), so that the pool
    // starts it at once and fills the other thread with the rest.
    order.sort_by_key(|&l| std::cmp::Reverse(blocks[l].1.len()));
    let block_roots = |l: usize| {
        let (grid_j, blocks, block_of) = &blocks[l];
        // Seeded per finest cell (its points share one component).
        let mut seeded = UnionFind::new(blocks.len());
        let mut first_block = vec![u32::MAX; m];
        for (f, &b) in block_of.iter().enumerate() {
            let first = &mut first_block[fine_roots[f] as usize];
            if *first == u32::MAX {
                *first = b;
            } else {
                seeded.union(*first, b);
            }
        }
        (l, blocks.roots(&cells, grid_j, eps[l], seeded))
    };
    // The finest labels and the tree's grouping of the points by them are
    // per-point passes that the coarser levels do not need: they run
    // meanwhile.
    let (mut roots, (fine, comp_cell, groups)) = crate::parallel::join(
        || crate::parallel::map(&order, |&l| block_roots(l)),
        || {
            let (fine, comp_cell) = cells.labels(&fine_roots);
            let groups = Groups::new(&fine);
            (fine, comp_cell, groups)
        },
    );
    roots.sort_by_key(|r| r.0);
    // A component's first point is the first point of its first finest
    // component, and those are numbered by first point: numbering the
    // components as the finest ones meet them is canonical.
    let coarse = roots
        .iter()
        .map(|(l, roots)| {
            let block_of = &blocks[*l].2;
            let mut label_of_root = vec![u32::MAX; roots.len()];
            let mut next = 0u32;
            comp_cell
                .iter()
                .map(|&c| {
                    let l = &mut label_of_root[roots[block_of[c as usize] as usize] as usize];
                    if *l == u32::MAX {
                        *l = next;
                        next += 1;
                    }
                    *l
                })
                .collect()
        })
        .collect();
    Some(Levels { fine, coarse, groups })
}

/// The cells of a coarser grid as blocks of finest cells: per block its
/// key, z coordinate, bounding box and representative point (a finest
/// representative), and its finest cells `cells[start[b]..start[b + 1]]`.
/// `key` and `start` end with a sentinel like [`Cells`]'.
struct Blocks {
    key: Vec<u64>,
    z: Vec<u32>,
    start: Vec<u32>,
    cells: Vec<u32>,
    boxes: Vec<Bbox>,
    reps: Vec<[f32; 3]>,
}

impl Blocks {
    /// The blocks of `coarse`, a grid of `k` of `fine`'s cells per axis
    /// ([`Grid::coarsened`]): the finest cells sorted by block key (stable,
    /// so in key order within a block), boxes merged, and as
    /// representative the finer one nearest the block box's centre; and
    /// the block of each finest cell.
    fn new(fine: &Cells, coarse: &Grid, k: u32) -> (Blocks, Vec<u32>) {
        let m = fine.len();
        let mut keys: Vec<u64> = fine.coord[..m].iter().map(|c| coarse.pack(&c.map(|v| v / k))).collect();
        let mut order: Vec<u32> = (0..m as u32).collect();
        sort_by_key(&mut keys, &mut order, coarse.max_key);

        let mut out = Blocks {
            key: Vec::with_capacity(m + 1),
            z: Vec::with_capacity(m),
            start: Vec::with_capacity(m + 1),
            cells: Vec::new(),
            boxes: Vec::with_capacity(m),
            reps: Vec::with_capacity(m),
        };
        let mut block_of = vec![0u32; m];
        let mut pos = 0;
        while pos < m {
            let first = pos;
            let f = order[pos] as usize;
            let mut bx = fine.boxes[f];
            pos += 1;
            while pos < m && keys[pos] == keys[first] {
                bx = bx.union(&fine.boxes[order[pos] as usize]);
                pos += 1;
            }
            let b = out.key.len() as u32;
            let mid = bx.mid();
            let mut rep = fine.reps[f];
            let mut best = mid_dist2(&rep, &mid);
            for &g in &order[first..pos] {
                block_of[g as usize] = b;
                let d = mid_dist2(&fine.reps[g as usize], &mid);
                if d < best {
                    (rep, best) = (fine.reps[g as usize], d);
                }
            }
            out.key.push(keys[first]);
            out.z.push(fine.coord[f][2] / k);
            out.start.push(first as u32);
            out.boxes.push(bx);
            out.reps.push(rep);
        }
        out.key.push(u64::MAX);
        out.start.push(m as u32);
        out.cells = order;
        (out, block_of)
    }

    fn len(&self) -> usize {
        self.key.len() - 1
    }

    /// [`Cells::roots`] for the blocks, at the coarser `eps`.
    fn roots(&self, fine: &Cells, grid: &Grid, eps: f32, seeded: UnionFind) -> Vec<u32> {
        let eps2 = (eps as f64) * (eps as f64);
        let cells = |b: usize| &self.cells[self.start[b] as usize..self.start[b + 1] as usize];
        scan_roots(&self.key, &self.z, grid, seeded, |a, b, s| {
            if dist2(&self.reps[a], &self.reps[b]) <= eps2 {
                return true;
            }
            let (ba, bb) = (&self.boxes[a], &self.boxes[b]);
            if ba.dist2_box(bb) > eps2 {
                return false;
            }
            // Only finest cells near the other block can hold a pair.
            s.cells.clear();
            s.cells.extend(cells(b).iter().copied().filter(|&g| fine.boxes[g as usize].dist2_box(ba) <= eps2));
            if s.cells.is_empty() {
                return false;
            }
            let near_b = std::mem::take(&mut s.cells);
            let found = cells(a).iter().any(|&f| {
                let bf = &fine.boxes[f as usize];
                bf.dist2_box(bb) <= eps2
                    && near_b.iter().any(|&g| {
                        let g = g as usize;
                        bf.dist2_box(&fine.boxes[g]) <= eps2
                            && touches(
                                [fine.cell_pts(f as usize), fine.cell_pts(g)],
                                [bf, &fine.boxes[g]],
                                [&fine.reps[f as usize], &fine.reps[g]],
                                eps2,
                                s,
                            )
                    })
            });
            s.cells = near_b;
            found
        })
    }
}

/// The points sorted by cell, and per cell its key, integer coordinates,
/// bounding box and representative point. `key` and `start` end with a
/// sentinel (key `u64::MAX`, start `n`).
struct Cells {
    key: Vec<u64>,
    coord: Vec<[u32; 3]>,
    start: Vec<u32>,
    /// Point indices in cell order.
    idx: Vec<u32>,
    /// Their coordinates, in the same order.
    pts: Vec<[f32; 3]>,
    boxes: Vec<Bbox>,
    reps: Vec<[f32; 3]>,
}

impl Cells {
    /// Radix-sorts the points by cell key (points of a cell in index order).
    fn sort(xyz: &[[f32; 3]], grid: &Grid) -> Cells {
        let n = xyz.len();
        let mut keys: Vec<u64> = xyz.iter().map(|p| grid.key(p)).collect();
        let mut idx: Vec<u32> = (0..n as u32).collect();
        sort_by_key(&mut keys, &mut idx, grid.max_key);

        // One sentinel past the last cell (key u64::MAX) ends every column
        // scan without a bounds test.
        let mut key: Vec<u64> = Vec::with_capacity(n + 1);
        let mut start: Vec<u32> = Vec::with_capacity(n + 1);
        for (pos, &k) in keys.iter().enumerate() {
            if pos == 0 || k != keys[pos - 1] {
                start.push(pos as u32);
                key.push(k);
            }
        }
        let m = key.len();
        start.push(n as u32);
        key.push(u64::MAX);
        drop(keys);

        let pts: Vec<[f32; 3]> = idx.iter().map(|&i| xyz[i as usize]).collect();
        let cell_pts = |c: usize| &pts[start[c] as usize..start[c + 1] as usize];
        let boxes: Vec<Bbox> = (0..m).map(|c| Bbox::of(cell_pts(c))).collect();
        let reps: Vec<[f32; 3]> = (0..m).map(|c| boxes[c].nearest_to_center(cell_pts(c))).collect();
        let coord: Vec<[u32; 3]> = (0..m).map(|c| grid.coord(&pts[start[c] as usize])).collect();
        Cells { key, coord, start, idx, pts, boxes, reps }
    }

    fn len(&self) -> usize {
        self.key.len() - 1
    }

    fn cell_pts(&self, c: usize) -> &[[f32; 3]] {
        &self.pts[self.start[c] as usize..self.start[c + 1] as usize]
    }

    /// Canonical point labels from the root of every cell, and the first
    /// cell of each component (in label order). One scatter per point: the
    /// components are numbered by their first point, the minimum of their
    /// cells' first points (points of a cell are in index order).
    fn labels(&self, roots: &[u32]) -> (Vec<u32>, Vec<u32>) {
        let m = self.len();
        let mut first = vec![u32::MAX; m];
        for c in 0..m {
            let r = roots[c] as usize;
            first[r] = first[r].min(self.idx[self.start[c] as usize]);
        }
        let mut by_first: Vec<(u32, u32)> =
            (0..m as u32).filter(|&r| first[r as usize] != u32::MAX).map(|r| (first[r as usize], r)).collect();
        by_first.sort_unstable();
        let mut label_of_root = vec![0u32; m];
        for (l, &(_, r)) in by_first.iter().enumerate() {
            label_of_root[r as usize] = l as u32;
        }
        let mut out = vec![0u32; self.idx.len()];
        let mut comp_cell = vec![0u32; by_first.len()];
        for c in 0..m {
            let l = label_of_root[roots[c] as usize];
            let pts = &self.idx[self.start[c] as usize..self.start[c + 1] as usize];
            if pts[0] == by_first[l as usize].0 {
                comp_cell[l as usize] = c as u32;
            }
            for &i in pts {
                out[i as usize] = l;
            }
        }
        (out, comp_cell)
    }

    /// Canonical point labels of the connected components at `eps`
    /// (`grid` being the grid these cells are of).
    fn components(&self, grid: &Grid, eps: f32, seed: Option<&[u32]>) -> Vec<u32> {
        let n = self.idx.len();
        let m = self.len();
        // Cells sharing a seed component are connected: unite them before
        // the scan, which then skips their pairs by the same-set check. On
        // LiDAR scans most neighbouring cells lie in one finer component
        // (the ground), so most pair tests go.
        let mut seeded = UnionFind::new(m);
        if let Some(seed) = seed {
            let mut first_cell = vec![u32::MAX; n];
            for c in 0..m {
                let mut last = u32::MAX;
                for &i in &self.idx[self.start[c] as usize..self.start[c + 1] as usize] {
                    let l = seed[i as usize];
                    if l == last {
                        continue; // runs of one label within a cell are common
                    }
                    last = l;
                    let f = &mut first_cell[l as usize];
                    if *f == u32::MAX {
                        *f = c as u32;
                    } else {
                        seeded.union(*f, c as u32);
                    }
                }
            }
        }
        let roots = self.roots(grid, eps, seeded);
        self.labels(&roots).0
    }

    /// The union-find root of every cell once the cells within eps are
    /// joined, starting from `seeded` (cells already known connected).
    fn roots(&self, grid: &Grid, eps: f32, seeded: UnionFind) -> Vec<u32> {
        let eps2 = (eps as f64) * (eps as f64);
        let z: Vec<u32> = self.coord.iter().map(|c| c[2]).collect();
        scan_roots(&self.key, &z, grid, seeded, |c, j, s| {
            touches(
                [self.cell_pts(c), self.cell_pts(j)],
                [&self.boxes[c], &self.boxes[j]],
                [&self.reps[c], &self.reps[j]],
                eps2,
                s,
            )
        })
    }
}

/// The union-find root of every cell of `grid` once neighbouring cells
/// that `touch` are joined, starting from `seeded` (cells already known
/// connected). `key` holds the sorted cell keys and a sentinel, `z` the
/// cells' z coordinates; `touch(c, j, scratch)` tells whether cells `c`
/// and `j` hold a pair within eps.
fn scan_roots<F>(key: &[u64], z: &[u32], grid: &Grid, mut seeded: UnionFind, touch: F) -> Vec<u32>
where
    F: Fn(usize, usize, &mut Scratch) -> bool + Sync,
{
    let m = key.len() - 1;
    assert!(z.len() == m && seeded.len() == m);
    let cell_key = key;
    // Point every cell at its root: most finds in the scan are then
    // one step.
    seeded.flatten();

    let cols = grid.forward_slabs();
    let scan = |range: std::ops::Range<usize>| {
        let mut uf = seeded.clone();
        let mut scratch = Scratch::default();
        let mut near = [0u32; 32];
        // Each slab's first candidate only moves forward with the key.
        let mut ptr = [range.start; 3];
        for c in range {
            let k = cell_key[c];
            let zc = z[c];
            let mut rc = uf.find(c as u32);
            for (p, &(off, width)) in ptr.iter_mut().zip(cols.iter()) {
                let lo = k + off;
                let hi = lo + width;
                // SAFETY: `lo` and `hi` are below the sentinel key
                // `u64::MAX` (keys are below 2^62, offsets small), so
                // both walks stop at index `m` at the latest, and
                // `cell_key` has `m + 1` entries.
                while unsafe { *cell_key.get_unchecked(*p) } < lo {
                    *p += 1;
                }
                let mut j = *p;
                // The z test passes about half the candidates at random: a
                // branch there mispredicts, so the candidates within two
                // cells in z (see `forward_slabs`) are gathered without
                // one, a batch at a time.
                loop {
                    let mut found = 0;
                    // SAFETY: `j < m` inside, as the sentinel is not below
                    // `hi`, and `z` has `m` entries (asserted).
                    while found < near.len() && unsafe { *cell_key.get_unchecked(j) } < hi {
                        near[found] = j as u32;
                        let zj = unsafe { *z.get_unchecked(j) };
                        found += (zj.wrapping_sub(zc).wrapping_add(2) <= 4) as usize;
                        j += 1;
                    }
                    for &jn in &near[..found] {
                        // SAFETY: gathered below `m`, as above.
                        let rj = unsafe { uf.find_unchecked(jn) };
                        if rc != rj && touch(c, jn as usize, &mut scratch) {
                            uf.union_roots(rc, rj);
                            rc = uf.find(rc);
                        }
                    }
                    if found < near.len() {
                        break;
                    }
                }
            }
        }
        uf
    };
    // Large grids scan in chunks of cells, one union-find each (a chunk
    // skips only the pairs it joined itself), merged afterwards: the
    // same partition for any chunking, so labels never depend on threads.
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

    (0..m as u32).map(|c| uf.find(c)).collect()
}

/// The grid geometry: origin, inverse side and the key strides.
struct Grid {
    lo: [f64; 3],
    inv: f64,
    /// Cells per axis, two padding cells included on each side.
    dims: [u64; 3],
    /// Key stride of y and of x (z has stride 1).
    sy: u64,
    sx: u64,
    max_key: u64,
}

impl Grid {
    /// The grid of side `eps / sqrt(3)` (shrunk) over `xyz`, its origin
    /// 2.5 * `pad_factor` cells below the data, so that
    /// [`Grid::coarsened`] grids up to that factor keep two padding cells.
    fn new(xyz: &[[f32; 3]], eps: f32, pad_factor: u32) -> Option<Grid> {
        let Bbox { lo, hi } = Bbox::of_many(xyz);
        let side = eps as f64 / 3f64.sqrt() * SHRINK;
        let inv = 1.0 / side;
        // 2.5 cells, so rounding cannot lose a padding cell below.
        let lo = lo.map(|v| v as f64 - 2.5 * pad_factor as f64 * side);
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
        Grid::with_dims(lo, inv, dims)
    }

    fn with_dims(lo: [f64; 3], inv: f64, dims: [u64; 3]) -> Option<Grid> {
        let sy = dims[2];
        let sx = dims[1].checked_mul(sy)?;
        let total = dims[0].checked_mul(sx)?;
        if total > 1 << 62 {
            return None;
        }
        Some(Grid { lo, inv, dims, sy, sx, max_key: total - 1 })
    }

    /// The grid whose cells are blocks of `k` of these cells per axis, on
    /// the same origin: a cell of side `k` times this side, so the grid of
    /// eps * k. Cell `c` of this grid lies in block `c / k` (its cells are
    /// only ever found that way: `inv` is not used on points); the highest
    /// data block is the highest data cell's, and two padding blocks stay
    /// above it (and below it, by the origin that [`Grid::new`] set).
    fn coarsened(&self, k: u32) -> Grid {
        let dims = self.dims.map(|d| (d - 3) / k as u64 + 3);
        Grid::with_dims(self.lo, self.inv / k as f64, dims).expect("fewer cells than the finer grid")
    }

    /// Integer cell coordinates of `p` (positive: the origin sits below the
    /// data).
    #[inline]
    fn coord(&self, p: &[f32; 3]) -> [u32; 3] {
        [0, 1, 2].map(|a| ((p[a] as f64 - self.lo[a]) * self.inv) as i64 as u32)
    }

    #[inline]
    fn pack(&self, c: &[u32; 3]) -> u64 {
        c[0] as u64 * self.sx + c[1] as u64 * self.sy + c[2] as u64
    }

    #[inline]
    fn key(&self, p: &[f32; 3]) -> u64 {
        // `lo` sits 2.5 cells below the data, so the products are positive
        // and truncation is floor; through i64 because f64 -> u64 needs a
        // slower saturating sequence on x86.
        let c = |a: usize| ((p[a] as f64 - self.lo[a]) * self.inv) as i64 as u64;
        c(0) * self.sx + c(1) * self.sy + c(2)
    }

    /// `(key offset, number of consecutive keys)` of the three forward
    /// slabs: for dx = 1, 2 every key with dy in -2..=2 (five columns of
    /// five cells and the cells between them), for dx = 0 the keys after
    /// the cell up to dy = 2. A key in a slab whose z is within two of the
    /// cell's is exactly one of the 62 forward neighbours: data cells have
    /// two padding cells on every side, so a key offset
    /// `dx * sx + dy * sy + dz` with `|dy|, |dz| <= 2` never aliases another
    /// (x, y) row (`sx >= 5 sy`, `sy >= 5`). All offsets are positive. One
    /// walk per slab instead of one per column: LiDAR cells are sparse in
    /// z, so the few extra candidates cost less than ten more walks.
    fn forward_slabs(&self) -> [(u64, u64); 3] {
        let slab = 4 * self.sy + 5;
        [(1, 2 * self.sy + 2), (self.sx - 2 * self.sy - 2, slab), (2 * self.sx - 2 * self.sy - 2, slab)]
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
            b = b.union(&Bbox { lo: *p, hi: *p });
        }
        b
    }

    /// [`Bbox::of`] for a whole cloud, four points (twelve values) at a
    /// time in independent lanes, which vectorises: a select on a
    /// comparison is one SIMD min or max, where `f32::min`'s NaN handling
    /// keeps the loop scalar. The points are finite (checked by the
    /// callers), so both agree.
    fn of_many(pts: &[[f32; 3]]) -> Bbox {
        let flat = pts.as_flattened();
        let chunks = flat.chunks_exact(12);
        let rest = chunks.remainder();
        let mut lo = [f32::INFINITY; 12];
        let mut hi = [f32::NEG_INFINITY; 12];
        for c in chunks {
            for k in 0..12 {
                lo[k] = if c[k] < lo[k] { c[k] } else { lo[k] };
                hi[k] = if c[k] > hi[k] { c[k] } else { hi[k] };
            }
        }
        let mut b = Bbox::of(&pts[pts.len() - rest.len() / 3..]);
        for k in 0..12 {
            b.lo[k % 3] = b.lo[k % 3].min(lo[k]);
            b.hi[k % 3] = b.hi[k % 3].max(hi[k]);
        }
        b
    }

    /// Selects on comparisons (see [`max_of`]).
    #[inline]
    fn union(&self, o: &Bbox) -> Bbox {
        let lo = [0, 1, 2].map(|a| if o.lo[a] < self.lo[a] { o.lo[a] } else { self.lo[a] });
        let hi = [0, 1, 2].map(|a| max_of(self.hi[a], o.hi[a]));
        Bbox { lo, hi }
    }

    fn mid(&self) -> [f32; 3] {
        [0, 1, 2].map(|a| 0.5 * (self.lo[a] + self.hi[a]))
    }

    /// The point of `pts` nearest the box centre (in f32: any point is a
    /// valid representative, this one is just the most useful).
    fn nearest_to_center(&self, pts: &[[f32; 3]]) -> [f32; 3] {
        if pts.len() == 1 {
            return pts[0];
        }
        let mid = self.mid();
        *pts.iter().min_by(|p, q| mid_dist2(p, &mid).total_cmp(&mid_dist2(q, &mid))).expect("a cell has points")
    }

    /// Squared distance from `p` to the box, in f32: never more than 1e-5
    /// (relative) above the exact distance, since each rounding is relative
    /// to its result; filters add that slack.
    #[inline]
    fn dist2_point_f32(&self, p: &[f32; 3]) -> f32 {
        let mut d = 0.0;
        for a in 0..3 {
            let g = max_of(max_of(self.lo[a] - p[a], p[a] - self.hi[a]), 0.0);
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
            let g = max_of(max_of(self.lo[a] as f64 - o.hi[a] as f64, o.lo[a] as f64 - self.hi[a] as f64), 0.0);
            d += g * g;
        }
        d
    }
}

/// The larger of two values that are not NaN: one instruction, where
/// `f32::max` and `f64::max` handle NaN with several (coordinates are
/// finite, so box gaps are too).
#[inline]
fn max_of<T: PartialOrd>(a: T, b: T) -> T {
    if a > b {
        a
    } else {
        b
    }
}

/// Squared distance in f32, only for choosing representatives.
#[inline]
fn mid_dist2(p: &[f32; 3], mid: &[f32; 3]) -> f32 {
    (0..3).map(|a| (p[a] - mid[a]) * (p[a] - mid[a])).sum::<f32>()
}

#[derive(Default)]
struct Scratch {
    a: Vec<[f32; 3]>,
    b: Vec<[f32; 3]>,
    cells: Vec<u32>,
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
        let g = Grid::new(&pts, eps, 0).unwrap();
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
        assert!(grid_clusters(&[[0.0; 3], [1e30, 1e30, 1e30]], 0.01, None).is_none());
        assert_eq!(super::super::euclidean_clusters(&[[0.0; 3], [1e30, 1e30, 1e30]], 0.01).unwrap(), vec![0, 1]);
    }
}
