//! `calib` files: camera projections and the velodyne-to-camera transforms.

use std::path::Path;

use nalgebra::{Matrix3, Matrix3x4, Matrix4};

use super::label::read_text;
use super::numfmt::sci;
use crate::error::{Error, Result};
use crate::io::atomic::write_atomic;

/// Which key names (and line layout) a calib file uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CalibLayout {
    /// Object detection: `R0_rect:`, `Tr_velo_to_cam:`, `Tr_imu_to_velo:`.
    #[default]
    Object,
    /// Tracking: `R_rect`, `Tr_velo_cam`, `Tr_imu_velo` (no colon).
    Tracking,
}

/// The calibration of one KITTI frame (or tracking sequence).
#[derive(Debug, Clone, PartialEq)]
pub struct Calib {
    /// Projection matrices of cameras 0-3 (rectified camera 0 coordinates to
    /// image pixels); camera 2 is the left colour camera.
    pub p: [Matrix3x4<f64>; 4],
    /// Rectifying rotation of camera 0.
    pub r0_rect: Matrix3<f64>,
    /// Velodyne to (unrectified) camera 0 coordinates.
    pub tr_velo_to_cam: Matrix3x4<f64>,
    /// IMU to velodyne coordinates.
    pub tr_imu_to_velo: Matrix3x4<f64>,
    /// The key names the file used; [`write_calib`] writes the same.
    pub layout: CalibLayout,
}

/// Key names per layout, in file order, with the number of values.
const KEYS: [(&str, &str, usize); 7] = [
    ("P0", "P0", 12),
    ("P1", "P1", 12),
    ("P2", "P2", 12),
    ("P3", "P3", 12),
    ("R0_rect", "R_rect", 9),
    ("Tr_velo_to_cam", "Tr_velo_cam", 12),
    ("Tr_imu_to_velo", "Tr_imu_velo", 12),
];

impl Calib {
    /// `R0_rect * Tr_velo_to_cam` as a homogeneous 4x4: velodyne to
    /// rectified camera coordinates, the frame KITTI's 3D boxes live in.
    pub fn velo_to_rect_matrix(&self) -> Matrix4<f64> {
        let mut r0 = Matrix4::identity();
        r0.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.r0_rect);
        r0 * homogeneous(&self.tr_velo_to_cam)
    }

    /// A velodyne point in rectified camera coordinates, computed in `f64`.
    pub fn velo_to_rect_f64(&self, p: [f64; 3]) -> [f64; 3] {
        apply(&self.velo_to_rect_matrix(), p)
    }

    /// A velodyne point in rectified camera coordinates. The product is taken
    /// in `f64` and only the result rounded, so it matches `f64` references.
    pub fn velo_to_rect(&self, p: [f32; 3]) -> [f32; 3] {
        let q = self.velo_to_rect_f64([p[0] as f64, p[1] as f64, p[2] as f64]);
        [q[0] as f32, q[1] as f32, q[2] as f32]
    }

    /// The rectified camera to velodyne transform, the inverse of
    /// [`Calib::velo_to_rect_matrix`] (`None` if the calib is singular).
    pub fn rect_to_velo_matrix(&self) -> Option<Matrix4<f64>> {
        self.velo_to_rect_matrix().try_inverse()
    }
}

/// `m * [p; 1]`, first three rows, summed left to right.
pub fn apply(m: &Matrix4<f64>, p: [f64; 3]) -> [f64; 3] {
    let row = |i: usize| m[(i, 0)] * p[0] + m[(i, 1)] * p[1] + m[(i, 2)] * p[2] + m[(i, 3)];
    [row(0), row(1), row(2)]
}

fn homogeneous(m: &Matrix3x4<f64>) -> Matrix4<f64> {
    let mut h = Matrix4::identity();
    h.fixed_view_mut::<3, 4>(0, 0).copy_from(m);
    h
}

/// Parses the text of a calib file, either layout (detected from the keys).
/// Lines with other keys are ignored; a missing or repeated key, a wrong
/// value count or a non-number is an [`Error::Parse`] naming `path`.
pub fn parse_calib(text: &str, path: &Path) -> Result<Calib> {
    let mut values: [Option<Vec<f64>>; 7] = Default::default();
    let mut layout = CalibLayout::Object;
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let trimmed = line.trim();
        if trimmed.is_empty() {
            continue;
        }
        // "P0: 1 2 ..." (object, and tracking's P lines) or "R_rect 1 2 ...".
        let (key, rest) = match trimmed.split_once(':') {
            Some((k, r)) if !k.contains(char::is_whitespace) => (k, r),
            _ => trimmed.split_once(char::is_whitespace).unwrap_or((trimmed, "")),
        };
        let Some(k) = KEYS.iter().position(|&(obj, trk, _)| key == obj || key == trk) else {
            continue;
        };
        if key == KEYS[k].1 && key != KEYS[k].0 {
            layout = CalibLayout::Tracking;
        }
        if values[k].is_some() {
            return Err(Error::parse(path, Some(line_no), format!("key {key} appears twice")));
        }
        let nums = rest
            .split_whitespace()
            .map(|s| match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(Error::parse(path, Some(line_no), format!("key {key}: expected a finite number, got {s:?}"))),
            })
            .collect::<Result<Vec<f64>>>()?;
        if nums.len() != KEYS[k].2 {
            return Err(Error::parse(
                path,
                Some(line_no),
                format!("key {key}: expected {} values, got {}", KEYS[k].2, nums.len()),
            ));
        }
        values[k] = Some(nums);
    }
    let mut take = |k: usize| {
        values[k].take().ok_or_else(|| {
            let (obj, trk, _) = KEYS[k];
            let name = if obj == trk { obj.to_string() } else { format!("{obj} (or {trk})") };
            Error::parse(path, None, format!("missing key {name}"))
        })
    };
    let m34 = |v: Vec<f64>| Matrix3x4::from_row_slice(&v);
    Ok(Calib {
        p: [m34(take(0)?), m34(take(1)?), m34(take(2)?), m34(take(3)?)],
        r0_rect: Matrix3::from_row_slice(&take(4)?),
        tr_velo_to_cam: m34(take(5)?),
        tr_imu_to_velo: m34(take(6)?),
        layout,
    })
}

