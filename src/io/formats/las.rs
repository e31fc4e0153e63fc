//! LAS and LAZ through the `las` crate (feature `las`, on by default).
//!
//! Coordinates come back scaled to metres in `f64`; intensity as
//! `count / 65535` (see the module docs of `formats` for the convention).
//! Every LAS dimension is read as a field, and the extra bytes a file's
//! Extra Bytes record describes (LAS 1.4), by their names and types.
//!
//! The header's counts and offsets are checked against the file's size
//! before the `las` crate sees the file: the crate trusts them and
//! allocates what they claim.
//!
//! Writing makes LAS 1.4 point format 0, extra fields as extra bytes
//! described by an Extra Bytes record (what laspy, PDAL and CloudCompare
//! read as named dimensions), into memory and then atomically to the
//! file; `.laz` is compressed. Each axis is stored at millimetre scale with
//! an offset at the cloud's rounded-down minimum, or at the smallest
//! coarser power-of-ten scale that fits a 32-bit integer for clouds wider
//! than about 2,147 km.

use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use super::{try_vec, Column, Field, PointFields, RawCloud, Scalar, WriteOptions};
use crate::error::{Error, Result};

/// Points decoded per batch: memory grows with the points a file holds,
/// never with the count its header claims.
const BATCH: u64 = 1 << 16;
/// Size of a VLR header, and of an EVLR header.
const VLR_HEADER: u64 = 54;
const EVLR_HEADER: u64 = 60;
/// The smallest point record (format 0).
const MIN_RECORD: u64 = 20;
/// Size of one Extra Bytes descriptor.
const DESCRIPTOR: usize = 192;

fn las_err(path: &Path, e: las::Error) -> Error {
    match e {
        las::Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            Error::parse(path, None, "truncated: the file ends inside its point data")
        }
        las::Error::Io(io) if io.kind() == std::io::ErrorKind::NotFound => Error::io(path, io),
        las::Error::Io(io) => Error::parse(path, None, io.to_string()),
        other => Error::parse(path, None, other.to_string()),
    }
}

/// Reads a `.las` or `.laz` file.
pub fn read_las(path: &Path) -> Result<RawCloud> {
    read_las_fields(path)?.to_raw(path)
}

fn le_u16(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}
fn le_u32(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}
fn le_u64(b: &[u8], at: usize) -> u64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(a)
}

