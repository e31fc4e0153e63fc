//! Point-cloud files beyond KITTI's `.bin`: numpy `.npy`, PCD (ascii,
//! binary and binary_compressed), PLY (ascii, binary little- and
//! big-endian) and LAS/LAZ.
//!
//! Every reader parses into [`PointFields`], the file's fields as typed
//! columns, one row per point of the file, in file order; [`RawCloud`] is
//! the view the pipeline uses: `f64` coordinates and an optional intensity.
//! Files in a map frame hold coordinates like 4e5 m that `f32` cannot carry
//! to the centimetre, so nothing is narrowed before the caller re-centres
//! (see [`RawCloud::recentred`]).
//!
//! Rows with a NaN or infinite coordinate (organised PCD files mark missing
//! returns that way) are kept, in place: a result computed per point lines
//! up with the file (see [`RawCloud::is_valid`]). An organised cloud (PCD
//! `HEIGHT > 1`, an `(H, W, C)` npy) keeps its shape in
//! [`RawCloud::shape`].
//!
//! Intensity is a float as the sensor reports it (KITTI reflectance in
//! [0, 1]), read and written as stored by npy, PCD and PLY. LAS stores it
//! as a 16-bit count normalised to the sensor's range: it is read as
//! `count / 65535`, and written as `round(i * 65535)` when every intensity
//! lies in [0, 1], else (raw counts, such as 0-255) rounded and clipped to
//! [0, 65535] unscaled. A [0, 1] reflectance survives a LAS round trip
//! within 1/65535.
//!
//! Every count a file states is checked against what the file's size can
//! hold before anything is allocated, and large buffers are reserved
//! fallibly: a lying header is a [`Error::Parse`], a cloud too large for
//! memory an [`Error::Io`] of kind `OutOfMemory`, never an abort.
//!
//! LAS/LAZ (feature `las`, on by default) goes through the `las` crate.

mod column;
#[cfg(feature = "las")]
mod las;
mod npy;
mod pcd;
mod ply;

use std::path::Path;

pub use column::{Column, Field, PointFields};
#[cfg(feature = "las")]
pub use las::{read_las, write_las};
#[cfg(feature = "python")]
pub(crate) use npy::column_name as npy_column_name;
pub use npy::{npy_bytes, parse_npy, write_npy};
pub use pcd::{parse_pcd, pcd_bytes, write_pcd};
pub use ply::{parse_ply, ply_bytes, write_ply};

use crate::cloud::PointCloud;
use crate::error::{Error, Result};

/// Points as read from a file: `f64` xyz and, when the file has one, an
/// intensity (reflectance) per point. Every row of the file is here, in
/// file order, invalid ones (a NaN or infinite coordinate) included.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RawCloud {
    /// Coordinates in the file's frame; NaN or infinite in invalid rows.
    pub xyz: Vec<[f64; 3]>,
    /// Intensity per point, if the file has a field for it.
    pub intensity: Option<Vec<f32>>,
    /// `[height, width]` of an organised cloud (rows are pixels, row-major:
    /// `xyz.len() == height * width`); `None` for an unorganised one.
    pub shape: Option<[usize; 2]>,
}

impl RawCloud {
    /// An unorganised cloud.
    pub fn new(xyz: Vec<[f64; 3]>, intensity: Option<Vec<f32>>) -> RawCloud {
        RawCloud { xyz, intensity, shape: None }
    }

    /// Number of points (rows), invalid ones included.
    pub fn len(&self) -> usize {
        self.xyz.len()
    }

    /// True when there is no point.
    pub fn is_empty(&self) -> bool {
        self.xyz.is_empty()
    }

    /// True when row `k` has three finite coordinates.
    pub fn is_valid(&self, k: usize) -> bool {
        self.xyz[k].iter().all(|v| v.is_finite())
    }

    /// Number of invalid rows (a NaN or infinite coordinate).
    pub fn invalid_count(&self) -> usize {
        (0..self.len()).filter(|&k| !self.is_valid(k)).count()
    }

    /// The points of a [`PointCloud`] (reflectance becomes the intensity).
    pub fn from_cloud(cloud: &PointCloud) -> RawCloud {
        RawCloud {
            xyz: cloud.points().iter().map(|p| [p[0] as f64, p[1] as f64, p[2] as f64]).collect(),
            intensity: Some(cloud.points().iter().map(|p| p[3]).collect()),
            shape: None,
        }
    }

