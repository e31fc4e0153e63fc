//! Per-segment geometry users ask for: centroid, range, axis-aligned and
//! oriented 3D boxes, and the 2D footprint polygon.
//!
//! Oriented boxes are fitted in the xy plane and extruded over the segment's
//! z extent (vehicles stand upright). Two fitters:
//!
//! - [`BoxMethod::LShape`] (default): Zhang et al., "Efficient L-Shape
//!   Fitting for Vehicle Detection Using Laser Scanners" (IV 2017). A LiDAR
//!   sees one or two sides of a car, so the rectangle whose edges the points
//!   hug is the right one, not the smallest one around them. For each
//!   heading in [0, 90°) (1° steps), points are projected on the two axes and
//!   the *closeness criterion* sums `1 / max(d, d0)` over the points, `d`
//!   being each point's distance to the nearer of the two rectangle edges
//!   they crowd along each axis; the best heading wins. Segments larger than
//!   [`LSHAPE_MAX_POINTS`] are subsampled with a fixed stride for the search
//!   only (the extent always uses every point).
//! - [`BoxMethod::MinArea`]: the minimum-area rectangle around the convex
//!   hull (rotating calipers): exact, and better for non-vehicles seen from
//!   all around.
//!
//! Everything is `f64` and NaN-free on degenerate input: no point (all zero),
//! one point or duplicates (a zero-size box at the point), collinear points
//! (a zero-width box along the line).

/// Which oriented-box fitter to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BoxMethod {
    /// L-shape fitting by the closeness criterion (Zhang et al. 2017).
    #[default]
    LShape,
    /// Minimum-area rectangle around the convex hull.
    MinArea,
}

impl BoxMethod {
    /// Parses `"lshape"` or `"min_area"`.
    pub fn from_name(name: &str) -> crate::Result<BoxMethod> {
        match name {
            "lshape" | "l_shape" => Ok(BoxMethod::LShape),
            "min_area" | "minarea" => Ok(BoxMethod::MinArea),
            _ => Err(crate::Error::invalid("box_method", format!("expected \"lshape\" or \"min_area\", got {name:?}"))),
        }
    }
}

/// The search of [`BoxMethod::LShape`] uses at most this many points.
pub const LSHAPE_MAX_POINTS: usize = 512;

/// Heading step of the L-shape search (radians): 1 degree.
const LSHAPE_STEP: f64 = std::f64::consts::PI / 180.0;

/// Distance floor of the closeness criterion (m), Zhang et al.'s d0.
const CLOSENESS_D0: f64 = 0.01;

/// An axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Aabb {
    /// Smallest x, y, z.
    pub min: [f64; 3],
    /// Largest x, y, z.
    pub max: [f64; 3],
}

/// A box rotated about z.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OrientedBox {
    /// Centre of the box (not of its bottom face).
    pub center: [f64; 3],
    /// Length (along the heading), width and height; length >= width.
    pub size: [f64; 3],
    /// Heading of the length axis about z, in `[-pi/2, pi/2)`: a box has no
    /// front, so headings a half turn apart are the same box.
    pub yaw: f64,
}

impl OrientedBox {
    /// The four footprint corners, counter-clockwise.
    pub fn corners_2d(&self) -> [[f64; 2]; 4] {
        let (s, c) = self.yaw.sin_cos();
        let (hl, hw) = (self.size[0] / 2.0, self.size[1] / 2.0);
        [[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]]
            .map(|[a, b]| [self.center[0] + c * a - s * b, self.center[1] + s * a + c * b])
    }
}

/// Everything [`describe`] computes for one segment.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SegmentGeometry {
    /// Number of points.
    pub num_points: usize,
    /// Mean of the points.
    pub centroid: [f64; 3],
    /// Distance of the centroid from the frame's origin (the sensor), 3D.
    pub range: f64,
    /// Axis-aligned bounds.
    pub aabb: Aabb,
    /// Oriented box.
    pub obb: OrientedBox,
    /// Convex hull of the xy projection, counter-clockwise, no repeated or
    /// collinear vertex (1 or 2 vertices for degenerate segments).
    pub footprint: Vec<[f64; 2]>,
}

