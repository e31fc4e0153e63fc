//! Point-cloud files beyond KITTI's `.bin`: numpy `.npy`, PCD (ascii and
//! binary) and PLY (ascii, binary little- and big-endian).
//!
//! Everything reads into [`RawCloud`], `f64` coordinates and an optional
//! intensity: files in a map frame hold coordinates like 4e5 m that `f32`
//! cannot carry to the centimetre, so nothing is narrowed before the caller
//! re-centres (see [`RawCloud::recentred`]). Rows with a NaN or infinite
//! coordinate (organised PCD files mark missing returns that way) are
//! skipped and counted in [`RawCloud::skipped`], never dropped silently.
//!
//! LAS/LAZ (feature `las`, on by default) goes through the `las` crate.

#[cfg(feature = "las")]
mod las;
mod npy;
mod pcd;
mod ply;

use std::path::Path;

#[cfg(feature = "las")]
pub use las::{read_las, write_las};
pub use npy::{npy_bytes, parse_npy, write_npy};
pub use pcd::{parse_pcd, pcd_bytes, write_pcd};
pub use ply::{parse_ply, ply_bytes, write_ply};

use crate::cloud::PointCloud;
use crate::error::{Error, Result};

/// Points as read from a file: `f64` xyz and, when the file has one, an
/// intensity (reflectance) per point.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RawCloud {
    /// Coordinates in the file's frame.
    pub xyz: Vec<[f64; 3]>,
    /// Intensity per point, if the file has a field for it.
    pub intensity: Option<Vec<f32>>,
    /// Rows skipped because a coordinate was NaN or infinite.
    pub skipped: usize,
}

impl RawCloud {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.xyz.len()
    }

    /// True when there is no point.
    pub fn is_empty(&self) -> bool {
        self.xyz.is_empty()
    }

    /// The points of a [`PointCloud`] (reflectance becomes the intensity).
    pub fn from_cloud(cloud: &PointCloud) -> RawCloud {
        RawCloud {
            xyz: cloud.points().iter().map(|p| [p[0] as f64, p[1] as f64, p[2] as f64]).collect(),
            intensity: Some(cloud.points().iter().map(|p| p[3]).collect()),
            skipped: 0,
        }
    }

    /// A [`PointCloud`] of the points minus `origin`, narrowed to `f32`
    /// after the subtraction (so far-away clouds keep their precision);
    /// missing intensity becomes 0. Fails when a coordinate minus the
    /// origin does not fit in `f32`.
    pub fn recentred(&self, origin: [f64; 3]) -> Result<PointCloud> {
        let mut data = Vec::with_capacity(self.len() * crate::cloud::FIELDS);
        for (k, p) in self.xyz.iter().enumerate() {
            let i = self.intensity.as_ref().map_or(0.0, |v| v[k]);
            data.extend_from_slice(&[
                (p[0] - origin[0]) as f32,
                (p[1] - origin[1]) as f32,
                (p[2] - origin[2]) as f32,
                i,
            ]);
        }
        // Finite unless a coordinate overflowed f32: then say so.
        PointCloud::from_flat(data, "points minus origin")
    }
}

/// Numeric storage types shared by the readers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

impl Scalar {
    pub(crate) fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::I64 | Scalar::U64 | Scalar::F64 => 8,
        }
    }

    /// The value at the start of `b` (at least `size()` bytes).
    pub(crate) fn read(self, b: &[u8], little: bool) -> f64 {
        macro_rules! get {
            ($t:ty, $n:expr) => {{
                let mut a = [0u8; $n];
                a.copy_from_slice(&b[..$n]);
                (if little { <$t>::from_le_bytes(a) } else { <$t>::from_be_bytes(a) }) as f64
            }};
        }
        match self {
            Scalar::I8 => b[0] as i8 as f64,
            Scalar::U8 => b[0] as f64,
            Scalar::I16 => get!(i16, 2),
            Scalar::U16 => get!(u16, 2),
            Scalar::I32 => get!(i32, 4),
            Scalar::U32 => get!(u32, 4),
            Scalar::I64 => get!(i64, 8),
            Scalar::U64 => get!(u64, 8),
            Scalar::F32 => get!(f32, 4),
            Scalar::F64 => get!(f64, 8),
        }
    }
}

/// Field names read as intensity, in order of preference.
pub(crate) const INTENSITY_NAMES: [&str; 5] = ["intensity", "reflectance", "remission", "scalar_intensity", "i"];

/// Collects rows, skipping (and counting) non-finite ones.
pub(crate) struct Builder {
    cloud: RawCloud,
}

impl Builder {
    pub(crate) fn new(capacity: usize, intensity: bool) -> Builder {
        let capacity = capacity.min(1 << 26);
        Builder {
            cloud: RawCloud {
                xyz: Vec::with_capacity(capacity),
                intensity: intensity.then(|| Vec::with_capacity(capacity)),
                skipped: 0,
            },
        }
    }