    /// A [`PointCloud`] of the points minus `origin`, narrowed to `f32`
    /// after the subtraction (so far-away clouds keep their precision);
    /// missing intensity becomes 0. Fails with [`Error::NonFinite`] on an
    /// invalid row, or when a coordinate minus the origin does not fit in
    /// `f32`.
    pub fn recentred(&self, origin: [f64; 3]) -> Result<PointCloud> {
        let mut data = Vec::with_capacity(self.len() * crate::cloud::FIELDS);
        for (k, p) in self.xyz.iter().enumerate() {
            let i = self.intensity.as_ref().map_or(0.0, |v| v[k]);
            data.extend_from_slice(&[
                (p[0] - origin[0]) as f32,
                (p[1] - origin[1]) as f32,
                (p[2] - origin[2]) as f32,
                if i.is_finite() { i } else { 0.0 },
            ]);
        }
        // Finite unless a row was invalid or a coordinate overflowed f32.
        PointCloud::from_flat(data, "points minus origin")
    }

    /// Like [`RawCloud::recentred`], but invalid rows become `(0, 0, 0, 0)`
    /// instead of an error, and the validity of each row comes back with
    /// the cloud (so indices stay those of the input).
    pub fn recentred_keeping_invalid(&self, origin: [f64; 3]) -> Result<(PointCloud, Vec<bool>)> {
        let (cloud, xyz) = self.recentred_with_xyz(origin)?;
        Ok((cloud, xyz.iter().map(|p| p[0].is_finite()).collect()))
    }

    /// [`RawCloud::recentred_keeping_invalid`] and the cloud's xyz in one
    /// pass, in parallel: the xyz of an invalid row is NaN (its row of the
    /// cloud zeros), every other row finite. A sweep's first stage: the
    /// three passes it replaces cost a 120k-point sweep about 2.3 ms.
    pub fn recentred_with_xyz(&self, origin: [f64; 3]) -> Result<(PointCloud, Vec<[f32; 3]>)> {
        recentre_rows(self.len(), origin, |i| (self.xyz[i], self.intensity.as_ref().map_or(0.0, |v| v[i])))
    }

