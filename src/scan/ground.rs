//! Ground removal for raw LiDAR sweeps: a zone-wise polar ground model in
//! the spirit of Patchwork / Patchwork++ (Lim et al., RA-L 2021; Lee et al.,
//! IROS 2022).
//!
//! A single plane (RANSAC or least squares) fails on what streets look like:
//! slopes that change, cambered roads, curbs and raised sidewalks. Instead the
//! xy plane around the sensor is cut into a *concentric zone model*: a few
//! zones of rings, each ring cut into sectors, coarser near the sensor (where
//! points are dense) and far away (where they are sparse). Each bin gets its
//! own plane:
//!
//! 1. *Seeds*: the mean height of the lowest `num_lpr` points (the "lowest
//!    point representative"), and every point within `seed_margin` of it. In
//!    the first zone, points far below the nominal ground are skipped: they
//!    are multipath reflections, and seeding on them tilts the plane.
//! 2. *Plane*: PCA of the seeds (normal = eigenvector of the smallest
//!    eigenvalue), then re-classification of the bin's points by their
//!    distance to it, `iterations` times.
//! 3. *Checks*: the plane must be upright (normal z >= `uprightness`); near
//!    the sensor a bin whose ground lies higher than `elevation[ring]` above
//!    the nominal ground must also be very flat (`flatness[ring]`, the
//!    smallest eigenvalue in m²), or it is a car roof, a wall top, a bush.
//!    Bins that fail hold no ground.
//! 4. *Curb step* (beyond Patchwork++, which handles it with temporal
//!    refinement we do not have): a bin that straddles a curb fits the road
//!    and leaves the sidewalk standing. When the points left above an
//!    accepted plane start within `max_step` of it and their own lowest
//!    layer is an upright, flat plane holding a good share of them, that
//!    layer is ground too.
//!
//! Points outside the zones or in bins too sparse to fit fall back to one
//! global plane fitted to all accepted ground (or to the nominal plane
//! `z = -sensor_height` when none was accepted), with a wider tolerance.
//!
//! Coordinates are metres in the sensor frame (x forward, y left, z up, the
//! origin at the optical centre). Re-centre clouds in a map frame first (see
//! `prepare`).

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use crate::defaults::{REATTACH_FLOOR_HEIGHT, REATTACH_FLOOR_RADIUS, REATTACH_HEIGHT, REATTACH_RADIUS};
use crate::error::{Error, Result};
use crate::scan::reattach::{reattach_ground_with, Reattach};

/// What [`remove_ground`] does, with defaults for KITTI's HDL-64E.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundConfig {
    /// Height of the sensor above the ground under it (m).
    pub sensor_height: f32,
    /// Zone boundaries in xy range (m), ascending: zone `k` covers
    /// `[zone_edges[k], zone_edges[k + 1])`.
    pub zone_edges: Vec<f32>,
    /// Rings per zone.
    pub rings_per_zone: Vec<u32>,
    /// Sectors per zone.
    pub sectors_per_zone: Vec<u32>,
    /// Number of lowest points averaged into the seed height.
    pub num_lpr: usize,
    /// Bins with fewer points are not fitted (they use the fallback plane).
    pub min_points: usize,
    /// Plane fit / re-classification rounds.
    pub iterations: usize,
    /// Seeds lie within this height above the lowest-point representative (m).
    pub seed_margin: f32,
    /// Points within this distance of (or below) a bin's plane are ground (m).
    pub distance: f32,
    /// Smallest z component of an accepted plane's unit normal.
    pub uprightness: f32,
    /// Per ring, counted from the sensor across zones: a ground higher than
    /// this above the nominal ground (m) must pass the flatness check.
    pub elevation: Vec<f32>,
    /// Per ring, same indexing as `elevation`: the largest accepted smallest
    /// eigenvalue (m²) of a bin that is higher than its elevation limit.
    pub flatness: Vec<f32>,
    /// In the first zone, seed candidates below `noise_factor * sensor_height`
    /// under the sensor are ignored (reflections off the road).
    pub noise_factor: f32,
    /// Largest curb step (m) accepted as a second ground layer in a bin;
    /// 0 disables the curb step.
    pub max_step: f32,
    /// Distance to the fallback plane under which points outside any fitted
    /// bin are ground (m).
    pub fallback_distance: f32,
    /// Beyond the rings of `elevation`, an accepted bin whose plane stands
    /// more than this (m) above its inner neighbour's plane (extrapolated to
    /// the bin's centre) is rejected unless it is as flat as the last
    /// `flatness` limit: far away, where no elevation limit applies, a
    /// truck's rear or a bus roof can pass for ground. `f32::INFINITY`
    /// disables the check.
    pub max_jump: f32,
    /// Smallest middle eigenvalue (m²) of a bin's seeds: below it the seeds
    /// lie on a line (one scan ring, the bottom edge of a truck's rear) and
    /// fix no plane, so the fallback plane judges the bin's points.
    pub min_spread: f32,
    /// Re-attachment (see [`crate::reattach_ground_with`]): a ground point
    /// more than this (m) above the plane that judged it is a candidate.
    pub reattach_height: f32,
    /// Re-attachment: a candidate within this distance (m, 3-D) of a
    /// non-ground point goes back to non-ground; 0 disables re-attachment.
    pub reattach_radius: f32,
    /// Re-attachment, second rule: a ground point more than this (m) above
    /// the local floor (the lowest ground point of the 3 x 3 cells of 0.5 m
    /// around it) is a candidate too, whatever its bin's plane says.
    pub reattach_floor_height: f32,
    /// Re-attachment, second rule: such a candidate within this distance
    /// (m, 3-D) of a non-ground point goes back to non-ground; 0 disables
    /// the rule.
    pub reattach_floor_radius: f32,
}