impl SegmentGeometry {
    /// The same geometry moved by `offset` (ranges stay relative to the
    /// original origin, the sensor).
    pub fn translated(mut self, offset: [f64; 3]) -> SegmentGeometry {
        for (a, d) in offset.iter().enumerate() {
            self.centroid[a] += d;
            self.aabb.min[a] += d;
            self.aabb.max[a] += d;
            self.obb.center[a] += d;
        }
        for v in &mut self.footprint {
            v[0] += offset[0];
            v[1] += offset[1];
        }
        self
    }
}

/// The geometry of the points `indices` of `xyz`.
pub fn describe(xyz: &[[f32; 3]], indices: &[u32], method: BoxMethod) -> SegmentGeometry {
    let n = indices.len();
    if n == 0 {
        return SegmentGeometry::default();
    }
    let pts: Vec<[f64; 3]> = indices.iter().map(|&i| xyz[i as usize].map(f64::from)).collect();
    let mut sum = [0.0f64; 3];
    let mut aabb = Aabb { min: [f64::MAX; 3], max: [f64::MIN; 3] };
    for p in &pts {
        for a in 0..3 {
            sum[a] += p[a];
            aabb.min[a] = aabb.min[a].min(p[a]);
            aabb.max[a] = aabb.max[a].max(p[a]);
        }
    }
    let centroid = sum.map(|s| s / n as f64);
    let range = centroid.iter().map(|v| v * v).sum::<f64>().sqrt();
    let xy: Vec<[f64; 2]> = pts.iter().map(|p| [p[0], p[1]]).collect();
    let footprint = convex_hull(&xy);
    let (c2, size2, yaw) = match method {
        BoxMethod::MinArea => min_area_rect(&footprint),
        BoxMethod::LShape => lshape_rect(&xy, &footprint),
    };
    let obb = OrientedBox {
        center: [c2[0], c2[1], (aabb.min[2] + aabb.max[2]) / 2.0],
        size: [size2[0], size2[1], aabb.max[2] - aabb.min[2]],
        yaw,
    };
    SegmentGeometry { num_points: n, centroid, range, aabb, obb, footprint }
}

/// [`describe`] for every segment, in parallel, in input order.
pub fn describe_segments(xyz: &[[f32; 3]], segments: &[Vec<u32>], method: BoxMethod) -> Vec<SegmentGeometry> {
    crate::parallel::map(segments, |s| describe(xyz, s, method))
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Convex hull of 2D points (Andrew's monotone chain), counter-clockwise,
/// starting at the lowest-x (then lowest-y) vertex. Duplicates and
/// collinear vertices are dropped: 0, 1 or 2 vertices for degenerate input.
pub fn convex_hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = points.iter().copied().filter(|q| q[0].is_finite() && q[1].is_finite()).collect();
    p.sort_unstable_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() <= 2 {
        return p;
    }
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> =
            if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for &q in iter {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0 {
                hull.pop();
            }
            hull.push(q);
        }
        // The last vertex of each chain is the first of the other.
        hull.pop();
    }
    if hull.len() < 2 {
        // All points collinear and the chains cancelled out: the two ends.
        return vec![p[0], p[p.len() - 1]];
    }
    hull
}

/// Centre, (length, width) and yaw of the rectangle with axes at heading
/// `theta` that bounds `points`, with length >= width.
fn rect_at(points: &[[f64; 2]], theta: f64) -> ([f64; 2], [f64; 2], f64) {
    let (s, c) = theta.sin_cos();
    let (mut lo1, mut hi1, mut lo2, mut hi2) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in points {
        let (a, b) = (c * p[0] + s * p[1], -s * p[0] + c * p[1]);
        lo1 = lo1.min(a);
        hi1 = hi1.max(a);
        lo2 = lo2.min(b);
        hi2 = hi2.max(b);
    }
    let (m1, m2) = ((lo1 + hi1) / 2.0, (lo2 + hi2) / 2.0);
    let center = [c * m1 - s * m2, s * m1 + c * m2];
    let (l1, l2) = (hi1 - lo1, hi2 - lo2);
    if l2 > l1 {
        (center, [l2, l1], wrap_half_turn(theta + std::f64::consts::FRAC_PI_2))
    } else {
        (center, [l1, l2], wrap_half_turn(theta))
    }
}

