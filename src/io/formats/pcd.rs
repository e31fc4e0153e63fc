//! PCD (the Point Cloud Library's format), `DATA ascii`, `binary` and
//! `binary_compressed`.
//! Fields `x y z` are required, an intensity field (see `INTENSITY_NAMES`)
//! is optional, anything else (rgb, normals, ring, padding `_`) is skipped.
//! `DATA binary_compressed` (LZF, column-major) is read and written.

use std::path::Path;

use super::{push_row, Builder, RawCloud, Scalar, WriteOptions, INTENSITY_NAMES};
use crate::error::{Error, Result};

struct Field {
    name: String,
    scalar: Scalar,
    count: usize,
}

/// Parses the bytes of a `.pcd` file; `path` names it in errors.
pub fn parse_pcd(bytes: &[u8], path: &Path) -> Result<RawCloud> {
    let mut names: Vec<String> = Vec::new();
    let mut sizes: Vec<usize> = Vec::new();
    let mut types: Vec<char> = Vec::new();
    let mut counts: Vec<usize> = Vec::new();
    let (mut width, mut height, mut points) = (None::<usize>, 1usize, None::<usize>);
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
        match key.as_str() {
            "VERSION" | "VIEWPOINT" => {}
            "FIELDS" | "COLUMNS" => names = vals.iter().map(|s| s.to_ascii_lowercase()).collect(),
            "SIZE" => sizes = nums(&vals).map_err(|_| bad("SIZE"))?,
            "TYPE" => {
                types = vals.iter().map(|s| s.chars().next().unwrap_or('?').to_ascii_uppercase()).collect();
            }
            "COUNT" => counts = nums(&vals).map_err(|_| bad("COUNT"))?,
            "WIDTH" => width = Some(vals.first().and_then(|s| s.parse().ok()).ok_or_else(|| bad("WIDTH"))?),
            "HEIGHT" => height = vals.first().and_then(|s| s.parse().ok()).ok_or_else(|| bad("HEIGHT"))?,
            "POINTS" => points = Some(vals.first().and_then(|s| s.parse().ok()).ok_or_else(|| bad("POINTS"))?),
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
    let mut fields = Vec::with_capacity(names.len());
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
        fields.push(Field { name: names[k].clone(), scalar, count: counts[k] });
    }
    let find = |name: &str| fields.iter().position(|f| f.name == name);
    let (Some(fx), Some(fy), Some(fz)) = (find("x"), find("y"), find("z")) else {
        return Err(header_err(format!("PCD file needs fields x, y and z, has {names:?}")));
    };
    let fi = INTENSITY_NAMES.iter().find_map(|n| find(n));
    let n = match (points, width) {
        (Some(p), _) => p,
        (None, Some(w)) => w * height,
        (None, None) => return Err(header_err("PCD header has neither POINTS nor WIDTH".into())),
    };
    // Offset of each field's first value within a row, in values and bytes.
    let mut value_at = Vec::with_capacity(fields.len());
    let mut byte_at = Vec::with_capacity(fields.len());
    let (mut nv, mut nb) = (0usize, 0usize);
    for f in &fields {
        value_at.push(nv);
        byte_at.push(nb);
        nv += f.count;
        nb += f.count * f.scalar.size();
    }
    let mut b = Builder::new(n, fi.is_some());
    let body = &bytes[pos..];
    match data_kind.as_str() {
        "ascii" => {
            let text = std::str::from_utf8(body).map_err(|_| header_err("PCD ascii data is not text".into()))?;
            let mut rows = 0usize;
            let mut vals: Vec<f64> = Vec::with_capacity(nv);
            for (k, line) in text.lines().enumerate() {
                let line = line.trim();
                if line.is_empty() {
                    continue;
                }
                if rows == n {
                    break;
                }
                vals.clear();
                for tok in line.split_whitespace() {
                    // PCL writes missing values as "nan".
                    let v = tok.parse::<f64>().map_err(|_| {
                        Error::parse(path, Some(line_no + k + 1), format!("expected a number, got {tok:?}"))
                    })?;
                    vals.push(v);
                }
                // A float32 field written in ascii means the float32 nearest
                // the text (what PCL itself reads).
                for (f, field) in fields.iter().enumerate() {
                    if field.scalar == Scalar::F32 {
                        for v in vals.iter_mut().skip(value_at[f]).take(field.count) {
                            *v = *v as f32 as f64;
                        }
                    }
                }
                if vals.len() < nv {
                    return Err(Error::parse(
                        path,
                        Some(line_no + k + 1),
                        format!("expected {nv} values per point, got {}", vals.len()),
                    ));
                }
                let i = fi.map_or(0.0, |f| vals[value_at[f]]);
                b.push([vals[value_at[fx]], vals[value_at[fy]], vals[value_at[fz]]], i);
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
            let get = |row: &[u8], f: usize| fields[f].scalar.read(&row[byte_at[f]..], true);
            for row in body[..need].chunks_exact(nb.max(1)) {
                let i = fi.map_or(0.0, |f| get(row, f));
                b.push([get(row, fx), get(row, fy), get(row, fz)], i);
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
            let raw = lzf_decompress(data, unpacked).map_err(|m| header_err(format!("binary_compressed: {m}")))?;
            // Start of each field's column.
            let mut col = Vec::with_capacity(fields.len());
            let mut at = 0usize;
            for f in &fields {
                col.push(at);
                at += n * f.count * f.scalar.size();
            }
            let get = |row: usize, f: usize| {
                let sz = fields[f].scalar.size();
                fields[f].scalar.read(&raw[col[f] + row * fields[f].count * sz..], true)
            };
            for row in 0..n {
                let i = fi.map_or(0.0, |f| get(row, f));
                b.push([get(row, fx), get(row, fy), get(row, fz)], i);
            }
        }
        other => return Err(header_err(format!("unknown PCD DATA kind {other:?} (expected ascii or binary)"))),
    }
    Ok(b.finish())
}

/// Expands LZF data (liblzf's format, what PCL uses) to exactly `expected`
/// bytes.
pub(crate) fn lzf_decompress(input: &[u8], expected: usize) -> std::result::Result<Vec<u8>, String> {
    let mut out: Vec<u8> = Vec::with_capacity(expected);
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
            return Err(format!("expands past the {expected} bytes the header promises"));
        }
    }
    if out.len() != expected {
        return Err(format!("expands to {} bytes, the header promises {expected}", out.len()));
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
/// for `binary_compressed` data past the format's 4 GiB (u32 sizes).
pub fn pcd_bytes(cloud: &RawCloud, options: WriteOptions) -> Result<Vec<u8>> {
    let with_i = options.intensity && cloud.intensity.is_some();
    let (size, nfields) = (if options.double { 8 } else { 4 }, if with_i { 4 } else { 3 });
    let list = |v: &str| vec![v; nfields].join(" ");
    let data = match (options.compressed, options.binary) {
        (true, _) => "binary_compressed",
        (false, true) => "binary",
        (false, false) => "ascii",
    };
    let header = format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z{}\nSIZE {}\nTYPE {}\nCOUNT {}\nWIDTH {}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {}\nDATA {data}\n",
        if with_i { " intensity" } else { "" },
        list(&size.to_string()),
        list("F"),
        list("1"),
        cloud.len(),
        cloud.len(),
    );
    let mut out = header.into_bytes();
    let intensity = |k: usize| cloud.intensity.as_ref().map_or(0.0, |v| v[k]);
    if options.compressed {
        // Column-major: all x, all y, all z, then all intensities.
        let mut raw = Vec::with_capacity(cloud.len() * nfields * size);
        for axis in 0..3 {
            for p in &cloud.xyz {
                super::push_le(&mut raw, p[axis], options.double);
            }
        }
        if with_i {
            for k in 0..cloud.len() {
                super::push_le(&mut raw, f64::from(intensity(k)), options.double);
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
    for (k, p) in cloud.xyz.iter().enumerate() {
        push_row(&mut out, p, with_i.then_some(intensity(k)), options, options.double);
    }
    Ok(out)
}

/// Writes `cloud` as PCD (atomically).
pub fn write_pcd(path: impl AsRef<Path>, cloud: &RawCloud, options: WriteOptions) -> Result<()> {
    crate::io::atomic::write_atomic(path.as_ref(), &pcd_bytes(cloud, options)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn round_trip(data: &[u8]) -> Vec<u8> {
        let packed = lzf_compress(data);
        assert_eq!(lzf_decompress(&packed, data.len()).unwrap(), data);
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
        let cloud = RawCloud { xyz, intensity, skipped: 0 };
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
