//! Roadside scenes ([`SceneConfig::roadside`]): hedges and fences right
//! behind the parked rows, cars parked bumper to bumper and people standing
//! beside parked cars and cyclists. Each puts background or another object
//! within half a metre of an object, where a sweep's segments merge.
//!
//! [`SceneConfig::roadside`]: super::SceneConfig::roadside

use parry3d::math::Pose;
use parry3d::shape::SharedShape;

use super::groups;
use super::scene::{
    pick, vehicle_size, Footprint, Ground, ObjectClass, Part, Placer, SceneConfig, CURB_HEIGHT, CURB_Y, HALF_ROAD,
    PARKING,
};
use crate::rng::Rng;

/// Hedge and fence footprints keep this far from every label box (m), so
/// that no background return falls inside a box, range noise included.
pub(super) const MARGIN: f32 = 0.1;

/// Gaps between consecutive cars of a bumper-to-bumper row (m).
pub const TIGHT_GAP: (f32, f32) = (0.2, 0.8);

/// Gaps between a parked car's box and the hedge or fence behind it (m);
/// the lower bound stays just above the 0.1 m the solids keep from every
/// label box, which their own footprint test needs.
pub const BEHIND_GAP: (f32, f32) = (MARGIN + 0.01, 0.5);

/// The objects: bumper-to-bumper rows, then people beside parked cars and
/// cyclists (they may stand beside the new rows too).
pub(super) fn place_objects(placer: &mut Placer<'_>, rng: &mut Rng) {
    for side in [-1.0f32, 1.0] {
        let rows = 1 + (rng.unit_f64() < 0.4) as usize;
        for _ in 0..rows {
            tight_row(placer, side, rng);
        }
    }
    let people = 2 + rng.below(4);
    for _ in 0..people {
        groups::place_beside(placer, rng);
    }
}

/// Four to nine cars (and the odd van) nose to tail in a parking lane,
/// 0.2-0.8 m apart, their outer sides 0.1-0.3 m from the lane's edge, as
/// drivers park along a curb. The row slips past cars already parked
/// there: where a car does not fit it moves on by a metre.
fn tight_row(placer: &mut Placer<'_>, side: f32, rng: &mut Rng) {
    let max_range = placer.cfg.max_range;
    let cars = 4 + rng.below(6) as usize;
    let mut x = rng.uniform(-max_range, 0.5 * max_range);
    let (mut placed, mut tries) = (0, 0);
    while placed < cars && x < max_range && tries < 60 {
        tries += 1;
        let class = pick(rng, &[(ObjectClass::Car, 0.88), (ObjectClass::Van, 0.12)]);
        let size = vehicle_size(class, rng);
        // Tightly parked cars stand straight, or their corners would touch.
        let yaw = if rng.unit_f64() < 0.8 { 0.0 } else { std::f32::consts::PI } + rng.uniform(-0.02, 0.02);
        let cx = x + size[0] / 2.0;
        let y = side * (HALF_ROAD + PARKING - size[1] / 2.0 - rng.uniform(0.1, 0.3));
        if placer.try_place(class, [cx, y], size, yaw, rng) {
            placed += 1;
            x = cx + size[0] / 2.0 + rng.uniform(TIGHT_GAP.0, TIGHT_GAP.1);
        } else {
            x += 1.0;
        }
    }
}

