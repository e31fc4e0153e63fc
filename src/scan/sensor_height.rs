//! The sensor's height above the ground, estimated from the sweep itself,
//! and the cheap test of whether a cloud holds ground at all.
//!
//! The ground model needs the mount height (its seeds, its elevation checks
//! and its fallback plane are measured from it), and a height that is wrong
//! by a metre leaves half the ground standing. Rather than assume KITTI's
//! 1.73 m, [`estimate_sensor_height`] finds the lowest dense plane under the
//! sensor:
//!
//! 1. *Cells*: the xy plane from 1 m to 40 m is cut into
//!    rings of geometric widths and 36 sectors. Near the sensor the
//!    cells are small, so counting cells weighs the ground under the sensor
//!    more than far ground, where slopes and sidewalks lie.
//! 2. *Representatives*: per cell with at least three points, the point at
//!    the cell's 10th height percentile: the ground where any is visible,
//!    under cars, beside walls, past a stray reflection below the road.
//! 3. *Plane*: a seeded RANSAC over the representatives (planes within 15
//!    degrees of horizontal, below the sensor), each inlier weighted by
//!    1 / range; a curb's sidewalk or a car's roof holds fewer, farther
//!    cells than the road under the sensor.
//! 4. *Refinement*: PCA of every point within 0.1 m of that plane, twice:
//!    the plane of the ground points themselves, free of the percentile's
//!    downward bias. The height is minus the plane's z under the sensor.
//!
//! [`SensorHeightEstimate::reliable`] says whether the plane is trustworthy
//! (enough inlier cells, spread around the sensor, thin), and
//! [`SensorHeightEstimate::has_ground`] whether the cloud holds ground at
//! all: a whole sweep, where a large share of the points lies in that band
//! and the band surrounds the sensor, as against a cloud of objects (the
//! paper's foreground clouds), whose lowest points (wheels, feet) make a
//! plane too but hold few points and cover few cells.
//!
//! Coordinates are metres in the sensor frame (origin at the optical
//! centre, z up); re-centre map-frame clouds first.

use nalgebra::{Matrix3, SymmetricEigen};

use crate::rng::Rng;
use crate::scan::ground::{azimuth, Plane};

/// Points closer than this (m, xy) are not used (the vehicle, the mount).
pub const MIN_RANGE: f32 = 1.0;
/// Points farther than this (m, xy) are not used.
pub const MAX_RANGE: f32 = 40.0;
/// Rings of the cell grid between 1 m and 40 m.
pub const RINGS: usize = 14;
/// Sectors of the cell grid.
pub const SECTORS: usize = 36;
/// Half-width (m) of the ground band around the plane: points within it
/// are ground points for the refinement and the shares.
pub const BAND: f32 = 0.1;
/// Heights (m) an estimate may take: a plane higher than `MIN_HEIGHT`
/// below the sensor and no lower than `MAX_HEIGHT`.
pub const MIN_HEIGHT: f32 = 0.1;
/// See `MIN_HEIGHT`.
pub const MAX_HEIGHT: f32 = 6.0;

/// What [`estimate_sensor_height`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorHeightEstimate {
    /// Height of the sensor above the ground plane under it (m); `None`
    /// when no plane was found (too few points below the sensor).
    pub height: Option<f32>,
    /// The fitted ground plane (sensor frame), when found.
    pub plane: Option<Plane>,
    /// Cells of the grid holding a representative.
    pub cells: usize,
    /// Of which within 0.1 m of the plane.
    pub inlier_cells: usize,
    /// Share of the sectors holding at least one inlier cell, in [0, 1]:
    /// how far the ground surrounds the sensor.
    pub coverage: f32,
    /// Share of the representatives' weight (1 / range) on the plane, in
    /// [0, 1]: how dominant it is among the lowest surfaces.
    pub support: f32,
    /// Root-mean-square distance (m) of the band's points to the plane.
    pub residual: f32,
    /// Points within 0.1 m of the plane (from 1 m to
    /// 40 m).
    pub ground_points: usize,
    /// Finite points from 1 m to 40 m (xy), any height.
    pub range_points: usize,
    /// Finite points looked at (all ranges).
    pub points: usize,
}

