//! Scenes: a ground plane, labelled objects of every KITTI class and
//! unlabelled clutter, placed the way streets look.

use parry3d::math::{Pose, Rot3, Vector};
use parry3d::shape::SharedShape;

use super::groups;
use super::people::{self, Body};
use super::roadside;
use crate::rng::Rng;

/// The KITTI object classes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ObjectClass {
    /// Passenger car.
    Car,
    /// Van or minibus.
    Van,
    /// Truck or lorry.
    Truck,
    /// Walking person.
    Pedestrian,
    /// Seated person.
    PersonSitting,
    /// Bicycle with rider (or a person walking a bicycle).
    Cyclist,
    /// Tram.
    Tram,
    /// Anything else: bins, debris, trailers.
    Misc,
}

impl ObjectClass {
    /// All classes.
    pub const ALL: [ObjectClass; 8] = [
        ObjectClass::Car,
        ObjectClass::Van,
        ObjectClass::Truck,
        ObjectClass::Pedestrian,
        ObjectClass::PersonSitting,
        ObjectClass::Cyclist,
        ObjectClass::Tram,
        ObjectClass::Misc,
    ];

    /// Pedestrians, seated persons and cyclists: the classes with bodies.
    pub fn is_person(self) -> bool {
        matches!(self, ObjectClass::Pedestrian | ObjectClass::PersonSitting | ObjectClass::Cyclist)
    }

    /// The class name as KITTI's `label_2` files spell it.
    pub fn kitti_name(self) -> &'static str {
        match self {
            ObjectClass::Car => "Car",
            ObjectClass::Van => "Van",
            ObjectClass::Truck => "Truck",
            ObjectClass::Pedestrian => "Pedestrian",
            ObjectClass::PersonSitting => "Person_sitting",
            ObjectClass::Cyclist => "Cyclist",
            ObjectClass::Tram => "Tram",
            ObjectClass::Misc => "Misc",
        }
    }
}

/// One solid of the scene in the velodyne frame.
#[derive(Clone)]
pub struct Part {
    /// The solid, in its own frame.
    pub shape: SharedShape,
    /// Where it stands.
    pub pose: Pose,
    /// Surface reflectance in [0, 1] at normal incidence.
    pub reflectance: f32,
}

impl std::fmt::Debug for Part {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Part").field("shape", &self.shape.shape_type()).field("pose", &self.pose).finish()
    }
}

/// A labelled object: its parts and its 3D box.
#[derive(Debug, Clone)]
pub struct SimObject {
    /// KITTI class.
    pub class: ObjectClass,
    /// Centre of the box's bottom face (velodyne frame, m).
    pub bottom_center: [f32; 3],
    /// Box length (along the heading), width and height (m).
    pub size: [f32; 3],
    /// Heading about the velodyne z axis (radians, 0 = +x).
    pub yaw: f32,
    /// The solids; all of them lie strictly inside the box.
    pub parts: Vec<Part>,
}

/// How the simulator builds people.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Bodies {
    /// Articulated bodies: torso, head, arms, legs apart when walking,
    /// children, bags, umbrellas; cyclists as a rider on a bicycle with
    /// tyre rings and frame tubes; seated persons on chairs. Their label
    /// boxes are tight (the body plus 7 cm on each side, 3 cm on top).
    #[default]
    Articulated,
    /// The first simulator's people: three capsules and a ball for a
    /// pedestrian, a slab and a capsule for a cyclist, inset 10 cm in their
    /// drawn boxes. Scenes are those of the releases before the articulated
    /// bodies, bit for bit.
    Capsules,
}

impl Bodies {
    /// The name `simulate(bodies=...)` takes.
    pub fn name(self) -> &'static str {
        match self {
            Bodies::Articulated => "articulated",
            Bodies::Capsules => "capsules",
        }
    }

    /// The variant of a name, if any.
    pub fn from_name(name: &str) -> Option<Bodies> {
        match name {
            "articulated" => Some(Bodies::Articulated),
            "capsules" => Some(Bodies::Capsules),
            _ => None,
        }
    }
}

/// The ground: `z = offset + slope_x * x + slope_y * y` (velodyne frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ground {
    /// Height of the ground under the sensor (minus the mount height).
    pub offset: f32,
    /// dz/dx.
    pub slope_x: f32,
    /// dz/dy.
    pub slope_y: f32,
    /// Reflectance of the road surface.
    pub reflectance: f32,
}

impl Ground {
    /// The ground height at `(x, y)`.
    pub fn height(&self, x: f32, y: f32) -> f32 {
        self.offset + self.slope_x * x + self.slope_y * y
    }
}

