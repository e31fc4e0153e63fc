//! Segment preprocessing for objectness models: centre, rotate, resample.
//!
//! This is the authors' input pipeline, done once in Rust so that training
//! (through the Python binding) and inference feed the network the very same
//! tensors: subtract the segment mean, rotate about z by
//! `-atan2(mean_y, mean_x)` so the viewing direction becomes +x, and draw
//! `num_points` points with replacement.
//!
//! Sampling is seeded per item through [`Rng::for_item`], keyed by the
//! caller's item key (the node id in the pipeline), so the output depends
//! only on `(seed, key, points)`, never on the thread count or on which other
//! segments share the batch.

use crate::defaults::DEFAULT_NUM_POINTS;
use crate::error::{Error, Result};
use crate::limits::{check_alloc, check_count, MAX_BATCH_FLOATS, MAX_NUM_POINTS, MAX_VOTES};
use crate::rng::Rng;

/// How segments are turned into network input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FeatureConfig {
    /// Points drawn per segment (`P`).
    pub num_points: usize,
    /// Independent resamplings per segment (`V`); a model scores each and the
    /// scores are averaged, which lowers the sampling noise on big segments.
    pub votes: usize,
    /// Base seed of the sampling.
    pub seed: u64,
}

impl Default for FeatureConfig {
    fn default() -> Self {
        FeatureConfig { num_points: DEFAULT_NUM_POINTS, votes: 1, seed: 0 }
    }
}

impl FeatureConfig {
    /// Checks `num_points` in `1..=MAX_NUM_POINTS` and `votes` in
    /// `1..=MAX_VOTES` (see [`crate::MAX_NUM_POINTS`]).
    pub fn validate(&self) -> Result<()> {
        check_count("num_points", self.num_points, MAX_NUM_POINTS, "point per segment")?;
        check_count("votes", self.votes, MAX_VOTES, "vote")
    }

    /// Floats one preprocessed segment takes (`votes * num_points * 3`;
    /// at most `3 * MAX_VOTES * MAX_NUM_POINTS` once validated).
    pub fn segment_floats(&self) -> usize {
        self.votes * self.num_points * 3
    }
}

/// Preprocessed segments: `len() * votes` items of `num_points x 3` floats.
///
/// Item `i * votes + v` is vote `v` of segment `i`; all votes of a segment
/// share its centroid and point count.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Features {
    /// Row-major `(items, num_points, 3)` coordinates in the segment frame.
    pub points: Vec<f32>,
    /// Points per item.
    pub num_points: usize,
    /// Items per segment.
    pub votes: usize,
    /// Each segment's mean in the sensor frame (before centring).
    pub centroids: Vec<[f32; 3]>,
    /// Each segment's number of points (before resampling).
    pub counts: Vec<u32>,
}

impl Features {
    /// Number of segments.
    pub fn len(&self) -> usize {
        self.counts.len()
    }

    /// True when there is no segment.
    pub fn is_empty(&self) -> bool {
        self.counts.is_empty()
    }

    /// Number of items (`len() * votes`).
    pub fn num_items(&self) -> usize {
        self.len() * self.votes
    }

    /// The `num_points x 3` floats of item `k`.
    pub fn item(&self, k: usize) -> &[f32] {
        let w = self.num_points * 3;
        &self.points[k * w..(k + 1) * w]
    }
}

/// Preprocesses `segments` (point indices into `xyz`), item `i` sampled with
/// the stream keyed by `keys[i]`.
///
/// Fails on an empty segment, an index outside `xyz`, `keys` of the wrong
/// length, or a batch above [`MAX_BATCH_FLOATS`] or the memory available
/// (checked before anything is allocated). Runs in parallel over segments.
pub fn preprocess(xyz: &[[f32; 3]], segments: &[&[u32]], keys: &[u64], config: &FeatureConfig) -> Result<Features> {
    config.validate()?;
    let floats = segments.len().checked_mul(config.segment_floats());
    let what =
        format!("preprocessing {} segments x {} votes x {} points", segments.len(), config.votes, config.num_points);
    check_alloc("segments", &what, floats, 4, MAX_BATCH_FLOATS)?;
    if keys.len() != segments.len() {
        return Err(Error::invalid("keys", format!("expected {} keys, got {}", segments.len(), keys.len())));
    }
    for (i, s) in segments.iter().enumerate() {
        if s.is_empty() {
            return Err(Error::invalid("segments", format!("segment {i} is empty")));
        }
        if let Some(&bad) = s.iter().find(|&&p| p as usize >= xyz.len()) {
            return Err(Error::invalid(
                "segments",
                format!("segment {i} holds point index {bad}, outside 0..{}", xyz.len()),
            ));
        }
    }
    let centroids: Vec<[f64; 3]> = crate::parallel::map(segments, |s| mean(xyz, s));
    // Filled in place: the batch is the only copy.
    let mut points = vec![0f32; segments.len() * config.segment_floats()];
    if !points.is_empty() {
        crate::parallel::for_each_chunk_mut(&mut points, config.segment_floats(), |i, out| {
            sample_into(out, xyz, segments[i], &centroids[i], keys[i], config)
        });
    }
    Ok(Features {
        points,
        num_points: config.num_points,
        votes: config.votes,
        centroids: centroids.iter().map(|m| m.map(|v| v as f32)).collect(),
        counts: segments.iter().map(|s| s.len() as u32).collect(),
    })
}

/// The mean of a segment's points, accumulated in f64: a far segment's
/// coordinates are ~80 m and it may hold tens of thousands of points,
/// enough for f32 sums to drift.
fn mean(xyz: &[[f32; 3]], idx: &[u32]) -> [f64; 3] {
    let mut mean = [0f64; 3];
    for &i in idx {
        let p = xyz[i as usize];
        for d in 0..3 {
            mean[d] += p[d] as f64;
        }
    }
    let n = idx.len() as f64;
    mean.map(|m| m / n)
}

/// Centres on `mean`, rotates and resamples one non-empty segment (indices
/// checked) into `out` (`votes * num_points * 3` floats).
fn sample_into(out: &mut [f32], xyz: &[[f32; 3]], idx: &[u32], mean: &[f64; 3], key: u64, config: &FeatureConfig) {
    let theta = mean[1].atan2(mean[0]);
    let (s, c) = theta.sin_cos();
    let mut rng = Rng::for_item(config.seed, key);
    for o in out.as_chunks_mut::<3>().0 {
        let p = xyz[idx[rng.below(idx.len() as u32) as usize] as usize];
        let (x, y, z) = (p[0] as f64 - mean[0], p[1] as f64 - mean[1], p[2] as f64 - mean[2]);
        *o = [(c * x + s * y) as f32, (-s * x + c * y) as f32, z as f32];
    }
}