impl Default for GroundConfig {
    /// Patchwork++'s published KITTI parameters (zones, sectors, seeds,
    /// thresholds), with a 1.73 m sensor height, a 0.25 m curb step and
    /// both re-attachment rules on ([`REATTACH_HEIGHT`], [`REATTACH_RADIUS`],
    /// [`REATTACH_FLOOR_HEIGHT`], [`REATTACH_FLOOR_RADIUS`]).
    fn default() -> Self {
        let (lo, hi) = (2.7f32, 80.0f32);
        GroundConfig {
            sensor_height: 1.73,
            // Patchwork's zone layout: 1/8, 1/4 and 1/2 of the span.
            zone_edges: vec![lo, (7.0 * lo + hi) / 8.0, (3.0 * lo + hi) / 4.0, (lo + hi) / 2.0, hi],
            rings_per_zone: vec![2, 4, 4, 4],
            sectors_per_zone: vec![16, 32, 54, 32],
            num_lpr: 20,
            min_points: 10,
            iterations: 3,
            seed_margin: 0.125,
            distance: 0.125,
            uprightness: 0.707,
            elevation: vec![0.523, 0.746, 0.879, 1.125],
            flatness: vec![0.0005, 0.000725, 0.001, 0.001],
            noise_factor: -1.2,
            max_step: 0.25,
            fallback_distance: 0.3,
            max_jump: 0.3,
            min_spread: 0.01,
            reattach_height: REATTACH_HEIGHT,
            reattach_radius: REATTACH_RADIUS,
            reattach_floor_height: REATTACH_FLOOR_HEIGHT,
            reattach_floor_radius: REATTACH_FLOOR_RADIUS,
        }
    }
}

impl GroundConfig {
    /// Checks that the zone layout and thresholds are usable.
    pub fn validate(&self) -> Result<()> {
        let fin = |name: &str, v: f32, lo: f32| {
            if v.is_finite() && v >= lo {
                Ok(())
            } else {
                Err(Error::invalid(name, format!("expected a finite value >= {lo}, got {v}")))
            }
        };
        fin("sensor_height", self.sensor_height, 0.0)?;
        fin("seed_margin", self.seed_margin, 0.0)?;
        fin("distance", self.distance, 0.0)?;
        fin("max_step", self.max_step, 0.0)?;
        fin("fallback_distance", self.fallback_distance, 0.0)?;
        fin("min_spread", self.min_spread, 0.0)?;
        fin("reattach_height", self.reattach_height, 0.0)?;
        fin("reattach_radius", self.reattach_radius, 0.0)?;
        fin("reattach_floor_height", self.reattach_floor_height, 0.0)?;
        fin("reattach_floor_radius", self.reattach_floor_radius, 0.0)?;
        if self.max_jump.is_nan() || self.max_jump < 0.0 {
            return Err(Error::invalid("max_jump", format!("expected a value >= 0, got {}", self.max_jump)));
        }
        if !(self.uprightness.is_finite() && (0.0..=1.0).contains(&self.uprightness)) {
            return Err(Error::invalid("uprightness", format!("expected a value in [0, 1], got {}", self.uprightness)));
        }
        if !self.noise_factor.is_finite() {
            return Err(Error::invalid("noise_factor", "expected a finite value"));
        }
        let zones = self.rings_per_zone.len();
        if zones == 0 || self.sectors_per_zone.len() != zones || self.zone_edges.len() != zones + 1 {
            return Err(Error::invalid(
                "zone_edges",
                format!(
                    "expected zones+1 edges and one ring and sector count per zone, got {} edges, {} ring counts, {} sector counts",
                    self.zone_edges.len(),
                    self.rings_per_zone.len(),
                    self.sectors_per_zone.len()
                ),
            ));
        }
        if self.zone_edges.iter().any(|e| !e.is_finite() || *e < 0.0)
            || self.zone_edges.windows(2).any(|w| w[0] >= w[1])
        {
            return Err(Error::invalid(
                "zone_edges",
                format!("expected finite, non-negative, ascending ranges, got {:?}", self.zone_edges),
            ));
        }
        if self.rings_per_zone.iter().chain(&self.sectors_per_zone).any(|&c| c == 0 || c > 4096) {
            return Err(Error::invalid("rings_per_zone", "expected ring and sector counts in 1..=4096"));
        }
        if self.elevation.len() != self.flatness.len() {
            return Err(Error::invalid(
                "elevation",
                format!(
                    "expected as many elevation as flatness limits, got {} and {}",
                    self.elevation.len(),
                    self.flatness.len()
                ),
            ));
        }
        if self.elevation.iter().chain(&self.flatness).any(|v| !v.is_finite()) {
            return Err(Error::invalid("elevation", "expected finite elevation and flatness limits"));
        }
        if self.num_lpr == 0 || self.iterations == 0 {
            return Err(Error::invalid("num_lpr", "expected num_lpr and iterations >= 1"));
        }
        Ok(())
    }

