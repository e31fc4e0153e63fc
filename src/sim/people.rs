//! People as a 64-beam sensor sees them: articulated pedestrians (adults
//! and children, walking with their legs apart or standing, arms swinging,
//! a head on a neck; backpacks, bags, umbrellas), seated persons on chairs,
//! cyclists (a rider on a bicycle with frame tubes and two tyre rings),
//! people pushing bicycles, and prams.
//!
//! A body is a list of solids (capsules for limbs, heads and tubes, rounded
//! boxes for torsos and bags, cones for umbrellas) in its box frame: x along
//! the heading, y to the left, z up from the box's bottom face. Builders put
//! the body's bounding box centred on the origin with its lowest point
//! [`BOTTOM_GAP`] above z = 0, so the label box is the body's bounding box
//! grown by [`SIDE_MARGIN`] on each side and [`TOP_MARGIN`] on top: tight,
//! and still holding every return (range noise included).

use std::f32::consts::{FRAC_PI_2, TAU};

use parry3d::math::{Pose, Rot3, Vector};
use parry3d::shape::SharedShape;

use super::scene::Part;
use crate::rng::Rng;

/// Gap between a label box's vertical faces and the body inside (m): the
/// sensor's range noise is clamped at 3 sigma (6 cm) along the ray, so a
/// return stays in its box whatever the ray's direction.
pub const SIDE_MARGIN: f32 = 0.07;
/// Gap between the body's top and the box's top face (m); returns near the
/// top come from nearly horizontal rays, whose noise barely moves them up.
pub const TOP_MARGIN: f32 = 0.03;
/// Height of the body's lowest point above the box's bottom face (m).
pub const BOTTOM_GAP: f32 = 0.03;

type V3 = [f32; 3];

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn scale(a: V3, s: f32) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

fn dot(a: V3, b: V3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: V3) -> f32 {
    dot(a, a).sqrt()
}

fn unit(a: V3) -> V3 {
    let n = norm(a).max(1e-6);
    scale(a, 1.0 / n)
}

/// `p` rotated about the y axis through `pivot` by `pitch` (positive tips
/// the top forward, towards +x).
fn pitch_about(p: V3, pivot: V3, pitch: f32) -> V3 {
    let (s, c) = pitch.sin_cos();
    let d = sub(p, pivot);
    add(pivot, [d[0] * c + d[2] * s, d[1], -d[0] * s + d[2] * c])
}

/// A limb's direction: pitched forward by `pitch` from straight down, and
/// tilted sideways (towards `side` * y) by `splay`.
fn down(pitch: f32, splay: f32, side: f32) -> V3 {
    let (sp, cp) = pitch.sin_cos();
    let (ss, cs) = splay.sin_cos();
    [sp * cs, side * ss, -cp * cs]
}

/// The middle joint of a two-segment limb from `root` towards `target`
/// (segment lengths `l1`, `l2`), bent towards `hint`; the end is `target`
/// when it is in reach, else as far towards it as the limb goes.
fn two_link(root: V3, target: V3, l1: f32, l2: f32, hint: V3) -> (V3, V3) {
    let to = sub(target, root);
    let dist = norm(to).clamp((l1 - l2).abs() + 1e-3, l1 + l2 - 1e-3);
    let u = unit(to);
    let a = (l1 * l1 - l2 * l2 + dist * dist) / (2.0 * dist);
    let h = (l1 * l1 - a * a).max(0.0).sqrt();
    let n = unit(sub(hint, scale(u, dot(hint, u))));
    let mid = add(add(root, scale(u, a)), scale(n, h));
    (mid, add(root, scale(u, dist)))
}

/// One solid of a body, in the body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Prim {
    /// A capsule from `a` to `b`.
    Capsule { a: V3, b: V3, r: f32 },
    /// A box with rounded edges: half extents (border included), pitched
    /// about y.
    RoundBox { c: V3, half: V3, border: f32, pitch: f32 },
    /// A disc (short cylinder) whose axis runs along y: a pram's wheel.
    Disc { c: V3, r: f32, half_width: f32 },
    /// An upright cone, apex up: an umbrella's canopy.
    Cone { c: V3, r: f32, half_height: f32 },
}

impl Prim {
    fn bounds(&self) -> (V3, V3) {
        match *self {
            Prim::Capsule { a, b, r } => ([0, 1, 2].map(|i| a[i].min(b[i]) - r), [0, 1, 2].map(|i| a[i].max(b[i]) + r)),
            Prim::RoundBox { c, half, pitch, .. } => {
                let (s, co) = pitch.sin_cos();
                let e =
                    [(half[0] * co).abs() + (half[2] * s).abs(), half[1], (half[0] * s).abs() + (half[2] * co).abs()];
                (sub(c, e), add(c, e))
            }
            Prim::Disc { c, r, half_width } => (sub(c, [r, half_width, r]), add(c, [r, half_width, r])),
            Prim::Cone { c, r, half_height } => (sub(c, [r, r, half_height]), add(c, [r, r, half_height])),
        }
    }

    fn moved(self, by: V3) -> Prim {
        match self {
            Prim::Capsule { a, b, r } => Prim::Capsule { a: add(a, by), b: add(b, by), r },
            Prim::RoundBox { c, half, border, pitch } => Prim::RoundBox { c: add(c, by), half, border, pitch },
            Prim::Disc { c, r, half_width } => Prim::Disc { c: add(c, by), r, half_width },
            Prim::Cone { c, r, half_height } => Prim::Cone { c: add(c, by), r, half_height },
        }
    }

    /// Positions (not sizes) scaled by `s` per axis about the origin.
    fn stretched(self, s: V3) -> Prim {
        let m = |p: V3| [p[0] * s[0], p[1] * s[1], p[2] * s[2]];
        match self {
            Prim::Capsule { a, b, r } => Prim::Capsule { a: m(a), b: m(b), r },
            Prim::RoundBox { c, half, border, pitch } => Prim::RoundBox { c: m(c), half, border, pitch },
            Prim::Disc { c, r, half_width } => Prim::Disc { c: m(c), r, half_width },
            Prim::Cone { c, r, half_height } => Prim::Cone { c: m(c), r, half_height },
        }
    }

