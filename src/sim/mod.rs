//! A seeded LiDAR scene simulator: a spinning 64-beam sensor, street scenes
//! with objects of every KITTI class, ray casting with parry. People are
//! articulated (see [`Walker`], [`Rider`], [`Sitter`], [`Pusher`]) and come
//! in groups as well ([`SceneConfig::people_groups`]).
//!
//! ```
//! use ptseg_rs::sim::{generate, scan, SceneConfig, Sensor};
//! let scene = generate(&SceneConfig::default(), 7);
//! let sweep = scan(&scene, &Sensor::hdl64e(), 7);
//! assert_eq!(sweep.cloud.len(), sweep.instance.len());
//! assert!(sweep.instance.iter().any(|&i| i >= 0));
//! ```

mod groups;
mod kitti_out;
mod lidar;
mod people;
mod roadside;
mod scene;
mod sensor;

pub use kitti_out::{
    frame_seed, nominal_calib, object_label, semantic_class, semantic_labels, simulate_dataset, simulate_frame,
    write_frame, write_semantic_frame, SimFrame, IMAGE_SIZE,
};

pub use groups::{GAP as GROUP_GAP, GROUP_RANGE};
pub use lidar::{scan, Scan};
pub use people::{
    pram, pram_pusher, Arms, Bicycle, Body, Carry, Person, Pusher, Rider, Sitter, Walker, BOTTOM_GAP, SIDE_MARGIN,
    TOP_MARGIN,
};
pub use roadside::{BEHIND_GAP, TIGHT_GAP};
pub use scene::{generate, wrap_angle, Bodies, Ground, ObjectClass, Part, Scene, SceneConfig, SimObject};
pub use sensor::{Sensor, SENSOR_PRESETS};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_ground_gives_rings_at_expected_ranges() {
        let scene = Scene {
            ground: Ground { offset: -1.73, slope_x: 0.0, slope_y: 0.0, reflectance: 0.2 },
            objects: vec![],
            clutter: vec![],
        };
        let sensor = Sensor { range_noise: 0.0, dropout: 0.0, ..Sensor::hdl64e() };
        let s = scan(&scene, &sensor, 1);
        assert!(s.instance.iter().all(|&i| i == -1));
        for p in s.cloud.points() {
            let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
            let el = (p[2] / r).atan().to_degrees();
            let nearest = sensor.elevations_deg.iter().map(|e| (e - el).abs()).fold(f32::MAX, f32::min);
            assert!(nearest < 1e-2, "point at elevation {el} matches no beam");
            assert!((p[2] + 1.73).abs() < 1e-3);
        }
        // The lowest beam meets the ground at 1.73 / tan(24.9 deg).
        let min_r = s.cloud.points().iter().map(|p| (p[0] * p[0] + p[1] * p[1]).sqrt()).fold(f32::MAX, f32::min);
        assert!((min_r - 1.73 / 24.9f32.to_radians().tan()).abs() < 0.01, "{min_r}");
    }

    #[test]
    fn deterministic_per_seed() {
        let cfg = SceneConfig::default();
        let a = scan(&generate(&cfg, 3), &Sensor::hdl64e(), 3);
        let b = scan(&generate(&cfg, 3), &Sensor::hdl64e(), 3);
        assert_eq!(a, b);
        let c = scan(&generate(&cfg, 4), &Sensor::hdl64e(), 4);
        assert_ne!(a.cloud, c.cloud);
    }

    /// FNV-1a over a scan's bits and ids.
    fn fingerprint(s: &Scan) -> u64 {
        let bits = s.cloud.as_flat().iter().map(|f| f.to_bits() as u64);
        bits.chain(s.instance.iter().map(|&i| i as u64))
            .fold(0xcbf2_9ce4_8422_2325u64, |h, v| (h ^ v).wrapping_mul(0x0000_0100_0000_01b3))
    }

    #[test]
    fn capsule_bodies_reproduce_the_previous_scenes() {
        // Fingerprints of frames simulated before the articulated bodies:
        // `Bodies::Capsules` gives them bit for bit.
        let capsules = SceneConfig { bodies: Bodies::Capsules, ..SceneConfig::default() };
        let cases = [
            (SceneConfig { ..capsules.clone() }, 0, 0x1d9d_51b3_499a_ba45u64, 106_920),
            (SceneConfig { crowds: 2, ..capsules.clone() }, 3, 0x2738_f87d_87e5_6444, 105_059),
            (SceneConfig { clutter: true, curbs: true, bumps: 2, ..capsules }, 11, 0x8f29_4384_c360_49b0, 102_450),
        ];
        for (cfg, seed, want, points) in cases {
            let f = simulate_frame(&cfg, &Sensor::hdl64e(), frame_seed(seed, 1));
            assert_eq!(f.scan.cloud.len(), points, "seed {seed}");
            assert_eq!(fingerprint(&f.scan), want, "seed {seed}");
        }
    }

    #[test]
    fn articulated_bodies_keep_every_object_in_place() {
        for seed in 0..4 {
            let crowded = SceneConfig { crowds: 1, ..SceneConfig::default() };
            let a = generate(&SceneConfig { bodies: Bodies::Capsules, ..crowded.clone() }, seed);
            let b = generate(&crowded, seed);
            assert_eq!(a.objects.len(), b.objects.len());
            assert_eq!(a.clutter.len(), b.clutter.len());
            for (x, y) in a.objects.iter().zip(&b.objects) {
                assert_eq!((x.class, x.bottom_center, x.yaw), (y.class, y.bottom_center, y.yaw));
                if x.class.is_person() {
                    // The box is tightened around the body, inside the drawn one.
                    assert!((0..3).all(|i| y.size[i] <= x.size[i] + 1e-5), "{:?} in {:?}", y.size, x.size);
                    assert!(y.parts.len() > 10);
                } else {
                    assert_eq!(x.size, y.size);
                    assert_eq!(x.parts.len(), y.parts.len());
                }
            }
        }
    }

    #[test]
    fn people_groups_stand_close_and_leave_the_rest() {
        let plain = SceneConfig::default();
        let grouped = SceneConfig { people_groups: 6, ..plain.clone() };
        let mut added_all = 0;
        let mut close = 0;
        let mut classes = std::collections::HashSet::new();
        for seed in 0..6 {
            let (a, b) = (generate(&plain, seed), generate(&grouped, seed));
            let n = a.objects.len();
            let where_ = |o: &SimObject| (o.class, o.bottom_center, o.size);
            assert_eq!(
                b.objects[..n].iter().map(where_).collect::<Vec<_>>(),
                a.objects.iter().map(where_).collect::<Vec<_>>()
            );
            let added = &b.objects[n..];
            assert!(added.len() >= 8, "seed {seed}: {} group members", added.len());
            for o in added {
                classes.insert(o.class);
                assert!(o.class.is_person() || o.class == ObjectClass::Misc);
                let r = o.bottom_center[0].hypot(o.bottom_center[1]);
                assert!((GROUP_RANGE.0 - 2.0..=GROUP_RANGE.1 + 4.0).contains(&r), "seed {seed}: member at {r} m");
                // A neighbour whose box is at most 0.6 m away (centre
                // distance against the half diagonals, a loose bound).
                let near = added.iter().any(|q| {
                    !std::ptr::eq(o, q) && {
                        let d =
                            (o.bottom_center[0] - q.bottom_center[0]).hypot(o.bottom_center[1] - q.bottom_center[1]);
                        let reach = |s: &[f32; 3]| s[0].hypot(s[1]) / 2.0;
                        d < reach(&o.size) + reach(&q.size) + GROUP_GAP.1
                    }
                });
                close += near as usize;
            }
            added_all += added.len();
        }
        assert!(close * 10 >= added_all * 8, "{close} of {added_all} members have a close neighbour");
        for c in [ObjectClass::Pedestrian, ObjectClass::Cyclist, ObjectClass::PersonSitting, ObjectClass::Misc] {
            assert!(classes.contains(&c), "no {c:?} in any group");
        }
    }

    #[test]
    fn groups_are_deterministic_per_seed() {
        let cfg = SceneConfig { people_groups: 4, crowds: 1, ..SceneConfig::default() };
        let a = scan(&generate(&cfg, 8), &Sensor::hdl64e(), 8);
        let b = scan(&generate(&cfg, 8), &Sensor::hdl64e(), 8);
        assert_eq!(a, b);
        assert_ne!(a, scan(&generate(&cfg, 9), &Sensor::hdl64e(), 9));
    }

    #[test]
    fn crowds_add_close_pedestrians_and_leave_the_rest() {
        let plain = SceneConfig::default();
        let crowded = SceneConfig { crowds: 3, ..plain.clone() };
        let is_ped = |o: &&SimObject| o.class == ObjectClass::Pedestrian;
        for seed in 0..5 {
            let (a, b) = (generate(&plain, seed), generate(&crowded, seed));
            // Crowds come after every other object: the rest of the scene is unchanged.
            let n = a.objects.len();
            assert_eq!(
                b.objects[..n].iter().map(|o| o.bottom_center).collect::<Vec<_>>(),
                a.objects.iter().map(|o| o.bottom_center).collect::<Vec<_>>()
            );
            let added: Vec<_> = b.objects[n..].iter().filter(is_ped).collect();
            assert_eq!(added.len(), b.objects.len() - n, "seed {seed}: only pedestrians are added");
            assert!(added.len() >= 6, "seed {seed}: {} crowd members", added.len());
            // Each member has a neighbour within 1.6 m (centre to centre).
            let near = |p: &[f32; 3], q: &[f32; 3]| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() < 1.6;
            let lonely = added
                .iter()
                .filter(|o| !added.iter().any(|q| !std::ptr::eq(**o, *q) && near(&o.bottom_center, &q.bottom_center)))
                .count();
            assert!(lonely * 5 <= added.len(), "seed {seed}: {lonely} of {} members stand alone", added.len());
        }
    }
}

