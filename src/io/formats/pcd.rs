//! PCD (the Point Cloud Library's format), `DATA ascii`, `binary` and
//! `binary_compressed` (LZF, column-major), read and written.
//! Fields `x y z` are required (one value each); every field is read
//! (types I, U, F of sizes 1, 2, 4, 8, any `COUNT`), an intensity field
//! (see `INTENSITY_NAMES`) becomes the cloud's intensity, and a cloud of
//! `HEIGHT > 1` is organised (`WIDTH x HEIGHT` pixels, row by row).

use std::path::Path;

use super::{out_fields, try_vec, write_rows, Column, Field, PointFields, RawCloud, Scalar, WriteOptions};
use crate::error::{Error, Result};

/// LZF expands at most this much: a 3-byte back reference copies 264 bytes.
const LZF_MAX_RATIO: usize = 88;

struct Decl {
    name: String,
    scalar: Scalar,
    count: usize,
}

/// Parses the bytes of a `.pcd` file; `path` names it in errors.
pub fn parse_pcd(bytes: &[u8], path: &Path) -> Result<RawCloud> {
    parse_pcd_fields(bytes, path)?.to_raw(path)
}

/// Parses every field of a `.pcd` file.
pub(crate) fn parse_pcd_fields(bytes: &[u8], path: &Path) -> Result<PointFields> {
    let mut names: Vec<String> = Vec::new();
    let mut sizes: Vec<usize> = Vec::new();
    let mut types: Vec<char> = Vec::new();
    let mut counts: Vec<usize> = Vec::new();
    let (mut width, mut height, mut points) = (None::<usize>, None::<usize>, None::<usize>);
    let mut pos = 0usize;
    let mut line_no = 0usize;
    let data_kind = loop {
        let Some(end) = bytes[pos..].iter().position(|&b| b == b'\n') else {
            return Err(Error::parse(path, Some(line_no + 1), "PCD header ends before its DATA line"));
        };
        line_no += 1;
        let line = std::str::from_utf8(&bytes[pos..pos + end])
            .map_err(|_| Error::parse(path, Some(line_no), "PCD header line is not text"))?
            .trim();
        pos += end + 1;
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut it = line.split_whitespace();
        let key = it.next().unwrap_or_default().to_ascii_uppercase();
        let vals: Vec<&str> = it.collect();
        let bad = |what: &str| Error::parse(path, Some(line_no), format!("bad PCD {what} line {line:?}"));
        let nums = |v: &[&str]| v.iter().map(|s| s.parse::<usize>()).collect::<std::result::Result<Vec<_>, _>>();
        let one = |what: &str| vals.first().and_then(|s| s.parse::<usize>().ok()).ok_or_else(|| bad(what));
        match key.as_str() {
            "VERSION" | "VIEWPOINT" => {}
            "FIELDS" | "COLUMNS" => names = vals.iter().map(|s| s.to_ascii_lowercase()).collect(),
            "SIZE" => sizes = nums(&vals).map_err(|_| bad("SIZE"))?,
            "TYPE" => {
                types = vals.iter().map(|s| s.chars().next().unwrap_or('?').to_ascii_uppercase()).collect();
            }
            "COUNT" => counts = nums(&vals).map_err(|_| bad("COUNT"))?,
            "WIDTH" => width = Some(one("WIDTH")?),
            "HEIGHT" => height = Some(one("HEIGHT")?),
            "POINTS" => points = Some(one("POINTS")?),
            "DATA" => break vals.first().map(|s| s.to_ascii_lowercase()).ok_or_else(|| bad("DATA"))?,
            _ => return Err(Error::parse(path, Some(line_no), format!("unknown PCD header key {key:?}"))),
        }
    };
    let header_err = |m: String| Error::parse(path, None, m);
    if names.is_empty() {
        return Err(header_err("PCD header has no FIELDS line".into()));
    }
    if counts.is_empty() {
        counts = vec![1; names.len()];
    }
    if sizes.len() != names.len() || types.len() != names.len() || counts.len() != names.len() {
        return Err(header_err(format!(
            "PCD header lists {} fields but {} sizes, {} types and {} counts",
            names.len(),
            sizes.len(),
            types.len(),
            counts.len()
        )));
    }
    let mut decls = Vec::with_capacity(names.len());
    for k in 0..names.len() {
        let scalar = match (types[k], sizes[k]) {
            ('F', 4) => Scalar::F32,
            ('F', 8) => Scalar::F64,
            ('I', 1) => Scalar::I8,
            ('I', 2) => Scalar::I16,
            ('I', 4) => Scalar::I32,
            ('I', 8) => Scalar::I64,
            ('U', 1) => Scalar::U8,
            ('U', 2) => Scalar::U16,
            ('U', 4) => Scalar::U32,
            ('U', 8) => Scalar::U64,
            (t, s) => return Err(header_err(format!("PCD field {:?} has unsupported TYPE {t} SIZE {s}", names[k]))),
        };
        if counts[k] == 0 {
            return Err(header_err(format!("PCD field {:?} has COUNT 0 (expected at least 1)", names[k])));
        }
        if names[..k].contains(&names[k]) && names[k] != "_" {
            return Err(header_err(format!("PCD field {:?} is listed twice", names[k])));
        }
        decls.push(Decl { name: names[k].clone(), scalar, count: counts[k] });
    }
    for axis in ["x", "y", "z"] {
        match decls.iter().find(|d| d.name == axis) {
            None => return Err(header_err(format!("PCD file needs fields x, y and z, has {names:?}"))),
            Some(d) if d.count != 1 => {
                return Err(header_err(format!("PCD field {axis} has COUNT {} (expected 1)", d.count)));
            }
            Some(_) => {}
        }
    }
    let n = match (points, width, height) {
        (Some(p), Some(w), h) => {
            let wh = w.checked_mul(h.unwrap_or(1));
            if wh != Some(p) {
                return Err(header_err(format!(
                    "PCD header says POINTS {p} but WIDTH {w} x HEIGHT {} points",
                    h.unwrap_or(1)
                )));
            }
            p
        }
        (Some(p), None, _) => p,
        (None, Some(w), h) => w
            .checked_mul(h.unwrap_or(1))
            .ok_or_else(|| header_err(format!("PCD WIDTH {w} x HEIGHT {} overflows", h.unwrap_or(1))))?,
        (None, None, _) => return Err(header_err("PCD header has neither POINTS nor WIDTH".into())),
    };
    let shape = match (width, height) {
        (Some(w), Some(h)) if h > 1 => Some([h, w]),
        _ => None,
    };
    // Values and bytes per point (checked: counts come from the file).
    let overflow = || header_err("PCD fields' COUNT x SIZE overflows".into());
    let mut nv = 0usize;
    let mut nb = 0usize;
    for d in &decls {
        nv = nv.checked_add(d.count).ok_or_else(overflow)?;
        nb = nb.checked_add(d.count.checked_mul(d.scalar.size()).ok_or_else(overflow)?).ok_or_else(overflow)?;
    }
    let body = &bytes[pos..];
    let columns = |rows: usize| -> Result<Vec<Column>> {
        decls.iter().map(|d| Column::with_capacity(d.scalar, rows.saturating_mul(d.count), path)).collect()
    };
    let mut cols: Vec<Column>;
    match data_kind.as_str() {
        "ascii" => {
            // A value takes at least two bytes (a digit and a separator):
            // a file this short cannot hold a point of `nv` values, and
            // cannot hold more than this many points.
            let fit = (body.len() / 2 + 1) / nv.max(1);
            if n > fit {
                return Err(header_err(format!(
                    "truncated: the header promises {n} points of {nv} values, {} bytes of ascii data hold at most {fit}",
                    body.len()
                )));
            }
            cols = columns(n)?;
            let text = std::str::from_utf8(body).map_err(|_| header_err("PCD ascii data is not text".into()))?;
            let mut rows = 0usize;
            for (k, line) in text.lines().enumerate() {
                if rows == n {
                    break;
                }
                let line = line.trim();
                if line.is_empty() {
                    continue;
                }
                let at = |m: String| Error::parse(path, Some(line_no + k + 1), m);
                let mut toks = line.split_whitespace();
                for (d, col) in decls.iter().zip(cols.iter_mut()) {
                    for _ in 0..d.count {
                        let tok = toks.next().ok_or_else(|| at(format!("expected {nv} values per point")))?;
                        col.push_text(tok).map_err(|m| at(format!("field {}: {m}", d.name)))?;
                    }
                }
                rows += 1;
            }
            if rows < n {
                return Err(header_err(format!(
                    "truncated: the header promises {n} points, the ascii data holds {rows}"
                )));
            }
        }
        "binary" => {
            let need = n.checked_mul(nb).ok_or_else(|| header_err("PCD point count too large".into()))?;
            if body.len() < need {
                return Err(header_err(format!(
                    "truncated: {n} points of {nb} bytes need {need} data bytes, found {}",
                    body.len()
                )));
            }
            cols = columns(n)?;
            for row in body[..need].chunks_exact(nb.max(1)) {
                let mut at = 0usize;
                for (d, col) in decls.iter().zip(cols.iter_mut()) {
                    for _ in 0..d.count {
                        col.push_bytes(&row[at..], true);
                        at += d.scalar.size();
                    }
                }
            }
        }
        "binary_compressed" => {
            // Two u32 sizes, then LZF data that expands to the fields one
            // after the other (all x, then all y, ...), not row by row.
            let size = |k: usize| body.get(k..k + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
            let (Some(packed), Some(unpacked)) = (size(0), size(4)) else {
                return Err(header_err("truncated: binary_compressed data ends before its sizes".into()));
            };
            let need = n.checked_mul(nb).ok_or_else(|| header_err("PCD point count too large".into()))?;
            if unpacked != need {
                return Err(header_err(format!(
                    "binary_compressed: {n} points of {nb} bytes need {need} bytes, the header says {unpacked}"
                )));
            }
            let data = body.get(8..8 + packed).ok_or_else(|| {
                header_err(format!(
                    "truncated: binary_compressed data of {packed} bytes, found {}",
                    body.len().saturating_sub(8)
                ))
            })?;
            if unpacked > packed.saturating_mul(LZF_MAX_RATIO) {
                return Err(header_err(format!(
                    "binary_compressed: {packed} bytes of LZF data cannot expand to the {unpacked} bytes the header says"
                )));
            }
            let raw = lzf_decompress(data, unpacked, path).map_err(|e| match e {
                LzfError::Memory(e) => e,
                LzfError::Data(m) => header_err(format!("binary_compressed: {m}")),
            })?;
            cols = columns(n)?;
            let mut at = 0usize;
            for (d, col) in decls.iter().zip(cols.iter_mut()) {
                let sz = d.scalar.size();
                for chunk in raw[at..at + n * d.count * sz].chunks_exact(sz) {
                    col.push_bytes(chunk, true);
                }
                at += n * d.count * sz;
            }
        }
        other => {
            return Err(header_err(format!(
                "unknown PCD DATA kind {other:?} (expected ascii, binary or binary_compressed)"
            )))
        }
    }
    let fields = decls
        .into_iter()
        .zip(cols)
        .filter(|(d, _)| d.name != "_")
        .map(|(d, values)| Field { name: d.name, count: d.count, values })
        .collect();
    Ok(PointFields { len: n, shape, fields })
}

pub(crate) enum LzfError {
    Data(String),
    Memory(Error),
}

impl From<&str> for LzfError {
    fn from(m: &str) -> Self {
        LzfError::Data(m.to_string())
    }
}

impl From<String> for LzfError {
    fn from(m: String) -> Self {
        LzfError::Data(m)
    }
}

/// Expands LZF data (liblzf's format, what PCL uses) to exactly `expected`
/// bytes (reserved up front: the caller bounds it by the input's size).
pub(crate) fn lzf_decompress(input: &[u8], expected: usize, path: &Path) -> std::result::Result<Vec<u8>, LzfError> {
    let mut out: Vec<u8> = try_vec(expected, path, "binary_compressed data").map_err(LzfError::Memory)?;
    let mut ip = 0usize;
    while ip < input.len() {
        let ctrl = input[ip] as usize;
        ip += 1;
        if ctrl < 32 {
            // A literal run of ctrl + 1 bytes.
            let run = input.get(ip..ip + ctrl + 1).ok_or("literal run past the end of the data")?;
            out.extend_from_slice(run);
            ip += ctrl + 1;
        } else {
            // A back reference: length in the top 3 bits (7 = extended).
            let mut len = ctrl >> 5;
            if len == 7 {
                len += *input.get(ip).ok_or("back reference past the end of the data")? as usize;
                ip += 1;
            }
            let low = *input.get(ip).ok_or("back reference past the end of the data")? as usize;
            ip += 1;
            let back = ((ctrl & 0x1f) << 8) + low + 1;
            let start = out.len().checked_sub(back).ok_or("back reference before the start of the data")?;
            // Byte by byte: the source may overlap what is being written.
            for k in 0..len + 2 {
                let v = out[start + k];
                out.push(v);
            }
        }
        if out.len() > expected {
            return Err(format!("expands past the {expected} bytes the header promises").into());
        }
    }
    if out.len() != expected {
        return Err(format!("expands to {} bytes, the header promises {expected}", out.len()).into());
    }
    Ok(out)
}

/// LZF-compresses `input` (liblzf's format, which [`lzf_decompress`] and
/// PCL read): literal runs of at most 32 bytes, back references of 3 to 264
/// bytes at most 8192 bytes back, found through a hash of the next 3 bytes.
pub(crate) fn lzf_compress(input: &[u8]) -> Vec<u8> {
    const HASH_BITS: u32 = 14;
    const MAX_OFF: usize = 1 << 13;
    const MAX_REF: usize = (1 << 8) + (1 << 3);
    const MAX_LIT: usize = 1 << 5;
    let hash = |i: usize| {
        let v = u32::from(input[i]) << 16 | u32::from(input[i + 1]) << 8 | u32::from(input[i + 2]);
        (v.wrapping_mul(2_654_435_761) >> (32 - HASH_BITS)) as usize
    };
    // Position + 1 of the last occurrence of each hash (0: none).
    let mut table = vec![0usize; 1 << HASH_BITS];
    let mut out = Vec::with_capacity(input.len() + input.len() / MAX_LIT + 1);
    let mut lit_start = 0usize;
    let flush = |out: &mut Vec<u8>, lit: &[u8]| {
        for chunk in lit.chunks(MAX_LIT) {
            out.push((chunk.len() - 1) as u8);
            out.extend_from_slice(chunk);
        }
    };
    let mut i = 0usize;
    while i + 2 < input.len() {
        let h = hash(i);
        let cand = table[h];
        table[h] = i + 1;
        if cand > 0 && i - (cand - 1) <= MAX_OFF {
            let r = cand - 1;
            let max = (input.len() - i).min(MAX_REF);
            let len = input[r..].iter().zip(&input[i..i + max]).take_while(|(a, b)| a == b).count();
            if len >= 3 {
                flush(&mut out, &input[lit_start..i]);
                let (l, off) = (len - 2, i - r - 1);
                if l < 7 {
                    out.push(((l << 5) | (off >> 8)) as u8);
                } else {
                    out.push(((7 << 5) | (off >> 8)) as u8);
                    out.push((l - 7) as u8);
                }
                out.push((off & 0xff) as u8);
                // Index the skipped positions too, so later repeats find them.
                for k in i + 1..(i + len).min(input.len().saturating_sub(2)) {
                    table[hash(k)] = k + 1;
                }
                i += len;
                lit_start = i;
                continue;
            }
        }
        i += 1;
    }
    flush(&mut out, &input[lit_start..]);
    out
}

/// The bytes of a PCD v0.7 file with fields `x y z [intensity]`. Fails only
/// for `binary_compressed` data past the format's 4 GiB (u32 sizes) and for
/// clouds whose shape disagrees with their length.
pub fn pcd_bytes(cloud: &RawCloud, options: WriteOptions) -> Result<Vec<u8>> {
    encode(cloud, &[], options)
}

/// The bytes of a PCD file with fields `x y z [intensity]` and `extra`; an
/// organised cloud is written `WIDTH x HEIGHT`.
pub(crate) fn encode(cloud: &RawCloud, extra: &[Field], options: WriteOptions) -> Result<Vec<u8>> {
    let fields = out_fields(cloud, extra, options, options.double);
    let list = |f: &dyn Fn(&super::OutField) -> String| fields.iter().map(f).collect::<Vec<_>>().join(" ");
    let kind = |s: Scalar| {
        if s.is_float() {
            "F"
        } else if s.is_signed() {
            "I"
        } else {
            "U"
        }
    };
    let data = match (options.compressed, options.binary) {
        (true, _) => "binary_compressed",
        (false, true) => "binary",
        (false, false) => "ascii",
    };
    let (width, height) = match cloud.shape {
        Some([h, w]) if h.checked_mul(w) == Some(cloud.len()) => (w, h),
        Some([h, w]) => {
            return Err(Error::invalid("points", format!("shape ({h}, {w}) does not hold {} points", cloud.len())))
        }
        None => (cloud.len(), 1),
    };
    let header = format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {}\nSIZE {}\nTYPE {}\nCOUNT {}\nWIDTH {width}\nHEIGHT {height}\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {}\nDATA {data}\n",
        list(&|f| f.name.to_string()),
        list(&|f| f.scalar.size().to_string()),
        list(&|f| kind(f.scalar).to_string()),
        list(&|f| f.count.to_string()),
        cloud.len(),
    );
    let mut out = header.into_bytes();
    if options.compressed {
        // Column-major: all values of the first field, then the next.
        let mut raw = Vec::new();
        for f in &fields {
            for row in 0..cloud.len() {
                f.write_le(cloud, row, &mut raw);
            }
        }
        let packed = lzf_compress(&raw);
        let too_big =
            || Error::invalid("points", format!("{} points are past binary_compressed PCD's 4 GiB", cloud.len()));
        out.extend_from_slice(&u32::try_from(packed.len()).map_err(|_| too_big())?.to_le_bytes());
        out.extend_from_slice(&u32::try_from(raw.len()).map_err(|_| too_big())?.to_le_bytes());
        out.extend_from_slice(&packed);
        return Ok(out);
    }
    write_rows(cloud, &fields, options.binary, &mut out);
    Ok(out)
}

