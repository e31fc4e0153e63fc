//! Raw sweeps: re-centring (precision far from the origin), range and
//! height crops, ground removal, and [`segment_scan`], the whole pipeline
//! from a sensor's sweep to labelled segments.
//!
//! Stage costs and memory are measured by `cargo bench --bench rawscan`
//! and the `#[ignore]` tests in `tests/rust/segment_scan.rs`; the figures are
//! in `benches/README.md`.
//!
//! Every point ends in exactly one bucket, counted in [`StageCounts`]:
//! invalid (a NaN or infinite coordinate: a missing return), cropped by
//! range, cropped by height, ground, or kept for segmentation. Nothing
//! disappears, and every label array has one entry per input row, in
//! input order.

use std::time::Instant;

use crate::cloud::PointCloud;
use crate::error::{Error, Result};
use crate::io::formats::RawCloud;
use crate::scan::boxes::{describe_segments, BoxMethod, SegmentGeometry};
use crate::scan::ground::{fit_ground, GroundConfig, GroundSegmentation};
use crate::scan::reattach::{reattach_ground_with, Reattach};
use crate::scan::sensor_height::{estimate_sensor_height, SensorHeightEstimate};
use crate::scan::settle::{settle_points, settled_labels, surface_heights, Settle};
use crate::segment::pipeline::{segment_with_heights, SegmentOptions};
use crate::segment::score::Objectness;
use crate::segment::segmentation::Segmentation;

/// Label of ground points in a raw-scan segmentation.
pub const GROUND_LABEL: i64 = -1;
/// Label of points removed by the range or height crop.
pub const CROPPED_LABEL: i64 = -2;
/// Label of invalid points: rows with a NaN or infinite coordinate (the
/// missing returns of an organised cloud).
pub const INVALID_LABEL: i64 = -3;

/// Clouds whose median point (per axis) lies within this distance (m) of
/// the origin are taken to be in the sensor frame already.
pub const SENSOR_FRAME_RADIUS: f64 = 1000.0;

/// Range and height limits; points outside are cropped. All in the
/// re-centred (sensor) frame: range is the xy distance from the origin,
/// height is z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crop {
    /// Points closer than this (m, xy) are cropped (the ego vehicle).
    pub min_range: f32,
    /// Points farther than this (m, xy) are cropped.
    pub max_range: f32,
    /// Points lower than this (m) are cropped.
    pub min_z: f32,
    /// Points higher than this (m) are cropped (overhanging trees, bridges).
    pub max_z: f32,
}

impl Default for Crop {
    /// No crop at all: every limit open.
    fn default() -> Self {
        Crop { min_range: 0.0, max_range: f32::INFINITY, min_z: f32::NEG_INFINITY, max_z: f32::INFINITY }
    }
}

impl Crop {
    /// Checks that the limits are ordered and not NaN.
    pub fn validate(&self) -> Result<()> {
        let ok = |a: f32, b: f32| !a.is_nan() && !b.is_nan() && a <= b;
        if !ok(self.min_range, self.max_range) || self.min_range < 0.0 {
            return Err(Error::invalid(
                "range",
                format!("expected 0 <= min_range <= max_range, got {} and {}", self.min_range, self.max_range),
            ));
        }
        if !ok(self.min_z, self.max_z) {
            return Err(Error::invalid("z", format!("expected min_z <= max_z, got {} and {}", self.min_z, self.max_z)));
        }
        Ok(())
    }

    /// Per point: 0 kept, 1 outside the range limits, 2 outside the height
    /// limits (range is checked first).
    pub fn classify(&self, xyz: &[[f32; 3]]) -> Vec<u8> {
        xyz.iter().map(|p| self.code(p)).collect()
    }

    /// [`Crop::classify`] of one point.
    fn code(&self, p: &[f32; 3]) -> u8 {
        let r2 = p[0] * p[0] + p[1] * p[1];
        if r2 < self.min_range * self.min_range || r2 > self.max_range * self.max_range {
            1
        } else if p[2] < self.min_z || p[2] > self.max_z {
            2
        } else {
            0
        }
    }
}