    /// Sizes (radii, half extents) scaled by `f`.
    fn thinned(self, f: f32) -> Prim {
        match self {
            Prim::Capsule { a, b, r } => Prim::Capsule { a, b, r: r * f },
            Prim::RoundBox { c, half, border, pitch } => {
                Prim::RoundBox { c, half: scale(half, f), border: border * f, pitch }
            }
            Prim::Disc { c, r, half_width } => Prim::Disc { c, r: r * f, half_width: half_width * f },
            Prim::Cone { c, r, half_height } => Prim::Cone { c, r: r * f, half_height: half_height * f },
        }
    }

    fn part(&self, refl: f32) -> Part {
        let (shape, pose) = match *self {
            Prim::Capsule { a, b, r } => {
                (SharedShape::capsule(Vector::new(a[0], a[1], a[2]), Vector::new(b[0], b[1], b[2]), r), Pose::IDENTITY)
            }
            Prim::RoundBox { c, half, border, pitch } => {
                let inner = half.map(|h| (h - border).max(1e-3));
                (
                    SharedShape::round_cuboid(inner[0], inner[1], inner[2], border),
                    Pose::from_parts(Vector::new(c[0], c[1], c[2]), Rot3::from_rotation_y(pitch)),
                )
            }
            // Parry's cylinders and cones stand along y.
            Prim::Disc { c, r, half_width } => {
                (SharedShape::cylinder(half_width, r), Pose::translation(c[0], c[1], c[2]))
            }
            Prim::Cone { c, r, half_height } => (
                SharedShape::cone(half_height, r),
                Pose::from_parts(Vector::new(c[0], c[1], c[2]), Rot3::from_rotation_x(FRAC_PI_2)),
            ),
        };
        Part { shape, pose, reflectance: refl }
    }
}

/// The solids of one person (or bicycle, or pram), in its box frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Body {
    solids: Vec<(Prim, f32)>,
}

impl Body {
    fn push(&mut self, prim: Prim, refl: f32) {
        self.solids.push((prim, refl));
    }

    fn extend(&mut self, other: Body) {
        self.solids.extend(other.solids);
    }

    /// A leg's thigh and shin, hip to knee to ankle.
    fn leg(&mut self, p: &Proportions, hip: [f32; 3], knee: [f32; 3], ankle: [f32; 3], refl: f32) {
        self.push(Prim::Capsule { a: hip, b: knee, r: p.thigh_r }, refl);
        self.push(Prim::Capsule { a: knee, b: ankle, r: p.shin_r }, refl);
    }

    /// The flat shoe of a seated or riding person, `toe` (m) ahead of the ankle.
    fn shoe(&mut self, ankle: [f32; 3], toe: f32) {
        self.push(
            Prim::RoundBox { c: add(ankle, [toe, 0.0, -0.04]), half: [0.12, 0.045, 0.035], border: 0.02, pitch: 0.0 },
            0.08,
        );
    }

    /// Number of solids.
    pub fn len(&self) -> usize {
        self.solids.len()
    }

    /// No solid at all.
    pub fn is_empty(&self) -> bool {
        self.solids.is_empty()
    }

    /// The axis-aligned bounds of every solid (lower and upper corner).
    pub fn bounds(&self) -> (V3, V3) {
        self.solids.iter().fold(([f32::MAX; 3], [f32::MIN; 3]), |(lo, hi), (p, _)| {
            let (a, b) = p.bounds();
            ([0, 1, 2].map(|i| lo[i].min(a[i])), [0, 1, 2].map(|i| hi[i].max(b[i])))
        })
    }

    fn moved(mut self, by: V3) -> Body {
        for (p, _) in &mut self.solids {
            *p = p.moved(by);
        }
        self
    }

    /// Centres the bounds on the z axis and puts the lowest point
    /// [`BOTTOM_GAP`] above z = 0.
    fn settled(self) -> Body {
        let (lo, hi) = self.bounds();
        self.moved([-(lo[0] + hi[0]) / 2.0, -(lo[1] + hi[1]) / 2.0, BOTTOM_GAP - lo[2]])
    }

    /// The body squeezed (joint positions first, then sizes) until its
    /// bounds fit `half[0]` x `half[1]` about the z axis and `height` above
    /// z = 0; settled as by [`Body::settled`].
    fn fitted(mut self, half: [f32; 2], height: f32) -> Body {
        let limit = [half[0], half[1], height - BOTTOM_GAP];
        for round in 0..12 {
            self = self.settled();
            let (lo, hi) = self.bounds();
            let ext = [(hi[0] - lo[0]) / 2.0, (hi[1] - lo[1]) / 2.0, hi[2] - lo[2]];
            if (0..3).all(|i| ext[i] <= limit[i] + 1e-4) {
                return self;
            }
            let f = [0, 1, 2].map(|i| if ext[i] > limit[i] { (limit[i] / ext[i]).max(0.5) } else { 1.0 });
            let shift = [0.0, 0.0, lo[2]];
            for (p, _) in &mut self.solids {
                *p = if round < 8 {
                    p.moved(scale(shift, -1.0)).stretched(f).moved(shift)
                } else {
                    p.thinned(f[0].min(f[1]).min(f[2]))
                };
            }
        }
        self.settled()
    }

    /// The parry solids.
    pub fn parts(&self) -> Vec<Part> {
        self.solids.iter().map(|(p, r)| p.part(*r)).collect()
    }

    /// Label box size (l, w, h) around the body: its bounds grown by the
    /// margins, rounded up to whole centimetres (labels have two decimals).
    pub fn box_size(&self) -> [f32; 3] {
        let (lo, hi) = self.bounds();
        let up = |v: f32| (v * 100.0 - 1e-3).ceil() / 100.0;
        [up(hi[0] - lo[0] + 2.0 * SIDE_MARGIN), up(hi[1] - lo[1] + 2.0 * SIDE_MARGIN), up(hi[2] + TOP_MARGIN)]
    }
}

/// What a pedestrian carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Carry {
    /// Empty-handed.
    Nothing,
    /// A backpack on the back.
    Backpack,
    /// A bag hanging from the shoulder at the hip.
    ShoulderBag,
    /// A shopping bag in one hand.
    HandBag,
    /// An open umbrella held above the head.
    Umbrella,
}

