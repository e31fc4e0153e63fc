//! Groups of people as streets hold them ([`SceneConfig::people_groups`]):
//! side by side, in a ring, queueing at a crossing, a cyclist stopped
//! beside pedestrians, a person walking a bicycle or pushing a pram with
//! company, cyclists riding two abreast, seated persons in a row. Members
//! stand 0.16-0.6 m apart (body to body), the case where Euclidean
//! clustering joins them at any threshold that keeps a distant person whole.
//!
//! [`SceneConfig::people_groups`]: super::SceneConfig::people_groups

use std::f32::consts::{FRAC_PI_2, PI, TAU};

use super::people::{pram_pusher, Body, Person, Pusher, Rider, Sitter, Walker, SIDE_MARGIN};
use super::scene::{ObjectClass, Placer, CURB_Y, HALF_ROAD, INSET, PARKING, WALK_Y};
use crate::rng::Rng;

/// Group centres lie this far from the sensor (m).
pub const GROUP_RANGE: (f32, f32) = (5.0, 40.0);

/// Body-to-body gaps between neighbours (m). The lower bound is what two
/// label boxes (7 cm around each body) need not to overlap.
pub const GAP: (f32, f32) = (2.0 * SIDE_MARGIN + 0.02, 0.6);

/// The layouts of [`place_group`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// Two to five people walking or standing side by side.
    Row,
    /// Three to six people standing in a ring, facing its centre.
    Ring,
    /// Three to eight people waiting at the curb of a crossing, facing
    /// the road, in one or two rows.
    Queue,
    /// A cyclist stopped at a crossing, a foot down, among one to three
    /// waiting pedestrians.
    CyclistStop,
    /// A person walking a bicycle, with up to two people beside.
    Pushing,
    /// A person pushing a pram, with a child or an adult beside.
    Pram,
    /// Two cyclists riding side by side.
    Riders,
    /// Two to four seated persons in a row.
    Seated,
}

impl Layout {
    const WEIGHTS: [(Layout, f64); 8] = [
        (Layout::Row, 0.26),
        (Layout::Ring, 0.12),
        (Layout::Queue, 0.2),
        (Layout::CyclistStop, 0.14),
        (Layout::Pushing, 0.08),
        (Layout::Pram, 0.08),
        (Layout::Riders, 0.06),
        (Layout::Seated, 0.06),
    ];

    fn draw(rng: &mut Rng) -> Layout {
        let mut u = rng.unit_f64();
        for (l, w) in Layout::WEIGHTS {
            if u < w {
                return l;
            }
            u -= w;
        }
        Layout::Row
    }
}

/// An adult's or a child's height and child factor.
fn stature(rng: &mut Rng, child_share: f64) -> (f32, f32) {
    if rng.unit_f64() < child_share {
        let h = rng.uniform(0.95, 1.45);
        (h, ((1.45 - h) / 0.5).clamp(0.0, 1.0))
    } else {
        ((1.72 + 0.08 * rng.normal()).clamp(1.5, 1.98), 0.0)
    }
}

fn walker(rng: &mut Rng, walking: bool, child_share: f64) -> Walker {
    let (h, child) = stature(rng, child_share);
    Walker::random(h, child, walking, rng)
}

/// One member: its class, body and heading offset from the group's.
struct Member {
    class: ObjectClass,
    body: Body,
    turn: f32,
}

impl Member {
    fn person(p: Person, turn: f32) -> Member {
        let class = match p {
            Person::Walker(_) => ObjectClass::Pedestrian,
            Person::Sitter(_) => ObjectClass::PersonSitting,
            Person::Rider(_) | Person::Pusher(_) => ObjectClass::Cyclist,
        };
        Member { class, body: p.body(), turn }
    }

    /// Half the member's box extent along the group's row axis (its left).
    fn half_across(&self) -> f32 {
        let [l, w, _] = self.body.box_size();
        (l / 2.0 * self.turn.sin()).abs() + (w / 2.0 * self.turn.cos()).abs()
    }

    /// Half the member's box extent along the group's heading.
    fn half_along(&self) -> f32 {
        let [l, w, _] = self.body.box_size();
        (l / 2.0 * self.turn.cos()).abs() + (w / 2.0 * self.turn.sin()).abs()
    }
}