/// The re-centring origin for `xyz`: zero for a cloud near the origin
/// (already in the sensor frame), else its median point (per axis) rounded
/// to whole metres (rows with a NaN or infinite coordinate are ignored). The
/// median, not the bounding box: one stray point far
/// out (a corrupt return at 1e8 m) must neither move the origin nor cost
/// the other points their float32 precision. The median is one of the
/// coordinates (the upper one for an even count) and is rounded, so the
/// origin of a cloud shifted by whole metres shifts by exactly as much and
/// results do not depend on the shift. For a map-frame cloud, pass the
/// sensor position instead: ground removal needs the sensor at the origin.
pub fn default_origin(xyz: &[[f64; 3]]) -> [f64; 3] {
    if xyz.is_empty() {
        return [0.0; 3];
    }
    // The median lies inside the bounding box of the finite points: a box
    // inside the cube of half-side SENSOR_FRAME_RADIUS / sqrt(3) puts it
    // within SENSOR_FRAME_RADIUS, so one pass settles a sensor-frame sweep
    // without the three selections.
    if xyz.iter().all(|p| near_sensor(*p)) {
        return [0.0; 3];
    }
    let finite: Vec<&[f64; 3]> = xyz.iter().filter(|p| p.iter().all(|v| v.is_finite())).collect();
    if finite.is_empty() {
        return [0.0; 3];
    }
    let median = |a: usize| {
        let mut v: Vec<f64> = finite.iter().map(|p| p[a]).collect();
        let k = v.len() / 2;
        *v.select_nth_unstable_by(k, f64::total_cmp).1
    };
    let c = [median(0), median(1), median(2)];
    if c.iter().map(|v| v * v).sum::<f64>().sqrt() <= SENSOR_FRAME_RADIUS {
        [0.0; 3]
    } else {
        c.map(f64::round)
    }
}

/// Whether a row leaves a sensor-frame cloud's origin at zero (see
/// [`default_origin`]): within the cube of half-side `SENSOR_FRAME_RADIUS /
/// sqrt(3)`, or invalid.
fn near_sensor(p: [f64; 3]) -> bool {
    let half = SENSOR_FRAME_RADIUS / 3f64.sqrt();
    p.iter().all(|v| v.abs() <= half) || !p.iter().all(|v| v.is_finite())
}

/// The points [`prepare_scan`] reads: a [`RawCloud`], or the rows of a
/// float32 array (`cols` values a row: x, y, z, then intensity), read as
/// they are instead of widened into a `RawCloud` first. Both give the same
/// result to the bit: widening a float32 is exact.
#[derive(Debug, Clone, Copy)]
enum ScanPoints<'a> {
    /// A cloud in `f64`.
    Raw(&'a RawCloud),
    /// Row-major float32 rows of `cols >= 3` values.
    F32 { rows: &'a [f32], cols: usize },
}

impl ScanPoints<'_> {
    fn len(&self) -> usize {
        match self {
            ScanPoints::Raw(raw) => raw.len(),
            ScanPoints::F32 { rows, cols } => rows.len() / cols,
        }
    }

    fn widened(rows: &[f32], cols: usize, i: usize) -> [f64; 3] {
        let r = &rows[i * cols..i * cols + 3];
        [r[0] as f64, r[1] as f64, r[2] as f64]
    }

    fn default_origin(&self) -> [f64; 3] {
        match *self {
            ScanPoints::Raw(raw) => default_origin(&raw.xyz),
            ScanPoints::F32 { rows, cols } => {
                let n = self.len();
                if (0..n).all(|i| near_sensor(Self::widened(rows, cols, i))) {
                    return [0.0; 3];
                }
                default_origin(&(0..n).map(|i| Self::widened(rows, cols, i)).collect::<Vec<_>>())
            }
        }
    }

    fn recentred_with_xyz(&self, origin: [f64; 3]) -> Result<(PointCloud, Vec<[f32; 3]>)> {
        match *self {
            ScanPoints::Raw(raw) => raw.recentred_with_xyz(origin),
            ScanPoints::F32 { rows, cols } => crate::io::formats::recentre_rows(self.len(), origin, |i| {
                (Self::widened(rows, cols, i), if cols > 3 { rows[i * cols + 3] } else { 0.0 })
            }),
        }
    }
}