/// Checks every count and offset of the header, its VLRs, its first EVLR
/// and (LAZ) the chunk table against the size of the file.
fn preflight(file: &mut std::fs::File, path: &Path) -> Result<()> {
    let bad = |m: String| Error::parse(path, None, m);
    let io = |e: std::io::Error| Error::io(path, e);
    let len = file.metadata().map_err(io)?.len();
    let mut read_at = |at: u64, n: usize| -> Result<Vec<u8>> {
        let mut buf = vec![0u8; n];
        file.seek(SeekFrom::Start(at)).map_err(io)?;
        file.read_exact(&mut buf)
            .map_err(|_| bad(format!("truncated: the file ends before byte {}", at + n as u64)))?;
        Ok(buf)
    };
    if len < 227 {
        return Err(bad(format!("not a LAS file: {len} bytes is shorter than a LAS header")));
    }
    let h = read_at(0, len.min(375) as usize)?;
    if &h[..4] != b"LASF" {
        return Err(bad("not a LAS file (missing the LASF signature)".into()));
    }
    let minor = h[25];
    let header_size = u64::from(le_u16(&h, 94));
    let offset = u64::from(le_u32(&h, 96));
    let nvlr = u64::from(le_u32(&h, 100));
    let format = h[104];
    let record = u64::from(le_u16(&h, 105));
    let legacy = u64::from(le_u32(&h, 107));
    let version_size = match minor {
        0..=2 => 227,
        3 => 235,
        _ => 375,
    };
    if header_size < version_size || header_size > len {
        return Err(bad(format!(
            "header size {header_size} (LAS 1.{minor} needs at least {version_size}, the file has {len} bytes)"
        )));
    }
    if offset < header_size || offset > len {
        return Err(bad(format!(
            "offset to point data {offset} outside the header's {header_size} to the file's {len} bytes"
        )));
    }
    let n = if legacy == 0 && minor >= 4 { le_u64(&h, 247) } else { legacy };
    if nvlr > (offset - header_size) / VLR_HEADER + 1 {
        return Err(bad(format!("{nvlr} VLRs cannot fit in {} bytes before the point data", offset - header_size)));
    }
    let compressed = format & 0xC0 != 0;
    let mut pos = header_size;
    let mut laz_items = None;
    for k in 0..nvlr {
        let v = read_at(pos, VLR_HEADER as usize).map_err(|_| bad(format!("truncated: VLR {k} of {nvlr}")))?;
        let length = u64::from(le_u16(&v, 20));
        if pos + VLR_HEADER + length > len {
            return Err(bad(format!("truncated: VLR {k} of {length} bytes runs past the end of the file")));
        }
        if &v[2..16] == b"laszip encoded" && le_u16(&v, 18) == 22204 && length >= 34 {
            let d = read_at(pos + VLR_HEADER, length as usize)?;
            let items = u64::from(le_u16(&d, 32));
            if 34 + 6 * items > length {
                return Err(bad(format!("the LAZ record lists {items} items in {length} bytes")));
            }
            laz_items = Some((0..items as usize).map(|i| u64::from(le_u16(&d, 34 + 6 * i + 2))).sum::<u64>());
        }
        pos += VLR_HEADER + length;
    }
    let total = n.checked_mul(record).filter(|t| offset.checked_add(*t).is_some());
    let Some(total) = total else {
        return Err(bad(format!("the header promises {n} points of {record} bytes: more than any file holds")));
    };
    if !compressed && offset + total > len {
        return Err(bad(format!(
            "truncated: the header promises {n} points of {record} bytes ({total} bytes), the file holds {} bytes of point data",
            len - offset
        )));
    }
    if compressed {
        let Some(items) = laz_items else {
            return Err(bad("a compressed point format without a LAZ record".into()));
        };
        if items != record {
            return Err(bad(format!("the LAZ record describes points of {items} bytes, the header {record}")));
        }
        // The chunk table's offset opens the point data (or, when the
        // writer could not seek back, closes the file); its chunk count is
        // reserved at once by the decoder. Each chunk opens with a raw point.
        if offset + 8 <= len {
            let mut table = le_u64(&read_at(offset, 8)?, 0) as i64;
            if table <= offset as i64 && len >= 8 {
                table = le_u64(&read_at(len - 8, 8)?, 0) as i64;
            }
            if table > offset as i64 && (table as u64).saturating_add(8) <= len {
                let chunks = u64::from(le_u32(&read_at(table as u64 + 4, 4)?, 0));
                let room = (table as u64 - offset) / MIN_RECORD + 1;
                if chunks > room {
                    return Err(bad(format!("the LAZ chunk table lists {chunks} chunks, the data can hold {room}")));
                }
            }
        }
    }
    if minor >= 4 && h.len() >= 247 {
        let (start, count) = (le_u64(&h, 235), le_u32(&h, 243));
        if start > 0 && count > 0 {
            if start.saturating_add(EVLR_HEADER) > len || (!compressed && start < offset + total) {
                return Err(bad(format!("the first EVLR at byte {start} lies outside the file's {len} bytes")));
            }
            let e = read_at(start, EVLR_HEADER as usize)?;
            let length = le_u64(&e, 20);
            if length > len - start - EVLR_HEADER {
                return Err(bad(format!("truncated: an EVLR of {length} bytes runs past the end of the file")));
            }
        }
    }
    Ok(())
}

/// An Extra Bytes descriptor: where in the extra bytes, of what type.
struct Extra {
    name: String,
    scalar: Option<Scalar>,
    count: usize,
    size: usize,
    scale: Option<(f64, f64)>,
}