/// Everything the sensor can see.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The ground plane.
    pub ground: Ground,
    /// Labelled objects; their index is their instance id.
    pub objects: Vec<SimObject>,
    /// Unlabelled solids: walls, poles, trees.
    pub clutter: Vec<Part>,
}

/// What a generated scene holds.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneConfig {
    /// Mount height of the sensor (m); the ground lies this far below it.
    pub sensor_height: f32,
    /// Largest ground slope (dz/dx and dz/dy are drawn within ±this).
    pub max_slope: f32,
    /// Objects are placed between these ranges from the sensor (m).
    pub min_range: f32,
    /// See `min_range`.
    pub max_range: f32,
    /// Parked cars, vans and trucks per side of the road (upper bound).
    pub parked_per_side: usize,
    /// Vehicles driving on the road.
    pub moving_vehicles: usize,
    /// Groups of pedestrians walking side by side.
    pub pedestrian_groups: usize,
    /// Cyclists, seated persons and misc objects.
    pub others: usize,
    /// Crowds: 4 to 16 pedestrians standing or walking close together, on a
    /// sidewalk or crossing the road, a few tens of centimetres apart (a
    /// tram stop, a crossing, a school group). Their segments merge at any
    /// threshold that keeps a distant person whole. 0 (the default) keeps
    /// older seeds' scenes unchanged.
    pub crowds: usize,
    /// Groups of people as they stand and walk, 5-40 m from the sensor:
    /// shoulder to shoulder (bodies 0.16-0.6 m apart), in a ring, queueing
    /// at a crossing, a cyclist stopped beside pedestrians, a person walking
    /// a bicycle or pushing a pram with company, cyclists side by side,
    /// seated persons in a row. Adults and children, with bags and
    /// umbrellas. Placed after every other object: 0 (the default) keeps
    /// the rest of the scene unchanged.
    pub people_groups: usize,
    /// How people are built (see [`Bodies`]).
    pub bodies: Bodies,
    /// Add walls, poles and trees (for raw-scan use).
    pub clutter: bool,
    /// Raise the sidewalks behind the parking lanes by `CURB_HEIGHT` (0.15 m):
    /// curbs, the case a single ground plane gets wrong. Objects standing on
    /// a sidewalk are raised with it. Off by default, which keeps older
    /// seeds' scenes unchanged.
    pub curbs: bool,
    /// Gentle road bumps (unevenness): this many spherical caps 8-15 cm
    /// high and about 6 m across, on the road away from every object. 0 (the
    /// default) keeps older seeds' scenes unchanged.
    pub bumps: usize,
    /// Streets as they crowd a scan: hedges (bumpy rows of shrubs, 0.8-2 m
    /// high) and fences (thin panels or post-and-rail) right behind the
    /// parked rows, 0.1-0.5 m from the nearest car; extra rows of cars
    /// parked bumper to bumper (0.2-0.8 m apart); pedestrians standing
    /// 0.2-0.6 m beside parked cars and cyclists. Hedges and fences are
    /// unlabelled clutter, at least 0.1 m from every label box. Drawn from
    /// a stream of their own: off (the default) keeps older seeds' scenes
    /// unchanged.
    pub roadside: bool,
}

impl Default for SceneConfig {
    fn default() -> Self {
        SceneConfig {
            sensor_height: 1.73,
            max_slope: 0.01,
            min_range: 5.0,
            max_range: 60.0,
            parked_per_side: 8,
            moving_vehicles: 4,
            pedestrian_groups: 3,
            others: 4,
            crowds: 0,
            people_groups: 0,
            bodies: Bodies::Articulated,
            clutter: false,
            curbs: false,
            bumps: 0,
            roadside: false,
        }
    }
}

pub(super) const HALF_ROAD: f32 = 5.5;
pub(super) const PARKING: f32 = 2.4;
/// The middle of the sidewalks' walking lane (distance from the road's centre line).
pub(super) const WALK_Y: f32 = HALF_ROAD + PARKING + 1.5;
/// The stream of `generate`'s body draws for the people whose boxes the
/// street's own draws fix: apart from the main stream, so that people's
/// bodies move nothing else.
const BODY_STREAM: u64 = 0x5EED_B0D1;
/// The stream of [`SceneConfig::roadside`]'s draws, apart from the main one
/// so that turning it on adds to a scene without moving what was there.
const ROADSIDE_STREAM: u64 = 0x5EED_0AD5;

