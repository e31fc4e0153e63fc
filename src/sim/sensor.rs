//! A spinning multi-beam LiDAR like KITTI's Velodyne HDL-64E.

/// Beam layout, range limits and the error model of a spinning LiDAR.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensor {
    /// Elevation of each beam in degrees, top to bottom.
    pub elevations_deg: Vec<f32>,
    /// Horizontal step between firings in degrees.
    pub azimuth_step_deg: f32,
    /// Returns beyond this range (m) are lost.
    pub max_range: f32,
    /// Returns closer than this (m) are lost (the car itself, the mount).
    pub min_range: f32,
    /// Height of the optical centre above the ground under it (m).
    pub height: f32,
    /// Standard deviation of the range error (m); clamped at 3 sigma.
    pub range_noise: f32,
    /// Probability that a return is lost.
    pub dropout: f32,
}

impl Sensor {
    /// The HDL-64E as mounted on the KITTI car: 64 beams from +2.0 to
    /// -24.9 degrees (the upper block of 32 at 1/3 degree spacing, the lower
    /// at about 1/2 degree), 120 m, 1.73 m high. The azimuth step is 0.18
    /// degrees, not the datasheet's 0.08: that is the median spacing within
    /// one ring of the real KITTI scans (000001: 0.179), and it gives their
    /// ~120k points per sweep.
    pub fn hdl64e() -> Sensor {
        let mut elevations_deg = Vec::with_capacity(64);
        for i in 0..32 {
            elevations_deg.push(2.0 - i as f32 * (10.33 / 31.0));
        }
        for i in 0..32 {
            elevations_deg.push(-8.83 - i as f32 * (16.07 / 31.0));
        }
        Sensor {
            elevations_deg,
            azimuth_step_deg: 0.18,
            max_range: 120.0,
            min_range: 2.5,
            height: 1.73,
            range_noise: 0.02,
            dropout: 0.05,
        }
    }

    /// Number of firings per revolution.
    pub fn columns(&self) -> usize {
        (360.0 / self.azimuth_step_deg).round() as usize
    }

    /// Unit direction of beam `beam` at column `col` (velodyne frame: x
    /// forward, y left, z up).
    pub fn direction(&self, beam: usize, col: usize) -> [f32; 3] {
        let el = self.elevations_deg[beam].to_radians();
        let az = (col as f32 * self.azimuth_step_deg).to_radians();
        [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hdl64e_layout() {
        let s = Sensor::hdl64e();
        assert_eq!(s.elevations_deg.len(), 64);
        assert!((s.elevations_deg[0] - 2.0).abs() < 1e-6);
        assert!((s.elevations_deg[63] + 24.9).abs() < 1e-4);
        assert!(s.elevations_deg.windows(2).all(|w| w[0] > w[1]));
        assert_eq!(s.columns(), 2000);
    }
}