impl SensorHeightEstimate {
    /// `ground_points / range_points`: the share of the cloud (from
    /// 1 m to 40 m) in the ground band.
    pub fn ground_share(&self) -> f32 {
        self.ground_points as f32 / self.range_points.max(1) as f32
    }

    /// A confidence in [0, 1]: the plane's support times its coverage
    /// (0 when no plane was found). Above about 0.3 the estimate is within
    /// a few centimetres on every simulated sensor and mount tested.
    pub fn confidence(&self) -> f32 {
        if self.height.is_none() {
            0.0
        } else {
            (self.support * self.coverage).clamp(0.0, 1.0)
        }
    }

    /// Whether the estimate can be trusted: a plane on at least 12 inlier
    /// cells, in at least a quarter of the sectors, a confidence of at
    /// least 0.2 and a residual under 5 cm.
    pub fn reliable(&self) -> bool {
        self.height.is_some()
            && self.inlier_cells >= 12
            && self.coverage >= 0.25
            && self.confidence() >= 0.2
            && self.residual <= 0.05
    }

    /// Why the estimate is not reliable, in words (`None` when it is).
    pub fn doubt(&self) -> Option<String> {
        if self.height.is_none() {
            return Some(format!("no ground plane below the sensor ({} cells with points)", self.cells));
        }
        let mut why = Vec::new();
        if self.inlier_cells < 12 {
            why.push(format!("only {} cells on the plane", self.inlier_cells));
        }
        if self.coverage < 0.25 {
            why.push(format!("the plane covers {:.0} % of the directions", 100.0 * self.coverage));
        }
        if self.confidence() < 0.2 {
            why.push(format!("confidence {:.2}", self.confidence()));
        }
        if self.residual > 0.05 {
            why.push(format!("residual {:.3} m", self.residual));
        }
        (!why.is_empty()).then(|| why.join(", "))
    }

    /// Whether the cloud holds ground, cheaply: a plane was found, at least
    /// 20 % of the points from 1 m to 40 m lie in its
    /// band, and the band holds at least 48 cells of the grid, in at least a
    /// third of the directions around the sensor. Whole sweeps pass: the
    /// real KITTI, SemanticKITTI and RELLIS-3D sweeps have 26-71 % of their
    /// points and 98-232 cells in the band, every simulated sensor and
    /// mount at least 28 % and 100 cells. Clouds of objects do not: a band
    /// across their vertical sides holds 10-15 % of the points and at most
    /// 28 cells (simulated scenes reduced to their objects), the paper's
    /// KITTI foreground clouds at most 13 % and 12 cells.
    pub fn has_ground(&self) -> bool {
        self.height.is_some() && self.ground_share() >= 0.2 && self.coverage >= 1.0 / 3.0 && self.inlier_cells >= 48
    }
}

/// The grid's ring edges, squared (xy range in m², ascending).
fn ring_edges2() -> [f32; RINGS + 1] {
    let ratio = (MAX_RANGE / MIN_RANGE).powf(1.0 / RINGS as f32);
    let mut e = [0f32; RINGS + 1];
    for (k, v) in e.iter_mut().enumerate() {
        let r = if k == RINGS { MAX_RANGE } else { MIN_RANGE * ratio.powi(k as i32) };
        *v = r * r;
    }
    e
}

/// Whether the squared xy range `r2` lies in the grid (`edges2`:
/// [`ring_edges2`]).
fn in_grid(r2: f32, edges2: &[f32; RINGS + 1]) -> bool {
    r2 >= edges2[0] && r2 < edges2[RINGS]
}

/// The cell of the grid holding `(x, y)`, whose squared range `r2` is
/// [`in_grid`]. Squared ranges and a polynomial azimuth: this runs for
/// every point below the sensor.
fn cell_of(x: f32, y: f32, r2: f32, edges2: &[f32; RINGS + 1]) -> usize {
    let ring = edges2[1..RINGS].iter().take_while(|&&e| e <= r2).count();
    let sector = ((azimuth(x, y) / std::f32::consts::TAU) * SECTORS as f32) as usize;
    ring * SECTORS + sector.min(SECTORS - 1)
}

