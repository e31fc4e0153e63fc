//! Spinning multi-beam LiDARs: KITTI's Velodyne HDL-64E (the default) and
//! presets for the other common sensors, each with its published beam
//! layout, horizontal resolution, range and noise.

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

/// The preset names [`Sensor::preset`] knows, the default first.
pub const SENSOR_PRESETS: [&str; 5] = ["hdl64e", "hdl32e", "vlp16", "os1-64", "os1-128"];

/// `n` beams evenly spaced from `top` down to `bottom` degrees.
fn uniform_beams(n: usize, top: f32, bottom: f32) -> Vec<f32> {
    let step = (top - bottom) / (n - 1) as f32;
    (0..n).map(|i| top - i as f32 * step).collect()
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

    /// Velodyne HDL-32E: 32 beams from +10.67 to -30.67 degrees, 4/3 degree
    /// apart (datasheet: 41.34 degrees vertical field of view); 0.16 degrees
    /// between firings at 10 Hz (2,250 per turn), 100 m, range accuracy
    /// under 2 cm (1 sigma taken as 2 cm).
    pub fn hdl32e() -> Sensor {
        Sensor {
            elevations_deg: uniform_beams(32, 10.67, -30.67),
            azimuth_step_deg: 0.16,
            max_range: 100.0,
            min_range: 1.0,
            height: 1.73,
            range_noise: 0.02,
            dropout: 0.05,
        }
    }

    /// Velodyne VLP-16 (Puck): 16 beams from +15 to -15 degrees, 2 degrees
    /// apart; 0.2 degrees between firings at 10 Hz (1,800 per turn), 100 m,
    /// range accuracy +/- 3 cm (1 sigma taken as 1.5 cm).
    pub fn vlp16() -> Sensor {
        Sensor {
            elevations_deg: uniform_beams(16, 15.0, -15.0),
            azimuth_step_deg: 0.2,
            max_range: 100.0,
            min_range: 1.0,
            height: 1.73,
            range_noise: 0.015,
            dropout: 0.05,
        }
    }

    /// Ouster OS1-64 (Rev 6 and later datasheets): 64 beams evenly over a
    /// 45 degree vertical field of view (+22.5 to -22.5), 1,024 columns per
    /// turn (the default 1024x10 mode: 0.3516 degrees), 120 m, range
    /// precision about 1.5-5 cm (1 sigma taken as 3 cm).
    pub fn os1_64() -> Sensor {
        Sensor {
            elevations_deg: uniform_beams(64, 22.5, -22.5),
            azimuth_step_deg: 360.0 / 1024.0,
            max_range: 120.0,
            min_range: 0.5,
            height: 1.73,
            range_noise: 0.03,
            dropout: 0.03,
        }
    }

    /// Ouster OS1-128: 128 beams evenly over 45 degrees (+22.5 to -22.5),
    /// 1,024 columns per turn (1024x10), 120 m, noise as the OS1-64.
    pub fn os1_128() -> Sensor {
        Sensor { elevations_deg: uniform_beams(128, 22.5, -22.5), ..Sensor::os1_64() }
    }

    /// A preset by name: `"hdl64e"` (the default, KITTI's), `"hdl32e"`,
    /// `"vlp16"`, `"os1-64"`, `"os1-128"` (case, `_` for `-` and a missing
    /// `-` are accepted: `"OS1_64"`, `"os164"`); `None` for another name.
    pub fn preset(name: &str) -> Option<Sensor> {
        let key: String = name.to_ascii_lowercase().chars().filter(|c| c.is_ascii_alphanumeric()).collect();
        match key.as_str() {
            "hdl64e" | "hdl64" => Some(Sensor::hdl64e()),
            "hdl32e" | "hdl32" => Some(Sensor::hdl32e()),
            "vlp16" | "puck" => Some(Sensor::vlp16()),
            "os164" => Some(Sensor::os1_64()),
            "os1128" => Some(Sensor::os1_128()),
            _ => None,
        }
    }

    /// This sensor mounted `height` metres above the ground (the scene's
    /// [`crate::sim::SceneConfig::sensor_height`] must say the same).
    pub fn at_height(self, height: f32) -> Sensor {
        Sensor { height, ..self }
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

    #[test]
    fn presets_have_their_published_layouts() {
        // (name, beams, top, bottom, spacing, columns)
        let cases = [
            ("hdl64e", 64, 2.0, -24.9, None, 2000),
            ("hdl32e", 32, 10.67, -30.67, Some(4.0 / 3.0), 2250),
            ("vlp16", 16, 15.0, -15.0, Some(2.0), 1800),
            ("os1-64", 64, 22.5, -22.5, Some(45.0 / 63.0), 1024),
            ("os1-128", 128, 22.5, -22.5, Some(45.0 / 127.0), 1024),
        ];
        for (name, beams, top, bottom, spacing, columns) in cases {
            let s = Sensor::preset(name).unwrap();
            assert_eq!(s.elevations_deg.len(), beams, "{name}");
            assert!((s.elevations_deg[0] - top).abs() < 1e-4, "{name}");
            assert!((s.elevations_deg[beams - 1] - bottom).abs() < 1e-4, "{name}");
            assert!(s.elevations_deg.windows(2).all(|w| w[0] > w[1]), "{name}");
            if let Some(d) = spacing {
                assert!(s.elevations_deg.windows(2).all(|w| ((w[0] - w[1]) - d).abs() < 1e-3), "{name}");
            }
            assert_eq!(s.columns(), columns, "{name}");
        }
        assert_eq!(SENSOR_PRESETS.iter().filter(|n| Sensor::preset(n).is_some()).count(), 5);
        assert_eq!(Sensor::preset("OS1_64"), Some(Sensor::os1_64()));
        assert_eq!(Sensor::preset("hdl64e"), Some(Sensor::hdl64e()));
        assert_eq!(Sensor::preset("velodyne"), None);
        assert_eq!(Sensor::vlp16().at_height(0.5).height, 0.5);
    }
}
