//! Re-attachment: giving back to the objects the points of their bases that
//! the ground model took.
//!
//! Near an object, a bin's plane is pulled up by the object's own underside
//! and bumpers (0.15-0.35 m on KITTI), so the lowest points of its base,
//! within `distance` of that raised plane, are called ground; and an object
//! that loses a point can no longer be segmented whole. Two rules find such
//! points among the ground, and a candidate goes back when a point that is
//! not ground lies within reach of it:
//!
//! - *above the plane*: a ground point more than `height` above the plane
//!   that judged it (within `radius`);
//! - *above the floor*: a ground point more than `floor_height` above the
//!   local floor, the lowest ground point of the 3 x 3 cells of
//!   [`FLOOR_CELL`] around it (within `floor_radius`). This one catches the
//!   bases lying *on* a raised plane: the plane says 0, but the road beside
//!   the object, a metre away, lies 0.2-0.4 m lower. It acts inside the
//!   zone model only (xy range up to the last zone edge), where bin planes
//!   are: a stray ground return kilometres out neither widens its grid
//!   nor has a floor.
//!
//! One pass: only the points that were non-ground before the call vouch,
//! so nothing chains along the road. The road itself lies on or under its
//! plane, near its own floor, and far from most non-ground points, so
//! little of it comes back (the figures are in `benches/README.md`).

use crate::error::{Error, Result};
use crate::grid::Columns;
use crate::scan::ground::{bin_of, zone_layout, GroundConfig, GroundSegmentation};

/// Side (m) of the cells of the local floor: 3 x 3 of them span 1-1.5 m
/// around a point, wide enough to reach the road beside a car's base at
/// 40 m (rings 0.3 m apart there), narrow enough that a 5 % slope moves the
/// floor by less than 0.08 m.
pub const FLOOR_CELL: f32 = 0.5;

/// The two re-attachment rules (see the module's text); a radius of 0
/// turns its rule off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reattach {
    /// Above the plane: height (m) over the plane that judged the point.
    pub height: f32,
    /// Above the plane: reach (m, 3-D) to a non-ground point.
    pub radius: f32,
    /// Above the floor: height (m) over the local floor.
    pub floor_height: f32,
    /// Above the floor: reach (m, 3-D) to a non-ground point.
    pub floor_radius: f32,
}

impl Reattach {
    /// The rules of a ground configuration (`reattach_height`,
    /// `reattach_radius`, `reattach_floor_height`, `reattach_floor_radius`).
    pub fn from_config(cfg: &GroundConfig) -> Reattach {
        Reattach {
            height: cfg.reattach_height,
            radius: cfg.reattach_radius,
            floor_height: cfg.reattach_floor_height,
            floor_radius: cfg.reattach_floor_radius,
        }
    }

    fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("reattach_height", self.height),
            ("reattach_radius", self.radius),
            ("reattach_floor_height", self.floor_height),
            ("reattach_floor_radius", self.floor_radius),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::invalid(name, format!("expected a finite value >= 0, got {v}")));
            }
        }
        Ok(())
    }
}

/// Gives object bases back by the rule *above the plane* alone: every
/// ground point of `g` more than `height` (m) above the plane that judged
/// it (`g.height`) and within `radius` (m, 3-D) of a point that is not
/// ground becomes non-ground. See [`reattach_ground_with`] for both rules,
/// the return value and the errors.
pub fn reattach_ground(xyz: &[[f32; 3]], g: &mut GroundSegmentation, height: f32, radius: f32) -> Result<usize> {
    reattach_ground_with(xyz, g, &Reattach { height, radius, floor_height: 0.0, floor_radius: 0.0 })
}

