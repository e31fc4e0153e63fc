//! PointNet++ sampling and grouping: farthest-point sampling and ball query.
//!
//! Both depend only on coordinates, never on learned features, so they are
//! computed here and handed to the network as integer inputs: the exported
//! ONNX graph is then plain gathers, matrix products and max-pooling, and
//! training and inference share this one implementation.
//!
//! The semantics are those of the reference CUDA kernels of PointNet++:
//! farthest-point sampling starts at index 0 and repeatedly takes the point
//! farthest from the chosen set (ties: the lowest index); ball query takes,
//! for each centre, the first `k` points in index order strictly within the
//! radius and pads the list with the first one found. The centre is itself
//! one of the points, so the list is never empty.
//!
//! A model with several set-abstraction levels samples level `l + 1` from the
//! centres of level `l`: [`sample_item`] runs the whole cascade for one
//! preprocessed segment and [`sample_batch`] for a batch, in parallel.

use crate::error::{Error, Result};
use crate::limits::{check_alloc, MAX_BATCH_FLOATS, MAX_NUM_POINTS};

/// One set-abstraction level: `centres` sampled points, and for each radius
/// a neighbourhood of `samples[k]` points.
#[derive(Debug, Clone, PartialEq)]
pub struct SaLevel {
    /// Number of centres drawn by farthest-point sampling.
    pub centres: usize,
    /// Ball radii (metres), one per scale.
    pub radii: Vec<f32>,
    /// Neighbours per ball, one per scale.
    pub samples: Vec<usize>,
}

/// The sampling and grouping a PointNet++ model needs, level by level.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SamplingConfig {
    /// Levels in network order; level 0 samples the input points, level
    /// `l + 1` the centres of level `l`.
    pub levels: Vec<SaLevel>,
}

impl SamplingConfig {
    /// Checks every level: at least one centre, one scale, matching
    /// `radii`/`samples` lengths, positive finite radii and sample counts,
    /// and centres and samples per ball up to [`crate::MAX_NUM_POINTS`].
    pub fn validate(&self) -> Result<()> {
        for (l, level) in self.levels.iter().enumerate() {
            if level.centres == 0 {
                return Err(Error::invalid("sampling", format!("level {l}: expected at least 1 centre")));
            }
            if level.radii.is_empty() || level.radii.len() != level.samples.len() {
                return Err(Error::invalid(
                    "sampling",
                    format!(
                        "level {l}: expected as many radii as sample counts (at least one), got {} and {}",
                        level.radii.len(),
                        level.samples.len()
                    ),
                ));
            }
            if let Some(r) = level.radii.iter().find(|r| !(r.is_finite() && **r > 0.0)) {
                return Err(Error::invalid("sampling", format!("level {l}: radius {r} is not a positive number")));
            }
            if level.samples.contains(&0) {
                return Err(Error::invalid("sampling", format!("level {l}: expected at least 1 sample per ball")));
            }
            if let Some(&big) = std::iter::once(&level.centres).chain(&level.samples).find(|&&v| v > MAX_NUM_POINTS) {
                return Err(Error::invalid(
                    "sampling",
                    format!("level {l}: {big} centres or samples per ball, above the limit of {MAX_NUM_POINTS}"),
                ));
            }
        }
        Ok(())
    }

    /// The names and per-item shapes of the index arrays, in order:
    /// `fps{l}` of shape `(centres,)` then `group{l}_{k}` of shape
    /// `(centres, samples[k])`, level by level (`l` from 1). These are the
    /// input names an ONNX model declares.
    pub fn outputs(&self) -> Vec<(String, Vec<usize>)> {
        let mut out = Vec::new();
        for (l, level) in self.levels.iter().enumerate() {
            out.push((format!("fps{}", l + 1), vec![level.centres]));
            for (k, &s) in level.samples.iter().enumerate() {
                out.push((format!("group{}_{k}", l + 1), vec![level.centres, s]));
            }
        }
        out
    }

    /// Number of indices per item over all arrays.
    fn item_len(&self) -> usize {
        self.outputs().iter().map(|(_, shape)| shape.iter().product::<usize>()).sum()
    }
}