/// Offsets across the row (to the left) of members side by side, `gap`
/// drawn per pair, centred on 0.
fn row_offsets(members: &[Member], rng: &mut Rng) -> Vec<f32> {
    let mut out = Vec::with_capacity(members.len());
    let mut v = 0.0;
    for (k, m) in members.iter().enumerate() {
        if k > 0 {
            v += members[k - 1].half_across() + rng.uniform(GAP.0, GAP.1) + m.half_across();
        }
        out.push(v);
    }
    let mid = (out.first().copied().unwrap_or(0.0) + out.last().copied().unwrap_or(0.0)) / 2.0;
    out.iter().map(|v| v - mid).collect()
}

/// Where a group stands: its centre and heading.
fn site(placer: &Placer<'_>, where_: Where, rng: &mut Rng) -> ([f32; 2], f32) {
    let side = if rng.unit_f64() < 0.5 { -1.0f32 } else { 1.0 };
    let along = if rng.unit_f64() < 0.5 { 0.0 } else { PI };
    let (y, heading) = match where_ {
        Where::Sidewalk => (side * (WALK_Y + rng.uniform(-1.0, 1.5)), along + rng.uniform(-0.15, 0.15)),
        Where::Crossing => (
            rng.uniform(-HALF_ROAD + 1.0, HALF_ROAD - 1.0),
            if rng.unit_f64() < 0.5 { FRAC_PI_2 } else { -FRAC_PI_2 } + rng.uniform(-0.15, 0.15),
        ),
        // At the curb, facing the road.
        Where::Curb => (side * (CURB_Y + rng.uniform(0.35, 0.9)), -side * FRAC_PI_2 + rng.uniform(-0.1, 0.1)),
        Where::Back => (side * (WALK_Y + rng.uniform(0.5, 2.5)), -side * FRAC_PI_2 + rng.uniform(-0.3, 0.3)),
        Where::RoadEdge => (side * (HALF_ROAD - 0.9), if side > 0.0 { PI } else { 0.0 } + rng.uniform(-0.05, 0.05)),
    };
    let lo = GROUP_RANGE.0.max(placer.cfg.min_range);
    let hi = GROUP_RANGE.1.min(placer.cfg.max_range).max(lo);
    let r = rng.uniform(lo, hi).max(y.abs() + 0.5);
    let x = (r * r - y * y).max(0.0).sqrt() * if rng.unit_f64() < 0.5 { -1.0 } else { 1.0 };
    ([x, y], heading)
}

#[derive(Debug, Clone, Copy)]
enum Where {
    Sidewalk,
    Crossing,
    Curb,
    Back,
    RoadEdge,
}

/// Places the members at `offsets` ([along the heading, across to the
/// left]) of the group frame; members that do not fit are left out.
fn place(placer: &mut Placer<'_>, centre: [f32; 2], heading: f32, members: &[Member], offsets: &[[f32; 2]]) {
    let (s, c) = heading.sin_cos();
    for (m, o) in members.iter().zip(offsets) {
        let xy = [centre[0] + c * o[0] - s * o[1], centre[1] + s * o[0] + c * o[1]];
        placer.try_place_body(m.class, xy, heading + m.turn, &m.body);
    }
}