/// Height of the raised sidewalks of [`SceneConfig::curbs`] above the road (m).
pub const CURB_HEIGHT: f32 = 0.15;
/// Distance of the curb from the road's centre line (m): just behind the
/// parking lanes, so parked cars stay on the road.
pub const CURB_Y: f32 = HALF_ROAD + PARKING + 0.3;

/// A random street scene, fully determined by `seed`.
pub fn generate(cfg: &SceneConfig, seed: u64) -> Scene {
    let mut rng = Rng::new(seed);
    let s = cfg.max_slope;
    let ground = Ground {
        offset: -cfg.sensor_height,
        slope_x: rng.uniform(-s, s),
        slope_y: rng.uniform(-s, s),
        reflectance: rng.uniform(0.15, 0.35),
    };
    let mut placer =
        Placer { cfg, ground, objects: Vec::new(), footprints: Vec::new(), body_rng: Rng::for_item(seed, BODY_STREAM) };
    let side_y = HALF_ROAD + PARKING / 2.0;
    for side in [-1.0f32, 1.0] {
        let mut x = -cfg.max_range + rng.uniform(0.0, 8.0);
        let mut placed = 0;
        while x < cfg.max_range && placed < cfg.parked_per_side {
            let class =
                pick(&mut rng, &[(ObjectClass::Car, 0.8), (ObjectClass::Van, 0.13), (ObjectClass::Truck, 0.07)]);
            let size = vehicle_size(class, &mut rng);
            let yaw = if rng.unit_f64() < 0.8 { 0.0 } else { std::f32::consts::PI } + rng.uniform(-0.08, 0.08);
            let cx = x + size[0] / 2.0;
            if placer.try_place(class, [cx, side * side_y + rng.uniform(-0.2, 0.2)], size, yaw, &mut rng) {
                placed += 1;
            }
            // Parked rows leave small gaps: the hard case for clustering.
            x = cx
                + size[0] / 2.0
                + rng.uniform(0.5, 3.5)
                + if rng.unit_f64() < 0.35 { rng.uniform(3.0, 15.0) } else { 0.0 };
        }
    }
    for _ in 0..cfg.moving_vehicles {
        let class = pick(
            &mut rng,
            &[(ObjectClass::Car, 0.7), (ObjectClass::Van, 0.12), (ObjectClass::Truck, 0.1), (ObjectClass::Tram, 0.08)],
        );
        let size = vehicle_size(class, &mut rng);
        let lane = if rng.unit_f64() < 0.5 { -1.75 } else { 1.75 };
        let yaw = if lane > 0.0 { std::f32::consts::PI } else { 0.0 } + rng.uniform(-0.05, 0.05);
        let x = rng.uniform(-cfg.max_range, cfg.max_range);
        placer.try_place(class, [x, lane + rng.uniform(-0.3, 0.3)], size, yaw, &mut rng);
    }
    let walk_y = WALK_Y;
    for _ in 0..cfg.pedestrian_groups {
        let side = if rng.unit_f64() < 0.5 { -1.0 } else { 1.0 };
        let x0 = rng.uniform(-cfg.max_range, cfg.max_range);
        let yaw = if rng.unit_f64() < 0.5 { 0.0 } else { std::f32::consts::PI } + rng.uniform(-0.3, 0.3);
        let members = 1 + rng.below(3) as usize;
        let mut y = side * walk_y - 0.7 * (members as f32 - 1.0) / 2.0;
        for _ in 0..members {
            let size = [rng.uniform(0.6, 0.95), rng.uniform(0.5, 0.7), rng.uniform(1.5, 1.95)];
            placer.try_place(ObjectClass::Pedestrian, [x0 + rng.uniform(-0.3, 0.3), y], size, yaw, &mut rng);
            // Side by side: boxes nearly touching, the case that merges at 0.5 m.
            y += size[1] + rng.uniform(0.3, 1.2);
        }
    }
    for _ in 0..cfg.others {
        let class = pick(
            &mut rng,
            &[(ObjectClass::Cyclist, 0.45), (ObjectClass::PersonSitting, 0.15), (ObjectClass::Misc, 0.4)],
        );
        let (size, y) = match class {
            ObjectClass::Cyclist => {
                ([rng.uniform(1.5, 1.9), rng.uniform(0.5, 0.8), rng.uniform(1.6, 1.85)], HALF_ROAD - 0.6)
            }
            ObjectClass::PersonSitting => {
                ([rng.uniform(0.6, 1.0), rng.uniform(0.5, 0.7), rng.uniform(1.0, 1.35)], walk_y + 1.5)
            }
            _ => {
                ([rng.uniform(0.5, 2.5), rng.uniform(0.5, 1.5), rng.uniform(0.6, 1.8)], walk_y + rng.uniform(-1.0, 1.5))
            }
        };
        let side = if rng.unit_f64() < 0.5 { -1.0 } else { 1.0 };
        let yaw = if class == ObjectClass::Cyclist {
            if side > 0.0 {
                std::f32::consts::PI
            } else {
                0.0
            }
        } else {
            rng.uniform(-3.1, 3.1)
        };
        let x = rng.uniform(-cfg.max_range, cfg.max_range);
        placer.try_place(class, [x, side * y], size, yaw, &mut rng);
    }
    for _ in 0..cfg.crowds {
        place_crowd(&mut placer, walk_y, &mut rng);
    }
    for _ in 0..cfg.people_groups {
        groups::place_group(&mut placer, &mut rng);
    }
    let mut roadside_rng = Rng::for_item(seed, ROADSIDE_STREAM);
    if cfg.roadside {
        // Before the clutter, so that its trees and poles keep off these
        // objects as they do off the others.
        roadside::place_objects(&mut placer, &mut roadside_rng);
    }
    let objects = placer.objects;
    let mut clutter = if cfg.clutter { clutter(cfg, &ground, &placer.footprints, &mut rng) } else { Vec::new() };
    if cfg.curbs {
        // Drawn after everything else so the random stream, hence the rest
        // of the scene, is the same with and without curbs.
        clutter.extend(sidewalks(&ground));
    }
    if cfg.bumps > 0 {
        // Last again, for the same reason.
        clutter.extend(bumps(cfg, &ground, &placer.footprints, &mut rng));
    }
    if cfg.roadside {
        // Last, once every object's footprint is known: hedges and fences
        // keep clear of all of them.
        clutter.extend(roadside::clutter(cfg, &ground, &placer.footprints, &mut roadside_rng));
    }
    Scene { ground, objects, clutter }
}