/// The descriptors of the Extra Bytes VLR (LASF_Spec, 4), if any.
fn extra_descriptors(header: &las::Header) -> Vec<Extra> {
    let Some(vlr) = header.all_vlrs().find(|v| v.user_id == "LASF_Spec" && v.record_id == 4) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for d in vlr.data.chunks_exact(DESCRIPTOR) {
        let (data_type, options) = (d[2], d[3]);
        let name: String = d[4..36].iter().take_while(|&&b| b != 0).map(|&b| b as char).collect();
        let f64_at = |at: usize| f64::from_le_bytes(d[at..at + 8].try_into().unwrap_or([0; 8]));
        let (scalar, count) = match data_type {
            0 => (None, usize::from(options)),
            1..=30 => {
                let base = [
                    Scalar::U8,
                    Scalar::I8,
                    Scalar::U16,
                    Scalar::I16,
                    Scalar::U32,
                    Scalar::I32,
                    Scalar::U64,
                    Scalar::I64,
                    Scalar::F32,
                    Scalar::F64,
                ][usize::from(data_type - 1) % 10];
                (Some(base), usize::from(data_type - 1) / 10 + 1)
            }
            _ => return Vec::new(),
        };
        let size = scalar.map_or(count, |s| s.size() * count);
        let scaled = data_type != 0 && options & 0b11000 != 0;
        let scale = scaled.then(|| {
            let s = if options & 0b01000 != 0 { f64_at(112) } else { 1.0 };
            let o = if options & 0b10000 != 0 { f64_at(136) } else { 0.0 };
            (s, o)
        });
        out.push(Extra {
            name: if name.is_empty() { format!("extra{}", out.len()) } else { name },
            scalar,
            count,
            size,
            scale,
        });
    }
    out
}

/// Reads every dimension of a `.las` or `.laz` file.
pub(crate) fn read_las_fields(path: &Path) -> Result<PointFields> {
    // Open first so a missing file is an I/O error, not a parse error.
    let mut file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    preflight(&mut file, path)?;
    file.seek(SeekFrom::Start(0)).map_err(|e| Error::io(path, e))?;
    let mut reader = las::Reader::new(std::io::BufReader::new(file)).map_err(|e| las_err(path, e))?;
    let header = reader.header().clone();
    let n = header.number_of_points();
    let format = *header.point_format();
    let extras = extra_descriptors(&header);
    let described: usize = extras.iter().map(|e| e.size).sum();
    let extras = if described <= usize::from(format.extra_bytes) { extras } else { Vec::new() };
    // Reserved for the points the file can hold (checked above for LAS;
    // LAZ grows batch by batch).
    let cap =
        usize::try_from(n).unwrap_or(usize::MAX).min(if format.is_compressed { BATCH as usize } else { usize::MAX });
    let mut f64s: Vec<(&str, Vec<f64>)> = vec![
        ("x", try_vec(cap, path, "the points")?),
        ("y", try_vec(cap, path, "the points")?),
        ("z", try_vec(cap, path, "the points")?),
    ];
    if format.has_gps_time {
        f64s.push(("gps_time", try_vec(cap, path, "the points")?));
    }
    let mut intensity: Vec<f32> = try_vec(cap, path, "the points")?;
    let mut scan_angle: Vec<f32> = try_vec(cap, path, "the points")?;
    let mut u8s: Vec<(&str, Vec<u8>)> =
        ["return_number", "number_of_returns", "classification", "user_data", "synthetic", "key_point", "withheld"]
            .into_iter()
            .map(|name| Ok((name, try_vec(cap, path, "the points")?)))
            .collect::<Result<_>>()?;
    let mut u16s: Vec<(&str, Vec<u16>)> = vec![("point_source_id", try_vec(cap, path, "the points")?)];
    if format.has_color {
        for c in ["red", "green", "blue"] {
            u16s.push((c, try_vec(cap, path, "the points")?));
        }
    }
    if format.has_nir {
        u16s.push(("nir", try_vec(cap, path, "the points")?));
    }
    let mut extra_cols: Vec<Column> = extras
        .iter()
        .map(|e| match (e.scale, e.scalar) {
            (Some(_), _) => Column::with_capacity(Scalar::F64, cap * e.count, path),
            (None, Some(s)) => Column::with_capacity(s, cap * e.count, path),
            (None, None) => Column::with_capacity(Scalar::U8, cap * e.count, path),
        })
        .collect::<Result<_>>()?;
    let mut batch = las::PointDataBuilder::new().for_header(&header).build();
    let mut done = 0u64;
    while done < n {
        let got = reader.fill_points(BATCH.min(n - done), &mut batch).map_err(|e| las_err(path, e))?;
        if got == 0 {
            return Err(Error::parse(
                path,
                None,
                format!("truncated: the header promises {n} points, the file holds {done}"),
            ));
        }
        done += got;
        for p in batch.points() {
            let p = p.map_err(|e| las_err(path, e))?;
            f64s[0].1.push(p.x);
            f64s[1].1.push(p.y);
            f64s[2].1.push(p.z);
            if let Some(t) = p.gps_time {
                if let Some(c) = f64s.get_mut(3) {
                    c.1.push(t);
                }
            }
            intensity.push(f32::from(p.intensity) / 65535.0);
            scan_angle.push(p.scan_angle);
            let flags = [
                p.return_number,
                p.number_of_returns,
                u8::from(p.classification),
                p.user_data,
                u8::from(p.is_synthetic),
                u8::from(p.is_key_point),
                u8::from(p.is_withheld),
            ];
            for (c, v) in u8s.iter_mut().zip(flags) {
                c.1.push(v);
            }
            u16s[0].1.push(p.point_source_id);
            let mut k = 1;
            if let Some(c) = p.color {
                for v in [c.red, c.green, c.blue] {
                    u16s[k].1.push(v);
                    k += 1;
                }
            }
            if let Some(v) = p.nir {
                u16s[k].1.push(v);
            }
            let mut at = 0usize;
            for (e, col) in extras.iter().zip(extra_cols.iter_mut()) {
                let bytes = &p.extra_bytes[at..at + e.size];
                match (e.scale, e.scalar) {
                    (Some((s, o)), Some(sc)) => {
                        if let Column::F64(v) = col {
                            v.extend(bytes.chunks_exact(sc.size()).map(|c| sc.read(c, true) * s + o));
                        }
                    }
                    (_, Some(sc)) => bytes.chunks_exact(sc.size()).for_each(|c| col.push_bytes(c, true)),
                    (_, None) => bytes.iter().for_each(|b| col.push_bytes(std::slice::from_ref(b), true)),
                }
                at += e.size;
            }
        }
    }
    let len = f64s[0].1.len();
    let mut fields: Vec<Field> = Vec::new();
    for (name, v) in f64s {
        fields.push(Field::new(name, Column::F64(v)));
        if name == "z" {
            fields.push(Field::new("intensity", Column::F32(std::mem::take(&mut intensity))));
        }
    }
    for (name, v) in u8s {
        fields.push(Field::new(name, Column::U8(v)));
    }
    fields.push(Field::new("scan_angle", Column::F32(scan_angle)));
    for (name, v) in u16s {
        fields.push(Field::new(name, Column::U16(v)));
    }
    for (e, values) in extras.into_iter().zip(extra_cols) {
        let count = if e.scalar.is_some() { e.count } else { e.size };
        if fields.iter().all(|f| f.name != e.name) {
            fields.push(Field { name: e.name, count, values });
        }
    }
    Ok(PointFields { len, shape: None, fields })
}