/// What [`prepare_scan`] does. The default is what Python's `segment_scan`
/// does by default: the default origin, no crop, ground removal with
/// [`GroundConfig::default`] (re-attachment included).
#[derive(Debug, Clone, PartialEq)]
pub struct ScanOptions {
    /// The sensor position in the input frame; `None`: [`default_origin`].
    pub origin: Option<[f64; 3]>,
    /// Crops, applied before ground removal.
    pub crop: Crop,
    /// Ground removal; `None` keeps the ground.
    pub ground: Option<GroundConfig>,
    /// Estimate the sensor height from the sweep
    /// ([`estimate_sensor_height`], on the cropped points) and fit the
    /// ground with it instead of `ground`'s `sensor_height`, which is kept
    /// only when the estimate is not reliable
    /// ([`SensorHeightEstimate::reliable`]). On by default, as in Python's
    /// `segment_scan`; [`ScanOptions::kitti`] keeps KITTI's 1.73 m.
    pub estimate_sensor_height: bool,
    /// After the search, the lowest layer of background segments goes to
    /// the ground ([`Settle`]; [`segment_scan`] only, with ground removal
    /// on; [`Settle::off`] keeps every segment whole).
    pub settle: Settle,
}

impl Default for ScanOptions {
    /// What Python's `segment_scan` does by default: the default origin, no
    /// crop, ground removal with the default ground model (re-attachment
    /// included), the sensor height estimated from the sweep, and settling.
    fn default() -> Self {
        ScanOptions {
            origin: None,
            crop: Crop::default(),
            ground: Some(GroundConfig::default()),
            estimate_sensor_height: true,
            settle: Settle::default(),
        }
    }
}

impl ScanOptions {
    /// Ground removal with KITTI defaults and KITTI's 1.73 m sensor height
    /// (not estimated), no crop, the default origin.
    pub fn kitti() -> ScanOptions {
        ScanOptions { estimate_sensor_height: false, ..ScanOptions::default() }
    }
}

/// How many points each stage removed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StageCounts {
    /// Points handed in, invalid ones included: `input == invalid +
    /// cropped_range + cropped_height + ground + kept`.
    pub input: usize,
    /// Rows with a NaN or infinite coordinate, labelled [`INVALID_LABEL`].
    pub invalid: usize,
    /// Removed by the range crop.
    pub cropped_range: usize,
    /// Removed by the height crop.
    pub cropped_height: usize,
    /// Removed as ground.
    pub ground: usize,
    /// Left for segmentation.
    pub kept: usize,
    /// Of the kept points, those the ground model called ground and
    /// re-attachment gave back ([`crate::reattach_ground_with`]).
    pub reattached: usize,
    /// Of the kept points, those labelled ground after the search
    /// ([`ScanOptions::settle`]; 0 from [`prepare_scan`], which runs no
    /// search).
    pub settled: usize,
}

/// Seconds spent in each stage of [`prepare_scan`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PrepareTimes {
    /// Re-centring, finite check and crops.
    pub crop_s: f64,
    /// The sensor-height estimate, when asked for
    /// ([`ScanOptions::estimate_sensor_height`]).
    pub sensor_height_s: f64,
    /// The ground model's fit ([`crate::fit_ground`]).
    pub ground_s: f64,
    /// Re-attachment ([`crate::reattach_ground_with`]).
    pub reattach_s: f64,
}