/// Pedestrians packed into a disc whose area grows with their number, at
/// about 0.9 m^2 each, so neighbours stand 0.1-1 m apart; a member whose
/// spot is taken gets a few more draws and is otherwise left out.
fn place_crowd(placer: &mut Placer<'_>, walk_y: f32, rng: &mut Rng) {
    // Within 60 % of the range: far crowds behind the parked rows leave
    // few returns, too few for a segment.
    let reach = 0.6 * placer.cfg.max_range;
    let side = if rng.unit_f64() < 0.5 { -1.0 } else { 1.0 };
    let crossing = rng.unit_f64() < 0.5;
    let centre = [
        rng.uniform(-reach, reach),
        if crossing { rng.uniform(-HALF_ROAD + 1.5, HALF_ROAD - 1.5) } else { side * (walk_y + rng.uniform(0.0, 1.5)) },
    ];
    let members = 4 + rng.below(13) as usize;
    let radius = (members as f32 * 0.9 / std::f32::consts::PI).sqrt();
    // Walking crowds share a heading, standing ones face anywhere.
    let heading = if rng.unit_f64() < 0.5 { Some(rng.uniform(-3.1, 3.1)) } else { None };
    for _ in 0..members {
        let size = [rng.uniform(0.5, 0.8), rng.uniform(0.45, 0.65), rng.uniform(1.45, 1.95)];
        let yaw = match heading {
            Some(h) => h + rng.uniform(-0.4, 0.4),
            None => rng.uniform(-3.1, 3.1),
        };
        for _ in 0..4 {
            // 3.1416, not PI: the embedded default.onnx was trained on the
            // crowds this bound draws; another value moves every member.
            #[allow(clippy::approx_constant)]
            let (r, a) = (radius * rng.unit_f64().sqrt() as f32, rng.uniform(-3.1416, 3.1416));
            let xy = [centre[0] + r * a.cos(), centre[1] + r * a.sin()];
            if placer.try_place(ObjectClass::Pedestrian, xy, size, yaw, rng) {
                break;
            }
        }
    }
}

pub(super) fn pick(rng: &mut Rng, weights: &[(ObjectClass, f64)]) -> ObjectClass {
    let total: f64 = weights.iter().map(|w| w.1).sum();
    let mut u = rng.unit_f64() * total;
    for &(c, w) in weights {
        if u < w {
            return c;
        }
        u -= w;
    }
    weights[weights.len() - 1].0
}