/// The LAS data type of an extra field (LAS 1.4 Table 24).
fn data_type(s: Scalar) -> u8 {
    match s {
        Scalar::U8 => 1,
        Scalar::I8 => 2,
        Scalar::U16 => 3,
        Scalar::I16 => 4,
        Scalar::U32 => 5,
        Scalar::I32 => 6,
        Scalar::U64 => 7,
        Scalar::I64 => 8,
        Scalar::F32 => 9,
        Scalar::F64 => 10,
    }
}

/// The smallest power-of-ten scale, at least a millimetre, at which every
/// coordinate in `[lo, hi]` minus `offset` fits an `i32`.
fn fit_scale(lo: f64, hi: f64, offset: f64) -> Option<f64> {
    let span = (hi - offset).max(offset - lo);
    if !span.is_finite() {
        return None;
    }
    let mut scale = 0.001f64;
    while span / scale > f64::from(i32::MAX - 1) {
        scale *= 10.0;
    }
    Some(scale)
}

/// The bytes of a LAS (or, `compressed`, LAZ) file of `cloud` and `extra`.
pub(crate) fn las_bytes(
    cloud: &RawCloud,
    extra: &[Field],
    options: WriteOptions,
    compressed: bool,
    path: &Path,
) -> Result<Vec<u8>> {
    let e = |err: las::Error| Error::invalid("points", format!("{}: {err}", path.display()));
    if let Some(k) = (0..cloud.len()).find(|&k| !cloud.is_valid(k)) {
        let value = cloud.xyz[k].iter().copied().find(|v| !v.is_finite()).unwrap_or(f64::NAN) as f32;
        return Err(Error::NonFinite {
            what: format!("points for {} (LAS stores scaled integers: drop the invalid rows first)", path.display()),
            index: k,
            value,
        });
    }
    let mut lo = [0.0f64; 3];
    let mut hi = [0.0f64; 3];
    if !cloud.is_empty() {
        lo = [f64::MAX; 3];
        hi = [f64::MIN; 3];
        for p in &cloud.xyz {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
    }
    let mut transforms = [las::Transform { scale: 0.001, offset: 0.0 }; 3];
    for a in 0..3 {
        let offset = lo[a].floor();
        let scale = fit_scale(lo[a], hi[a], offset).ok_or_else(|| {
            Error::invalid("points", format!("coordinates from {} to {} span more than LAS can store", lo[a], hi[a]))
        })?;
        transforms[a] = las::Transform { scale, offset };
    }
    // One intensity convention: [0, 1] reflectance scales to the 16-bit
    // range; anything larger is taken for raw counts.
    let intensity: Vec<u16> = match (&cloud.intensity, options.intensity) {
        (Some(v), true) => {
            let unit = v.iter().all(|&i| i.is_nan() || i <= 1.0);
            let scale = if unit { 65535.0 } else { 1.0 };
            v.iter()
                .map(|&i| if i.is_nan() { 0 } else { (f64::from(i) * scale).round().clamp(0.0, 65535.0) as u16 })
                .collect()
        }
        _ => vec![0; cloud.len()],
    };
    let mut descriptors = Vec::new();
    let mut extra_size = 0usize;
    for f in extra {
        if f.count != 1 {
            return Err(Error::invalid(
                "fields",
                format!("field {:?}: LAS extra bytes hold one value per point here", f.name),
            ));
        }
        let scalar = f.values.scalar();
        let mut d = vec![0u8; DESCRIPTOR];
        d[2] = data_type(scalar);
        d[4..4 + f.name.len()].copy_from_slice(f.name.as_bytes());
        let desc = b"written by ptseg-rs";
        d[160..160 + desc.len()].copy_from_slice(desc);
        descriptors.extend_from_slice(&d);
        extra_size += scalar.size();
    }
    let mut builder = las::Builder::from((1, 4));
    builder.point_format = las::point::Format::new(0).map_err(e)?;
    builder.point_format.extra_bytes =
        u16::try_from(extra_size).map_err(|_| Error::invalid("fields", "too many extra bytes for LAS"))?;
    builder.point_format.is_compressed = compressed;
    builder.transforms = las::Vector { x: transforms[0], y: transforms[1], z: transforms[2] };
    builder.generating_software = "ptseg-rs".into();
    if !descriptors.is_empty() {
        builder.vlrs.push(las::Vlr {
            user_id: "LASF_Spec".into(),
            record_id: 4,
            description: "extra bytes".into(),
            data: descriptors,
        });
    }
    let header = builder.into_header().map_err(e)?;
    let mut writer = las::Writer::new(std::io::Cursor::new(Vec::new()), header).map_err(e)?;
    for (k, p) in cloud.xyz.iter().enumerate() {
        let mut extra_bytes = Vec::with_capacity(extra_size);
        for f in extra {
            f.values.write_le(k, &mut extra_bytes);
        }
        let point =
            las::Point { x: p[0], y: p[1], z: p[2], intensity: intensity[k], extra_bytes, ..Default::default() };
        writer.write_point(point).map_err(e)?;
    }
    Ok(writer.into_inner().map_err(e)?.into_inner())
}

/// Writes `cloud` as `.las` (or compressed `.laz`, by extension),
/// atomically.
pub fn write_las(path: &Path, cloud: &RawCloud, options: WriteOptions) -> Result<()> {
    let compressed = path.extension().is_some_and(|x| x.eq_ignore_ascii_case("laz"));
    let bytes = las_bytes(cloud, &[], options, compressed, path)?;
    crate::io::atomic::write_atomic(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scales_fit_wide_clouds() {
        assert_eq!(fit_scale(0.0, 1000.0, 0.0), Some(0.001));
        let s = fit_scale(-1e8, 1e8, -1e8).unwrap();
        assert!((2e8 / s) < f64::from(i32::MAX) && s <= 0.1 + 1e-12, "{s}");
        assert_eq!(fit_scale(-1e308, 1e308, -1e308), None);
    }
}