    pub(crate) fn push(&mut self, p: [f64; 3], i: f64) {
        if p.iter().all(|v| v.is_finite()) {
            self.cloud.xyz.push(p);
            if let Some(v) = &mut self.cloud.intensity {
                v.push(if i.is_finite() { i as f32 } else { 0.0 });
            }
        } else {
            self.cloud.skipped += 1;
        }
    }

    pub(crate) fn finish(self) -> RawCloud {
        self.cloud
    }
}

/// Options for [`write_points`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WriteOptions {
    /// Binary (default) or ascii, for PCD and PLY.
    pub binary: bool,
    /// Store coordinates as `f64` (default `f32`; `.bin` is always `f32`).
    pub double: bool,
    /// Write the intensity column when the cloud has one (default true).
    pub intensity: bool,
    /// PCD only: `DATA binary_compressed` (LZF over the columns, what PCL
    /// writes with `writeBinaryCompressed`); takes precedence over `binary`.
    /// Other formats ignore it.
    pub compressed: bool,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions { binary: true, double: false, intensity: true, compressed: false }
    }
}

/// The formats [`read_points`] knows, by extension.
#[cfg(feature = "las")]
pub const EXTENSIONS: &[&str] = &["bin", "npy", "pcd", "ply", "las", "laz"];
/// The formats [`read_points`] knows, by extension.
#[cfg(not(feature = "las"))]
pub const EXTENSIONS: &[&str] = &["bin", "npy", "pcd", "ply"];

fn extension(path: &Path) -> Result<String> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).unwrap_or_default();
    if EXTENSIONS.contains(&ext.as_str()) {
        Ok(ext)
    } else {
        let known: Vec<String> = EXTENSIONS.iter().map(|e| format!(".{e}")).collect();
        Err(Error::invalid(
            "path",
            format!(
                "{}: unsupported point-cloud extension {:?} (expected one of {})",
                path.display(),
                ext,
                known.join(", ")
            ),
        ))
    }
}

/// Reads a point cloud, the format chosen by the file's extension (`.bin`,
/// `.npy`, `.pcd`, `.ply`, and `.las`/`.laz` with the `las` feature;
/// case-insensitive). Errors name the file.
pub fn read_points(path: impl AsRef<Path>) -> Result<RawCloud> {
    let path = path.as_ref();
    let ext = extension(path)?;
    if ext == "bin" {
        return Ok(RawCloud::from_cloud(&crate::io::kitti::read_bin(path)?));
    }
    #[cfg(feature = "las")]
    if ext == "las" || ext == "laz" {
        return read_las(path);
    }
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    match ext.as_str() {
        "npy" => parse_npy(&bytes, path),
        "pcd" => parse_pcd(&bytes, path),
        _ => parse_ply(&bytes, path),
    }
}

/// Writes `cloud` in the format of `path`'s extension, atomically (a
/// temporary file renamed into place; LAS/LAZ are written in place).
pub fn write_points(path: impl AsRef<Path>, cloud: &RawCloud, options: WriteOptions) -> Result<()> {
    let path = path.as_ref();
    let ext = extension(path)?;
    #[cfg(feature = "las")]
    if ext == "las" || ext == "laz" {
        return write_las(path, cloud, options);
    }
    let bytes = match ext.as_str() {
        "bin" => crate::io::kitti::bin_bytes(&cloud.recentred([0.0; 3])?),
        "npy" => npy_bytes(cloud, options),
        "pcd" => pcd_bytes(cloud, options)?,
        _ => ply_bytes(cloud, options),
    };
    crate::io::atomic::write_atomic(path, &bytes)
}

/// Appends one point (and its intensity when given) as a binary or ascii row
/// of a PCD or PLY body; `double_intensity` says how a binary intensity is
/// stored.
pub(crate) fn push_row(
    out: &mut Vec<u8>,
    p: &[f64; 3],
    intensity: Option<f32>,
    options: WriteOptions,
    double_intensity: bool,
) {
    if options.binary {
        for &v in p {
            push_le(out, v, options.double);
        }
        if let Some(i) = intensity {
            push_le(out, i as f64, double_intensity);
        }
        return;
    }
    // Rust's shortest round-trip formatting: reading back is exact.
    let line = if options.double {
        format!("{} {} {}", p[0], p[1], p[2])
    } else {
        format!("{} {} {}", p[0] as f32, p[1] as f32, p[2] as f32)
    };
    out.extend_from_slice(line.as_bytes());
    if let Some(i) = intensity {
        out.extend_from_slice(format!(" {i}").as_bytes());
    }
    out.push(b'\n');
}

/// Appends the value as `f32` or `f64` little-endian bytes.
pub(crate) fn push_le(out: &mut Vec<u8>, v: f64, double: bool) {
    if double {
        out.extend_from_slice(&v.to_le_bytes());
    } else {
        out.extend_from_slice(&(v as f32).to_le_bytes());
    }
}