    /// Total number of bins of the zone model.
    pub fn num_bins(&self) -> usize {
        self.rings_per_zone.iter().zip(&self.sectors_per_zone).map(|(&r, &s)| (r * s) as usize).sum()
    }
}

/// A plane `normal · p + offset = 0` with a unit normal pointing up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Unit normal, `normal[2] >= 0`.
    pub normal: [f32; 3],
    /// Offset: minus the normal's dot product with a point of the plane.
    pub offset: f32,
}

impl Plane {
    /// The horizontal plane `z = z0`.
    pub fn horizontal(z0: f32) -> Plane {
        Plane { normal: [0.0, 0.0, 1.0], offset: -z0 }
    }

    /// Signed distance of `p` above the plane (m).
    pub fn distance(&self, p: &[f32; 3]) -> f32 {
        self.normal[0] * p[0] + self.normal[1] * p[1] + self.normal[2] * p[2] + self.offset
    }

    /// The plane's height at `(x, y)`; `None` for a vertical plane.
    pub fn z_at(&self, x: f32, y: f32) -> Option<f32> {
        (self.normal[2] > 1e-6).then(|| -(self.normal[0] * x + self.normal[1] * y + self.offset) / self.normal[2])
    }
}

/// Why a bin does or does not hold ground.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum BinStatus {
    /// No point fell in the bin.
    Empty,
    /// Fewer than `min_points`: the fallback plane decides.
    TooFew,
    /// A plane was fitted and accepted.
    Ground,
    /// The fitted plane is too steep (a wall, a vehicle side).
    NotUpright,
    /// The fitted plane is too high above the nominal ground (or above its
    /// inner neighbour) and not flat.
    TooHigh,
    /// The seeds lie on a line and fix no plane: the fallback plane decides.
    Degenerate,
}

impl BinStatus {
    /// A short lower-case name (`"ground"`, `"not_upright"`, ...).
    pub fn name(self) -> &'static str {
        match self {
            BinStatus::Empty => "empty",
            BinStatus::TooFew => "too_few",
            BinStatus::Ground => "ground",
            BinStatus::NotUpright => "not_upright",
            BinStatus::TooHigh => "too_high",
            BinStatus::Degenerate => "degenerate",
        }
    }
}

/// The fitted ground of one bin of the zone model.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundBin {
    /// Zone index.
    pub zone: u16,
    /// Ring index counted from the sensor across all zones.
    pub ring: u16,
    /// Sector index within the zone (sector 0 starts at azimuth 0, +x).
    pub sector: u16,
    /// Points in the bin.
    pub points: u32,
    /// Of which ground.
    pub ground: u32,
    /// Verdict.
    pub status: BinStatus,
    /// The fitted plane (also for rejected bins, when one was fitted).
    pub plane: Option<Plane>,
    /// A second, higher ground layer (a sidewalk behind a curb).
    pub step: Option<Plane>,
    /// Smallest eigenvalue of the seeds' covariance (m²).
    pub flatness: f32,
    /// Centroid of the plane's inliers (where the plane is supported).
    pub mean: [f32; 3],
}

/// The fitted ground: one entry per bin, plus the global fallback plane.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundModel {
    /// Bins in order: zone, then ring, then sector.
    pub bins: Vec<GroundBin>,
    /// Least-squares plane of all accepted ground points (the nominal plane
    /// when none).
    pub global: Plane,
    config: GroundConfig,
}

impl GroundModel {
    /// The configuration the model was fitted with.
    pub fn config(&self) -> &GroundConfig {
        &self.config
    }