#[cfg(test)]
mod box_tests {
    use super::*;

    /// Index of the object whose box holds `p` (velodyne frame), -1 if none.
    fn box_of(scene: &Scene, p: &[f32; 4]) -> i32 {
        let mut found = -1;
        for (k, o) in scene.objects.iter().enumerate() {
            let (s, c) = o.yaw.sin_cos();
            let (dx, dy) = (p[0] - o.bottom_center[0], p[1] - o.bottom_center[1]);
            let (lx, ly) = (c * dx + s * dy, -s * dx + c * dy);
            let dz = p[2] - o.bottom_center[2];
            if lx.abs() <= o.size[0] / 2.0 && ly.abs() <= o.size[1] / 2.0 && (0.0..=o.size[2]).contains(&dz) {
                assert_eq!(found, -1, "point in two boxes");
                found = k as i32;
            }
        }
        found
    }

    #[test]
    fn boxes_recover_the_instance_ids() {
        for seed in 0..6 {
            let cfg = SceneConfig {
                clutter: seed % 2 == 1,
                max_slope: 0.02,
                people_groups: 4 * (seed as usize % 3),
                crowds: (seed == 3) as usize,
                roadside: seed >= 4,
                ..SceneConfig::default()
            };
            let scene = generate(&cfg, seed);
            let s = scan(&scene, &Sensor::hdl64e(), seed);
            let mut hit = vec![0usize; scene.objects.len()];
            for (p, &id) in s.cloud.points().iter().zip(&s.instance) {
                assert_eq!(box_of(&scene, p), id, "seed {seed} point {p:?}");
                if id >= 0 {
                    hit[id as usize] += 1;
                }
            }
            assert!(scene.objects.len() >= 10, "seed {seed}: only {} objects", scene.objects.len());
            assert!(hit.iter().filter(|&&h| h > 0).count() >= scene.objects.len() / 2);
        }
    }
}