/// What the arms do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Arms {
    /// Swinging against the legs (walking) or hanging (standing).
    Swing,
    /// One forearm raised, as with a phone.
    Phone,
    /// Both hands on a target each (body frame, before settling): a
    /// handlebar, a pram's handle.
    Reach(V3, V3),
}

/// An upright person, walking or standing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Walker {
    /// Standing height, soles to the top of the head (m).
    pub height: f32,
    /// Child proportions (bigger head, shorter legs), 0 = adult, 1 = a small child.
    pub child: f32,
    /// Girth factor (1 = average).
    pub girth: f32,
    /// Gait phase (rad).
    pub phase: f32,
    /// Leg swing amplitude (rad): 0 standing, 0.3-0.45 walking.
    pub stride: f32,
    /// Forward lean of the upper body (rad).
    pub lean: f32,
    /// Arm pose.
    pub arms: Arms,
    /// What is carried.
    pub carry: Carry,
    /// Reflectance of the upper clothes, the lower clothes, skin and hair.
    pub refl: [f32; 3],
}

/// Joint heights and limb sizes of a person of height `h` (`child` in [0, 1]).
struct Proportions {
    head_r: f32,
    head_half: f32,
    shoulder_z: f32,
    hip_z: f32,
    thigh: f32,
    shin: f32,
    upper_arm: f32,
    forearm: f32,
    chest_half: [f32; 2],
    pelvis_half: [f32; 2],
    hip_y: f32,
    thigh_r: f32,
    shin_r: f32,
    arm_r: [f32; 2],
    foot: f32,
}

impl Proportions {
    fn new(h: f32, child: f32, girth: f32) -> Proportions {
        // Drillis-Contini fractions of the stature for adults; children
        // have a larger head and shorter legs.
        let hip_z = h * (0.53 - 0.05 * child);
        let ankle = 0.045 * h;
        let knee = 0.285 * h / 0.53 * (0.53 - 0.05 * child);
        let s = h / 1.75;
        Proportions {
            head_r: h * (0.056 + 0.016 * child),
            head_half: 0.025 * s,
            shoulder_z: h * (0.815 - 0.035 * child),
            hip_z,
            thigh: hip_z - knee,
            shin: knee - ankle,
            upper_arm: 0.186 * h,
            forearm: 0.2 * h,
            chest_half: [0.07 * h * girth, 0.096 * h * girth],
            pelvis_half: [0.064 * h * girth, 0.088 * h * girth],
            hip_y: 0.05 * h * girth,
            thigh_r: 0.045 * h * girth,
            shin_r: 0.034 * h * girth,
            arm_r: [0.029 * h * girth, 0.024 * h * girth],
            foot: 0.14 * h,
        }
    }
}

impl Walker {
    /// A random adult or child (`child` in [0, 1]) of height `height`.
    pub fn random(height: f32, child: f32, walking: bool, rng: &mut Rng) -> Walker {
        let carry = match rng.unit_f64() {
            u if u < 0.55 => Carry::Nothing,
            u if u < 0.75 => Carry::Backpack,
            u if u < 0.87 => Carry::ShoulderBag,
            u if u < 0.95 => Carry::HandBag,
            _ => Carry::Umbrella,
        };
        let carry = if child > 0.5 && carry == Carry::Umbrella { Carry::Nothing } else { carry };
        Walker {
            height,
            child,
            girth: rng.uniform(0.85, 1.2),
            phase: rng.uniform(0.0, TAU),
            stride: if walking { rng.uniform(0.22, 0.45) } else { rng.uniform(0.0, 0.08) },
            lean: rng.uniform(-0.03, 0.12),
            arms: if rng.unit_f64() < 0.12 { Arms::Phone } else { Arms::Swing },
            carry,
            refl: [rng.uniform(0.04, 0.6), rng.uniform(0.04, 0.45), rng.uniform(0.1, 0.5)],
        }
    }