/// The plane through three points with its normal up, `None` when they are
/// (nearly) collinear.
fn plane_through(a: &[f32; 3], b: &[f32; 3], c: &[f32; 3]) -> Option<Plane> {
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let mut n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if len.is_nan() || len <= 1e-6 {
        return None;
    }
    if n[2] < 0.0 {
        n = n.map(|v| -v);
    }
    let n = n.map(|v| v / len);
    Some(Plane { normal: n, offset: -(n[0] * a[0] + n[1] * a[1] + n[2] * a[2]) })
}

/// PCA plane of `pts` (normal up), `None` under 3 points.
fn pca_plane(pts: &[[f32; 3]]) -> Option<Plane> {
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let mut m = [0f64; 3];
    for p in pts {
        for a in 0..3 {
            m[a] += p[a] as f64 / n;
        }
    }
    let mut acc = [0f64; 6];
    for p in pts {
        let d = [p[0] as f64 - m[0], p[1] as f64 - m[1], p[2] as f64 - m[2]];
        acc[0] += d[0] * d[0];
        acc[1] += d[0] * d[1];
        acc[2] += d[0] * d[2];
        acc[3] += d[1] * d[1];
        acc[4] += d[1] * d[2];
        acc[5] += d[2] * d[2];
    }
    let [xx, xy, xz, yy, yz, zz] = acc.map(|v| v / n);
    let c = Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz);
    let eig = SymmetricEigen::new(c);
    let k = eig.eigenvalues.imin();
    let mut v = eig.eigenvectors.column(k).into_owned();
    if v[2] < 0.0 {
        v = -v;
    }
    let len = v.norm();
    if len.is_nan() || len <= 0.0 || !v.iter().all(|x| x.is_finite()) {
        return None;
    }
    v /= len;
    let offset = -(v[0] * m[0] + v[1] * m[1] + v[2] * m[2]);
    Some(Plane { normal: [v[0] as f32, v[1] as f32, v[2] as f32], offset: offset as f32 })
}

/// Smallest z component of a candidate plane's normal (15 degrees of tilt).
const UPRIGHT: f32 = 0.966;
/// RANSAC rounds (seeded: the estimate is a function of the cloud).
const ROUNDS: usize = 300;

fn acceptable(p: &Plane) -> Option<f32> {
    let h = -p.z_at(0.0, 0.0)?;
    (p.normal[2] >= UPRIGHT && (MIN_HEIGHT..=MAX_HEIGHT).contains(&h)).then_some(h)
}