/// Gives object bases back by both rules of `rule` (see the module's
/// text). Returns how many points changed (also added to `g.reattached`;
/// each bin's `ground` count drops by its own); with both radii 0 nothing
/// changes. Fails when `xyz` is not the cloud of `g` (another length) or a
/// value of `rule` is not finite and >= 0.
///
/// Cost: the non-ground points near the candidates go into a 2-D grid of
/// columns at least the larger radius wide, over the candidates' box only
/// (so neighbours are at most one column away), and each candidate tests
/// the points of its 3 x 3 columns up to the first within reach; the floor
/// is one more pass over the ground points.
pub fn reattach_ground_with(xyz: &[[f32; 3]], g: &mut GroundSegmentation, rule: &Reattach) -> Result<usize> {
    if xyz.len() != g.mask.len() {
        return Err(Error::invalid(
            "points",
            format!("expected the {} points the ground was fitted to, got {}", g.mask.len(), xyz.len()),
        ));
    }
    rule.validate()?;
    let back = candidates_back(xyz, g, rule);
    let cfg = g.model.config();
    let layout = zone_layout(cfg);
    let bins: Vec<Option<u32>> =
        back.iter().map(|&i| bin_of(cfg, &layout, xyz[i as usize][0], xyz[i as usize][1])).collect();
    for (&i, b) in back.iter().zip(bins) {
        g.mask[i as usize] = false;
        if let Some(b) = b {
            let bin = &mut g.model.bins[b as usize];
            bin.ground = bin.ground.saturating_sub(1);
        }
    }
    g.reattached += back.len();
    Ok(back.len())
}

/// Points per chunk of the parallel per-point passes.
const CHUNK: usize = 8192;

