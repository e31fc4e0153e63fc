//! numpy `.npy` (format versions 1-3): a float32 or float64 array of shape
//! `(N, 3)` (xyz), `(N, 4+)` (xyz, intensity, extra columns) or `(H, W, C)`
//! (an organised cloud, `C >= 3`), C or Fortran order, either byte order.
//! Columns are fields `x`, `y`, `z`, `intensity`, then `c4`, `c5`, ...

use std::path::Path;

use super::{push_le, Column, Field, PointFields, RawCloud, Scalar, WriteOptions};
use crate::error::{Error, Result};

const MAGIC: &[u8] = b"\x93NUMPY";

/// Shapes `(rows, cols)` with at most this many rows and more than
/// [`TRANSPOSED_COLS`] columns are taken for a transposed `(C, N)` cloud.
pub(crate) const TRANSPOSED_ROWS: usize = 4;
/// See [`TRANSPOSED_ROWS`].
pub(crate) const TRANSPOSED_COLS: usize = 8;

/// Parses the bytes of a `.npy` file; `path` names it in errors.
pub fn parse_npy(bytes: &[u8], path: &Path) -> Result<RawCloud> {
    parse_npy_fields(bytes, path)?.to_raw(path)
}

/// The name of column `c` of a points array.
pub(crate) fn column_name(c: usize) -> String {
    match c {
        0 => "x".into(),
        1 => "y".into(),
        2 => "z".into(),
        3 => "intensity".into(),
        _ => format!("c{c}"),
    }
}

/// Parses a `.npy` file into its columns.
pub(crate) fn parse_npy_fields(bytes: &[u8], path: &Path) -> Result<PointFields> {
    let err = |m: String| Error::parse(path, None, m);
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err(err("not a .npy file (missing the \\x93NUMPY magic)".into()));
    }
    let major = bytes[6];
    let (header_len, start): (usize, usize) = match major {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12),
        _ => return Err(err(format!("unsupported .npy format version {major}"))),
    };
    let header =
        bytes.get(start..start.saturating_add(header_len)).ok_or_else(|| err("truncated .npy header".into()))?;
    let header = std::str::from_utf8(header).map_err(|_| err("the .npy header is not text".into()))?;
    let descr = dict_value(header, "descr").ok_or_else(|| err(format!("no 'descr' in the .npy header {header:?}")))?;
    let descr = descr.trim_matches(|c| c == '\'' || c == '"');
    let (little, scalar) = match descr {
        "<f4" | "|f4" => (true, Scalar::F32),
        "<f8" | "|f8" => (true, Scalar::F64),
        ">f4" => (false, Scalar::F32),
        ">f8" => (false, Scalar::F64),
        "=f4" => (cfg!(target_endian = "little"), Scalar::F32),
        "=f8" => (cfg!(target_endian = "little"), Scalar::F64),
        _ => return Err(err(format!("expected a float32 or float64 array, got dtype {descr:?}"))),
    };
    let fortran = dict_value(header, "fortran_order").map(|v| v.trim() == "True").unwrap_or(false);
    let shape = dict_value(header, "shape").ok_or_else(|| err(format!("no 'shape' in the .npy header {header:?}")))?;
    let dims: Vec<usize> = shape
        .trim_matches(|c| c == '(' || c == ')')
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>().map_err(|_| err(format!("bad shape {shape:?}"))))
        .collect::<Result<_>>()?;
    let (n, cols, organised) = match dims[..] {
        [r, c] if r <= TRANSPOSED_ROWS && c > TRANSPOSED_COLS => {
            return Err(err(format!(
                "shape ({r}, {c}) looks transposed: expected (N, 3) or (N, 4+) with one row per point \
                 (save points.T instead)"
            )))
        }
        [n, c] if c >= 3 => (n, c, None),
        [h, w, c] if c >= 3 => {
            (h.checked_mul(w).ok_or_else(|| err(format!("shape {shape} too large")))?, c, Some([h, w]))
        }
        _ => return Err(err(format!("expected an array of shape (N, 3), (N, 4+) or (H, W, 3+), got shape {shape}"))),
    };
    let data = &bytes[(start + header_len).min(bytes.len())..];
    let size = scalar.size();
    let need = n.checked_mul(cols).and_then(|v| v.checked_mul(size)).ok_or_else(|| err("shape too large".into()))?;
    if data.len() < need {
        return Err(err(format!("truncated: shape {shape} needs {need} data bytes, found {}", data.len())));
    }
    let mut fields = Vec::with_capacity(cols);
    for j in 0..cols {
        let mut col = Column::with_capacity(scalar, n, path)?;
        for i in 0..n {
            let k = if fortran { j * n + i } else { i * cols + j };
            col.push_bytes(&data[k * size..], little);
        }
        fields.push(Field::new(column_name(j), col));
    }
    Ok(PointFields { len: n, shape: organised, fields })
}