    /// Index into [`GroundModel::bins`] of the bin holding `(x, y)`, if any.
    pub fn bin_index(&self, x: f32, y: f32) -> Option<usize> {
        bin_of(&self.config, &zone_layout(&self.config), x, y).map(|b| b as usize)
    }

    /// The ground height under `(x, y)`: the bin's accepted plane, else the
    /// global plane.
    pub fn height_at(&self, x: f32, y: f32) -> f32 {
        let plane = self.bin_index(x, y).and_then(|b| {
            if self.bins[b].status == BinStatus::Ground {
                self.bins[b].plane
            } else {
                None
            }
        });
        let z = plane.unwrap_or(self.global).z_at(x, y);
        z.unwrap_or(-self.config.sensor_height)
    }
}

/// The result of [`remove_ground`].
#[derive(Debug, Clone, PartialEq)]
pub struct GroundSegmentation {
    /// Per point: true for ground.
    pub mask: Vec<bool>,
    /// Per point: signed height (m) above the ground that judged it: its
    /// bin's plane (or curb layer) where accepted, else the global plane.
    pub height: Vec<f32>,
    /// The fitted ground.
    pub model: GroundModel,
    /// How many points the plane fit called ground and re-attachment gave
    /// back (they are not ground in `mask`).
    pub reattached: usize,
}

impl GroundSegmentation {
    /// Number of ground points.
    pub fn num_ground(&self) -> usize {
        self.mask.iter().filter(|&&g| g).count()
    }

    /// Indices of the points that are not ground, ascending.
    pub fn non_ground(&self) -> Vec<u32> {
        (0..self.mask.len() as u32).filter(|&i| !self.mask[i as usize]).collect()
    }
}

/// Per zone: first bin index, first ring index, ring width, sector width.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ZoneLayout {
    first_bin: u32,
    first_ring: u32,
    ring_width: f32,
    sector_width: f32,
}

pub(crate) fn zone_layout(cfg: &GroundConfig) -> Vec<ZoneLayout> {
    let mut out = Vec::with_capacity(cfg.rings_per_zone.len());
    let (mut bin, mut ring) = (0u32, 0u32);
    for z in 0..cfg.rings_per_zone.len() {
        let (rings, sectors) = (cfg.rings_per_zone[z], cfg.sectors_per_zone[z]);
        out.push(ZoneLayout {
            first_bin: bin,
            first_ring: ring,
            ring_width: (cfg.zone_edges[z + 1] - cfg.zone_edges[z]) / rings as f32,
            sector_width: std::f32::consts::TAU / sectors as f32,
        });
        bin += rings * sectors;
        ring += rings;
    }
    out
}

fn zone_of(cfg: &GroundConfig, r: f32) -> Option<usize> {
    let edges = &cfg.zone_edges;
    if !(r >= edges[0] && r < edges[edges.len() - 1]) {
        return None;
    }
    // At most a handful of zones: a linear scan beats a binary search.
    (0..edges.len() - 1).find(|&z| r < edges[z + 1])
}

pub(crate) fn bin_of(cfg: &GroundConfig, layout: &[ZoneLayout], x: f32, y: f32) -> Option<u32> {
    let r = (x * x + y * y).sqrt();
    let z = zone_of(cfg, r)?;
    let l = &layout[z];
    let (rings, sectors) = (cfg.rings_per_zone[z], cfg.sectors_per_zone[z]);
    let ring = (((r - cfg.zone_edges[z]) / l.ring_width) as u32).min(rings - 1);
    let sector = ((azimuth(x, y) / l.sector_width) as u32).min(sectors - 1);
    Some(l.first_bin + ring * sectors + sector)
}

/// Azimuth of `(x, y)` in `[0, 2 pi)`, to about 1e-5 rad: a polynomial
/// atan on the octant, several times faster than `atan2`, which dominated
/// the binning of a full sweep. A point within 1e-5 rad of a sector edge
/// may land in the neighbouring sector, which changes nothing that matters.
pub(crate) fn azimuth(x: f32, y: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, PI, TAU};
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = if ax < ay { (ax, ay) } else { (ay, ax) };
    if hi == 0.0 {
        return 0.0;
    }
    let t = lo / hi;
    let t2 = t * t;
    // Minimax polynomial for atan on [0, 1] (max error ~1e-5 rad).
    let mut a = t * (0.999_866 + t2 * (-0.330_299_5 + t2 * (0.180_141 + t2 * (-0.085_133 + t2 * 0.020_835_1))));
    if ax < ay {
        a = FRAC_PI_2 - a;
    }
    if x < 0.0 {
        a = PI - a;
    }
    if y < 0.0 {
        a = TAU - a;
    }
    if a >= TAU {
        0.0
    } else {
        a
    }
}

