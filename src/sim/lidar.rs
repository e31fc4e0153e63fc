//! Ray casting a scene with parry: a BVH over every solid, the ground as an
//! analytic plane, one ray per beam and firing, in parallel over beams.

use parry3d::bounding_volume::Aabb;
use parry3d::math::Vector;
use parry3d::partitioning::{Bvh, BvhBuildStrategy};
use parry3d::query::Ray;

use super::scene::{Part, Scene};
use super::sensor::Sensor;
use crate::cloud::PointCloud;
use crate::rng::Rng;

/// A simulated sweep: the points and, per point, the index of the object it
/// hit (`-1` for the ground and clutter).
#[derive(Debug, Clone, PartialEq)]
pub struct Scan {
    /// N x 4 points in the velodyne frame.
    pub cloud: PointCloud,
    /// Object index per point, `-1` for background.
    pub instance: Vec<i32>,
    /// Per point, the index in [`Scene::clutter`] of the solid it hit, `-1`
    /// for the ground and objects.
    pub clutter: Vec<i32>,
}

/// Casts every ray of `sensor` into `scene`. The noise draws depend on
/// `seed` and the beam only, so the result is the same for any thread count.
pub fn scan(scene: &Scene, sensor: &Sensor, seed: u64) -> Scan {
    // Each solid with its object (-1: none) and its clutter index (-1: none).
    let mut solids: Vec<(&Part, i32, i32)> = Vec::new();
    for (k, o) in scene.objects.iter().enumerate() {
        solids.extend(o.parts.iter().map(|p| (p, k as i32, -1)));
    }
    solids.extend(scene.clutter.iter().enumerate().map(|(j, p)| (p, -1, j as i32)));
    let aabbs: Vec<(usize, Aabb)> =
        solids.iter().enumerate().map(|(i, (p, _, _))| (i, p.shape.compute_aabb(&p.pose))).collect();
    let bvh = Bvh::from_iter(BvhBuildStrategy::Binned, aabbs);
    let columns = sensor.columns();
    type Beam = (Vec<[f32; 4]>, Vec<i32>, Vec<i32>);
    let beams: Vec<Beam> = crate::parallel::map_range(sensor.elevations_deg.len(), |beam| {
        let mut rng = Rng::for_item(seed, beam as u64);
        let mut pts = Vec::with_capacity(columns / 2);
        let mut ids = Vec::with_capacity(columns / 2);
        let mut parts = Vec::with_capacity(columns / 2);
        for col in 0..columns {
            let d = sensor.direction(beam, col);
            let ray = Ray::new(Vector::ZERO, Vector::new(d[0], d[1], d[2]));
            let mut best = ground_hit(scene, &d, sensor.max_range)
                .map(|t| (t, -1i32, scene.ground.reflectance, ground_cos(scene, &d), -1i32));
            let limit = best.map_or(sensor.max_range, |b| b.0);
            let hit = bvh.cast_ray(&ray, limit, |leaf, max| {
                let (p, _, _) = solids[leaf as usize];
                p.shape.cast_ray(&p.pose, &ray, max, true)
            });
            if let Some((leaf, t)) = hit {
                let (p, owner, part) = solids[leaf as usize];
                let cos = p
                    .shape
                    .cast_ray_and_get_normal(&p.pose, &ray, t + 1e-3, true)
                    .map_or(1.0, |i| (-i.normal.dot(ray.dir)).abs());
                best = Some((t, owner, p.reflectance, cos, part));
            }
            let (noise, drop, jitter) = (rng.normal().clamp(-3.0, 3.0), rng.unit_f64(), rng.normal());
            let Some((t, owner, refl, cos, part)) = best else { continue };
            if t < sensor.min_range || drop < sensor.dropout as f64 {
                continue;
            }
            let r = t + noise * sensor.range_noise;
            let intensity = (refl * cos.clamp(0.0, 1.0).sqrt() + 0.03 * jitter).clamp(0.0, 1.0);
            pts.push([d[0] * r, d[1] * r, d[2] * r, (intensity * 100.0).round() / 100.0]);
            ids.push(owner);
            parts.push(part);
        }
        (pts, ids, parts)
    });
    let total: usize = beams.iter().map(|b| b.0.len()).sum();
    let mut flat = Vec::with_capacity(total * 4);
    let mut instance = Vec::with_capacity(total);
    let mut clutter = Vec::with_capacity(total);
    for (pts, ids, parts) in beams {
        flat.extend(pts.iter().flatten());
        instance.extend(ids);
        clutter.extend(parts);
    }
    // Finite by construction: directions are unit vectors, ranges bounded.
    let cloud = PointCloud::from_flat(flat, "simulated scan").unwrap_or_default();
    Scan { cloud, instance, clutter }
}

fn ground_hit(scene: &Scene, d: &[f32; 3], max: f32) -> Option<f32> {
    let g = &scene.ground;
    // o = 0: z(t) = t dz must meet offset + sx t dx + sy t dy.
    let denom = d[2] - g.slope_x * d[0] - g.slope_y * d[1];
    if denom >= -1e-6 {
        return None;
    }
    let t = g.offset / denom;
    (t > 0.0 && t <= max).then_some(t)
}

fn ground_cos(scene: &Scene, d: &[f32; 3]) -> f32 {
    let g = &scene.ground;
    let n = [-g.slope_x, -g.slope_y, 1.0];
    let norm = (n[0] * n[0] + n[1] * n[1] + 1.0).sqrt();
    ((n[0] * d[0] + n[1] * d[1] + n[2] * d[2]) / norm).abs()
}