/// Box sizes (l, w, h) after the KITTI class statistics.
pub(super) fn vehicle_size(class: ObjectClass, rng: &mut Rng) -> [f32; 3] {
    match class {
        ObjectClass::Van => [rng.uniform(4.4, 5.8), rng.uniform(1.8, 2.1), rng.uniform(1.9, 2.5)],
        ObjectClass::Truck => [rng.uniform(6.5, 12.0), rng.uniform(2.3, 2.6), rng.uniform(2.8, 3.7)],
        ObjectClass::Tram => [rng.uniform(14.0, 20.0), rng.uniform(2.4, 2.7), rng.uniform(3.2, 3.6)],
        _ => [rng.uniform(3.5, 4.8), rng.uniform(1.55, 1.9), rng.uniform(1.4, 1.65)],
    }
}

pub(super) struct Placer<'a> {
    pub(super) cfg: &'a SceneConfig,
    ground: Ground,
    objects: Vec<SimObject>,
    footprints: Vec<Footprint>,
    body_rng: Rng,
}

/// An oriented rectangle on the ground, for overlap tests.
#[derive(Debug, Clone, Copy)]
pub(super) struct Footprint {
    pub(super) c: [f32; 2],
    pub(super) half: [f32; 2],
    pub(super) yaw: f32,
}

impl Footprint {
    pub(super) fn axes(&self) -> [[f32; 2]; 2] {
        let (s, c) = self.yaw.sin_cos();
        [[c, s], [-s, c]]
    }

    /// Separating-axis test on the four edge normals.
    pub(super) fn overlaps(&self, o: &Footprint) -> bool {
        let d = [o.c[0] - self.c[0], o.c[1] - self.c[1]];
        let (a, b) = (self.axes(), o.axes());
        for axis in a.iter().chain(b.iter()) {
            let proj = |f: &Footprint, ax: &[[f32; 2]; 2]| {
                f.half[0] * (ax[0][0] * axis[0] + ax[0][1] * axis[1]).abs()
                    + f.half[1] * (ax[1][0] * axis[0] + ax[1][1] * axis[1]).abs()
            };
            if (d[0] * axis[0] + d[1] * axis[1]).abs() > proj(self, &a) + proj(o, &b) {
                return false;
            }
        }
        true
    }
}

/// Inset of the solids from their label box on every side (m). Keeps every
/// return of an object (range noise included) inside its own box, and the
/// ground (under a sloped road) below it, so boxes recover the ids exactly.
pub(super) const INSET: f32 = 0.1;

impl Placer<'_> {
    pub(super) fn try_place(
        &mut self,
        class: ObjectClass,
        xy: [f32; 2],
        size: [f32; 3],
        yaw: f32,
        rng: &mut Rng,
    ) -> bool {
        let Some((xy, size, yaw, bottom)) = self.admit(xy, size, yaw) else { return false };
        let object = if class.is_person() && self.cfg.bodies == Bodies::Articulated {
            // The one draw the capsule bodies took from the main stream, so
            // that the rest of the scene stays where it was; the body's own
            // draws come from their stream.
            let refl = rng.uniform(0.05, 0.6);
            let body = people::fitted_person(class, size, refl, &mut self.body_rng);
            SimObject::from_body(class, [xy[0], xy[1], bottom], yaw, &body)
        } else {
            SimObject::with_bodies(class, [xy[0], xy[1], bottom], size, yaw, Bodies::Capsules, rng)
        };
        self.objects.push(object);
        true
    }

    /// The objects placed so far, in scene order.
    pub(super) fn objects(&self) -> &[SimObject] {
        &self.objects
    }

    /// Places a person (or a pram) built beforehand, its box tight around
    /// it, centred at `xy`.
    pub(super) fn try_place_body(&mut self, class: ObjectClass, xy: [f32; 2], yaw: f32, body: &Body) -> bool {
        let Some((xy, _, yaw, bottom)) = self.admit(xy, body.box_size(), yaw) else { return false };
        self.objects.push(SimObject::from_body(class, [xy[0], xy[1], bottom], yaw, body));
        true
    }

    /// The quantised box (centre, size, yaw, bottom height) if a box there
    /// is in range and free; its footprint is then taken.
    fn admit(&mut self, xy: [f32; 2], size: [f32; 3], yaw: f32) -> Option<([f32; 2], [f32; 3], f32, f32)> {
        // Labels are written with two decimals: quantise the geometry to
        // them, so the box read back from a file is the box simulated.
        let (xy, size) = (xy.map(centi), size.map(centi));
        let yaw = -std::f32::consts::FRAC_PI_2 - centi(wrap_angle(-yaw - std::f32::consts::FRAC_PI_2));
        let range = (xy[0] * xy[0] + xy[1] * xy[1]).sqrt();
        if range < self.cfg.min_range || range > self.cfg.max_range {
            return None;
        }
        let fp = Footprint { c: xy, half: [size[0] / 2.0, size[1] / 2.0], yaw };
        if self.footprints.iter().any(|f| f.overlaps(&fp)) {
            return None;
        }
        let half_diag = (size[0] * size[0] + size[1] * size[1]).sqrt() / 2.0;
        let slope = self.ground.slope_x.abs().max(self.ground.slope_y.abs()) * std::f32::consts::SQRT_2;
        // On a sidewalk (any part of the footprint beyond the curb), stand on it.
        let (sy, cy) = yaw.sin_cos();
        let y_reach = xy[1].abs() + (size[0] / 2.0 * sy).abs() + (size[1] / 2.0 * cy).abs();
        let curb = if self.cfg.curbs && y_reach > CURB_Y { CURB_HEIGHT } else { 0.0 };
        let bottom = ((self.ground.height(xy[0], xy[1]) + curb + 0.04 + slope * half_diag) * 100.0).ceil() / 100.0;
        self.footprints.push(fp);
        Some((xy, size, yaw, bottom))
    }
}