/// Splits `xyz` into ground and the rest with the zone model of `cfg`,
/// then gives object bases back ([`reattach_ground_with`] with the rules
/// of `cfg`: [`Reattach::from_config`]).
///
/// Runs the bins in parallel; the result does not depend on the thread
/// count. Non-finite coordinates are rejected.
pub fn remove_ground(xyz: &[[f32; 3]], cfg: &GroundConfig) -> Result<GroundSegmentation> {
    let mut g = fit_ground(xyz, cfg)?;
    reattach_ground_with(xyz, &mut g, &Reattach::from_config(cfg))?;
    Ok(g)
}

/// [`remove_ground`] without re-attachment: the zone model's own verdict.
pub fn fit_ground(xyz: &[[f32; 3]], cfg: &GroundConfig) -> Result<GroundSegmentation> {
    cfg.validate()?;
    if let Some(k) = xyz.iter().position(|p| p.iter().any(|v| !v.is_finite())) {
        let value = xyz[k].iter().copied().find(|v| !v.is_finite()).unwrap_or(f32::NAN);
        return Err(Error::NonFinite { what: "points".into(), index: k, value });
    }
    let layout = zone_layout(cfg);
    let nbins = cfg.num_bins();
    // Counting sort of the points by bin: one pass to count, one to place,
    // so every bin is a contiguous slice of `order`.
    let chunks: Vec<&[[f32; 3]]> = xyz.chunks(crate::parallel::CHUNK_POINTS).collect();
    let bin_ids: Vec<u32> = crate::parallel::map(&chunks, |c| {
        c.iter().map(|p| bin_of(cfg, &layout, p[0], p[1]).unwrap_or(u32::MAX)).collect::<Vec<u32>>()
    })
    .concat();
    let mut start = vec![0u32; nbins + 1];
    for &b in &bin_ids {
        if b != u32::MAX {
            start[b as usize + 1] += 1;
        }
    }
    for b in 0..nbins {
        start[b + 1] += start[b];
    }
    let mut fill = start.clone();
    let mut order = vec![0u32; start[nbins] as usize];
    for (i, &b) in bin_ids.iter().enumerate() {
        if b != u32::MAX {
            order[fill[b as usize] as usize] = i as u32;
            fill[b as usize] += 1;
        }
    }
    let zone_ring: Vec<(u16, u16, u16)> = (0..cfg.rings_per_zone.len())
        .flat_map(|z| {
            let l = layout[z];
            let s = cfg.sectors_per_zone[z];
            (0..cfg.rings_per_zone[z] * s).map(move |k| (z as u16, (l.first_ring + k / s) as u16, (k % s) as u16))
        })
        .collect();
    let mut results: Vec<BinFit> = crate::parallel::map_range(nbins, |b| {
        let idx = &order[start[b] as usize..start[b + 1] as usize];
        // A contiguous copy: the bin's points are scattered over the sweep,
        // and every step below walks them several times.
        let pts: Vec<[f32; 3]> = idx.iter().map(|&i| xyz[i as usize]).collect();
        fit_bin(&pts, cfg, zone_ring[b])
    });
    reject_jumps(&mut results, cfg, &layout);

    let mut mask = vec![false; xyz.len()];
    let mut height = vec![0.0f32; xyz.len()];
    let mut acc = Moments::default();
    let mut bins = Vec::with_capacity(nbins);
    for (b, fit) in results.into_iter().enumerate() {
        let idx = &order[start[b] as usize..start[b + 1] as usize];
        for (k, &i) in idx.iter().enumerate() {
            mask[i as usize] = fit.ground[k];
            height[i as usize] = fit.height[k];
            if fit.ground[k] && fit.bin.status == BinStatus::Ground {
                acc.add(&xyz[i as usize]);
            }
        }
        bins.push(fit.bin);
    }
    let global =
        acc.plane().filter(|p| p.normal[2] >= cfg.uprightness).unwrap_or(Plane::horizontal(-cfg.sensor_height));
    // Points outside the zones or in unfitted bins: the global plane decides.
    for (i, p) in xyz.iter().enumerate() {
        let b = bin_ids[i];
        let unfitted = b == u32::MAX || matches!(bins[b as usize].status, BinStatus::TooFew | BinStatus::Degenerate);
        if unfitted {
            let h = global.distance(p);
            height[i] = h;
            mask[i] = h < cfg.fallback_distance;
            if mask[i] && b != u32::MAX {
                bins[b as usize].ground += 1;
            }
        } else if matches!(bins[b as usize].status, BinStatus::NotUpright | BinStatus::TooHigh) {
            // A rejected plane (a wall, a roof) is no ground to measure
            // from: report the height above the global plane instead.
            height[i] = global.distance(p);
        }
    }
    Ok(GroundSegmentation { mask, height, model: GroundModel { bins, global, config: cfg.clone() }, reattached: 0 })
}