/// `a` wrapped into `[-pi/2, pi/2)`.
fn wrap_half_turn(a: f64) -> f64 {
    let pi = std::f64::consts::PI;
    let w = (a + pi / 2.0).rem_euclid(pi) - pi / 2.0;
    // rem_euclid can round up to exactly pi for tiny negative inputs.
    if w >= pi / 2.0 {
        w - pi
    } else {
        w
    }
}

/// Minimum-area bounding rectangle of a convex polygon (rotating calipers:
/// the optimum has a side on a hull edge).
pub fn min_area_rect(hull: &[[f64; 2]]) -> ([f64; 2], [f64; 2], f64) {
    match hull.len() {
        0 => ([0.0; 2], [0.0; 2], 0.0),
        1 => (hull[0], [0.0; 2], 0.0),
        _ => {
            let mut best = (f64::MAX, 0.0);
            for k in 0..hull.len() {
                let (a, b) = (hull[k], hull[(k + 1) % hull.len()]);
                let theta = (b[1] - a[1]).atan2(b[0] - a[0]);
                let (_, size, _) = rect_at(hull, theta);
                let area = size[0] * size[1];
                // Ties (a square, a segment) keep the first edge: deterministic.
                if area < best.0 - 1e-12 {
                    best = (area, theta);
                }
            }
            rect_at(hull, best.1)
        }
    }
}

/// L-shape fit by the closeness criterion; falls back to the hull's
/// minimum-area rectangle for fewer than 3 distinct points, where every
/// heading fits equally.
fn lshape_rect(points: &[[f64; 2]], hull: &[[f64; 2]]) -> ([f64; 2], [f64; 2], f64) {
    if hull.len() < 3 {
        return min_area_rect(hull);
    }
    let stride = points.len().div_ceil(LSHAPE_MAX_POINTS).max(1);
    let sample: Vec<[f64; 2]> = points.iter().step_by(stride).copied().collect();
    let steps = (std::f64::consts::FRAC_PI_2 / LSHAPE_STEP).round() as usize;
    let mut c1 = vec![0.0f64; sample.len()];
    let mut c2 = vec![0.0f64; sample.len()];
    let mut best = (f64::MIN, 0.0);
    for k in 0..steps {
        let theta = k as f64 * LSHAPE_STEP;
        let (s, c) = theta.sin_cos();
        for (j, p) in sample.iter().enumerate() {
            c1[j] = c * p[0] + s * p[1];
            c2[j] = -s * p[0] + c * p[1];
        }
        let d1 = edge_distances(&c1);
        let d2 = edge_distances(&c2);
        let score: f64 = d1.iter().zip(&d2).map(|(a, b)| 1.0 / a.min(*b).max(CLOSENESS_D0)).sum();
        if score > best.0 {
            best = (score, theta);
        }
    }
    rect_at(points, best.1)
}

/// Per point, its distance to the nearer of the two extreme values, where
/// "nearer" is decided once for the whole axis: the edge the points crowd
/// (Zhang et al.: the smaller of the two distance vectors' norms).
fn edge_distances(c: &[f64]) -> Vec<f64> {
    let (lo, hi) = c.iter().fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
    let to_lo: f64 = c.iter().map(|v| (v - lo).powi(2)).sum();
    let to_hi: f64 = c.iter().map(|v| (hi - v).powi(2)).sum();
    if to_lo <= to_hi {
        c.iter().map(|v| v - lo).collect()
    } else {
        c.iter().map(|v| hi - v).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_a_square_with_inner_and_duplicate_points() {
        let pts = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5], [1.0, 1.0], [0.5, 0.0]];
        assert_eq!(convex_hull(&pts), vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        assert_eq!(convex_hull(&[[2.0, 2.0], [0.0, 0.0], [1.0, 1.0]]), vec![[0.0, 0.0], [2.0, 2.0]]);
    }

    #[test]
    fn wrap_is_half_open() {
        let pi = std::f64::consts::PI;
        assert!((wrap_half_turn(pi / 2.0) + pi / 2.0).abs() < 1e-12);
        assert!((wrap_half_turn(pi) - 0.0).abs() < 1e-12);
        assert!((wrap_half_turn(-0.3) + 0.3).abs() < 1e-12);
    }
}