impl SimObject {
    /// An object of `class` whose box has its bottom centre at
    /// `bottom_center`, size (l, w, h) and heading `yaw`; the solids (drawn
    /// with `rng`) lie inside the box, inset on every side. People get
    /// articulated bodies that fill the box.
    pub fn new(class: ObjectClass, bottom_center: [f32; 3], size: [f32; 3], yaw: f32, rng: &mut Rng) -> SimObject {
        SimObject::with_bodies(class, bottom_center, size, yaw, Bodies::Articulated, rng)
    }

    /// As [`SimObject::new`], people built as `bodies` says; the box is
    /// the one given either way.
    pub fn with_bodies(
        class: ObjectClass,
        bottom_center: [f32; 3],
        size: [f32; 3],
        yaw: f32,
        bodies: Bodies,
        rng: &mut Rng,
    ) -> SimObject {
        let parts = if class.is_person() && bodies == Bodies::Articulated {
            let refl = rng.uniform(0.05, 0.6);
            people::fitted_person(class, size, refl, rng).parts()
        } else {
            build_parts(class, size, rng)
        };
        let pose = box_pose(bottom_center, yaw);
        let parts = parts.into_iter().map(|p| Part { pose: pose * p.pose, ..p }).collect();
        SimObject { class, bottom_center, size, yaw, parts }
    }

    /// An object whose box is tight around `body` (see [`Body::box_size`]),
    /// its bottom centre at `bottom_center`; `body` as its builders leave
    /// it (centred, resting just above z = 0).
    pub fn from_body(class: ObjectClass, bottom_center: [f32; 3], yaw: f32, body: &Body) -> SimObject {
        let pose = box_pose(bottom_center, yaw);
        let parts = body.parts().into_iter().map(|p| Part { pose: pose * p.pose, ..p }).collect();
        SimObject { class, bottom_center, size: body.box_size(), yaw, parts }
    }
}

fn box_pose(bottom_center: [f32; 3], yaw: f32) -> Pose {
    let [x, y, z] = bottom_center;
    Pose::from_parts(Vector::new(x, y, z), Rot3::from_rotation_z(yaw))
}

fn centi(v: f32) -> f32 {
    (v * 100.0).round() / 100.0
}

/// `a` wrapped into `[-pi, pi)`.
pub fn wrap_angle(a: f32) -> f32 {
    let tau = std::f32::consts::TAU;
    (a + std::f32::consts::PI).rem_euclid(tau) - std::f32::consts::PI
}