/// Hedges and fences in runs along both parking lanes, set back from the
/// road by the outermost parked vehicle beside each run plus 0.1-0.5 m
/// (mostly under 0.25 m: hedges grow and fences stand up to the cars);
/// the solids that would come within [`MARGIN`] of any object are left
/// out, which leaves gaps where people stand.
pub(super) fn clutter(cfg: &SceneConfig, ground: &Ground, taken: &[Footprint], rng: &mut Rng) -> Vec<Part> {
    let mut out = Vec::new();
    for side in [-1.0f32, 1.0] {
        let mut x = -cfg.max_range + rng.uniform(0.0, 6.0);
        while x < cfg.max_range {
            let fence = rng.unit_f64() < 0.45;
            let len = if fence { rng.uniform(5.0, 30.0) } else { rng.uniform(3.0, 20.0) };
            if rng.unit_f64() < 0.85 {
                let reach = parked_reach(taken, side, x, x + len).unwrap_or(HALF_ROAD + PARKING);
                let u = rng.unit_f64() as f32;
                let gap = BEHIND_GAP.0 + (BEHIND_GAP.1 - BEHIND_GAP.0) * u * u;
                let run = Run { cfg, ground, taken, side, x0: x, len, inner: reach + gap, gap };
                let parts = if fence { run.fence(rng) } else { run.hedge(rng) };
                out.extend(parts.into_iter().filter(|(fp, _)| !taken.iter().any(|f| f.overlaps(fp))).map(|p| p.1));
            }
            x += len + rng.uniform(0.5, 8.0);
        }
    }
    out
}

/// The largest distance from the road's centre line reached by a vehicle
/// parked on `side` whose footprint spans part of `[x0, x1]`.
fn parked_reach(taken: &[Footprint], side: f32, x0: f32, x1: f32) -> Option<f32> {
    let lane = HALF_ROAD..HALF_ROAD + PARKING;
    taken
        .iter()
        .filter(|f| f.c[1] * side > 0.0 && lane.contains(&f.c[1].abs()))
        .filter_map(|f| {
            let [[ax, ay], [bx, by]] = f.axes();
            let ext_x = (f.half[0] * ax).abs() + (f.half[1] * bx).abs();
            let ext_y = (f.half[0] * ay).abs() + (f.half[1] * by).abs();
            (f.c[0] + ext_x > x0 && f.c[0] - ext_x < x1).then_some(f.c[1].abs() + ext_y)
        })
        .reduce(f32::max)
}

/// One hedge or fence: from `x0` along +x for `len`, its road-facing side
/// `inner` from the road's centre line on `side`, `gap` behind the
/// outermost parked vehicle beside it.
struct Run<'a> {
    cfg: &'a SceneConfig,
    ground: &'a Ground,
    taken: &'a [Footprint],
    side: f32,
    x0: f32,
    len: f32,
    inner: f32,
    gap: f32,
}