    /// The solids, feet on z = 0 (roughly), hips over the origin.
    pub fn body(&self) -> Body {
        let p = Proportions::new(self.height, self.child, self.girth);
        let [top, bottom, skin] = self.refl;
        let mut b = Body::default();
        let hip = [0.0, 0.0, p.hip_z];
        let lean = |q: V3| pitch_about(q, hip, self.lean);
        // Legs: thigh angle against the gait, the rear knee bent.
        for side in [1.0f32, -1.0] {
            let theta = side * self.stride * self.phase.sin();
            let knee_flex = 0.06 + 1.1 * (-theta).max(0.0);
            let h0 = [0.0, side * p.hip_y, p.hip_z];
            let knee = add(h0, scale(down(theta, 0.02, side), p.thigh));
            let ankle = add(knee, scale(down(theta - knee_flex, 0.0, side), p.shin));
            b.leg(&p, h0, knee, ankle, bottom);
            let foot_c = add(ankle, [0.3 * p.foot, 0.0, -0.02 * self.height]);
            b.push(
                Prim::RoundBox {
                    c: foot_c,
                    half: [p.foot / 2.0, 0.045 * self.height / 1.75, 0.035 * self.height / 1.75],
                    border: 0.02,
                    pitch: -(theta - knee_flex) * 0.5,
                },
                0.08,
            );
        }
        // Pelvis and chest, pitched with the lean.
        let pelvis_top = p.hip_z + 0.08 * self.height;
        b.push(
            Prim::RoundBox {
                c: lean([0.0, 0.0, (p.hip_z - 0.03 * self.height + pelvis_top) / 2.0]),
                half: [p.pelvis_half[0], p.pelvis_half[1], (pelvis_top - p.hip_z + 0.03 * self.height) / 2.0],
                border: 0.05,
                pitch: self.lean,
            },
            bottom,
        );
        let chest_lo = pelvis_top - 0.02 * self.height;
        let chest_hi = p.shoulder_z + 0.02 * self.height;
        b.push(
            Prim::RoundBox {
                c: lean([0.0, 0.0, (chest_lo + chest_hi) / 2.0]),
                half: [p.chest_half[0], p.chest_half[1], (chest_hi - chest_lo) / 2.0],
                border: 0.06,
                pitch: self.lean,
            },
            top,
        );
        // Neck and head.
        let neck_lo = lean([0.0, 0.0, chest_hi - 0.02]);
        let head_c = lean([0.01, 0.0, self.height - p.head_r - p.head_half]);
        b.push(Prim::Capsule { a: neck_lo, b: sub(head_c, [0.0, 0.0, p.head_half + 0.5 * p.head_r]), r: 0.055 }, skin);
        b.push(
            Prim::Capsule {
                a: sub(head_c, [0.0, 0.0, p.head_half]),
                b: add(head_c, [0.0, 0.0, p.head_half]),
                r: p.head_r,
            },
            skin * 0.7,
        );
        // Arms.
        let mut hands = [[0.0f32; 3]; 2];
        for (k, side) in [1.0f32, -1.0].into_iter().enumerate() {
            let shoulder = lean([0.0, side * (p.chest_half[1] + p.arm_r[0] * 0.6), p.shoulder_z - 0.02]);
            let theta = side * self.stride * self.phase.sin();
            let (elbow, hand) = match self.arms {
                Arms::Reach(left, right) => {
                    let target = if side > 0.0 { left } else { right };
                    two_link(shoulder, target, p.upper_arm, p.forearm, [-0.4, side * 0.5, -1.0])
                }
                Arms::Phone if side < 0.0 => {
                    let elbow = add(shoulder, scale(down(0.15, 0.08, side), p.upper_arm));
                    (elbow, add(elbow, scale(down(2.2, 0.25, -side), p.forearm)))
                }
                _ if self.carry == Carry::Umbrella && side < 0.0 => {
                    let elbow = add(shoulder, scale(down(0.35, 0.15, side), p.upper_arm));
                    (elbow, add(elbow, scale(down(2.5, 0.35, -side), p.forearm)))
                }
                _ => {
                    // Arms swing against the legs; a loaded hand hangs still.
                    let loaded = self.carry == Carry::HandBag && side < 0.0;
                    let alpha = if loaded { 0.02 } else { -0.8 * theta };
                    let elbow = add(shoulder, scale(down(alpha, 0.05, side), p.upper_arm));
                    let flex = if loaded { 0.05 } else { 0.12 + 0.6 * alpha.max(0.0) };
                    (elbow, add(elbow, scale(down(alpha + flex, 0.03, side), p.forearm)))
                }
            };
            b.push(Prim::Capsule { a: shoulder, b: elbow, r: p.arm_r[0] }, top);
            b.push(Prim::Capsule { a: elbow, b: hand, r: p.arm_r[1] }, skin);
            hands[k] = hand;
        }
        let bag_refl = self.refl[0] * 0.7 + 0.05;
        match self.carry {
            Carry::Nothing => {}
            Carry::Backpack => {
                let half = [0.07 + 0.03 * self.girth, 0.15, 0.2 * self.height / 1.75];
                let c = [-p.chest_half[0] - half[0] + 0.01, 0.0, p.shoulder_z - 0.05 - half[2]];
                b.push(Prim::RoundBox { c: lean(c), half, border: 0.04, pitch: self.lean }, bag_refl);
            }
            Carry::ShoulderBag => {
                let c = [0.02, p.pelvis_half[1] + 0.08, p.hip_z + 0.03];
                b.push(Prim::RoundBox { c, half: [0.13, 0.05, 0.12], border: 0.03, pitch: 0.0 }, bag_refl);
            }
            Carry::HandBag => {
                let hand = hands[1];
                let c = [hand[0], hand[1] - 0.02, hand[2] - 0.18];
                b.push(Prim::RoundBox { c, half: [0.18, 0.06, 0.15], border: 0.02, pitch: 0.0 }, bag_refl);
            }
            Carry::Umbrella => {
                let hand = hands[1];
                let tip = [hand[0] * 0.5, hand[1] * 0.3, self.height + 0.28];
                b.push(Prim::Capsule { a: sub(hand, [0.0, 0.0, 0.12]), b: tip, r: 0.012 }, 0.2);
                b.push(Prim::Cone { c: sub(tip, [0.0, 0.0, 0.1]), r: 0.48, half_height: 0.1 }, bag_refl);
            }
        }
        b
    }
}

/// A seated person on a chair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sitter {
    /// Standing height (m).
    pub height: f32,
    /// Seat height (m).
    pub seat: f32,
    /// Backward recline (+) or forward lean (-) of the upper body (rad).
    pub recline: f32,
    /// Knees apart (m).
    pub knees: f32,
    /// A backrest behind the person.
    pub backrest: bool,
    /// Clothes and skin reflectance, as for [`Walker::refl`].
    pub refl: [f32; 3],
}

impl Sitter {
    /// A random seated adult.
    pub fn random(height: f32, rng: &mut Rng) -> Sitter {
        Sitter {
            height,
            seat: rng.uniform(0.4, 0.48),
            recline: rng.uniform(-0.25, 0.2),
            knees: rng.uniform(0.0, 0.12),
            backrest: rng.unit_f64() < 0.6,
            refl: [rng.uniform(0.04, 0.6), rng.uniform(0.04, 0.45), rng.uniform(0.1, 0.5)],
        }
    }

