//! Settling: after the search, the lowest layer of the segments that are
//! no object goes to the ground.
//!
//! The zone model fits one plane per bin, and real ground is not one plane
//! a bin: grass verges and terrain banks stand 0.13-0.3 m above the road's
//! plane, and a bin with a wall or a car in it is rejected whole. A wider
//! inlier distance would take those points and the objects' bases with
//! them, and no local rule tells grass under a hedge from the base of a car:
//! both have something standing over them (the figures are in
//! `benches/README.md`, "Settling"). The search does tell them apart: a
//! segment it scores as no object (below [`Settle::score`]) or one larger
//! than any object (an xy diagonal over [`Settle::extent`]) is background,
//! and its points within [`Settle::height`] of the local ground surface
//! are ground. The segments that are objects keep their bases.
//!
//! The local ground surface under a point is the lower of two heights: its
//! bin's plane (the height the ground model reports,
//! [`GroundSegmentation::height`]) and the mean height of the ground points
//! in the [`SURFACE_WINDOW`] x [`SURFACE_WINDOW`] cells of [`SURFACE_CELL`]
//! around it (at least [`SURFACE_MIN_POINTS`] of them). In a bin whose
//! plane was rejected (a wall, a roof) only the second counts.

use crate::defaults::{SWEEP_SETTLE_EXTENT, SWEEP_SETTLE_HEIGHT, SWEEP_SETTLE_SCORE};
use crate::error::{Error, Result};
use crate::scan::ground::{bin_of, zone_layout, BinStatus, GroundSegmentation};
use crate::scan::prepare::GROUND_LABEL;
use crate::segment::segmentation::{NOISE_LABEL, NOISE_POINT};

/// Side (m) of the cells of the local ground surface.
pub const SURFACE_CELL: f32 = 1.0;

/// Cells per side of the window the local surface averages over: 5 x 5
/// cells of 1 m reach 2-2.5 m from a point, past the width of a hedge's or
/// a parked car's footprint to the ground beside it.
pub const SURFACE_WINDOW: usize = 5;

/// Fewest ground points in the window for a local surface.
pub const SURFACE_MIN_POINTS: u32 = 3;

/// The settling rule; a `height` of 0 turns it off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settle {
    /// Points of a background segment less than this (m) above the local
    /// ground surface go to the ground.
    pub height: f32,
    /// A segment scoring below this is background.
    pub score: f32,
    /// A segment whose xy bounding box has a longer diagonal (m) is
    /// background, whatever its score.
    pub extent: f32,
}

impl Default for Settle {
    /// [`SWEEP_SETTLE_HEIGHT`], [`SWEEP_SETTLE_SCORE`], [`SWEEP_SETTLE_EXTENT`].
    fn default() -> Self {
        Settle { height: SWEEP_SETTLE_HEIGHT, score: SWEEP_SETTLE_SCORE, extent: SWEEP_SETTLE_EXTENT }
    }
}

impl Settle {
    /// No settling.
    pub fn off() -> Settle {
        Settle { height: 0.0, ..Settle::default() }
    }

    /// True when the rule moves anything (`height > 0`).
    pub fn is_on(&self) -> bool {
        self.height > 0.0
    }

    /// Checks that every value is usable: `height` finite and >= 0, `score`
    /// finite, `extent` > 0 (infinity: no size limit).
    pub fn validate(&self) -> Result<()> {
        if !(self.height.is_finite() && self.height >= 0.0) {
            return Err(Error::invalid("settle_height", format!("expected a finite value >= 0, got {}", self.height)));
        }
        if !self.score.is_finite() {
            return Err(Error::invalid("settle_score", format!("expected a finite value, got {}", self.score)));
        }
        if self.extent.is_nan() || self.extent <= 0.0 {
            return Err(Error::invalid("settle_extent", format!("expected a value > 0, got {}", self.extent)));
        }
        Ok(())
    }
}