/// The solids of one object in its box frame (x along the heading, origin at
/// the centre of the bottom face), all inside the box inset by [`INSET`].
fn build_parts(class: ObjectClass, size: [f32; 3], rng: &mut Rng) -> Vec<Part> {
    let [l, w, h] = [size[0] - 2.0 * INSET, size[1] - 2.0 * INSET, size[2] - 2.0 * INSET];
    let refl = rng.uniform(0.05, 0.6);
    let cuboid = |cx: f32, cz: f32, hx: f32, hy: f32, hz: f32, r: f32| Part {
        shape: SharedShape::cuboid(hx, hy, hz),
        pose: Pose::translation(cx, 0.0, INSET + cz),
        reflectance: r,
    };
    let capsule = |cx: f32, cy: f32, z0: f32, z1: f32, r: f32, refl: f32| Part {
        shape: SharedShape::capsule_z((z1 - z0 - 2.0 * r).max(0.01) / 2.0, r),
        pose: Pose::translation(cx, cy, INSET + (z0 + z1) / 2.0),
        reflectance: refl,
    };
    match class {
        ObjectClass::Car => {
            // Body, then a shorter cabin set back: the silhouette that makes
            // the scan of a car an L with a step, not a cuboid.
            let body_h = h * 0.55;
            let wheel = (body_h * 0.35).min(0.3);
            let cabin_l = l * rng.uniform(0.45, 0.6);
            vec![
                cuboid(0.0, wheel + (body_h - wheel) / 2.0, l / 2.0, w / 2.0, (body_h - wheel) / 2.0, refl),
                cuboid(-l * 0.05, body_h + (h - body_h) / 2.0, cabin_l / 2.0, w * 0.42, (h - body_h) / 2.0, refl * 0.5),
            ]
            .into_iter()
            .chain(wheels(l, w, wheel))
            .collect()
        }
        ObjectClass::Van => {
            let hood = l * 0.15;
            vec![
                cuboid(-hood / 2.0, 0.3 + (h - 0.3) / 2.0, (l - hood) / 2.0, w / 2.0, (h - 0.3) / 2.0, refl),
                cuboid(l / 2.0 - hood / 2.0, 0.3 + h * 0.25, hood / 2.0, w / 2.0, h * 0.25, refl),
            ]
            .into_iter()
            .chain(wheels(l, w, 0.3))
            .collect()
        }
        ObjectClass::Truck => {
            let cab = 2.2f32.min(l * 0.3);
            let gap = 0.3;
            let cargo = l - cab - gap;
            vec![
                cuboid(
                    l / 2.0 - cab / 2.0,
                    0.45 + (h * 0.8 - 0.45) / 2.0,
                    cab / 2.0,
                    w / 2.0,
                    (h * 0.8 - 0.45) / 2.0,
                    refl,
                ),
                cuboid(
                    -l / 2.0 + cargo / 2.0,
                    0.9 + (h - 0.9) / 2.0,
                    cargo / 2.0,
                    w / 2.0,
                    (h - 0.9) / 2.0,
                    refl * 0.8,
                ),
            ]
            .into_iter()
            .chain(wheels(l, w, 0.45))
            .collect()
        }
        ObjectClass::Tram => vec![cuboid(0.0, 0.4 + (h - 0.4) / 2.0, l / 2.0, w / 2.0, (h - 0.4) / 2.0, refl)],
        ObjectClass::Pedestrian => {
            let r = (w / 2.0).min(0.2);
            vec![
                capsule(0.0, 0.0, h * 0.45, h * 0.85, r, refl),
                capsule(0.0, -r * 0.5, 0.0, h * 0.5, r * 0.5, refl),
                capsule(0.0, r * 0.5, 0.0, h * 0.5, r * 0.5, refl),
                Part {
                    shape: SharedShape::ball(0.11f32.min(h * 0.07)),
                    pose: Pose::translation(0.0, 0.0, INSET + h * 0.92),
                    reflectance: refl,
                },
            ]
        }
        ObjectClass::PersonSitting => vec![
            capsule(-l * 0.2, 0.0, h * 0.35, h * 0.9, (w / 2.0).min(0.2), refl),
            cuboid(l * 0.1, h * 0.2, l * 0.35, w * 0.45, h * 0.2, refl),
        ],
        ObjectClass::Cyclist => vec![
            cuboid(0.0, 0.35, l / 2.0, 0.04f32.min(w / 2.0), 0.3, refl * 0.5),
            capsule(-l * 0.1, 0.0, h * 0.45, h * 0.95, (w / 2.0).min(0.2), refl),
        ],
        ObjectClass::Misc => vec![cuboid(0.0, h / 2.0, l / 2.0, w / 2.0, h / 2.0, refl)],
    }
}

/// Four wheels as vertical-disc cylinders at the corners of the body.
fn wheels(l: f32, w: f32, r: f32) -> Vec<Part> {
    let mut out = Vec::with_capacity(4);
    for sx in [-1.0f32, 1.0] {
        for sy in [-1.0f32, 1.0] {
            // Parry's cylinder stands along y, which is already the axle.
            out.push(Part {
                shape: SharedShape::cylinder(0.1, r),
                pose: Pose::translation(sx * (l / 2.0 - r - 0.2), sy * (w / 2.0 - 0.1), INSET + r),
                reflectance: 0.05,
            });
        }
    }
    out
}