    /// The person and the chair.
    pub fn body(&self) -> Body {
        let p = Proportions::new(self.height, 0.0, 1.0);
        let [top, bottom, skin] = self.refl;
        let mut b = Body::default();
        let hip = [0.0, 0.0, self.seat + p.thigh_r];
        let upper = |q: V3| pitch_about(q, hip, -self.recline);
        for side in [1.0f32, -1.0] {
            let h0 = [0.0, side * p.hip_y, hip[2]];
            let knee = [p.thigh, side * (p.hip_y + self.knees), hip[2] + 0.02];
            let ankle = [p.thigh + 0.06, side * (p.hip_y + self.knees * 0.7), 0.08];
            b.leg(&p, h0, knee, ankle, bottom);
            b.shoe(ankle, 0.07);
        }
        let torso_len = p.shoulder_z - p.hip_z;
        let chest_hi = hip[2] + torso_len + 0.03;
        b.push(
            Prim::RoundBox {
                c: upper([0.0, 0.0, (hip[2] - 0.04 + chest_hi) / 2.0]),
                half: [p.chest_half[0], p.chest_half[1], (chest_hi - hip[2] + 0.04) / 2.0],
                border: 0.06,
                pitch: -self.recline,
            },
            top,
        );
        let head_c = upper([0.01, 0.0, chest_hi + 0.06 + p.head_r + p.head_half]);
        b.push(Prim::Capsule { a: upper([0.0, 0.0, chest_hi - 0.02]), b: head_c, r: 0.055 }, skin);
        b.push(
            Prim::Capsule {
                a: sub(head_c, [0.0, 0.0, p.head_half]),
                b: add(head_c, [0.0, 0.0, p.head_half]),
                r: p.head_r,
            },
            skin * 0.7,
        );
        for side in [1.0f32, -1.0] {
            let shoulder = upper([0.0, side * (p.chest_half[1] + p.arm_r[0] * 0.6), chest_hi - 0.05]);
            let target = [p.thigh * 0.75, side * (p.hip_y + 0.05), hip[2] + p.thigh_r + 0.03];
            let (elbow, hand) = two_link(shoulder, target, p.upper_arm, p.forearm, [-1.0, side * 0.3, -0.3]);
            b.push(Prim::Capsule { a: shoulder, b: elbow, r: p.arm_r[0] }, top);
            b.push(Prim::Capsule { a: elbow, b: hand, r: p.arm_r[1] }, skin);
        }
        // The chair: a seat on four legs, and maybe a backrest.
        let chair = 0.3;
        let seat_c = [0.12, 0.0, self.seat - 0.02];
        b.push(Prim::RoundBox { c: seat_c, half: [0.22, 0.21, 0.02], border: 0.01, pitch: 0.0 }, chair);
        for (sx, sy) in [(-1.0f32, -1.0f32), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
            let top_p = add(seat_c, [sx * 0.19, sy * 0.18, -0.02]);
            b.push(Prim::Capsule { a: top_p, b: [top_p[0], top_p[1], 0.02], r: 0.015 }, chair);
        }
        if self.backrest {
            let back_x = -p.chest_half[0] - 0.03 - (self.recline.max(0.0) * 0.35);
            b.push(
                Prim::RoundBox {
                    c: [back_x, 0.0, self.seat + 0.25],
                    half: [0.02, 0.2, 0.2],
                    border: 0.01,
                    pitch: -self.recline.max(0.0),
                },
                chair,
            );
        }
        b
    }
}

/// A bicycle: two tyre rings with spokes, frame tubes, saddle and handlebar.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bicycle {
    /// Wheel radius to the tyre's outside (m).
    pub wheel: f32,
    /// Axle to axle (m).
    pub wheelbase: f32,
    /// Saddle height above the bottom bracket (m).
    pub saddle: f32,
    /// Half the handlebar's width (m).
    pub bar_half: f32,
    /// Crank angle (rad).
    pub crank: f32,
    /// Frame reflectance.
    pub refl: f32,
}

/// Spokes per wheel.
const SPOKES: usize = 10;

/// Where a bicycle's contact points are (body frame).
struct BikePoints {
    bb: V3,
    saddle: V3,
    bar: V3,
    pedals: [V3; 2],
}

impl Bicycle {
    /// A random bicycle for a rider of height `rider`, at most `length`
    /// long overall.
    pub fn random(rider: f32, length: f32, rng: &mut Rng) -> Bicycle {
        let wheel = rng.uniform(0.31, 0.35);
        let wheelbase = (length - 2.0 * wheel).clamp(0.85, rng.uniform(0.98, 1.1));
        Bicycle {
            wheel,
            wheelbase,
            saddle: 0.415 * rider * rng.uniform(0.95, 1.03),
            bar_half: rng.uniform(0.2, 0.3),
            crank: rng.uniform(0.0, TAU),
            refl: rng.uniform(0.1, 0.7),
        }
    }

    fn points(&self) -> BikePoints {
        let half = self.wheelbase / 2.0;
        let bb = [-half + 0.43, 0.0, self.wheel - 0.07];
        let (sa, ca) = 73f32.to_radians().sin_cos();
        let saddle = add(bb, [-self.saddle * ca, 0.0, self.saddle * sa]);
        let head = [half - 0.17, 0.0, bb[2] + self.saddle * 0.82];
        let bar = add(head, [0.04, 0.0, 0.07]);
        let (s, c) = self.crank.sin_cos();
        let pedals = [add(bb, [0.17 * c, 0.1, 0.17 * s]), add(bb, [-0.17 * c, -0.1, -0.17 * s])];
        BikePoints { bb, saddle, bar, pedals }
    }