/// Places one group of people (see [`Layout`]).
pub(super) fn place_group(placer: &mut Placer<'_>, rng: &mut Rng) {
    let layout = Layout::draw(rng);
    match layout {
        Layout::Row => {
            let where_ = if rng.unit_f64() < 0.7 { Where::Sidewalk } else { Where::Crossing };
            let (centre, heading) = site(placer, where_, rng);
            let walking = rng.unit_f64() < 0.7;
            let n = 2 + rng.below(4) as usize;
            let members: Vec<Member> = (0..n)
                .map(|_| {
                    let turn = if walking { rng.uniform(-0.08, 0.08) } else { rng.uniform(-0.5, 0.5) };
                    Member::person(Person::Walker(walker(rng, walking, 0.12)), turn)
                })
                .collect();
            let across = row_offsets(&members, rng);
            let offsets: Vec<[f32; 2]> = across.iter().map(|&v| [rng.uniform(-0.25, 0.25), v]).collect();
            place(placer, centre, heading, &members, &offsets);
        }
        Layout::Ring => {
            let (centre, _) = site(placer, Where::Sidewalk, rng);
            let n = 3 + rng.below(4) as usize;
            let members: Vec<Member> =
                (0..n).map(|_| Member::person(Person::Walker(walker(rng, false, 0.08)), 0.0)).collect();
            // Neighbours' centres a body width plus a gap apart on the circle.
            let spacing = members.iter().map(|m| 2.0 * m.half_across()).fold(0.0, f32::max) + rng.uniform(GAP.0, GAP.1);
            let radius = (spacing / 2.0 / (PI / n as f32).sin()).max(0.45);
            let start = rng.uniform(0.0, TAU);
            for (k, m) in members.iter().enumerate() {
                let a = start + TAU * k as f32 / n as f32 + rng.uniform(-0.1, 0.1);
                let xy = [centre[0] + radius * a.cos(), centre[1] + radius * a.sin()];
                // Facing the ring's centre, more or less.
                placer.try_place_body(m.class, xy, a + PI + rng.uniform(-0.3, 0.3), &m.body);
            }
        }
        Layout::Queue | Layout::CyclistStop => {
            let (centre, heading) = site(placer, Where::Curb, rng);
            let n = if layout == Layout::Queue { 3 + rng.below(6) as usize } else { 1 + rng.below(3) as usize };
            let mut members: Vec<Member> = (0..n)
                .map(|_| Member::person(Person::Walker(walker(rng, false, 0.1)), rng.uniform(-0.3, 0.3)))
                .collect();
            if layout == Layout::CyclistStop {
                let rider = Rider::random((1.74 + 0.07 * rng.normal()).clamp(1.55, 1.95), 1.85, true, rng);
                let at = rng.below(n as u32 + 1) as usize;
                members.insert(at, Member::person(Person::Rider(rider), rng.uniform(-0.08, 0.08)));
            }
            // Up to five abreast at the curb; the rest wait behind them.
            let front = members.len().min(5);
            let back: Vec<Member> = members.split_off(front);
            let mut offsets: Vec<[f32; 2]> = row_offsets(&members, rng).into_iter().map(|v| [0.0, v]).collect();
            let depth = members.iter().map(Member::half_along).fold(0.0, f32::max);
            let behind_along =
                -(depth + rng.uniform(GAP.0, GAP.1)) - back.iter().map(Member::half_along).fold(0.0, f32::max);
            let shift = rng.uniform(-0.4, 0.4);
            offsets.extend(row_offsets(&back, rng).into_iter().map(|v| [behind_along, v + shift]));
            members.extend(back);
            place(placer, centre, heading, &members, &offsets);
        }
        Layout::Pushing => {
            let (centre, heading) = site(placer, Where::Sidewalk, rng);
            let (h, _) = stature(rng, 0.0);
            let mut members = vec![Member::person(Person::Pusher(Pusher::random(h, rng)), 0.0)];
            for _ in 0..rng.below(3) {
                members.push(Member::person(Person::Walker(walker(rng, true, 0.1)), rng.uniform(-0.06, 0.06)));
            }
            let across = row_offsets(&members, rng);
            let offsets: Vec<[f32; 2]> = across.iter().map(|&v| [rng.uniform(-0.2, 0.2), v]).collect();
            place(placer, centre, heading, &members, &offsets);
        }
        Layout::Pram => {
            let (centre, heading) = site(placer, Where::Sidewalk, rng);
            let parent = walker(rng, true, 0.0);
            let (person, pram, along) = pram_pusher(parent, rng.uniform(0.02, 0.1), rng);
            let mut members = vec![Member { class: ObjectClass::Pedestrian, body: person, turn: 0.0 }];
            if rng.unit_f64() < 0.8 {
                let child_share = if rng.unit_f64() < 0.6 { 1.0 } else { 0.0 };
                members.push(Member::person(Person::Walker(walker(rng, true, child_share)), 0.0));
            }
            let across = row_offsets(&members, rng);
            let mut offsets: Vec<[f32; 2]> = across.iter().map(|&v| [0.0, v]).collect();
            offsets.push([along, across[0]]);
            members.push(Member { class: ObjectClass::Misc, body: pram, turn: 0.0 });
            place(placer, centre, heading, &members, &offsets);
        }
        Layout::Riders => {
            let (centre, heading) = site(placer, Where::RoadEdge, rng);
            let members: Vec<Member> = (0..2)
                .map(|_| {
                    let h = (1.74 + 0.07 * rng.normal()).clamp(1.55, 1.95);
                    Member::person(Person::Rider(Rider::random(h, 1.85, false, rng)), rng.uniform(-0.04, 0.04))
                })
                .collect();
            let across = row_offsets(&members, rng);
            let offsets: Vec<[f32; 2]> = across.iter().map(|&v| [rng.uniform(-0.6, 0.6), v]).collect();
            place(placer, centre, heading, &members, &offsets);
        }
        Layout::Seated => {
            let (centre, heading) = site(placer, Where::Back, rng);
            let n = 2 + rng.below(3) as usize;
            let members: Vec<Member> = (0..n)
                .map(|_| {
                    let h = (1.72 + 0.08 * rng.normal()).clamp(1.5, 1.95);
                    Member::person(Person::Sitter(Sitter::random(h, rng)), rng.uniform(-0.15, 0.15))
                })
                .collect();
            let across = row_offsets(&members, rng);
            let offsets: Vec<[f32; 2]> = across.iter().map(|&v| [rng.uniform(-0.1, 0.1), v]).collect();
            place(placer, centre, heading, &members, &offsets);
        }
    }
}