/// The ground points `rule` gives back, ascending.
fn candidates_back(xyz: &[[f32; 3]], g: &GroundSegmentation, rule: &Reattach) -> Vec<u32> {
    let reach = g.model.config().zone_edges.last().copied().unwrap_or(0.0);
    let zoned = |i: usize| g.mask[i] && xyz[i][0] * xyz[i][0] + xyz[i][1] * xyz[i][1] <= reach * reach;
    let floor = (rule.floor_radius > 0.0 && reach > 0.0).then(|| local_floor(xyz, reach, zoned));
    // Each candidate with its own reach: the larger of the rules it meets.
    let cand: Vec<(u32, f32)> = crate::parallel::map_range(xyz.len().div_ceil(CHUNK), |c| {
        let (lo, hi) = (c * CHUNK, ((c + 1) * CHUNK).min(xyz.len()));
        (lo..hi)
            .filter(|&k| g.mask[k])
            .filter_map(|k| {
                let plane = rule.radius > 0.0 && g.height[k] > rule.height;
                let raised = floor.as_ref().is_some_and(|f| zoned(k) && xyz[k][2] - f.at(&xyz[k]) > rule.floor_height);
                let reach = match (plane, raised) {
                    (true, true) => rule.radius.max(rule.floor_radius),
                    (true, false) => rule.radius,
                    (false, true) => rule.floor_radius,
                    (false, false) => return None,
                };
                Some((k as u32, reach))
            })
            .collect::<Vec<_>>()
    })
    .concat();
    if cand.is_empty() {
        return Vec::new();
    }
    let r = rule.radius.max(rule.floor_radius) as f64;
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for &(i, _) in &cand {
        for a in 0..3 {
            lo[a] = lo[a].min(xyz[i as usize][a] as f64 - r);
            hi[a] = hi[a].max(xyz[i as usize][a] as f64 + r);
        }
    }
    let inside = |p: &[f32; 3]| (0..3).all(|a| p[a] as f64 >= lo[a] && p[a] as f64 <= hi[a]);
    let near: Vec<u32> = (0..xyz.len() as u32).filter(|&i| !g.mask[i as usize] && inside(&xyz[i as usize])).collect();
    if near.is_empty() {
        return Vec::new();
    }
    let columns = Columns::new([lo[0], lo[1]], [hi[0], hi[1]], r);
    let near: Vec<[f32; 3]> = near.iter().map(|&i| xyz[i as usize]).collect();
    let (start, pts) = columns.sort(&near, |p| *p);
    let chunks: Vec<&[(u32, f32)]> = cand.chunks(CHUNK).collect();
    crate::parallel::map(&chunks, |chunk| {
        chunk
            .iter()
            .filter(|&&(i, reach)| {
                let p = &xyz[i as usize];
                let r2 = reach * reach;
                columns.neighbourhood(p).any(|(a, b)| {
                    pts[start[a] as usize..start[b + 1] as usize].iter().any(|q| {
                        let d = [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
                        d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= r2
                    })
                })
            })
            .map(|&(i, _)| i)
            .collect::<Vec<u32>>()
    })
    .concat()
}

/// The lowest ground point over the 3 x 3 [`FLOOR_CELL`] cells around each
/// cell (a min filter of the per-cell lowest points, done once).
struct Floor {
    columns: Columns,
    low: Vec<f32>,
}

impl Floor {
    /// The local floor under `p`: the lowest ground point of its 3 x 3
    /// cells.
    fn at(&self, p: &[f32; 3]) -> f32 {
        self.low[self.columns.index(p)]
    }
}

/// The floor of the points `ground(i)` says are ground, all within `reach`
/// (m, xy) of the sensor.
fn local_floor(xyz: &[[f32; 3]], reach: f32, ground: impl Fn(usize) -> bool) -> Floor {
    let r = reach as f64;
    let columns = Columns::new([-r, -r], [r, r], FLOOR_CELL as f64);
    let (nx, ny) = (columns.nx, columns.ny);
    let mut cell = vec![f32::INFINITY; nx * ny];
    for (_, p) in xyz.iter().enumerate().filter(|&(i, _)| ground(i)) {
        let c = columns.index(p);
        cell[c] = cell[c].min(p[2]);
    }
    // Separable 3 x 3 min filter: along x (whole rows at once), then along
    // y within each row.
    let mut rows = cell.clone();
    for x in 0..nx {
        let out = &mut rows[x * ny..(x + 1) * ny];
        for k in [x.wrapping_sub(1), x + 1] {
            if k < nx {
                let other = &cell[k * ny..(k + 1) * ny];
                out.iter_mut().zip(other).for_each(|(o, &v)| *o = o.min(v));
            }
        }
    }
    let mut low = rows.clone();
    for (out, row) in low.chunks_exact_mut(ny).zip(rows.chunks_exact(ny)) {
        for y in 0..ny {
            if y > 0 {
                out[y] = out[y].min(row[y - 1]);
            }
            if y + 1 < ny {
                out[y] = out[y].min(row[y + 1]);
            }
        }
    }
    Floor { columns, low }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scan::ground::fit_ground;

    /// A flat road at z = -1.73 with one raised patch of "ground" standing
    /// 0.3 m higher beside a block (the base of an object on a raised plane).
    fn scene() -> (Vec<[f32; 3]>, std::ops::Range<usize>) {
        let mut xyz = Vec::new();
        for i in 0..60 {
            for j in 0..60 {
                xyz.push([5.0 + i as f32 * 0.1, -3.0 + j as f32 * 0.1, -1.73]);
            }
        }
        let base = xyz.len()..xyz.len() + 10;
        for k in 0..10 {
            xyz.push([8.0 + k as f32 * 0.05, 0.0, -1.43]);
        }
        for k in 0..40 {
            xyz.push([8.0 + (k % 10) as f32 * 0.05, 0.0, -1.2 + (k / 10) as f32 * 0.2]);
        }
        (xyz, base)
    }

    #[test]
    fn floor_is_the_lowest_of_three_by_three_cells() {
        // Cells counted from -reach: 0.0 and 0.6 are neighbours, 1.6 is not.
        let xyz = [[0.0, 0.0, 1.0], [0.6, 0.0, 0.5], [1.6, 0.0, -1.0], [0.0, 0.6, 2.0]];
        let f = local_floor(&xyz, 10.0, |_| true);
        assert_eq!(f.at(&xyz[0]), 0.5);
        assert_eq!(f.at(&xyz[2]), -1.0);
        assert_eq!(f.at(&xyz[3]), 0.5);
        assert_eq!(local_floor(&xyz, 10.0, |_| false).at(&xyz[0]), f32::INFINITY);
    }

    #[test]
    fn the_floor_rule_takes_a_base_on_a_raised_plane_and_no_road() {
        let (xyz, base) = scene();
        let mut g = fit_ground(&xyz, &GroundConfig::default()).unwrap();
        // As if a raised plane had judged the base: ground, at height 0.
        for i in base.clone() {
            g.mask[i] = true;
            g.height[i] = 0.0;
        }
        let plane_only = Reattach { height: 0.1, radius: 0.7, floor_height: 0.2, floor_radius: 0.0 };
        assert_eq!(candidates_back(&xyz, &g, &plane_only), Vec::<u32>::new());
        let both = Reattach { floor_radius: 0.35, ..plane_only };
        let back = candidates_back(&xyz, &g, &both);
        assert_eq!(back, base.clone().map(|i| i as u32).collect::<Vec<_>>());
        let mut g2 = g.clone();
        assert_eq!(reattach_ground_with(&xyz, &mut g2, &both).unwrap(), base.len());
        assert!(base.clone().all(|i| !g2.mask[i]));
        assert!(reattach_ground_with(&xyz, &mut g2, &Reattach { floor_height: f32::NAN, ..both }).is_err());
    }
}