    /// The solids.
    pub fn body(&self) -> Body {
        let mut b = Body::default();
        let half = self.wheelbase / 2.0;
        let tyre = 0.022;
        let tyre_refl = 0.06;
        for x in [-half, half] {
            let c = [x, 0.0, self.wheel];
            let r = self.wheel - tyre;
            let n = 16;
            for k in 0..n {
                let (a0, a1) = (TAU * k as f32 / n as f32, TAU * (k + 1) as f32 / n as f32);
                let p0 = add(c, [r * a0.cos(), 0.0, r * a0.sin()]);
                let p1 = add(c, [r * a1.cos(), 0.0, r * a1.sin()]);
                b.push(Prim::Capsule { a: p0, b: p1, r: tyre }, tyre_refl);
            }
            b.push(Prim::Capsule { a: sub(c, [0.0, 0.05, 0.0]), b: add(c, [0.0, 0.05, 0.0]), r: 0.025 }, 0.3);
            // Spokes, thicker than steel: a real beam is a few centimetres
            // wide at range and returns from them about as often.
            for k in 0..SPOKES {
                let a = TAU * (k as f32 + 0.5 * (x > 0.0) as u8 as f32) / SPOKES as f32 + self.crank;
                let rim = add(c, [(r - tyre) * a.cos(), 0.0, (r - tyre) * a.sin()]);
                b.push(Prim::Capsule { a: c, b: rim, r: 0.009 }, 0.35);
            }
        }
        let pts = self.points();
        let rear = [-half, 0.0, self.wheel];
        let front = [half, 0.0, self.wheel];
        let seat_top = add(pts.bb, scale(sub(pts.saddle, pts.bb), 0.75));
        let head_top = sub(pts.bar, [0.04, 0.0, 0.07]);
        let head_low = add(head_top, [0.04, 0.0, -0.16]);
        let tube = 0.02;
        for (a, c) in [
            (pts.bb, seat_top),
            (seat_top, head_top),
            (pts.bb, head_low),
            (head_low, head_top),
            (pts.bb, rear),
            (seat_top, rear),
            (head_low, front),
            (seat_top, pts.saddle),
            (head_top, pts.bar),
        ] {
            b.push(Prim::Capsule { a, b: c, r: tube }, self.refl);
        }
        b.push(
            Prim::Capsule {
                a: add(pts.bar, [0.0, self.bar_half, 0.0]),
                b: sub(pts.bar, [0.0, self.bar_half, 0.0]),
                r: 0.018,
            },
            0.15,
        );
        b.push(
            Prim::RoundBox { c: add(pts.saddle, [0.0, 0.0, 0.03]), half: [0.13, 0.07, 0.03], border: 0.02, pitch: 0.0 },
            0.1,
        );
        let (s, c) = self.crank.sin_cos();
        for (k, side) in [1.0f32, -1.0].into_iter().enumerate() {
            let crank_end = add(pts.bb, scale([c, 0.0, s], 0.17 * side));
            b.push(
                Prim::Capsule {
                    a: add(pts.bb, [0.0, side * 0.07, 0.0]),
                    b: add(crank_end, [0.0, side * 0.08, 0.0]),
                    r: 0.012,
                },
                0.3,
            );
            b.push(Prim::RoundBox { c: pts.pedals[k], half: [0.05, 0.04, 0.012], border: 0.008, pitch: 0.0 }, 0.2);
        }
        b
    }
}

/// A rider on a bicycle, pedalling or stopped with a foot down.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rider {
    /// The bicycle.
    pub bike: Bicycle,
    /// The rider's standing height (m).
    pub height: f32,
    /// Forward lean of the upper body from upright (rad).
    pub lean: f32,
    /// Stopped with one foot on the ground (`Some(side)`, +1 left) or riding.
    pub foot_down: Option<f32>,
    /// A backpack.
    pub backpack: bool,
    /// Clothes and skin reflectance.
    pub refl: [f32; 3],
}

impl Rider {
    /// A random cyclist no longer than `length`.
    pub fn random(height: f32, length: f32, stopped: bool, rng: &mut Rng) -> Rider {
        let bike = Bicycle::random(height, length, rng);
        Rider {
            bike,
            height,
            lean: if stopped { rng.uniform(0.05, 0.3) } else { rng.uniform(0.3, 0.8) },
            foot_down: stopped.then(|| if rng.unit_f64() < 0.5 { 1.0 } else { -1.0 }),
            backpack: rng.unit_f64() < 0.25,
            refl: [rng.uniform(0.04, 0.6), rng.uniform(0.04, 0.45), rng.uniform(0.1, 0.5)],
        }
    }

    /// Bicycle and rider.
    pub fn body(&self) -> Body {
        let p = Proportions::new(self.height, 0.0, 1.0);
        let [top, bottom, skin] = self.refl;
        let pts = self.bike.points();
        let mut b = self.bike.body();
        // Stopped riders slide forward off the saddle.
        let hip = match self.foot_down {
            Some(_) => add(pts.saddle, [0.12, 0.0, -0.02]),
            None => add(pts.saddle, [0.02, 0.0, 0.07]),
        };
        for (k, side) in [1.0f32, -1.0].into_iter().enumerate() {
            let h0 = add(hip, [0.0, side * p.hip_y, 0.0]);
            let target = match self.foot_down {
                Some(s) if s == side => [hip[0] + 0.12, side * 0.3, 0.08],
                Some(_) => add(pts.bb, [0.17, side * 0.1, 0.08]),
                None => add(pts.pedals[k], [0.0, 0.0, 0.06]),
            };
            let (knee, ankle) = two_link(h0, target, p.thigh, p.shin, [1.0, side * 0.15, 0.4]);
            b.leg(&p, h0, knee, ankle, bottom);
            b.shoe(ankle, 0.06);
        }
        let torso_len = p.shoulder_z - p.hip_z;
        let shoulder_c = pitch_about(add(hip, [0.0, 0.0, torso_len]), hip, self.lean);
        let chest_c = pitch_about(add(hip, [0.0, 0.0, torso_len * 0.5]), hip, self.lean);
        b.push(
            Prim::RoundBox {
                c: chest_c,
                half: [p.chest_half[0], p.chest_half[1], torso_len * 0.5 + 0.05],
                border: 0.06,
                pitch: self.lean,
            },
            top,
        );
        let head_c = pitch_about(add(hip, [0.04, 0.0, torso_len + 0.08 + p.head_r]), hip, self.lean * 0.75);
        b.push(Prim::Capsule { a: shoulder_c, b: head_c, r: 0.055 }, skin);
        b.push(
            Prim::Capsule {
                a: sub(head_c, [0.0, 0.0, p.head_half]),
                b: add(head_c, [0.0, 0.0, p.head_half]),
                r: p.head_r + 0.01,
            },
            skin * 0.7,
        );
        if self.backpack {
            let c = pitch_about(add(hip, [-p.chest_half[0] - 0.08, 0.0, torso_len * 0.62]), hip, self.lean);
            b.push(Prim::RoundBox { c, half: [0.09, 0.15, 0.19], border: 0.04, pitch: self.lean }, top * 0.7 + 0.05);
        }
        for side in [1.0f32, -1.0] {
            let shoulder = pitch_about(
                add(hip, [0.0, side * (p.chest_half[1] + p.arm_r[0] * 0.6), torso_len - 0.02]),
                hip,
                self.lean,
            );
            let grip = add(pts.bar, [0.0, side * (self.bike.bar_half - 0.05), 0.02]);
            let (elbow, hand) = two_link(shoulder, grip, p.upper_arm, p.forearm, [-0.3, side * 0.6, -1.0]);
            b.push(Prim::Capsule { a: shoulder, b: elbow, r: p.arm_r[0] }, top);
            b.push(Prim::Capsule { a: elbow, b: hand, r: p.arm_r[1] }, skin);
        }
        b
    }
}