/// Height (m) above the local ground surface (see the module's text) of
/// each point `points[k]` of `xyz`, the cloud `g` was fitted to;
/// `f32::INFINITY` where no surface is known (a rejected bin with no ground
/// around). Fails when `xyz` is not the cloud of `g` or an index is out of
/// range.
pub fn surface_heights(xyz: &[[f32; 3]], g: &GroundSegmentation, points: &[u32]) -> Result<Vec<f32>> {
    if xyz.len() != g.mask.len() {
        return Err(Error::invalid(
            "points",
            format!("expected the {} points the ground was fitted to, got {}", g.mask.len(), xyz.len()),
        ));
    }
    if let Some(&i) = points.iter().find(|&&i| i as usize >= xyz.len()) {
        return Err(Error::invalid("points", format!("index {i} out of range for {} points", xyz.len())));
    }
    let cfg = g.model.config();
    let layout = zone_layout(cfg);
    let surface = Surface::new(xyz, g);
    let height = |i: u32| {
        let p = &xyz[i as usize];
        let (local, plane) = (surface.height_above(p), g.height[i as usize]);
        // Only where the surface lies lower than the plane does it matter
        // whether the plane was rejected (then the surface alone counts).
        if local <= plane {
            return local;
        }
        let rejected = bin_of(cfg, &layout, p[0], p[1])
            .is_some_and(|b| matches!(g.model.bins[b as usize].status, BinStatus::NotUpright | BinStatus::TooHigh));
        if rejected {
            local
        } else {
            plane
        }
    };
    let chunks: Vec<&[u32]> = points.chunks(crate::parallel::CHUNK_POINTS).collect();
    Ok(crate::parallel::map(&chunks, |c| c.iter().map(|&i| height(i)).collect::<Vec<f32>>()).concat())
}

/// The points that settle: indices `k` into `xyz` (the segmented points),
/// ascending, with `labels[k]` a segment (not [`NOISE_POINT`]) that is
/// background by `rule` (its `scores` entry below `rule.score`, or its xy
/// diagonal over `rule.extent`) and `heights[k]` (from [`surface_heights`])
/// below `rule.height`. Empty when the rule is off. Fails on arrays of
/// different lengths, a label without a score, or a bad rule.
pub fn settle_points(
    xyz: &[[f32; 3]],
    heights: &[f32],
    labels: &[u32],
    scores: &[f32],
    rule: &Settle,
) -> Result<Vec<u32>> {
    rule.validate()?;
    if heights.len() != xyz.len() || labels.len() != xyz.len() {
        return Err(Error::invalid(
            "labels",
            format!(
                "expected one height and one label per point ({}), got {} and {}",
                xyz.len(),
                heights.len(),
                labels.len()
            ),
        ));
    }
    if let Some(&l) = labels.iter().find(|&&l| l != NOISE_POINT && l as usize >= scores.len()) {
        return Err(Error::invalid("labels", format!("segment {l} has no score ({} scores)", scores.len())));
    }
    if !rule.is_on() {
        return Ok(Vec::new());
    }
    let mut lo = vec![[f32::INFINITY; 2]; scores.len()];
    let mut hi = vec![[f32::NEG_INFINITY; 2]; scores.len()];
    for (p, &l) in xyz.iter().zip(labels).filter(|&(_, &l)| l != NOISE_POINT) {
        let (a, b) = (&mut lo[l as usize], &mut hi[l as usize]);
        for d in 0..2 {
            a[d] = a[d].min(p[d]);
            b[d] = b[d].max(p[d]);
        }
    }
    let background: Vec<bool> = (0..scores.len())
        .map(|s| {
            let (dx, dy) = ((hi[s][0] - lo[s][0]) as f64, (hi[s][1] - lo[s][1]) as f64);
            scores[s] < rule.score || (dx * dx + dy * dy).sqrt() > rule.extent as f64
        })
        .collect();
    Ok((0..xyz.len() as u32)
        .filter(|&k| {
            let l = labels[k as usize];
            l != NOISE_POINT && background[l as usize] && heights[k as usize] < rule.height
        })
        .collect())
}

/// Cells per axis of the surface grid at most: a zone model kilometres wide
/// gets wider cells, never a larger grid.
const MAX_CELLS: f32 = 1024.0;

/// The segmented points' labels after settling: per point the index of its
/// segment among those that keep a point, [`GROUND_LABEL`] for a settled
/// point, [`NOISE_LABEL`] for [`NOISE_POINT`]; and per such segment its index
/// among the search's `segments` (a segment that settles whole leaves the
/// numbering). `settled` holds indices into `labels`, as [`settle_points`]
/// returns them.
pub(crate) fn settled_labels(labels: &[u32], segments: usize, settled: &[u32]) -> (Vec<i64>, Vec<u32>) {
    let mut gone = vec![false; labels.len()];
    settled.iter().for_each(|&k| gone[k as usize] = true);
    let mut left = vec![0u32; segments];
    for (&l, &g) in labels.iter().zip(&gone) {
        if l != NOISE_POINT && !g {
            left[l as usize] += 1;
        }
    }
    let segment_ids: Vec<u32> = (0..segments as u32).filter(|&s| left[s as usize] > 0).collect();
    let mut new_id = vec![GROUND_LABEL; segments];
    segment_ids.iter().enumerate().for_each(|(j, &s)| new_id[s as usize] = j as i64);
    let out = labels
        .iter()
        .zip(&gone)
        .map(|(&l, &g)| match (l, g) {
            (NOISE_POINT, _) => NOISE_LABEL,
            (_, true) => GROUND_LABEL,
            _ => new_id[l as usize],
        })
        .collect();
    (out, segment_ids)
}

