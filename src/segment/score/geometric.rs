//! A scorer from geometry alone: object-sized segments score high.

use crate::error::Result;
use crate::segment::features::Features;
use crate::segment::score::Objectness;

/// A box-shaped object size prior: length >= width (horizontal, metres),
/// height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SizeTemplate {
    /// Longer horizontal extent.
    pub length: f32,
    /// Shorter horizontal extent.
    pub width: f32,
    /// Vertical extent.
    pub height: f32,
}

/// A scorer from geometry alone, so the pipeline runs before a learned model
/// exists.
///
/// It measures how well a segment's extent fits a plausible object: the
/// horizontal extents along the principal axes of the points (robust 2nd to
/// 98th percentile spread) and the vertical extent are compared with size
/// templates of KITTI's classes (car, van, pedestrian, cyclist). Per
/// dimension the fit is `(obs / t)^0.5` when the segment is smaller than the
/// template (lenient: LiDAR sees only the near faces, so observed extents
/// undershoot) and `(t / obs)^2` when larger (harsh: an oversized segment is
/// usually two objects merged). The score is the best template's product,
/// times a factor that falls to 0 for segments of very few points (a handful
/// of returns is rarely a whole object). It cannot tell two pedestrians
/// side by side from one car, and it is a stand-in, not a learned objectness.
#[derive(Debug, Clone, PartialEq)]
pub struct GeometricScorer {
    /// Size priors; the best fit wins.
    pub templates: Vec<SizeTemplate>,
    /// Below this many points the score is scaled down linearly to 0.
    pub full_points: u32,
}

impl Default for GeometricScorer {
    fn default() -> Self {
        let t = |length, width, height| SizeTemplate { length, width, height };
        GeometricScorer {
            templates: vec![t(4.2, 1.7, 1.5), t(5.5, 2.0, 2.2), t(0.8, 0.6, 1.75), t(1.8, 0.6, 1.75)],
            full_points: 20,
        }
    }
}

impl GeometricScorer {
    /// The score of one preprocessed item of `count` original points.
    pub fn score_item(&self, item: &[f32], count: u32) -> f32 {
        let (length, width, height) = extents(item);
        let fit = |obs: f32, t: f32| {
            let obs = obs.max(1e-3);
            if obs <= t {
                (obs / t).sqrt()
            } else {
                (t / obs).powi(2)
            }
        };
        let best = self
            .templates
            .iter()
            .map(|t| fit(length, t.length) * fit(width, t.width) * fit(height, t.height))
            .fold(0.0f32, f32::max);
        let few = (count as f32 / self.full_points.max(1) as f32).min(1.0);
        (best * few).clamp(0.0, 1.0)
    }
}

impl Objectness for GeometricScorer {
    fn score(&mut self, batch: &Features) -> Result<Vec<f32>> {
        let votes = batch.votes.max(1);
        Ok(crate::parallel::map_range(batch.num_items(), |k| self.score_item(batch.item(k), batch.counts[k / votes])))
    }
}

/// (length, width, height) of an `(n, 3)` item: robust spreads along the two
/// horizontal principal axes (length >= width) and along z.
fn extents(item: &[f32]) -> (f32, f32, f32) {
    let pts = item.as_chunks::<3>().0;
    if pts.is_empty() {
        return (0.0, 0.0, 0.0);
    }
    let n = pts.len() as f64;
    let (mut mx, mut my) = (0f64, 0f64);
    for p in pts {
        mx += p[0] as f64;
        my += p[1] as f64;
    }
    mx /= n;
    my /= n;
    let (mut sxx, mut syy, mut sxy) = (0f64, 0f64, 0f64);
    for p in pts {
        let (x, y) = (p[0] as f64 - mx, p[1] as f64 - my);
        sxx += x * x;
        syy += y * y;
        sxy += x * y;
    }
    let phi = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (s, c) = phi.sin_cos();
    let mut u: Vec<f32> = pts.iter().map(|p| (c * p[0] as f64 + s * p[1] as f64) as f32).collect();
    let mut v: Vec<f32> = pts.iter().map(|p| (-s * p[0] as f64 + c * p[1] as f64) as f32).collect();
    let mut z: Vec<f32> = pts.iter().map(|p| p[2]).collect();
    let (a, b) = (spread(&mut u), spread(&mut v));
    (a.max(b), a.min(b), spread(&mut z))
}

/// 2nd to 98th percentile range: a stray return must not inflate a size.
fn spread(v: &mut [f32]) -> f32 {
    v.sort_unstable_by(f32::total_cmp);
    let k = v.len() / 50;
    v[v.len() - 1 - k] - v[k]
}