/// A sweep after re-centring, crops and ground removal.
#[derive(Debug, Clone)]
pub struct PreparedScan {
    /// The origin that was subtracted (add it back for input coordinates).
    pub origin: [f64; 3],
    /// All points, re-centred, in input order; invalid rows are zeros here.
    pub cloud: PointCloud,
    /// Per point: [`INVALID_LABEL`], [`GROUND_LABEL`], [`CROPPED_LABEL`]
    /// or 0 (kept).
    pub class: Vec<i64>,
    /// Indices of the kept points, ascending.
    pub kept: Vec<u32>,
    /// Ground removal's result on the cropped cloud, indexed like
    /// `cropped_kept` (the points that survived the crop).
    pub ground: Option<GroundSegmentation>,
    /// Indices of the points that survived the crop, ascending.
    pub cropped_kept: Vec<u32>,
    /// Per-stage counts.
    pub counts: StageCounts,
    /// The sensor height (m) the ground was fitted with; `None` without
    /// ground removal.
    pub sensor_height: Option<f32>,
    /// The estimate, when [`ScanOptions::estimate_sensor_height`] asked for one.
    pub height_estimate: Option<SensorHeightEstimate>,
    /// Per-stage times.
    pub times: PrepareTimes,
}

impl PreparedScan {
    /// The kept points' xyz (re-centred).
    pub fn kept_xyz(&self) -> Vec<[f32; 3]> {
        self.kept.iter().map(|&i| self.cloud.xyz(i as usize)).collect()
    }

    /// The kept points' heights above the ground model (m; the plane that
    /// judged each, [`GroundSegmentation::height`]), in `kept`'s order;
    /// `None` without ground removal.
    pub fn kept_heights(&self) -> Option<Vec<f32>> {
        let g = self.ground.as_ref()?;
        Some((0..self.cropped_kept.len()).filter(|&k| !g.mask[k]).map(|k| g.height[k]).collect())
    }

    /// The kept points' heights above the local ground surface (m,
    /// [`surface_heights`]: what settling measures), in `kept`'s order;
    /// `None` without ground removal.
    pub fn kept_surface_heights(&self) -> Option<Result<Vec<f32>>> {
        let g = self.ground.as_ref()?;
        let sub: Vec<[f32; 3]> = self.cropped_kept.iter().map(|&i| self.cloud.xyz(i as usize)).collect();
        let kept: Vec<u32> = (0..self.cropped_kept.len() as u32).filter(|&k| !g.mask[k as usize]).collect();
        Some(surface_heights(&sub, g, &kept))
    }
}

/// Re-centres, crops and removes the ground of `raw`. Rows with a NaN or
/// infinite coordinate are labelled [`INVALID_LABEL`] and take no part.
pub fn prepare_scan(raw: &RawCloud, options: &ScanOptions) -> Result<PreparedScan> {
    prepare_points(ScanPoints::Raw(raw), options)
}

/// [`prepare_scan`] of float32 rows (`rows`: row-major, `cols >= 3`
/// values a row: x, y, z, then intensity, the KITTI `.bin` layout of a
/// [`PointCloud`]'s [`as_flat`](PointCloud::as_flat) with `cols` 4), read
/// as they are instead of widened into a [`RawCloud`]: the same result to
/// the bit (widening a float32 is exact), without the float64 copy.
pub fn prepare_scan_f32(rows: &[f32], cols: usize, options: &ScanOptions) -> Result<PreparedScan> {
    if cols < 3 || !rows.len().is_multiple_of(cols) {
        return Err(Error::invalid(
            "points",
            format!("expected rows of at least 3 values (x, y, z, ...), got {} values in rows of {cols}", rows.len()),
        ));
    }
    prepare_points(ScanPoints::F32 { rows, cols }, options)
}