/// The window means of the ground points' heights over a grid of
/// [`SURFACE_CELL`] (wider past [`MAX_CELLS`] cells a side) within the zone
/// model's reach.
struct Surface {
    /// Lower corner of the grid (m), on both axes.
    lo: f32,
    cell: f32,
    n: usize,
    reach: f32,
    /// Per cell, the window's mean ground height; minus infinity with fewer
    /// than [`SURFACE_MIN_POINTS`] ground points, so that the height above it
    /// is infinite: no surface.
    mean: Vec<f32>,
}

impl Surface {
    fn new(xyz: &[[f32; 3]], g: &GroundSegmentation) -> Surface {
        let reach = g.model.config().zone_edges.last().copied().unwrap_or(0.0);
        // 161 x 161 cells for KITTI's 80 m.
        let cell = SURFACE_CELL.max(2.0 * reach / MAX_CELLS);
        let n = ((2.0 * reach / cell) as usize + 1).min(MAX_CELLS as usize + 1);
        let mut surface = Surface { lo: -reach, cell, n, reach, mean: Vec::new() };
        let mut sum = vec![0.0f64; n * n];
        let mut count = vec![0u32; n * n];
        for (p, _) in xyz.iter().zip(&g.mask).filter(|&(p, &m)| m && within(p, reach)) {
            let c = surface.cell(p);
            sum[c] += p[2] as f64;
            count[c] += 1;
        }
        let half = SURFACE_WINDOW / 2;
        let (sum, count) = (box_sum(&sum, n, n, half), box_sum(&count, n, n, half));
        surface.mean = sum
            .iter()
            .zip(&count)
            .map(|(&s, &c)| if c >= SURFACE_MIN_POINTS { (s / c as f64) as f32 } else { f32::NEG_INFINITY })
            .collect();
        surface
    }

    fn cell(&self, p: &[f32; 3]) -> usize {
        let at = |v: f32| (((v - self.lo) / self.cell).max(0.0) as usize).min(self.n - 1);
        at(p[0]) * self.n + at(p[1])
    }

    fn height_above(&self, p: &[f32; 3]) -> f32 {
        if !within(p, self.reach) {
            return f32::INFINITY;
        }
        p[2] - self.mean[self.cell(p)]
    }
}

fn within(p: &[f32; 3], reach: f32) -> bool {
    p[0] * p[0] + p[1] * p[1] <= reach * reach
}

/// Sums over the `(2 half + 1)`-square window around every cell of an
/// `nx` x `ny` grid (cells outside count 0): separable, along y then x.
fn box_sum<T: Copy + Default + std::ops::Add<Output = T> + std::ops::Sub<Output = T>>(
    v: &[T],
    nx: usize,
    ny: usize,
    half: usize,
) -> Vec<T> {
    let mut rows = vec![T::default(); nx * ny];
    for x in 0..nx {
        running(&v[x * ny..(x + 1) * ny], &mut rows[x * ny..(x + 1) * ny], half);
    }
    let mut out = vec![T::default(); nx * ny];
    for y in 0..ny {
        let col: Vec<T> = (0..nx).map(|x| rows[x * ny + y]).collect();
        let mut s = vec![T::default(); nx];
        running(&col, &mut s, half);
        for x in 0..nx {
            out[x * ny + y] = s[x];
        }
    }
    out
}