impl Run<'_> {
    /// The ground under `(x, y)`, on the sidewalk when curbs raise it.
    fn base(&self, x: f32, y: f32) -> f32 {
        let curb = if self.cfg.curbs && y.abs() > CURB_Y { CURB_HEIGHT } else { 0.0 };
        self.ground.height(x, y) + curb
    }

    /// The footprint of a solid at `(x, y)` reaching `half` along x and y,
    /// grown by [`MARGIN`].
    fn footprint(x: f32, y: f32, half: [f32; 2]) -> Footprint {
        Footprint { c: [x, y], half: [half[0] + MARGIN, half[1] + MARGIN], yaw: 0.0 }
    }

    /// Overlapping balls 0.24-0.66 m across, irregular in size and place:
    /// a face towards the road, a top and two ends (the inside stays empty,
    /// as no ray reaches it), 0.6-1.5 m deep and 0.8-2 m high. The back is
    /// straight; the face bulges up to 0.4 m towards the road where the
    /// car beside it stands further in, as an untrimmed hedge does, keeping
    /// the run's gap to each car. Balls read as vegetation in the semantic
    /// labels.
    fn hedge(&self, rng: &mut Rng) -> Vec<(Footprint, Part)> {
        let depth = rng.uniform(0.6, 1.5);
        let height = rng.uniform(0.8, 2.0);
        let r = rng.uniform(0.3, 0.5).min(depth / 2.0).min(height / 2.0);
        let refl = rng.uniform(0.05, 0.3);
        // Room for the deepest column, where the face bulges.
        let across = (((depth + 0.4 - 2.0 * r) / (1.2 * r)).round() as usize) + 1;
        let layers = (((height - 2.0 * r) / (1.2 * r)).round() as usize) + 1;
        let columns = ((self.len / r).round() as usize).max(2);
        let mut out = Vec::new();
        let back = self.inner + depth;
        for col in 0..columns {
            let x = self.x0 + self.len * col as f32 / (columns - 1) as f32;
            let end = col == 0 || col == columns - 1;
            let inner = parked_reach(self.taken, self.side, x - 1.5 * r, x + 1.5 * r)
                .map_or(self.inner, |reach| (reach + self.gap).clamp(self.inner - 0.4, self.inner));
            let depth = back - inner;
            for k in 0..across {
                for layer in 0..layers {
                    let top = layer == layers - 1;
                    if !(k == 0 || top || end) {
                        continue;
                    }
                    // Dips in the top line.
                    if top && !end && rng.unit_f64() < 0.15 {
                        continue;
                    }
                    let radius = r * rng.uniform(0.8, 1.1);
                    let t = if across > 1 { k as f32 / (across - 1) as f32 } else { 0.0 };
                    // Nothing reaches nearer the road than `inner`.
                    let d = inner + radius + t * (depth - 2.0 * r).max(0.0) + rng.uniform(0.0, 0.3 * r);
                    let y = self.side * d;
                    let h = if layers > 1 { layer as f32 / (layers - 1) as f32 } else { 0.0 };
                    let z = self.base(x, y) + 0.8 * r + h * (height - 1.8 * r) + rng.uniform(-0.3, 0.3) * r;
                    let xj = x + rng.uniform(-0.3, 0.3) * r;
                    out.push((
                        Self::footprint(xj, y, [radius, radius]),
                        Part {
                            shape: SharedShape::ball(radius),
                            pose: Pose::translation(xj, y, z),
                            reflectance: (refl + rng.uniform(-0.04, 0.04)).max(0.02),
                        },
                    ));
                }
            }
        }
        out
    }

    /// Sections 2-2.6 m long, 5-10 cm thick and 1-2 m high: solid panels,
    /// or posts with two or three rails. Boxes this thin read as fence in
    /// the semantic labels.
    fn fence(&self, rng: &mut Rng) -> Vec<(Footprint, Part)> {
        let thick = rng.uniform(0.05, 0.1);
        let height = rng.uniform(1.0, 2.0);
        let panels = rng.unit_f64() < 0.5;
        let rails = 2 + rng.below(2) as usize;
        let refl = rng.uniform(0.1, 0.6);
        let y = self.side * (self.inner + thick / 2.0);
        let sections = ((self.len / rng.uniform(2.0, 2.6)).round() as usize).max(1);
        let step = self.len / sections as f32;
        // Sunk into the ground, so that a slope leaves no slit under it.
        let sink = 0.3;
        let post = (thick / 2.0).max(0.03);
        let mut out = Vec::new();
        for s in 0..=sections {
            let x = self.x0 + step * s as f32;
            let (z0, top) = (self.base(x, y) - sink, self.base(x, y) + height);
            if !panels {
                out.push(cuboid([x, y, (z0 + top) / 2.0], [post, post, (top - z0) / 2.0], refl));
            }
            if s == sections {
                break;
            }
            let cx = x + step / 2.0;
            let half_len = step / 2.0 - if panels { 0.01 } else { post };
            if panels {
                out.push(cuboid([cx, y, (z0 + top) / 2.0], [half_len, thick / 2.0, (top - z0) / 2.0], refl));
            } else {
                for k in 0..rails {
                    let cz = top - 0.06 - k as f32 * (height - 0.25) / rails as f32;
                    out.push(cuboid([cx, y, cz], [half_len, 0.3 * thick, 0.06], refl));
                }
            }
        }
        out
    }
}

/// An upright box centred at `c` and its footprint grown by [`MARGIN`].
fn cuboid(c: [f32; 3], half: [f32; 3], reflectance: f32) -> (Footprint, Part) {
    (
        Run::footprint(c[0], c[1], [half[0], half[1]]),
        Part {
            shape: SharedShape::cuboid(half[0], half[1], half[2]),
            pose: Pose::translation(c[0], c[1], c[2]),
            reflectance,
        },
    )
}