/// Estimates the sensor's height above the ground from `xyz` (sensor
/// frame); non-finite points are ignored. See the module docs for the
/// method and [`SensorHeightEstimate`] for what it reports.
pub fn estimate_sensor_height(xyz: &[[f32; 3]]) -> SensorHeightEstimate {
    // Candidates: below the sensor (the ground cannot be above it), in
    // range, bucketed by cell: a counting sort whose cells and counts are
    // found in parallel chunks, then one serial pass places the points.
    use crate::parallel::CHUNK_POINTS as ROWS;
    const CELLS: usize = RINGS * SECTORS;
    let edges2 = ring_edges2();
    let mut cell_ids = vec![u16::MAX; xyz.len()];
    // Per chunk: the cells' counts, then the chunk's finite and in-range points.
    let mut counts = vec![0u32; xyz.len().div_ceil(ROWS) * (CELLS + 2)];
    crate::parallel::for_each_chunk_pair_mut(&mut cell_ids, ROWS, &mut counts, CELLS + 2, |c, ids, count| {
        for (p, id) in xyz[c * ROWS..].iter().zip(ids.iter_mut()) {
            if !p.iter().all(|v| v.is_finite()) {
                continue;
            }
            count[CELLS] += 1;
            let r2 = p[0] * p[0] + p[1] * p[1];
            if !in_grid(r2, &edges2) {
                continue;
            }
            count[CELLS + 1] += 1;
            // Only candidates need their cell (the azimuth is the cost).
            if p[2] < -MIN_HEIGHT + BAND && p[2] > -MAX_HEIGHT - 1.0 {
                let cell = cell_of(p[0], p[1], r2, &edges2);
                *id = cell as u16;
                count[cell] += 1;
            }
        }
    });
    let mut start = vec![0u32; CELLS + 1];
    let (mut points, mut range_points) = (0usize, 0usize);
    for count in counts.chunks_exact(CELLS + 2) {
        for c in 0..CELLS {
            start[c + 1] += count[c];
        }
        points += count[CELLS] as usize;
        range_points += count[CELLS + 1] as usize;
    }
    let mut out = SensorHeightEstimate {
        height: None,
        plane: None,
        cells: 0,
        inlier_cells: 0,
        coverage: 0.0,
        support: 0.0,
        residual: 0.0,
        ground_points: 0,
        range_points: 0,
        points,
    };
    for c in 0..CELLS {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut near = vec![[0f32; 3]; start[CELLS] as usize];
    for (p, &c) in xyz.iter().zip(&cell_ids) {
        if c != u16::MAX {
            near[fill[c as usize] as usize] = *p;
            fill[c as usize] += 1;
        }
    }
    drop(cell_ids);
    out.range_points = range_points;
    // Per cell (in cell order, so the RANSAC draws are reproducible): the
    // point at its 10th height percentile, its weight 1 / range. The
    // selection reorders the cell's points, which nothing below minds.
    let mut reps: Vec<([f32; 3], f32, usize)> = Vec::new();
    for c in 0..RINGS * SECTORS {
        let cell = &mut near[start[c] as usize..start[c + 1] as usize];
        if cell.len() < 3 {
            continue;
        }
        let k = (cell.len() - 1) / 10;
        cell.select_nth_unstable_by(k, |a, b| a[2].total_cmp(&b[2]));
        let p = cell[k];
        reps.push((p, 1.0 / (p[0] * p[0] + p[1] * p[1]).sqrt().max(MIN_RANGE), c % SECTORS));
    }
    out.cells = reps.len();
    if reps.len() < 3 {
        return out;
    }
    let total_w: f32 = reps.iter().map(|r| r.1).sum();
    let score = |p: &Plane| reps.iter().filter(|r| p.distance(&r.0).abs() < BAND).map(|r| r.1).sum::<f32>();
    let mut rng = Rng::new(0x5e_b5_0e);
    let mut best: Option<(Plane, f32)> = None;
    let n = reps.len() as u32;
    for _ in 0..ROUNDS {
        let (i, j, k) = (rng.below(n) as usize, rng.below(n) as usize, rng.below(n) as usize);
        if i == j || j == k || i == k {
            continue;
        }
        let Some(p) = plane_through(&reps[i].0, &reps[j].0, &reps[k].0) else { continue };
        if acceptable(&p).is_none() {
            continue;
        }
        let s = score(&p);
        if best.is_none_or(|b| s > b.1) {
            best = Some((p, s));
        }
    }
    // A flat ground seen by few cells (a sparse sensor, a narrow view) can
    // miss every RANSAC draw of three inliers; the horizontal plane through
    // the lowest dense representative height is always a candidate.
    let mut zs: Vec<f32> = reps.iter().map(|r| r.0[2]).collect();
    zs.sort_unstable_by(f32::total_cmp);
    for &z in zs.iter().take(zs.len().min(64)) {
        let p = Plane::horizontal(z);
        if acceptable(&p).is_some() {
            let s = score(&p);
            if best.is_none_or(|b| s > b.1) {
                best = Some((p, s));
            }
        }
    }
    let Some((mut plane, _)) = best else { return out };
    // Refine on the ground points themselves (twice: the band moves with
    // the plane). `near` holds every point in range below the sensor.
    for _ in 0..2 {
        let band: Vec<[f32; 3]> = near.iter().filter(|p| plane.distance(p).abs() < BAND).copied().collect();
        match pca_plane(&band) {
            Some(p) if acceptable(&p).is_some() => plane = p,
            _ => break,
        }
    }
    let Some(height) = acceptable(&plane) else { return out };
    let (mut sum2, mut count) = (0f64, 0usize);
    for p in &near {
        let d = plane.distance(p);
        if d.abs() < BAND {
            sum2 += (d as f64) * (d as f64);
            count += 1;
        }
    }
    let inliers: Vec<&([f32; 3], f32, usize)> = reps.iter().filter(|r| plane.distance(&r.0).abs() < BAND).collect();
    let mut sectors = [false; SECTORS];
    for r in &inliers {
        sectors[r.2] = true;
    }
    out.height = Some(height);
    out.plane = Some(plane);
    out.inlier_cells = inliers.len();
    out.coverage = sectors.iter().filter(|&&s| s).count() as f32 / SECTORS as f32;
    out.support = inliers.iter().map(|r| r.1).sum::<f32>() / total_w;
    out.residual = if count > 0 { (sum2 / count as f64).sqrt() as f32 } else { 0.0 };
    out.ground_points = count;
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat disc of ground `h` below the sensor, a ring of points every
    /// `step` metres, with two boxes (cars) on it.
    fn street(h: f32, step: f32) -> Vec<[f32; 3]> {
        let mut pts = Vec::new();
        let mut r = 2.0;
        while r < 45.0 {
            for k in 0..720 {
                let a = k as f32 * std::f32::consts::TAU / 720.0;
                pts.push([r * a.cos(), r * a.sin(), -h + 0.01 * ((k % 5) as f32 - 2.0)]);
            }
            r += step;
        }
        for (cx, cy) in [(8.0f32, 3.0f32), (-12.0, -4.0)] {
            for i in 0..40 {
                for j in 0..15 {
                    pts.push([cx + 0.1 * i as f32, cy, -h + 0.3 + 0.08 * j as f32]);
                }
            }
        }
        pts
    }

    #[test]
    fn flat_ground_at_any_height() {
        for h in [0.5f32, 1.0, 1.73, 2.5] {
            let e = estimate_sensor_height(&street(h, 1.5));
            let got = e.height.unwrap();
            assert!((got - h).abs() < 0.02, "{h}: {got}");
            assert!(e.reliable(), "{h}: {e:?}");
            assert!(e.has_ground(), "{h}: {e:?}");
            assert!(e.coverage > 0.99 && e.residual < 0.02, "{e:?}");
        }
    }

    #[test]
    fn objects_alone_hold_no_ground() {
        // Two cars and a person with nothing around them: a plane through
        // their lowest points exists, but holds little and covers little.
        let mut pts = Vec::new();
        for (cx, cy) in [(8.0f32, 3.0f32), (-12.0, -4.0), (5.0, -6.0)] {
            for i in 0..40 {
                for j in 0..20 {
                    pts.push([cx + 0.1 * i as f32, cy + 0.02 * j as f32, -1.73 + 0.05 * j as f32]);
                }
            }
        }
        let e = estimate_sensor_height(&pts);
        assert!(!e.has_ground(), "{e:?}");
        assert!(!e.reliable(), "{e:?}");
        assert!(e.doubt().is_some());
    }

    #[test]
    fn empty_and_degenerate_clouds() {
        let e = estimate_sensor_height(&[]);
        assert_eq!(e.height, None);
        assert!(!e.has_ground() && !e.reliable() && e.confidence() == 0.0);
        let above: Vec<[f32; 3]> = (0..100).map(|k| [k as f32 * 0.3, 1.0, 2.0]).collect();
        assert_eq!(estimate_sensor_height(&above).height, None);
        let nan = [[f32::NAN, 0.0, 0.0], [1.0, f32::INFINITY, 0.0]];
        assert_eq!(estimate_sensor_height(&nan).points, 0);
    }
}