/// The text after `'key':` in a numpy header dict, up to the next top-level
/// comma (a tuple's commas are inside parentheses).
fn dict_value<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let k = header.find(&format!("'{key}'")).or_else(|| header.find(&format!("\"{key}\"")))?;
    let rest = &header[k + key.len() + 2..];
    let rest = rest.trim_start().strip_prefix(':')?.trim_start();
    let mut depth = 0i32;
    for (i, c) in rest.char_indices() {
        match c {
            '(' => depth += 1,
            ')' => {
                depth -= 1;
                if depth == 0 {
                    return Some(&rest[..=i]);
                }
            }
            ',' | '}' if depth == 0 => return Some(rest[..i].trim()),
            _ => {}
        }
    }
    None
}

/// The bytes of a version 1.0 `.npy` holding `(N, 3)` or `(N, 4)` floats
/// (`(H, W, 3|4)` for an organised cloud).
pub fn npy_bytes(cloud: &RawCloud, options: WriteOptions) -> Vec<u8> {
    encode(cloud, &[], options)
}

/// Like [`npy_bytes`], with `columns` (fields `c4`, `c5`, ...: the points
/// array's columns past intensity) appended in the same float type.
pub(crate) fn encode(cloud: &RawCloud, columns: &[Field], options: WriteOptions) -> Vec<u8> {
    let with_i = options.intensity && cloud.intensity.is_some();
    let cols = if with_i { 4 } else { 3 } + columns.len();
    let descr = if options.double { "<f8" } else { "<f4" };
    let shape = match cloud.shape {
        Some([h, w]) if h.checked_mul(w) == Some(cloud.len()) => format!("({h}, {w}, {cols})"),
        _ => format!("({}, {cols})", cloud.len()),
    };
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    // numpy pads the header with spaces and a newline to a multiple of 64.
    let total = (10 + header.len() + 1).div_ceil(64) * 64;
    header.push_str(&" ".repeat(total - 10 - header.len() - 1));
    header.push('\n');
    let mut out = Vec::with_capacity(total + cloud.len() * cols * if options.double { 8 } else { 4 });
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for (k, p) in cloud.xyz.iter().enumerate() {
        for &v in p {
            push_le(&mut out, v, options.double);
        }
        if with_i {
            let i = cloud.intensity.as_ref().map_or(0.0, |v| v[k]);
            push_le(&mut out, i as f64, options.double);
        }
        for c in columns {
            push_le(&mut out, c.values.get(k * c.count), options.double);
        }
    }
    out
}

/// Writes `cloud` as `.npy` (atomically).
pub fn write_npy(path: impl AsRef<Path>, cloud: &RawCloud, options: WriteOptions) -> Result<()> {
    if !options.double {
        cloud.check_fits_f32(true, "write with double=True to keep it")?;
    }
    crate::io::atomic::write_atomic(path.as_ref(), &npy_bytes(cloud, options))
}