/// [`prepare_scan`] of either kind of [`ScanPoints`].
fn prepare_points(points: ScanPoints<'_>, options: &ScanOptions) -> Result<PreparedScan> {
    let t0 = Instant::now();
    let mut times = PrepareTimes::default();
    options.crop.validate()?;
    if let Some(g) = &options.ground {
        g.validate()?;
    }
    let origin = options.origin.unwrap_or_else(|| points.default_origin());
    if origin.iter().any(|v| !v.is_finite()) {
        return Err(Error::invalid("origin", format!("expected finite coordinates, got {origin:?}")));
    }
    let (cloud, mut xyz) = points.recentred_with_xyz(origin)?;
    crate::interrupt::check()?;
    let mut class = vec![0i64; xyz.len()];
    let mut counts = StageCounts { input: xyz.len(), ..StageCounts::default() };
    let mut cropped_kept = Vec::with_capacity(xyz.len());
    for (i, p) in xyz.iter().enumerate() {
        // An invalid row's xyz is NaN.
        if p[0].is_nan() {
            class[i] = INVALID_LABEL;
            counts.invalid += 1;
            continue;
        }
        let c = options.crop.code(p);
        match c {
            0 => cropped_kept.push(i as u32),
            1 => counts.cropped_range += 1,
            _ => counts.cropped_height += 1,
        }
        if c != 0 {
            class[i] = CROPPED_LABEL;
        }
    }
    let mut height_estimate = None;
    let mut sensor_height = None;
    let ground = match &options.ground {
        Some(cfg) => {
            let sub: Vec<[f32; 3]> = if cropped_kept.len() == xyz.len() {
                std::mem::take(&mut xyz)
            } else {
                cropped_kept.iter().map(|&i| xyz[i as usize]).collect()
            };
            times.crop_s = t0.elapsed().as_secs_f64();
            let mut cfg = std::borrow::Cow::Borrowed(cfg);
            if options.estimate_sensor_height {
                let t = Instant::now();
                let e = estimate_sensor_height(&sub);
                times.sensor_height_s = t.elapsed().as_secs_f64();
                // An unreliable plane can sit metres off (a wall's foot, a
                // slope seen in a few cells): the configured height is the
                // safer guess then.
                if let (Some(h), true) = (e.height, e.reliable()) {
                    cfg.to_mut().sensor_height = h;
                }
                height_estimate = Some(e);
            }
            sensor_height = Some(cfg.sensor_height);
            let t = Instant::now();
            let mut g = fit_ground(&sub, &cfg)?;
            times.ground_s = t.elapsed().as_secs_f64();
            crate::interrupt::check()?;
            let t = Instant::now();
            reattach_ground_with(&sub, &mut g, &Reattach::from_config(&cfg))?;
            times.reattach_s = t.elapsed().as_secs_f64();
            counts.reattached = g.reattached;
            Some(g)
        }
        None => {
            times.crop_s = t0.elapsed().as_secs_f64();
            None
        }
    };
    let mut kept = Vec::with_capacity(cropped_kept.len());
    for (k, &i) in cropped_kept.iter().enumerate() {
        if ground.as_ref().is_some_and(|g| g.mask[k]) {
            class[i as usize] = GROUND_LABEL;
            counts.ground += 1;
        } else {
            kept.push(i);
        }
    }
    counts.kept = kept.len();
    Ok(PreparedScan { origin, cloud, class, kept, ground, cropped_kept, counts, sensor_height, height_estimate, times })
}

/// A raw sweep segmented by [`segment_scan`]: every input point labelled.
#[derive(Debug, Clone)]
pub struct ScanSegmentation {
    /// Per input point, in input order: the segment index (into `segments`),
    /// [`GROUND_LABEL`] (settled points included), [`CROPPED_LABEL`],
    /// [`INVALID_LABEL`] or, with `min_segment_points`, [`NOISE_LABEL`](crate::NOISE_LABEL).
    pub labels: Vec<i64>,
    /// Per segment, the indices of its points in the input, ascending
    /// (settled points left out).
    pub segments: Vec<Vec<u32>>,
    /// Per segment, its index in `segmentation`: a segment whose points all
    /// settled is in `segmentation` only, so the numbers differ after it.
    pub segment_ids: Vec<u32>,
    /// Indices in the input of the kept points settling labelled ground
    /// after the search ([`ScanOptions::settle`]), ascending.
    pub settled: Vec<u32>,
    /// The search's result on the kept points (indices into `prepared.kept`;
    /// the settled points are still in their segments here).
    pub segmentation: Segmentation,
    /// Re-centring, crops and ground removal.
    pub prepared: PreparedScan,
    /// Seconds spent in [`prepare_scan`].
    pub prepare_s: f64,
}