/// `out[i]` = the sum of `v[i - half ..= i + half]` (clipped to the slice).
fn running<T: Copy + Default + std::ops::Add<Output = T> + std::ops::Sub<Output = T>>(
    v: &[T],
    out: &mut [T],
    half: usize,
) {
    let n = v.len();
    let mut acc = T::default();
    for &x in v.iter().take(half.min(n)) {
        acc = acc + x;
    }
    for i in 0..n {
        if i + half < n {
            acc = acc + v[i + half];
        }
        if i > half {
            acc = acc - v[i - half - 1];
        }
        out[i] = acc;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scan::ground::{fit_ground, GroundConfig};

    #[test]
    fn box_sums_match_brute_force() {
        let (nx, ny, half) = (7usize, 5usize, 2usize);
        let v: Vec<u32> = (0..(nx * ny) as u32).map(|k| (k * 7919) % 13).collect();
        let got = box_sum(&v, nx, ny, half);
        for x in 0..nx {
            for y in 0..ny {
                let mut want = 0;
                for a in x.saturating_sub(half)..=(x + half).min(nx - 1) {
                    for b in y.saturating_sub(half)..=(y + half).min(ny - 1) {
                        want += v[a * ny + b];
                    }
                }
                assert_eq!(got[x * ny + y], want, "cell ({x}, {y})");
            }
        }
    }

    /// A flat road at -1.73 m with a verge 0.2 m higher on one side.
    fn road_and_verge() -> Vec<[f32; 3]> {
        let mut xyz = Vec::new();
        for i in 0..80 {
            for j in 0..40 {
                let y = -4.0 + j as f32 * 0.2;
                xyz.push([4.0 + i as f32 * 0.1, y, if y > 2.0 { -1.53 } else { -1.73 }]);
            }
        }
        xyz
    }

    #[test]
    fn surface_follows_the_ground_around_a_point() {
        let xyz = road_and_verge();
        let g = fit_ground(&xyz, &GroundConfig::default()).unwrap();
        let all: Vec<u32> = (0..xyz.len() as u32).collect();
        let h = surface_heights(&xyz, &g, &all).unwrap();
        for (k, p) in xyz.iter().enumerate() {
            // Never above the plane's own verdict, and the road (far from the
            // verge) within a few cm of its surface.
            assert!(h[k] <= g.height[k] + 1e-6);
            if p[1] < 0.0 && p[0] > 5.0 && p[0] < 11.0 {
                assert!(h[k].abs() < 0.05, "road point {p:?}: {}", h[k]);
            }
        }
        // Out of the zones there is no local surface: the plane's verdict.
        let far = [[200.0, 0.0, 0.0]];
        let gf = fit_ground(&far, &GroundConfig::default()).unwrap();
        assert_eq!(surface_heights(&far, &gf, &[0]).unwrap(), vec![gf.height[0]]);
        assert!(surface_heights(&xyz[..10], &g, &[0]).is_err());
        assert!(surface_heights(&xyz, &g, &[xyz.len() as u32]).is_err());
    }

    #[test]
    fn settled_labels_renumber_past_segments_that_settle_whole() {
        // Segment 1 settles whole; segment 2 loses one point.
        let labels = [0, 1, 1, 2, 2, NOISE_POINT];
        let (out, ids) = settled_labels(&labels, 3, &[1, 2, 4]);
        assert_eq!(out, vec![0, GROUND_LABEL, GROUND_LABEL, 1, GROUND_LABEL, NOISE_LABEL]);
        assert_eq!(ids, vec![0, 2]);
        let (same, all) = settled_labels(&labels, 3, &[]);
        assert_eq!(same, vec![0, 1, 1, 2, 2, NOISE_LABEL]);
        assert_eq!(all, vec![0, 1, 2]);
    }

    #[test]
    fn a_zone_model_kilometres_wide_keeps_the_grid_small() {
        let cfg = GroundConfig { zone_edges: vec![2.7, 100.0, 1000.0, 5000.0, 20_000.0], ..GroundConfig::default() };
        let xyz = road_and_verge();
        let g = fit_ground(&xyz, &cfg).unwrap();
        let s = Surface::new(&xyz, &g);
        assert!(s.n <= MAX_CELLS as usize + 1 && s.mean.len() == s.n * s.n);
        let h = surface_heights(&xyz, &g, &[0, 1]).unwrap();
        assert!(h.iter().all(|v| !v.is_nan()));
    }

    #[test]
    fn only_low_points_of_background_segments_settle() {
        // Segment 0: an object (score 0.9); 1: background by score; 2:
        // background by size (20 m long, score 0.9).
        let xyz =
            [[0.0, 0.0, 0.0], [1.0, 0.0, 1.0], [5.0, 0.0, 0.0], [5.0, 1.0, 1.0], [10.0, 0.0, 0.0], [30.0, 0.0, 0.0]];
        let heights = [0.1, 1.0, 0.1, 1.0, 0.1, 0.3];
        let labels = [0, 0, 1, 1, 2, 2];
        let scores = [0.9, 0.01, 0.9];
        let rule = Settle { height: 0.2, score: 0.03, extent: 10.0 };
        assert_eq!(settle_points(&xyz, &heights, &labels, &scores, &rule).unwrap(), vec![2, 4]);
        assert_eq!(settle_points(&xyz, &heights, &labels, &scores, &Settle::off()).unwrap(), Vec::<u32>::new());
        let noise = [0, 0, NOISE_POINT, 1, 2, 2];
        assert_eq!(settle_points(&xyz, &heights, &noise, &scores, &rule).unwrap(), vec![4]);
        assert!(settle_points(&xyz, &heights, &labels, &scores[..2], &rule).is_err());
        assert!(settle_points(&xyz, &heights[..3], &labels, &scores, &rule).is_err());
        assert!(settle_points(&xyz, &heights, &labels, &scores, &Settle { height: f32::NAN, ..rule }).is_err());
        assert!(settle_points(&xyz, &heights, &labels, &scores, &Settle { extent: 0.0, ..rule }).is_err());
    }
}