/// The continuity check of [`GroundConfig::max_jump`], ring by ring outwards
/// (so a rejected bin never vouches for the next one).
fn reject_jumps(fits: &mut [BinFit], cfg: &GroundConfig, layout: &[ZoneLayout]) {
    if !cfg.max_jump.is_finite() {
        return;
    }
    let first = cfg.elevation.len();
    // (zone, ring within zone) of every global ring index.
    let rings: Vec<(usize, u32)> =
        (0..cfg.rings_per_zone.len()).flat_map(|z| (0..cfg.rings_per_zone[z]).map(move |r| (z, r))).collect();
    let bin_at = |ring: usize, theta: f32| {
        let (z, r) = rings[ring];
        let sector = ((theta / layout[z].sector_width) as u32).min(cfg.sectors_per_zone[z] - 1);
        (layout[z].first_bin + r * cfg.sectors_per_zone[z] + sector) as usize
    };
    for (ring, &(z, r)) in rings.iter().enumerate().skip(first.max(1)) {
        for sector in 0..cfg.sectors_per_zone[z] {
            let b = (layout[z].first_bin + r * cfg.sectors_per_zone[z] + sector) as usize;
            if fits[b].bin.status != BinStatus::Ground {
                continue;
            }
            let theta = (sector as f32 + 0.5) * layout[z].sector_width;
            // Compare where this plane is supported: a tilted plane says
            // little about the bin's far corner.
            let [x, y, here] = fits[b].bin.mean;
            // The nearest accepted bin inwards along the same azimuth.
            let reference = (0..ring).rev().map(|inner| bin_at(inner, theta)).find_map(|k| {
                let f = &fits[k].bin;
                if f.status == BinStatus::Ground {
                    f.plane
                } else {
                    None
                }
            });
            let Some(there) = reference.and_then(|p| p.z_at(x, y)) else { continue };
            let flat_limit = cfg.flatness.last().copied().unwrap_or(0.0);
            if here - there > cfg.max_jump && fits[b].bin.flatness > flat_limit {
                let fit = &mut fits[b];
                fit.bin.status = BinStatus::TooHigh;
                fit.bin.step = None;
                fit.bin.ground = 0;
                fit.ground.iter_mut().for_each(|g| *g = false);
            }
        }
    }
}

struct BinFit {
    bin: GroundBin,
    ground: Vec<bool>,
    height: Vec<f32>,
}

/// Running first and second moments of points, for a PCA plane.
#[derive(Default, Clone)]
struct Moments {
    n: f64,
    s: [f64; 3],
    ss: [[f64; 3]; 3],
}

impl Moments {
    fn add(&mut self, p: &[f32; 3]) {
        let q = [p[0] as f64, p[1] as f64, p[2] as f64];
        self.n += 1.0;
        for a in 0..3 {
            self.s[a] += q[a];
            for b in a..3 {
                self.ss[a][b] += q[a] * q[b];
            }
        }
    }

    /// The PCA plane and its smallest eigenvalue, `None` under 3 points.
    fn fit(&self) -> Option<(Plane, f32)> {
        self.fit_spread().map(|(p, f, _)| (p, f))
    }

    /// [`Moments::fit`] plus the middle eigenvalue (the seeds' spread
    /// across their main direction).
    fn fit_spread(&self) -> Option<(Plane, f32, f32)> {
        if self.n < 3.0 {
            return None;
        }
        let m = self.s.map(|v| v / self.n);
        let mut c = Matrix3::zeros();
        for a in 0..3 {
            for b in a..3 {
                let v = self.ss[a][b] / self.n - m[a] * m[b];
                c[(a, b)] = v;
                c[(b, a)] = v;
            }
        }
        let eig = SymmetricEigen::new(c);
        let k = eig.eigenvalues.imin();
        let mut nrm: Vector3<f64> = eig.eigenvectors.column(k).into_owned();
        if nrm[2] < 0.0 {
            nrm = -nrm;
        }
        let len = nrm.norm();
        if len.is_nan() || len <= 0.0 || !nrm.iter().all(|v| v.is_finite()) {
            return None;
        }
        nrm /= len;
        let offset = -(nrm[0] * m[0] + nrm[1] * m[1] + nrm[2] * m[2]);
        let plane = Plane { normal: [nrm[0] as f32, nrm[1] as f32, nrm[2] as f32], offset: offset as f32 };
        let mut ev = [eig.eigenvalues[0], eig.eigenvalues[1], eig.eigenvalues[2]];
        ev.sort_unstable_by(f64::total_cmp);
        Some((plane, ev[0].max(0.0) as f32, ev[1].max(0.0) as f32))
    }