impl ScanSegmentation {
    /// Number of segments.
    pub fn len(&self) -> usize {
        self.segments.len()
    }

    /// True when no segment was found.
    pub fn is_empty(&self) -> bool {
        self.segments.is_empty()
    }

    /// Boxes, footprints, centroids and ranges of every segment, in the
    /// input frame (computed re-centred, then shifted back in `f64`).
    pub fn geometry(&self, method: BoxMethod) -> Vec<SegmentGeometry> {
        let xyz = self.prepared.cloud.xyz_vec();
        let o = self.prepared.origin;
        describe_segments(&xyz, &self.segments, method).into_iter().map(|g| g.translated(o)).collect()
    }
}

/// A raw sweep to segments: [`prepare_scan`] (re-centring, crops, ground
/// removal), then [`crate::segment::pipeline::segment_with_heights`]
/// (hierarchy, objectness, search) on the kept points and their heights
/// above the ground, which `options.base_height` turns into bases, and
/// settling ([`ScanOptions::settle`]: the lowest layer of background
/// segments goes to the ground). Ground points are labelled
/// [`GROUND_LABEL`], cropped points [`CROPPED_LABEL`], invalid rows (NaN or
/// infinite coordinates) [`INVALID_LABEL`]; the counts say how many each
/// stage took.
pub fn segment_scan(
    raw: &RawCloud,
    scorer: &mut dyn Objectness,
    scan: &ScanOptions,
    options: &SegmentOptions,
) -> Result<ScanSegmentation> {
    scan.settle.validate()?;
    let t0 = std::time::Instant::now();
    let mut prepared = prepare_scan(raw, scan)?;
    let prepare_s = t0.elapsed().as_secs_f64();
    crate::interrupt::check()?;
    let kept_xyz = prepared.kept_xyz();
    let heights = options.uses_bases().then(|| prepared.kept_heights()).flatten();
    let (segmentation, _) = segment_with_heights(&kept_xyz, heights.as_deref(), scorer, options)?;
    // The surface is measured only when settling is on.
    let settled = match scan.settle.is_on().then(|| prepared.kept_surface_heights()).flatten() {
        Some(h) => settle_points(&kept_xyz, &h?, &segmentation.labels, &segmentation.scores, &scan.settle)?,
        None => Vec::new(),
    };
    prepared.counts.settled = settled.len();
    let (kept_labels, segment_ids) = settled_labels(&segmentation.labels, segmentation.len(), &settled);
    let mut labels = prepared.class.clone();
    for (&i, &l) in prepared.kept.iter().zip(&kept_labels) {
        labels[i as usize] = l;
    }
    let segments: Vec<Vec<u32>> = segment_ids
        .iter()
        .map(|&s| {
            let mut v: Vec<u32> = segmentation
                .segment(s as usize)
                .iter()
                .filter(|&&k| kept_labels[k as usize] != GROUND_LABEL)
                .map(|&k| prepared.kept[k as usize])
                .collect();
            v.sort_unstable();
            v
        })
        .collect();
    let settled = settled.iter().map(|&k| prepared.kept[k as usize]).collect();
    Ok(ScanSegmentation { labels, segments, segment_ids, settled, segmentation, prepared, prepare_s })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn origin_is_zero_near_and_rounded_far() {
        assert_eq!(default_origin(&[[1.0, 2.0, 3.0], [50.0, -3.0, 1.0]]), [0.0; 3]);
        assert_eq!(default_origin(&[[4e5 + 0.4, 2.0, 3.0], [4e5 + 1.7, 2.0, 3.0]]), [400002.0, 2.0, 3.0]);
        // One far point moves neither a sensor-frame origin nor a far one.
        assert_eq!(default_origin(&[[1.0, 2.0, 3.0], [50.0, -3.0, 1.0], [2e8, 0.0, 0.0]]), [0.0; 3]);
        let far = [[4e5, 3e5, 1.0], [4e5 + 1.0, 3e5, 2.0], [4e5 + 2.0, 3e5 + 1.0, 2.0], [1e12, 0.0, 1e12]];
        assert_eq!(default_origin(&far), [400002.0, 300000.0, 2.0]);
    }

    #[test]
    fn float32_rows_prepare_as_the_widened_cloud() {
        let mut rng = crate::rng::Rng::new(7);
        let mut rows = Vec::new();
        for k in 0..5000 {
            let (a, r) = (rng.uniform(0.0, std::f32::consts::TAU), rng.uniform(2.0, 60.0));
            let z = if k % 3 == 0 { rng.uniform(-0.5, 2.0) } else { -1.73 + rng.uniform(-0.03, 0.03) };
            rows.extend_from_slice(&[r * a.cos(), r * a.sin(), z, rng.uniform(0.0, 1.0)]);
        }
        rows[4 * 17 + 1] = f32::NAN; // an invalid row
        rows[4 * 40 + 3] = f32::INFINITY; // a bad intensity
        let raw = RawCloud::new(
            rows.chunks_exact(4).map(|r| [r[0] as f64, r[1] as f64, r[2] as f64]).collect(),
            Some(rows.chunks_exact(4).map(|r| r[3]).collect()),
        );
        let crop = Crop { min_range: 3.0, max_range: 50.0, min_z: -3.0, max_z: 1.5 };
        for options in [ScanOptions::default(), ScanOptions { crop, ..ScanOptions::kitti() }] {
            let (a, b) = (prepare_scan(&raw, &options).unwrap(), prepare_scan_f32(&rows, 4, &options).unwrap());
            assert_eq!((a.class, a.kept, a.counts, a.origin), (b.class, b.kept, b.counts, b.origin));
            assert_eq!(a.cloud, b.cloud);
            assert_eq!(a.sensor_height, b.sensor_height);
        }
        // Far from the origin, both re-centre on the same median.
        let far: Vec<f32> = rows.chunks_exact(4).flat_map(|r| [r[0] + 4e5, r[1], r[2]]).collect();
        let raw = RawCloud::new(far.chunks_exact(3).map(|r| [r[0] as f64, r[1] as f64, r[2] as f64]).collect(), None);
        let opts = ScanOptions { ground: None, ..ScanOptions::default() };
        let (a, b) = (prepare_scan(&raw, &opts).unwrap(), prepare_scan_f32(&far, 3, &opts).unwrap());
        assert_eq!((a.origin, a.cloud, a.class), (b.origin, b.cloud, b.class));
        assert!(prepare_scan_f32(&far[..7], 3, &opts).is_err());
        assert!(prepare_scan_f32(&far, 2, &opts).is_err());
    }

    #[test]
    fn crop_counts_every_point() {
        let raw = RawCloud::new(
            vec![[1.0, 0.0, 0.0], [f64::NAN, 0.0, 0.0], [10.0, 0.0, 0.0], [5.0, 0.0, 9.0], [5.0, 0.0, 0.0]],
            None,
        );
        let opts = ScanOptions {
            crop: Crop { min_range: 2.0, max_range: 8.0, min_z: -3.0, max_z: 3.0 },
            ground: None,
            ..ScanOptions::default()
        };
        let p = prepare_scan(&raw, &opts).unwrap();
        assert_eq!(
            p.counts,
            StageCounts {
                input: 5,
                invalid: 1,
                cropped_range: 2,
                cropped_height: 1,
                ground: 0,
                kept: 1,
                reattached: 0,
                settled: 0
            }
        );
        assert_eq!(p.kept, vec![4]);
        assert_eq!(p.class, vec![CROPPED_LABEL, INVALID_LABEL, CROPPED_LABEL, CROPPED_LABEL, 0]);
    }
}