/// A person walking beside a bicycle, a hand on the handlebar.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pusher {
    /// The bicycle.
    pub bike: Bicycle,
    /// The person.
    pub walker: Walker,
    /// Which side of the bicycle the person walks on (+1 left).
    pub side: f32,
}

impl Pusher {
    /// A random person pushing a bicycle.
    pub fn random(height: f32, rng: &mut Rng) -> Pusher {
        let bike = Bicycle::random(height, 1.85, rng);
        let mut walker = Walker::random(height, 0.0, true, rng);
        walker.carry = if walker.carry == Carry::Umbrella { Carry::Nothing } else { walker.carry };
        walker.stride = walker.stride.min(0.32);
        Pusher { bike, walker, side: if rng.unit_f64() < 0.5 { 1.0 } else { -1.0 } }
    }

    /// Bicycle and person.
    pub fn body(&self) -> Body {
        let pts = self.bike.points();
        let side = self.side;
        let offset = [pts.saddle[0] + 0.25, side * (self.bike.bar_half + 0.2), 0.0];
        let near = sub(add(pts.bar, [0.0, side * (self.bike.bar_half - 0.04), 0.02]), offset);
        let far = sub(add(pts.saddle, [0.05, 0.0, 0.02]), offset);
        let (left, right) = if side > 0.0 { (near, far) } else { (far, near) };
        let walker = Walker { arms: Arms::Reach(left, right), ..self.walker };
        let mut b = self.bike.body();
        b.extend(walker.body().moved(offset));
        b
    }
}

/// A pram: four wheels, a chassis, a bassinet with a hood, a handle at the
/// back (x < 0). Returns the body and the handle's height above the ground.
pub fn pram(rng: &mut Rng) -> (Body, f32) {
    let mut b = Body::default();
    let refl = rng.uniform(0.05, 0.5);
    let (hl, hw) = (rng.uniform(0.34, 0.42), rng.uniform(0.2, 0.25));
    let wheel = rng.uniform(0.1, 0.15);
    for (sx, sy) in [(-1.0f32, -1.0f32), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
        b.push(Prim::Disc { c: [sx * (hl - 0.05), sy * (hw + 0.02), wheel], r: wheel, half_width: 0.02 }, 0.06);
    }
    let basket_z = wheel + rng.uniform(0.35, 0.45);
    b.push(Prim::RoundBox { c: [0.0, 0.0, basket_z], half: [hl, hw, 0.17], border: 0.06, pitch: 0.0 }, refl);
    b.push(
        Prim::RoundBox { c: [-hl * 0.45, 0.0, basket_z + 0.22], half: [hl * 0.5, hw, 0.1], border: 0.06, pitch: -0.3 },
        refl * 0.8,
    );
    let handle = [-hl - 0.25, 0.0, basket_z + 0.38];
    b.push(Prim::Capsule { a: add(handle, [0.0, -hw, 0.0]), b: add(handle, [0.0, hw, 0.0]), r: 0.018 }, 0.1);
    for sy in [-1.0f32, 1.0] {
        let h = add(handle, [0.0, sy * (hw - 0.02), 0.0]);
        let (back, front) = ([-hl * 0.6, sy * hw, basket_z - 0.12], [hl * 0.6, sy * hw, basket_z - 0.12]);
        b.push(Prim::Capsule { a: h, b: back, r: 0.015 }, 0.25);
        b.push(Prim::Capsule { a: back, b: [-(hl - 0.05), sy * hw, wheel], r: 0.015 }, 0.25);
        b.push(Prim::Capsule { a: front, b: [hl - 0.05, sy * hw, wheel], r: 0.015 }, 0.25);
    }
    (b, handle[2])
}

/// A person pushing a pram from behind: the person's body and the pram's,
/// each settled, and the pram's centre ahead of the person's along the
/// heading that leaves their boxes `gap` apart.
pub fn pram_pusher(walker: Walker, gap: f32, rng: &mut Rng) -> (Body, Body, f32) {
    let (pram_body, handle_z) = pram(rng);
    let reach = [0.42 * walker.height / 1.75, 0.0, handle_z.min(walker.height * 0.6)];
    let hands = (add(reach, [0.0, 0.18, 0.0]), add(reach, [0.0, -0.18, 0.0]));
    let person = Walker { arms: Arms::Reach(hands.0, hands.1), stride: walker.stride.min(0.3), ..walker };
    let person = person.body().settled();
    let pram_body = pram_body.settled();
    let (_, hi_p) = person.bounds();
    let (lo_c, _) = pram_body.bounds();
    let along = hi_p[0] + 2.0 * SIDE_MARGIN + gap - lo_c[0];
    (person, pram_body, along)
}

/// The kinds of person a street scene holds, by KITTI class.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Person {
    /// Walking or standing (Pedestrian).
    Walker(Walker),
    /// Seated (Person_sitting).
    Sitter(Sitter),
    /// Riding or stopped on a bicycle (Cyclist).
    Rider(Rider),
    /// Walking a bicycle (labelled Cyclist: the box holds both).
    Pusher(Pusher),
}

impl Person {
    /// The settled solids.
    pub fn body(&self) -> Body {
        match self {
            Person::Walker(w) => w.body(),
            Person::Sitter(s) => s.body(),
            Person::Rider(r) => r.body(),
            Person::Pusher(p) => p.body(),
        }
        .settled()
    }
}