    fn plane(&self) -> Option<Plane> {
        self.fit().map(|f| f.0)
    }
}

/// Seeds, iterated PCA plane, checks and the curb step for one bin.
fn fit_bin(pts: &[[f32; 3]], cfg: &GroundConfig, (zone, ring, sector): (u16, u16, u16)) -> BinFit {
    let n = pts.len();
    let mut bin = GroundBin {
        zone,
        ring,
        sector,
        points: n as u32,
        ground: 0,
        status: BinStatus::Empty,
        plane: None,
        step: None,
        flatness: 0.0,
        mean: [0.0; 3],
    };
    let mut ground = vec![false; n];
    let mut height = vec![0.0f32; n];
    if n == 0 {
        return BinFit { bin, ground, height };
    }
    if n < cfg.min_points {
        bin.status = BinStatus::TooFew;
        return BinFit { bin, ground, height };
    }
    // Seed heights: the mean of the lowest `num_lpr` (a partial selection,
    // not a sort: this runs for every bin of every sweep), after dropping
    // reflections below the road in the first zone.
    let floor = if zone == 0 { cfg.noise_factor * cfg.sensor_height } else { f32::NEG_INFINITY };
    let mut zs: Vec<f32> = pts.iter().map(|p| p[2]).filter(|&z| z >= floor).collect();
    if zs.len() < 3 {
        bin.status = BinStatus::TooFew;
        return BinFit { bin, ground, height };
    }
    let lpr = mean_of_lowest(&mut zs, cfg.num_lpr);
    let seed_top = lpr as f32 + cfg.seed_margin;
    let mut m = Moments::default();
    for p in pts.iter().filter(|p| p[2] >= floor && p[2] < seed_top) {
        m.add(p);
    }
    let mut fitted = None;
    for _ in 0..cfg.iterations {
        let Some((plane, flat, spread)) = m.fit_spread() else { break };
        fitted = Some((plane, flat, spread));
        m = Moments::default();
        for (k, p) in pts.iter().enumerate() {
            height[k] = plane.distance(p);
            if height[k] < cfg.distance {
                m.add(p);
            }
        }
    }
    let Some((plane, flatness, spread)) = fitted else {
        bin.status = BinStatus::TooFew;
        return BinFit { bin, ground, height };
    };
    bin.plane = Some(plane);
    bin.flatness = flatness;
    if spread < cfg.min_spread {
        bin.status = BinStatus::Degenerate;
        return BinFit { bin, ground, height };
    }
    // The inliers' centroid: on the plane, and where it is supported.
    let mean = if m.n > 0.0 { m.s.map(|v| (v / m.n) as f32) } else { [0.0, 0.0, lpr as f32] };
    bin.mean = mean;
    let mean_z = mean[2];
    let elevation = mean_z + cfg.sensor_height;
    let r = ring as usize;
    bin.status = if plane.normal[2] < cfg.uprightness {
        BinStatus::NotUpright
    } else if r < cfg.elevation.len() && elevation > cfg.elevation[r] && flatness > cfg.flatness[r] {
        BinStatus::TooHigh
    } else {
        BinStatus::Ground
    };
    if bin.status != BinStatus::Ground {
        return BinFit { bin, ground, height };
    }
    for k in 0..n {
        ground[k] = height[k] < cfg.distance;
    }
    if cfg.max_step > 0.0 {
        if let Some(step) = curb_step(pts, &height, &ground, cfg) {
            bin.step = Some(step);
            for (k, p) in pts.iter().enumerate() {
                if !ground[k] {
                    let h = step.distance(p);
                    if h < cfg.distance {
                        ground[k] = true;
                        height[k] = h;
                    }
                }
            }
        }
    }
    bin.ground = ground.iter().filter(|&&g| g).count() as u32;
    BinFit { bin, ground, height }
}

/// Mean of the `k` smallest values (all when fewer); reorders `v`.
fn mean_of_lowest(v: &mut [f32], k: usize) -> f64 {
    let k = k.min(v.len());
    if k == 0 {
        return 0.0;
    }
    if k < v.len() {
        v.select_nth_unstable_by(k - 1, f32::total_cmp);
    }
    v[..k].iter().map(|&z| z as f64).sum::<f64>() / k as f64
}