#[cfg(test)]
mod kitti_tests {
    use super::*;
    use crate::eval::GroundTruth;
    use crate::io::kitti::KittiDataset;

    #[test]
    fn labels_round_trip_to_the_simulator_ids() {
        let dir = std::env::temp_dir().join(format!("ptseg-sim-{}", std::process::id()));
        let cfg = SceneConfig { clutter: true, people_groups: 3, ..SceneConfig::default() };
        simulate_dataset(&dir, 2, 11, &cfg, &Sensor::hdl64e(), |_| {}).unwrap();
        let ds = KittiDataset::open(&dir).unwrap();
        assert_eq!(ds.ids(), &["000000", "000001"]);
        for (i, id) in ds.ids().iter().enumerate() {
            let sim = simulate_frame(&cfg, &Sensor::hdl64e(), frame_seed(11, i as u64));
            let frame = ds.frame(id).unwrap();
            assert_eq!(frame.points, sim.scan.cloud);
            let labels = frame.labels.unwrap();
            let gt = GroundTruth::compute(&frame.points, &labels, &frame.calib);
            assert_eq!(gt.point_instance, sim.scan.instance, "frame {id}");
            assert!(gt.shared.is_empty());
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn touching_objects_keep_their_ids() {
        let mut rng = crate::Rng::new(5);
        let ground = Ground { offset: -1.73, slope_x: 0.0, slope_y: 0.0, reflectance: 0.2 };
        // Two cars nose to tail, their boxes sharing a face, and two
        // pedestrians shoulder to shoulder.
        let objects = vec![
            SimObject::new(ObjectClass::Car, [10.0, 3.0, -1.69], [4.5, 1.8, 1.5], 0.0, &mut rng),
            SimObject::new(ObjectClass::Car, [14.5, 3.0, -1.69], [4.5, 1.8, 1.5], 0.0, &mut rng),
            SimObject::new(ObjectClass::Pedestrian, [8.0, -4.0, -1.69], [0.7, 0.6, 1.8], 0.0, &mut rng),
            SimObject::new(ObjectClass::Pedestrian, [8.0, -4.6, -1.69], [0.7, 0.6, 1.8], 0.0, &mut rng),
        ];
        let scene = Scene { ground, objects, clutter: vec![] };
        let calib = nominal_calib();
        let labels: Vec<_> = scene.objects.iter().map(|o| object_label(o, &calib)).collect();
        let s = scan(&scene, &Sensor::hdl64e(), 2);
        for id in 0..4 {
            assert!(s.instance.iter().filter(|&&i| i == id).count() > 30, "object {id}");
        }
        let gt = GroundTruth::compute(&s.cloud, &labels, &calib);
        assert_eq!(gt.point_instance, s.instance);
    }
}