/// A body for a person of `class` drawn into a box of `size` (l, w, h)
/// fixed beforehand (the street scenes' draws): the body fills the box
/// less the margins, so the label, tightened around it, stays inside the
/// drawn box. `refl` is the base reflectance drawn with the box.
pub fn fitted_person(class: super::ObjectClass, size: [f32; 3], refl: f32, rng: &mut Rng) -> Body {
    use super::ObjectClass as C;
    // 1.5 cm to spare on each side, so the rounded-up label box stays in
    // the drawn one.
    let half = [size[0] / 2.0 - SIDE_MARGIN - 0.015, size[1] / 2.0 - SIDE_MARGIN - 0.015];
    let height = size[2] - TOP_MARGIN - 0.01;
    let person = match class {
        C::Cyclist => {
            let stopped = rng.unit_f64() < 0.2;
            Person::Rider(Rider::random(rng.uniform(1.6, 1.9), 2.0 * half[0], stopped, rng))
        }
        C::PersonSitting => Person::Sitter(Sitter::random(rng.uniform(1.55, 1.9), rng)),
        _ => {
            let mut w = Walker::random(height - BOTTOM_GAP, 0.0, rng.unit_f64() < 0.65, rng);
            if w.carry == Carry::Umbrella {
                w.carry = Carry::Nothing;
            }
            Person::Walker(w)
        }
    };
    let mut body = person.body();
    for (_, r) in &mut body.solids {
        // The scene's drawn reflectance sets the main tone.
        if *r > 0.1 {
            *r = (0.5 * *r + 0.5 * refl).clamp(0.02, 0.9);
        }
    }
    body.fitted(half, height)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn extent(b: &Body) -> V3 {
        let (lo, hi) = b.bounds();
        sub(hi, lo)
    }

    #[test]
    fn walker_is_person_sized_and_walks_with_legs_apart() {
        let mut rng = Rng::new(1);
        let mut w = Walker::random(1.75, 0.0, true, &mut rng);
        w.carry = Carry::Nothing;
        w.arms = Arms::Swing;
        w.stride = 0.4;
        w.phase = FRAC_PI_2;
        let walking = Person::Walker(w).body();
        let standing = Person::Walker(Walker { stride: 0.0, ..w }).body();
        let (ew, es) = (extent(&walking), extent(&standing));
        assert!((1.6..1.8).contains(&es[2]), "standing height {}", es[2]);
        assert!((0.4..0.7).contains(&es[1]), "shoulder width {}", es[1]);
        assert!(es[0] < 0.45, "standing depth {}", es[0]);
        // A stride puts the feet half a metre or more apart.
        assert!(ew[0] > es[0] + 0.3, "walking {} vs standing {}", ew[0], es[0]);
        let (lo, _) = walking.bounds();
        assert!((lo[2] - BOTTOM_GAP).abs() < 1e-5);
    }

    #[test]
    fn children_are_smaller_with_bigger_heads() {
        let mut rng = Rng::new(2);
        let child = Walker { carry: Carry::Nothing, ..Walker::random(1.1, 1.0, false, &mut rng) };
        let e = extent(&Person::Walker(child).body());
        assert!((1.0..1.2).contains(&e[2]), "{e:?}");
        assert!(Proportions::new(1.1, 1.0, 1.0).head_r / 1.1 > Proportions::new(1.75, 0.0, 1.0).head_r / 1.75);
    }

    #[test]
    fn carried_things_widen_the_box() {
        let mut rng = Rng::new(3);
        let base = Walker {
            carry: Carry::Nothing,
            arms: Arms::Swing,
            stride: 0.0,
            ..Walker::random(1.7, 0.0, false, &mut rng)
        };
        let plain = extent(&Person::Walker(base).body());
        let pack = extent(&Person::Walker(Walker { carry: Carry::Backpack, ..base }).body());
        let umbrella = extent(&Person::Walker(Walker { carry: Carry::Umbrella, ..base }).body());
        assert!(pack[0] > plain[0] + 0.1, "{pack:?} {plain:?}");
        assert!(umbrella[1] > 0.9 && umbrella[2] > plain[2] + 0.2, "{umbrella:?}");
    }

    #[test]
    fn cyclists_and_pushers_are_bicycle_long() {
        let mut rng = Rng::new(4);
        for stopped in [false, true] {
            let r = Rider::random(1.78, 1.8, stopped, &mut rng);
            let e = extent(&Person::Rider(r).body());
            assert!((1.55..1.9).contains(&e[0]), "length {e:?}");
            assert!((1.3..1.95).contains(&e[2]), "height {e:?}");
            assert!(e[1] < if stopped { 0.95 } else { 0.75 }, "width {e:?}");
        }
        let p = Pusher::random(1.75, &mut rng);
        let e = extent(&Person::Pusher(p).body());
        assert!(e[1] > 0.8 && e[1] < 1.3 && e[0] > 1.5, "{e:?}");
        let s = Sitter::random(1.75, &mut rng);
        let e = extent(&Person::Sitter(s).body());
        assert!((1.05..1.45).contains(&e[2]) && e[0] < 1.0, "{e:?}");
    }

    #[test]
    fn fitted_bodies_stay_inside_the_drawn_box() {
        use super::super::ObjectClass as C;
        let mut rng = Rng::new(5);
        for k in 0..200 {
            let (class, size) = match k % 3 {
                0 => (C::Pedestrian, [rng.uniform(0.5, 0.95), rng.uniform(0.45, 0.7), rng.uniform(1.45, 1.95)]),
                1 => (C::Cyclist, [rng.uniform(1.5, 1.9), rng.uniform(0.5, 0.8), rng.uniform(1.6, 1.85)]),
                _ => (C::PersonSitting, [rng.uniform(0.6, 1.0), rng.uniform(0.5, 0.7), rng.uniform(1.0, 1.35)]),
            };
            let body = fitted_person(class, size, 0.3, &mut rng);
            let tight = body.box_size();
            for i in 0..3 {
                assert!(tight[i] <= size[i] + 1e-4, "{class:?} {tight:?} in {size:?}");
            }
            let (lo, hi) = body.bounds();
            assert!((lo[0] + hi[0]).abs() < 1e-3 && (lo[1] + hi[1]).abs() < 1e-3);
            assert!(lo[2] >= BOTTOM_GAP - 1e-4);
        }
    }

    #[test]
    fn pram_leads_its_pusher() {
        let mut rng = Rng::new(6);
        let w = Walker::random(1.7, 0.0, true, &mut rng);
        let (person, pram, along) = pram_pusher(w, 0.05, &mut rng);
        let (lp, hp) = person.bounds();
        let (lc, hc) = pram.bounds();
        // The boxes, margins included, are `gap` apart.
        assert!((along + lc[0] - SIDE_MARGIN - (hp[0] + SIDE_MARGIN) - 0.05).abs() < 1e-4);
        assert!(hc[2] > 0.8 && hc[2] < 1.3 && lp[2] < 0.1);
    }
}