/// A second ground layer above a curb, if the points left above the bin's
/// plane start with one.
fn curb_step(pts: &[[f32; 3]], height: &[f32], ground: &[bool], cfg: &GroundConfig) -> Option<Plane> {
    let rest: Vec<u32> = (0..pts.len() as u32).filter(|&k| !ground[k as usize]).collect();
    if rest.len() < cfg.min_points {
        return None;
    }
    let mut hs: Vec<f32> = rest.iter().map(|&k| height[k as usize]).collect();
    let lpr = mean_of_lowest(&mut hs, cfg.num_lpr) as f32;
    // The layer must start just above the road: a curb, not a car's sill.
    if lpr > cfg.max_step {
        return None;
    }
    let mut m = Moments::default();
    let top = lpr + cfg.seed_margin;
    for &k in rest.iter().filter(|&&k| height[k as usize] < top) {
        m.add(&pts[k as usize]);
    }
    let (mut plane, mut flat) = m.fit()?;
    // One refinement round on the layer's own inliers.
    let mut m2 = Moments::default();
    for &k in &rest {
        let p = &pts[k as usize];
        if plane.distance(p).abs() < cfg.distance {
            m2.add(p);
        }
    }
    if let Some(f) = m2.fit() {
        (plane, flat) = f;
    }
    // A horizontal strip of a vertical side is thin but not upright; an L of
    // a car's sill can be upright, so the layer must also be flat and hold a
    // good share of what is left (a sidewalk does, a sill strip does not).
    let flat_limit = cfg.flatness.iter().copied().fold(0.0f32, f32::max).max(0.002);
    let share = m2.n / rest.len() as f64;
    (plane.normal[2] >= cfg.uprightness.max(0.9) && flat <= flat_limit && m2.n >= cfg.min_points as f64 && share >= 0.3)
        .then_some(plane)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_azimuth_matches_atan2() {
        for k in 0..10_000 {
            let a = k as f32 * 0.000_628_3;
            let (x, y) = (a.cos() * 7.0, a.sin() * 7.0);
            let want = y.atan2(x).rem_euclid(std::f32::consts::TAU);
            let d = (azimuth(x, y) - want).abs();
            assert!(d < 2e-5 || (std::f32::consts::TAU - d) < 2e-5, "{a}: {} vs {want}", azimuth(x, y));
        }
        assert_eq!(azimuth(0.0, 0.0), 0.0);
    }

    #[test]
    fn bins_cover_the_zones() {
        let cfg = GroundConfig::default();
        let layout = zone_layout(&cfg);
        assert_eq!(cfg.num_bins(), 2 * 16 + 4 * 32 + 4 * 54 + 4 * 32);
        assert_eq!(bin_of(&cfg, &layout, 1.0, 0.0), None);
        assert_eq!(bin_of(&cfg, &layout, 3.0, 0.0), Some(0));
        assert_eq!(bin_of(&cfg, &layout, 0.0, -79.9), Some(cfg.num_bins() as u32 - 32 + 24));
        assert_eq!(bin_of(&cfg, &layout, 80.0, 0.0), None);
    }

    #[test]
    fn flat_plane_is_all_ground_and_a_wall_is_not() {
        let mut pts = Vec::new();
        for i in 0..200 {
            for j in 0..200 {
                pts.push([-30.0 + 0.3 * i as f32, -30.0 + 0.3 * j as f32, -1.73]);
            }
        }
        let n_ground = pts.len();
        for i in 0..50 {
            for j in 0..20 {
                pts.push([10.0, -5.0 + 0.2 * i as f32, -1.6 + 0.1 * j as f32]);
            }
        }
        let g = remove_ground(&pts, &GroundConfig::default()).unwrap();
        let inner = (0..n_ground).filter(|&i| (pts[i][0].powi(2) + pts[i][1].powi(2)).sqrt() > 3.0);
        assert!(inner.clone().all(|i| g.mask[i]));
        let wall_ground = (n_ground..pts.len()).filter(|&i| g.mask[i]).count();
        assert!(wall_ground <= 20, "{wall_ground} wall points called ground");
    }

    #[test]
    fn seeds_on_a_line_fix_no_plane() {
        // One horizontal row of returns (the bottom edge of a truck's rear)
        // 1 m above the ground, alone in its bin: degenerate, and the
        // fallback (nominal) plane calls it not ground.
        let pts: Vec<[f32; 3]> = (0..40).map(|k| [30.0, -1.0 + 0.05 * k as f32, -0.73]).collect();
        let g = remove_ground(&pts, &GroundConfig::default()).unwrap();
        let b = g.model.bin_index(30.0, 0.0).unwrap();
        assert_eq!(g.model.bins[b].status, BinStatus::Degenerate);
        assert!(g.mask.iter().all(|&m| !m));
    }

    #[test]
    fn rejects_bad_config_and_points() {
        let cfg = GroundConfig { zone_edges: vec![1.0, 0.5], ..GroundConfig::default() };
        assert!(remove_ground(&[], &cfg).is_err());
        assert!(remove_ground(&[[0.0, f32::NAN, 0.0]], &GroundConfig::default()).is_err());
        assert!(remove_ground(&[], &GroundConfig::default()).unwrap().mask.is_empty());
    }
}