/// Farthest-point sampling of `n` indices into `points`, starting at 0.
///
/// When `n` exceeds the number of distinct points the remaining picks are
/// all at distance 0 and repeat index 0, as the reference kernel does.
/// Empty input gives an empty result.
pub fn farthest_point_sample(points: &[[f32; 3]], n: usize) -> Vec<u32> {
    if points.is_empty() {
        return Vec::new();
    }
    let mut dist = vec![f32::INFINITY; points.len()];
    let mut out = Vec::with_capacity(n);
    let mut last = 0usize;
    for _ in 0..n {
        out.push(last as u32);
        let c = points[last];
        let (mut best, mut best_d) = (0usize, -1.0f32);
        for (i, (p, d)) in points.iter().zip(dist.iter_mut()).enumerate() {
            let e = sq_dist(p, &c);
            if e < *d {
                *d = e;
            }
            if *d > best_d {
                best_d = *d;
                best = i;
            }
        }
        last = best;
    }
    out
}

/// Ball query: for each centre (an index into `points`), the first `k`
/// indices of points with squared distance `< radius^2`, padded with the
/// first one found. Row-major `(centres.len(), k)`.
pub fn ball_query(points: &[[f32; 3]], centres: &[u32], radius: f32, k: usize) -> Vec<u32> {
    let r2 = radius * radius;
    let mut out = Vec::with_capacity(centres.len() * k);
    for &c in centres {
        let c = points[c as usize];
        let start = out.len();
        for (i, p) in points.iter().enumerate() {
            if sq_dist(p, &c) < r2 {
                out.push(i as u32);
                if out.len() - start == k {
                    break;
                }
            }
        }
        // The centre is within any positive radius of itself, so `start` is
        // filled unless the coordinates are NaN; fall back to index 0 then.
        let first = out.get(start).copied().unwrap_or(0);
        out.resize(start + k, first);
    }
    out
}

fn sq_dist(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    let (x, y, z) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
    x * x + y * y + z * z
}

/// The cascade of one item (`points` of one preprocessed segment): the
/// arrays of [`SamplingConfig::outputs`], concatenated in that order.
///
/// The same indices as [`farthest_point_sample`] then [`ball_query`] per
/// radius, level by level, computed in one pass per level: the distances
/// farthest-point sampling computes from each pick are the ball queries'
/// distances, kept and reused.
pub fn sample_item(points: &[[f32; 3]], config: &SamplingConfig) -> Vec<u32> {
    let mut out = Vec::with_capacity(config.item_len());
    let mut level_points: Vec<[f32; 3]> = points.to_vec();
    let mut rows = Vec::new();
    for level in &config.levels {
        let centres = fps_with_rows(&level_points, level.centres, &mut rows);
        out.extend_from_slice(&centres);
        let n = level_points.len();
        for (&r, &k) in level.radii.iter().zip(&level.samples) {
            let r2 = r * r;
            for j in 0..centres.len() {
                let start = out.len();
                // 64 points at a time: a bit mask of those within reach,
                // then its lowest bits in order.
                'row: for (b, block) in rows[j * n..(j + 1) * n].chunks(64).enumerate() {
                    let mut mask = 0u64;
                    for (i, &d) in block.iter().enumerate() {
                        mask |= ((d < r2) as u64) << i;
                    }
                    while mask != 0 {
                        out.push((b * 64) as u32 + mask.trailing_zeros());
                        if out.len() - start == k {
                            break 'row;
                        }
                        mask &= mask - 1;
                    }
                }
                let first = out.get(start).copied().unwrap_or(0);
                out.resize(start + k, first);
            }
        }
        level_points = centres.iter().map(|&c| level_points[c as usize]).collect();
    }
    out
}

/// [`farthest_point_sample`], also leaving in `rows` (row-major `(n,
/// points.len())`) each pick's squared distances to every point, computed
/// as [`ball_query`] computes them. The distances, the running minimum and
/// the arg-max are separate loops over coordinate columns, which the
/// compiler vectorises; the arithmetic is the reference's, in its order.
fn fps_with_rows(points: &[[f32; 3]], n: usize, rows: &mut Vec<f32>) -> Vec<u32> {
    rows.clear();
    if points.is_empty() {
        return Vec::new();
    }
    let len = points.len();
    rows.resize(n * len, 0.0);
    let (xs, ys, zs): (Vec<f32>, Vec<f32>, Vec<f32>) = (
        points.iter().map(|p| p[0]).collect(),
        points.iter().map(|p| p[1]).collect(),
        points.iter().map(|p| p[2]).collect(),
    );
    let mut dist = vec![f32::INFINITY; len];
    let mut out = Vec::with_capacity(n);
    let mut last = 0usize;
    for row in rows.chunks_exact_mut(len) {
        out.push(last as u32);
        let c = points[last];
        for (((e, x), y), z) in row.iter_mut().zip(&xs).zip(&ys).zip(&zs) {
            let (dx, dy, dz) = (x - c[0], y - c[1], z - c[2]);
            *e = dx * dx + dy * dy + dz * dz;
        }
        for (d, &e) in dist.iter_mut().zip(row.iter()) {
            *d = if e < *d { e } else { *d };
        }
        let (mut best, mut best_d) = (0usize, -1.0f32);
        for (i, &d) in dist.iter().enumerate() {
            if d > best_d {
                best_d = d;
                best = i;
            }
        }
        last = best;
    }
    out
}