/// Two slabs whose tops run `CURB_HEIGHT` (0.15 m) above the (sloped) road plane,
/// from the curbs outwards, as far as the sensor reaches.
fn sidewalks(ground: &Ground) -> Vec<Part> {
    let n = Vector::new(-ground.slope_x, -ground.slope_y, 1.0).normalize();
    let rot = Rot3::from_rotation_arc(Vector::Z, n);
    let (hx, hy, hz) = (130.0f32, 30.0f32, 0.4f32);
    [-1.0f32, 1.0]
        .iter()
        .map(|&side| {
            let cy = side * (CURB_Y + hy);
            let top = Vector::new(0.0, cy, ground.height(0.0, cy) + CURB_HEIGHT);
            Part {
                shape: SharedShape::cuboid(hx, hy, hz),
                pose: Pose::from_parts(top - n * hz, rot),
                reflectance: ground.reflectance * 1.3,
            }
        })
        .collect()
}

/// Road bumps: caps of large balls just breaking through the road plane
/// (a cap of height h on a ball of radius R is sqrt(2 R h) wide), placed on
/// the road where no object stands.
fn bumps(cfg: &SceneConfig, ground: &Ground, taken: &[Footprint], rng: &mut Rng) -> Vec<Part> {
    let mut out = Vec::new();
    let mut tries = 0;
    while out.len() < cfg.bumps && tries < 50 * cfg.bumps {
        tries += 1;
        let (h, radius) = (rng.uniform(0.08, 0.15), 40.0f32);
        let half = (2.0 * radius * h).sqrt();
        let xy = [rng.uniform(-cfg.max_range, cfg.max_range), rng.uniform(-HALF_ROAD + half, HALF_ROAD - half)];
        let fp = Footprint { c: xy, half: [half + 0.3, half + 0.3], yaw: 0.0 };
        if taken.iter().any(|f| f.overlaps(&fp)) || (xy[0] * xy[0] + xy[1] * xy[1]).sqrt() < 4.0 {
            continue;
        }
        let z = ground.height(xy[0], xy[1]) + h - radius;
        out.push(Part {
            shape: SharedShape::ball(radius),
            pose: Pose::translation(xy[0], xy[1], z),
            reflectance: ground.reflectance,
        });
    }
    out
}

/// Walls behind the sidewalks, poles and trees between the objects.
fn clutter(cfg: &SceneConfig, ground: &Ground, taken: &[Footprint], rng: &mut Rng) -> Vec<Part> {
    let mut out = Vec::new();
    let wall_y = HALF_ROAD + PARKING + 6.0;
    for side in [-1.0f32, 1.0] {
        let mut x = -cfg.max_range;
        while x < cfg.max_range {
            let len = rng.uniform(8.0, 30.0);
            let h = rng.uniform(2.5, 12.0);
            let y = side * (wall_y + rng.uniform(0.0, 4.0));
            let z = ground.height(x + len / 2.0, y) - 0.5;
            out.push(Part {
                shape: SharedShape::cuboid(len / 2.0, 0.3, (h + 0.5) / 2.0),
                pose: Pose::translation(x + len / 2.0, y, z + (h + 0.5) / 2.0),
                reflectance: rng.uniform(0.1, 0.5),
            });
            x += len + rng.uniform(1.0, 10.0);
        }
    }
    for _ in 0..24 {
        let side = if rng.unit_f64() < 0.5 { -1.0 } else { 1.0 };
        let xy = [rng.uniform(-cfg.max_range, cfg.max_range), side * (HALF_ROAD + PARKING + rng.uniform(0.3, 4.5))];
        let fp = Footprint { c: xy, half: [1.6, 1.6], yaw: 0.0 };
        if taken.iter().any(|f| f.overlaps(&fp)) {
            continue;
        }
        let z = ground.height(xy[0], xy[1]) - 0.3;
        let tree = rng.unit_f64() < 0.5;
        let (h, r) = if tree { (rng.uniform(2.0, 3.5), 0.15) } else { (rng.uniform(3.0, 7.0), 0.07) };
        let upright = Rot3::from_rotation_x(std::f32::consts::FRAC_PI_2);
        out.push(Part {
            shape: SharedShape::cylinder((h + 0.3) / 2.0, r),
            pose: Pose::from_parts(Vector::new(xy[0], xy[1], z + (h + 0.3) / 2.0), upright),
            reflectance: rng.uniform(0.1, 0.4),
        });
        if tree {
            out.push(Part {
                shape: SharedShape::ball(rng.uniform(1.0, 1.5)),
                pose: Pose::translation(xy[0], xy[1], z + h + 1.0),
                reflectance: rng.uniform(0.05, 0.3),
            });
        }
    }
    out
}