    /// Fails when a finite coordinate or intensity would overflow `f32`
    /// (write with `double` to keep it); `why` says what stores `f32`.
    pub(crate) fn check_fits_f32(&self, coordinates: bool, why: &str) -> Result<()> {
        let fits = |v: f64| !v.is_finite() || (v as f32).is_finite();
        if coordinates {
            for (k, p) in self.xyz.iter().enumerate() {
                if let Some(v) = p.iter().find(|&&v| !fits(v)) {
                    return Err(Error::invalid(
                        "points",
                        format!("point {k}: coordinate {v:e} does not fit float32 ({why})"),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The pass behind [`RawCloud::recentred_with_xyz`] over any rows:
/// `row(i)` is row `i`'s coordinates and intensity. Coordinates minus
/// `origin` are narrowed to `f32` after the subtraction; an invalid row (a
/// NaN or infinite coordinate) gets zeros in the cloud and NaN in the xyz,
/// a non-finite intensity 0.
pub(crate) fn recentre_rows(
    n: usize,
    origin: [f64; 3],
    row: impl Fn(usize) -> ([f64; 3], f32) + Sync,
) -> Result<(PointCloud, Vec<[f32; 3]>)> {
    use crate::cloud::FIELDS;
    use crate::parallel::CHUNK_POINTS as ROWS;
    use std::sync::atomic::{AtomicUsize, Ordering};
    let mut data = vec![0f32; n * FIELDS];
    let mut xyz = vec![[f32::NAN; 3]; n];
    let overflow = AtomicUsize::new(usize::MAX);
    crate::parallel::for_each_chunk_pair_mut(&mut data, ROWS * FIELDS, &mut xyz, ROWS, |c, rows, out| {
        for (k, (cells, o)) in rows.chunks_exact_mut(FIELDS).zip(out.iter_mut()).enumerate() {
            let i = c * ROWS + k;
            let (p, v) = row(i);
            if !p.iter().all(|v| v.is_finite()) {
                continue;
            }
            let q = [(p[0] - origin[0]) as f32, (p[1] - origin[1]) as f32, (p[2] - origin[2]) as f32];
            if !q.iter().all(|v| v.is_finite()) {
                overflow.fetch_min(i, Ordering::Relaxed);
                continue;
            }
            cells.copy_from_slice(&[q[0], q[1], q[2], if v.is_finite() { v } else { 0.0 }]);
            *o = q;
        }
    });
    match overflow.into_inner() {
        usize::MAX => Ok((PointCloud::from_finite_flat(data), xyz)),
        index => Err(Error::NonFinite { what: "points minus origin".into(), index, value: f32::INFINITY }),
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

    pub(crate) fn is_float(self) -> bool {
        matches!(self, Scalar::F32 | Scalar::F64)
    }

    pub(crate) fn is_signed(self) -> bool {
        matches!(self, Scalar::I8 | Scalar::I16 | Scalar::I32 | Scalar::I64)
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

/// An empty `Vec` with room for `n` items, or an `OutOfMemory` I/O error
/// naming `path` (instead of the abort a failed allocation is in Rust).
pub(crate) fn try_vec<T>(n: usize, path: &Path, what: &str) -> Result<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| out_of_memory(path, n.saturating_mul(size_of::<T>()), what))?;
    Ok(v)
}

/// The error for an allocation of `bytes` that failed.
pub(crate) fn out_of_memory(path: &Path, bytes: usize, what: &str) -> Error {
    Error::io(
        path,
        std::io::Error::new(std::io::ErrorKind::OutOfMemory, format!("cannot allocate {bytes} bytes for {what}")),
    )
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

/// The whole of a file, read with a fallible allocation.
pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>> {
    use std::io::Read;
    let mut file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let size = file.metadata().map_err(|e| Error::io(path, e))?.len();
    let size = usize::try_from(size).map_err(|_| out_of_memory(path, usize::MAX, "the file"))?;
    let mut bytes = try_vec::<u8>(size, path, "the file")?;
    file.read_to_end(&mut bytes).map_err(|e| Error::io(path, e))?;
    Ok(bytes)
}

/// Reads every field of a point-cloud file, the format chosen by the
/// extension (as for [`read_points`]), as typed columns.
pub fn read_fields(path: impl AsRef<Path>) -> Result<PointFields> {
    let path = path.as_ref();
    let ext = extension(path)?;
    #[cfg(feature = "las")]
    if ext == "las" || ext == "laz" {
        return las::read_las_fields(path);
    }
    let bytes = read_file(path)?;
    parse_fields(&bytes, &ext, path)
}

/// Parses the bytes of a file of format `ext` (`"bin"`, `"npy"`, `"pcd"`,
/// `"ply"`; LAS needs a file: see [`read_fields`]).
pub(crate) fn parse_fields(bytes: &[u8], ext: &str, path: &Path) -> Result<PointFields> {
    match ext {
        "bin" => bin_fields(bytes, path),
        "npy" => npy::parse_npy_fields(bytes, path),
        "pcd" => pcd::parse_pcd_fields(bytes, path),
        "ply" => ply::parse_ply_fields(bytes, path),
        other => Err(Error::invalid("path", format!("{}: cannot parse {other:?} from bytes", path.display()))),
    }
}

/// A KITTI `.bin` as four float32 fields, NaN rows kept (`read_bin`, which
/// builds a [`PointCloud`], rejects them).
fn bin_fields(bytes: &[u8], path: &Path) -> Result<PointFields> {
    let rows = bytes.len() / crate::io::kitti::POINT_BYTES;
    if !bytes.len().is_multiple_of(crate::io::kitti::POINT_BYTES) {
        return Err(Error::parse(
            path,
            None,
            format!(
                "size {} bytes is not a multiple of {} (x, y, z, reflectance as float32); \
                 the file is truncated or not a velodyne scan",
                bytes.len(),
                crate::io::kitti::POINT_BYTES
            ),
        ));
    }
    let mut cols: Vec<Vec<f32>> = Vec::with_capacity(4);
    for _ in 0..4 {
        cols.push(try_vec(rows, path, "the points")?);
    }
    for row in bytes.chunks_exact(16) {
        for (c, col) in cols.iter_mut().enumerate() {
            let b = &row[4 * c..4 * c + 4];
            col.push(f32::from_le_bytes([b[0], b[1], b[2], b[3]]));
        }
    }
    let fields = ["x", "y", "z", "intensity"]
        .iter()
        .zip(cols)
        .map(|(n, c)| Field { name: n.to_string(), count: 1, values: Column::F32(c) })
        .collect();
    Ok(PointFields { len: rows, shape: None, fields })
}

/// Reads a point cloud, the format chosen by the file's extension (`.bin`,
/// `.npy`, `.pcd`, `.ply`, and `.las`/`.laz` with the `las` feature;
/// case-insensitive). Every row of the file comes back, in file order,
/// invalid ones included. Errors name the file.
pub fn read_points(path: impl AsRef<Path>) -> Result<RawCloud> {
    let path = path.as_ref();
    read_fields(path)?.to_raw(path)
}

/// Writes `cloud` in the format of `path`'s extension, atomically (a
/// temporary file renamed into place).
pub fn write_points(path: impl AsRef<Path>, cloud: &RawCloud, options: WriteOptions) -> Result<()> {
    write_points_with(path, cloud, &[], options)
}

/// Writes `cloud` and `extra` fields (per-point labels, ring numbers, ...:
/// one value, or `count` values, per point) in the format of `path`'s
/// extension, atomically. PCD, PLY and LAS (as LAS 1.4 extra bytes) store
/// them as named fields; `.npy` and `.bin` hold plain arrays and refuse
/// extra fields. `Field::labels` makes the `label` field.
pub fn write_points_with(
    path: impl AsRef<Path>,
    cloud: &RawCloud,
    extra: &[Field],
    options: WriteOptions,
) -> Result<()> {
    let path = path.as_ref();
    let ext = extension(path)?;
    check_extra(cloud, extra, &ext)?;
    #[cfg(feature = "las")]
    if ext == "las" || ext == "laz" {
        let bytes = las::las_bytes(cloud, extra, options, ext == "laz", path)?;
        return crate::io::atomic::write_atomic(path, &bytes);
    }
    if let Some(k) = (0..cloud.len()).find(|&k| ext == "bin" && !cloud.is_valid(k)) {
        let value = cloud.xyz[k].iter().copied().find(|v| !v.is_finite()).unwrap_or(f64::NAN) as f32;
        let what = format!("points for {} (a KITTI .bin has no invalid rows: drop them first)", path.display());
        return Err(Error::NonFinite { what, index: k, value });
    }
    if ext == "bin" || !options.double {
        let why = if ext == "bin" { "a .bin stores float32" } else { "write with double=True to keep it" };
        cloud.check_fits_f32(true, why)?;
    }
    let bytes = match ext.as_str() {
        "bin" => crate::io::kitti::bin_bytes(&cloud.recentred([0.0; 3])?),
        "npy" => npy::encode(cloud, extra, options),
        "pcd" => pcd::encode(cloud, extra, options)?,
        _ => ply::encode(cloud, extra, options)?,
    };
    crate::io::atomic::write_atomic(path, &bytes)
}

/// Extra fields must be named uniquely, not shadow the cloud's own, have a
/// value per point, and go to a format that stores them.
fn check_extra(cloud: &RawCloud, extra: &[Field], ext: &str) -> Result<()> {
    if extra.is_empty() {
        return Ok(());
    }
    let plain_columns = extra.iter().enumerate().all(|(k, f)| f.name == format!("c{}", k + 4) && f.count == 1);
    if (ext == "npy" && !plain_columns) || ext == "bin" {
        let holds = if ext == "bin" { "x, y, z and reflectance only" } else { "one float array, no named fields" };
        return Err(Error::invalid(
            "fields",
            format!(
                "a .{ext} file holds {holds} (got {}); write labels and fields to .pcd, .ply or .las, \
                 or save them with numpy",
                extra.iter().map(|f| f.name.as_str()).collect::<Vec<_>>().join(", ")
            ),
        ));
    }
    let mut seen: Vec<&str> = vec!["x", "y", "z"];
    if cloud.intensity.is_some() {
        seen.push("intensity");
    }
    for f in extra {
        let ok = !f.name.is_empty()
            && f.name.len() <= 32
            && f.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            && !f.name.starts_with(|c: char| c.is_ascii_digit());
        if !ok {
            return Err(Error::invalid(
                "fields",
                format!(
                    "field name {:?}: expected 1 to 32 ASCII letters, digits or '_', not starting with a digit",
                    f.name
                ),
            ));
        }
        if seen.contains(&f.name.as_str()) {
            return Err(Error::invalid(
                "fields",
                format!("field {:?} given twice (or shadows the points' own)", f.name),
            ));
        }
        seen.push(&f.name);
        if f.count == 0 || f.values.len() != cloud.len().saturating_mul(f.count) {
            return Err(Error::invalid(
                "fields",
                format!(
                    "field {:?} has {} values, expected {} ({} points x {})",
                    f.name,
                    f.values.len(),
                    cloud.len().saturating_mul(f.count),
                    cloud.len(),
                    f.count
                ),
            ));
        }
    }
    Ok(())
}

/// Appends the value as `f32` or `f64` little-endian bytes.
pub(crate) fn push_le(out: &mut Vec<u8>, v: f64, double: bool) {
    if double {
        out.extend_from_slice(&v.to_le_bytes());
    } else {
        out.extend_from_slice(&(v as f32).to_le_bytes());
    }
}

/// A float as text: Rust's shortest round-trip form (reading it back is
/// exact), `nan`/`inf`/`-inf` for the others (what PCL writes and reads).
pub(crate) fn float_text(v: f64, double: bool) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        }
    } else if double {
        format!("{v}")
    } else {
        format!("{}", v as f32)
    }
}

/// Where a written field's values come from.
pub(crate) enum Source<'a> {
    Axis(usize),
    Intensity(&'a [f32]),
    Extra(&'a Field),
}

/// One field as a writer lays it out.
pub(crate) struct OutField<'a> {
    pub name: &'a str,
    pub scalar: Scalar,
    pub count: usize,
    pub source: Source<'a>,
}

/// The fields PCD and PLY writers write: x, y, z (`f32`, or `f64` with
/// `double`), the intensity when the cloud has one and `options.intensity`
/// (`f64` only with `double_intensity`), then `extra`.
pub(crate) fn out_fields<'a>(
    cloud: &'a RawCloud,
    extra: &'a [Field],
    options: WriteOptions,
    double_intensity: bool,
) -> Vec<OutField<'a>> {
    let coord = if options.double { Scalar::F64 } else { Scalar::F32 };
    let mut out: Vec<OutField<'a>> = ["x", "y", "z"]
        .into_iter()
        .enumerate()
        .map(|(a, name)| OutField { name, scalar: coord, count: 1, source: Source::Axis(a) })
        .collect();
    if let (Some(i), true) = (&cloud.intensity, options.intensity) {
        let scalar = if double_intensity { Scalar::F64 } else { Scalar::F32 };
        out.push(OutField { name: "intensity", scalar, count: 1, source: Source::Intensity(i) });
    }
    for f in extra {
        out.push(OutField { name: &f.name, scalar: f.values.scalar(), count: f.count, source: Source::Extra(f) });
    }
    out
}

/// Appends every point of `cloud` as rows of `fields`: little-endian
/// bytes with `binary`, else one line of space-separated text per point
/// (the PCD and PLY bodies).
pub(crate) fn write_rows(cloud: &RawCloud, fields: &[OutField<'_>], binary: bool, out: &mut Vec<u8>) {
    let mut line = String::new();
    for row in 0..cloud.len() {
        if binary {
            for f in fields {
                f.write_le(cloud, row, out);
            }
        } else {
            line.clear();
            for f in fields {
                f.write_text(cloud, row, &mut line);
            }
            out.extend_from_slice(&line.as_bytes()[1..]);
            out.push(b'\n');
        }
    }
}

impl OutField<'_> {
    /// Appends the values of point `row` as little-endian bytes.
    pub(crate) fn write_le(&self, cloud: &RawCloud, row: usize, out: &mut Vec<u8>) {
        match self.source {
            Source::Axis(a) => push_le(out, cloud.xyz[row][a], self.scalar == Scalar::F64),
            Source::Intensity(v) => push_le(out, f64::from(v[row]), self.scalar == Scalar::F64),
            Source::Extra(f) => {
                for k in 0..f.count {
                    f.values.write_le(row * f.count + k, out);
                }
            }
        }
    }

    /// Appends the values of point `row` as text, each after a space.
    pub(crate) fn write_text(&self, cloud: &RawCloud, row: usize, out: &mut String) {
        let double = self.scalar == Scalar::F64;
        let mut push = |s: String| {
            out.push(' ');
            out.push_str(&s);
        };
        match self.source {
            Source::Axis(a) => push(float_text(cloud.xyz[row][a], double)),
            Source::Intensity(v) => push(float_text(f64::from(v[row]), double)),
            Source::Extra(f) => {
                for k in 0..f.count {
                    push(f.values.text(row * f.count + k));
                }
            }
        }
    }
}