/// Sampling indices for a batch: `arrays[j]` is output `j` of
/// [`SamplingConfig::outputs`] for every item, row-major
/// `(items, shape...)`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SampledBatch {
    /// Number of items.
    pub items: usize,
    /// `(name, per-item shape, indices)` per output.
    pub arrays: Vec<(String, Vec<usize>, Vec<u32>)>,
}

/// Runs [`sample_item`] on each item of a row-major `(items, num_points, 3)`
/// batch, in parallel over items. The result depends only on the
/// coordinates, never on the thread count.
pub fn sample_batch(points: &[f32], num_points: usize, config: &SamplingConfig) -> Result<SampledBatch> {
    sample_batch_on(points, num_points, config, true)
}

/// [`sample_batch`], on the calling thread alone unless `parallel`: for
/// callers that already run one batch per thread.
pub(crate) fn sample_batch_on(
    points: &[f32],
    num_points: usize,
    config: &SamplingConfig,
    parallel: bool,
) -> Result<SampledBatch> {
    config.validate()?;
    if num_points == 0 || !points.len().is_multiple_of(num_points * 3) {
        return Err(Error::invalid(
            "points",
            format!("expected (items, {num_points}, 3) coordinates, got {} floats", points.len()),
        ));
    }
    if let Some(k) = points.iter().position(|v| !v.is_finite()) {
        return Err(Error::NonFinite { what: "points".into(), index: k / 3, value: points[k] });
    }
    let items = points.len() / (num_points * 3);
    let what = format!("sampling indices for {items} items");
    // Gathered per item, then copied into the arrays: two u32 per index.
    check_alloc("points", &what, items.checked_mul(config.item_len()), 8, MAX_BATCH_FLOATS)?;
    let item = |i: usize| {
        let item = &points[i * num_points * 3..(i + 1) * num_points * 3];
        sample_item(item.as_chunks::<3>().0, config)
    };
    let per: Vec<Vec<u32>> =
        if parallel { crate::parallel::map_range(items, item) } else { (0..items).map(item).collect() };
    let outputs = config.outputs();
    let mut arrays: Vec<(String, Vec<usize>, Vec<u32>)> = outputs
        .into_iter()
        .map(|(name, shape)| {
            let len = shape.iter().product::<usize>() * items;
            (name, shape, Vec::with_capacity(len))
        })
        .collect();
    for item in &per {
        let mut at = 0;
        for (_, shape, out) in arrays.iter_mut() {
            let len: usize = shape.iter().product();
            out.extend_from_slice(&item[at..at + len]);
            at += len;
        }
    }
    Ok(SampledBatch { items, arrays })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn cloud(n: usize, seed: u64) -> Vec<[f32; 3]> {
        let mut rng = Rng::for_item(seed, 0);
        (0..n).map(|_| [rng.below(1000) as f32 / 500.0, rng.below(1000) as f32 / 500.0, 0.0]).collect()
    }

    /// Brute force: each pick maximises the minimum distance to the chosen
    /// set, recomputed from scratch.
    fn fps_reference(points: &[[f32; 3]], n: usize) -> Vec<u32> {
        let mut chosen = vec![0u32];
        while chosen.len() < n {
            let mut best = (0usize, -1.0f32);
            for (i, p) in points.iter().enumerate() {
                let d = chosen.iter().map(|&c| sq_dist(p, &points[c as usize])).fold(f32::INFINITY, f32::min);
                if d > best.1 {
                    best = (i, d);
                }
            }
            chosen.push(best.0 as u32);
        }
        chosen
    }

    #[test]
    fn fps_matches_brute_force() {
        for seed in 0..5 {
            let pts = cloud(200, seed);
            assert_eq!(farthest_point_sample(&pts, 40), fps_reference(&pts, 40));
        }
    }

    #[test]
    fn fps_repeats_index_zero_past_distinct_points() {
        let pts = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
        assert_eq!(farthest_point_sample(&pts, 5), vec![0, 1, 0, 0, 0]);
        assert!(farthest_point_sample(&[], 3).is_empty());
    }

    #[test]
    fn ball_query_takes_first_in_order_and_pads() {
        let pts = vec![[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [5.0, 0.0, 0.0], [0.0, 0.09, 0.0], [0.0, 0.0, 0.1]];
        // 0.1 is not strictly within 0.1.
        assert_eq!(ball_query(&pts, &[0, 2], 0.1, 4), vec![0, 1, 3, 0, 2, 2, 2, 2]);
        assert_eq!(ball_query(&pts, &[3], 0.1, 2), vec![0, 3]);
    }

    /// The cascade as the reference kernels compute it, one call each.
    fn cascade_reference(points: &[[f32; 3]], config: &SamplingConfig) -> Vec<u32> {
        let mut out = Vec::new();
        let mut level_points = points.to_vec();
        for level in &config.levels {
            let centres = farthest_point_sample(&level_points, level.centres);
            out.extend_from_slice(&centres);
            for (&r, &k) in level.radii.iter().zip(&level.samples) {
                out.extend(ball_query(&level_points, &centres, r, k));
            }
            level_points = centres.iter().map(|&c| level_points[c as usize]).collect();
        }
        out
    }

    #[test]
    fn sample_item_equals_the_reference_kernels() {
        let config = SamplingConfig {
            levels: vec![
                SaLevel { centres: 16, radii: vec![0.3, 0.8], samples: vec![4, 8] },
                SaLevel { centres: 8, radii: vec![1.0, 2.5], samples: vec![4, 8] },
            ],
        };
        for seed in 0..200u64 {
            let mut rng = Rng::for_item(seed, 1);
            let n = 1 + rng.below(80) as usize;
            // Coarse coordinates repeat points and distances: ties and
            // fewer distinct points than centres happen.
            let step = if seed % 2 == 0 { 0.25 } else { 0.0137 };
            let mut pts: Vec<[f32; 3]> =
                (0..n).map(|_| [0, 1, 2].map(|_| (rng.below(12) as f32 - 6.0) * step)).collect();
            if seed % 17 == 0 {
                pts[0][1] = f32::NAN;
            }
            assert_eq!(sample_item(&pts, &config), cascade_reference(&pts, &config), "seed {seed}, {n} points");
        }
    }

    #[test]
    fn batch_cascade_and_shapes() {
        let config = SamplingConfig {
            levels: vec![
                SaLevel { centres: 16, radii: vec![0.2, 0.4], samples: vec![4, 8] },
                SaLevel { centres: 4, radii: vec![0.8], samples: vec![8] },
            ],
        };
        let a = cloud(64, 1);
        let b = cloud(64, 2);
        let flat: Vec<f32> = a.iter().chain(&b).flatten().copied().collect();
        let batch = sample_batch(&flat, 64, &config).unwrap();
        assert_eq!(batch.items, 2);
        let names: Vec<&str> = batch.arrays.iter().map(|(n, _, _)| n.as_str()).collect();
        assert_eq!(names, ["fps1", "group1_0", "group1_1", "fps2", "group2_0"]);
        let fps1 = farthest_point_sample(&b, 16);
        assert_eq!(&batch.arrays[0].2[16..], fps1.as_slice());
        let centres: Vec<[f32; 3]> = fps1.iter().map(|&i| b[i as usize]).collect();
        let fps2 = farthest_point_sample(&centres, 4);
        assert_eq!(&batch.arrays[3].2[4..], fps2.as_slice());
        assert_eq!(&batch.arrays[4].2[32..], ball_query(&centres, &fps2, 0.8, 8).as_slice());
        assert!(batch.arrays[4].2.iter().all(|&i| i < 16));
    }

    #[test]
    fn bad_input_is_rejected() {
        let config = SamplingConfig { levels: vec![SaLevel { centres: 2, radii: vec![0.1], samples: vec![2] }] };
        assert!(sample_batch(&[0.0; 10], 2, &config).is_err());
        assert!(sample_batch(&[f32::NAN; 6], 2, &config).is_err());
        let bad = SamplingConfig { levels: vec![SaLevel { centres: 2, radii: vec![0.1, 0.2], samples: vec![2] }] };
        assert!(bad.validate().is_err());
    }
}