/// One pedestrian standing 0.2-0.6 m (body to solids) beside a parked
/// vehicle or a cyclist ([`SceneConfig::roadside`]): at a door, at either
/// end or by the rider, facing along it or towards it. Left out when no
/// spot is free after a few draws.
///
/// [`SceneConfig::roadside`]: super::SceneConfig::roadside
pub(super) fn place_beside(placer: &mut Placer<'_>, rng: &mut Rng) {
    let lane = HALF_ROAD..HALF_ROAD + PARKING;
    let anchors: Vec<(ObjectClass, [f32; 3], [f32; 3], f32)> = placer
        .objects()
        .iter()
        .filter(|o| {
            o.class == ObjectClass::Cyclist
                || (matches!(o.class, ObjectClass::Car | ObjectClass::Van | ObjectClass::Truck)
                    && lane.contains(&o.bottom_center[1].abs()))
        })
        .map(|o| (o.class, o.bottom_center, o.size, o.yaw))
        .collect();
    if anchors.is_empty() {
        return;
    }
    let body = Person::Walker(walker(rng, false, 0.1)).body();
    let [l, w, _] = body.box_size();
    for _ in 0..6 {
        let (class, at, size, yaw) = anchors[rng.below(anchors.len() as u32) as usize];
        // How far the anchor's solids stand inside its box.
        let inset = if class.is_person() { SIDE_MARGIN } else { INSET };
        let gap = rng.uniform(0.2, 0.6) - SIDE_MARGIN - inset;
        let turn = if rng.unit_f64() < 0.5 { 0.0 } else { FRAC_PI_2 } + rng.uniform(-0.3, 0.3);
        // The person's half extents along and across the anchor's heading.
        let (s, c) = turn.sin_cos();
        let half = [(l / 2.0 * c).abs() + (w / 2.0 * s).abs(), (l / 2.0 * s).abs() + (w / 2.0 * c).abs()];
        let sign = if rng.unit_f64() < 0.5 { -1.0 } else { 1.0 };
        let local = if rng.unit_f64() < 0.7 {
            [rng.uniform(-0.35, 0.35) * size[0], sign * (size[1] / 2.0 + gap + half[1])]
        } else {
            [sign * (size[0] / 2.0 + gap + half[0]), rng.uniform(-0.3, 0.3) * size[1]]
        };
        let (sy, cy) = yaw.sin_cos();
        let xy = [at[0] + cy * local[0] - sy * local[1], at[1] + sy * local[0] + cy * local[1]];
        if placer.try_place_body(ObjectClass::Pedestrian, xy, yaw + turn, &body) {
            return;
        }
    }
}