/// Reads a calib file (object or tracking layout).
pub fn read_calib(path: impl AsRef<Path>) -> Result<Calib> {
    let path = path.as_ref();
    parse_calib(&read_text(path)?, path)
}

/// The text of a calib file in its [`CalibLayout`], formatted as KITTI does
/// (`%.12e`), so that real files round-trip byte for byte.
pub fn format_calib(calib: &Calib) -> String {
    let rows = |vals: Vec<f64>| vals.iter().map(|&v| sci(v, 12)).collect::<Vec<_>>().join(" ");
    let m34 = |m: &Matrix3x4<f64>| rows((0..3).flat_map(|r| (0..4).map(move |c| m[(r, c)])).collect());
    let m33 = |m: &Matrix3<f64>| rows((0..3).flat_map(|r| (0..3).map(move |c| m[(r, c)])).collect());
    let bodies = [
        m34(&calib.p[0]),
        m34(&calib.p[1]),
        m34(&calib.p[2]),
        m34(&calib.p[3]),
        m33(&calib.r0_rect),
        m34(&calib.tr_velo_to_cam),
        m34(&calib.tr_imu_to_velo),
    ];
    let mut out = String::new();
    for (k, body) in bodies.iter().enumerate() {
        let (obj, trk, _) = KEYS[k];
        match calib.layout {
            CalibLayout::Object => out.push_str(&format!("{obj}: {body}\n")),
            // The tracking files keep the colon on the P lines only and end
            // every line with two spaces.
            CalibLayout::Tracking if k < 4 => out.push_str(&format!("{trk}: {body}  \n")),
            CalibLayout::Tracking => out.push_str(&format!("{trk} {body}  \n")),
        }
    }
    if calib.layout == CalibLayout::Object {
        // Object calib files end with an empty line.
        out.push('\n');
    }
    out
}

/// Writes a calib file atomically in its [`CalibLayout`].
pub fn write_calib(path: impl AsRef<Path>, calib: &Calib) -> Result<()> {
    write_atomic(path.as_ref(), format_calib(calib).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    const RAW: &str = "P0: 1 0 0 0 0 1 0 0 0 0 1 0\nP1: 1 0 0 0 0 1 0 0 0 0 1 0\nP2: 7 0 6 4 0 7 1 2 0 0 1 3\n\
                       P3: 1 0 0 0 0 1 0 0 0 0 1 0\nR0_rect: 1 0 0 0 1 0 0 0 1\n\
                       Tr_velo_to_cam: 0 -1 0 0 0 0 -1 0 1 0 0 -0.27\nTr_imu_to_velo: 1 0 0 0 0 1 0 0 0 0 1 0\n";

    fn text(layout: CalibLayout) -> String {
        let mut c = parse_calib(RAW, Path::new("c")).unwrap();
        c.layout = layout;
        format_calib(&c)
    }

    #[test]
    fn both_layouts_round_trip() {
        for layout in [CalibLayout::Object, CalibLayout::Tracking] {
            let t = text(layout);
            let c = parse_calib(&t, Path::new("c")).unwrap();
            assert_eq!(c.layout, layout);
            assert_eq!(format_calib(&c), t);
        }
    }

    #[test]
    fn velo_to_rect_is_r0_times_tr() {
        let c = parse_calib(&text(CalibLayout::Object), Path::new("c")).unwrap();
        // velodyne x forward -> camera z forward, minus the 0.27 m offset.
        let q = c.velo_to_rect([10.0, 2.0, 1.0]);
        assert_eq!(q, [-2.0, -1.0, 9.73]);
    }

    #[test]
    fn missing_key_is_named() {
        let t = RAW.replace("Tr_velo_to_cam", "Tr_other");
        let err = parse_calib(&t, Path::new("calib/1.txt")).unwrap_err();
        assert!(err.to_string().contains("calib/1.txt: missing key Tr_velo_to_cam"), "{err}");
        let t = RAW.replace("R0_rect: 1 0 0", "R0_rect: 1 0");
        let err = parse_calib(&t, Path::new("c")).unwrap_err();
        assert!(err.to_string().starts_with("c:5: key R0_rect: expected 9 values"), "{err}");
    }
}