/// Writes `cloud` as PCD (atomically).
pub fn write_pcd(path: impl AsRef<Path>, cloud: &RawCloud, options: WriteOptions) -> Result<()> {
    if !options.double {
        cloud.check_fits_f32(true, "write with double=True to keep it")?;
    }
    crate::io::atomic::write_atomic(path.as_ref(), &pcd_bytes(cloud, options)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn round_trip(data: &[u8]) -> Vec<u8> {
        let packed = lzf_compress(data);
        assert!(matches!(lzf_decompress(&packed, data.len(), Path::new("t")), Ok(ref v) if v == data));
        packed
    }

    #[test]
    fn lzf_round_trips_and_compresses_repeats() {
        round_trip(&[]);
        round_trip(&[7]);
        round_trip(&[1, 2]);
        let mut rng = Rng::new(3);
        let noise: Vec<u8> = (0..20_000).map(|_| (rng.next_u64() & 0xff) as u8).collect();
        // Incompressible data grows by at most one control byte per 32.
        assert!(round_trip(&noise).len() <= noise.len() + noise.len() / 32 + 1);
        let runs: Vec<u8> = (0..50_000u32).map(|i| (i / 700) as u8).collect();
        assert!(round_trip(&runs).len() < runs.len() / 20);
        // Repeats farther back than the 8 KiB window, overlapping copies,
        // matches of every length up to the longest.
        let mut mixed = noise[..9_000].to_vec();
        mixed.extend_from_slice(&noise[..9_000]);
        for len in 1..300 {
            mixed.extend(std::iter::repeat_n((len % 251) as u8, len));
            mixed.extend_from_slice(&noise[len..len + 5]);
        }
        round_trip(&mixed);
    }

    #[test]
    fn compressed_pcd_round_trips() {
        let mut rng = Rng::new(9);
        let xyz: Vec<[f64; 3]> =
            (0..3_000).map(|k| [f64::from(rng.uniform(-50.0, 50.0)), f64::from(k % 40) * 0.25, -1.5]).collect();
        let intensity = Some((0..3_000).map(|k| (k % 7) as f32 / 7.0).collect());
        let cloud = RawCloud::new(xyz, intensity);
        let path = Path::new("mem.pcd");
        for double in [false, true] {
            let plain = pcd_bytes(&cloud, WriteOptions { double, ..WriteOptions::default() }).unwrap();
            let bytes =
                pcd_bytes(&cloud, WriteOptions { double, compressed: true, ..WriteOptions::default() }).unwrap();
            assert!(String::from_utf8_lossy(&bytes[..250]).contains("DATA binary_compressed\n"));
            let (back, want) = (parse_pcd(&bytes, path).unwrap(), parse_pcd(&plain, path).unwrap());
            assert_eq!((back.xyz, back.intensity), (want.xyz, want.intensity));
            // Constant and repeating columns compress well.
            assert!(bytes.len() < plain.len() * 3 / 4, "{} vs {}", bytes.len(), plain.len());
        }
    }
}
