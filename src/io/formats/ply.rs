//! PLY: `ascii 1.0`, `binary_little_endian 1.0` and `binary_big_endian
//! 1.0`. The `vertex` element must have `x y z`; every scalar vertex
//! property is read as a field, an intensity property (see
//! `INTENSITY_NAMES`) becomes the cloud's intensity; list properties and
//! other elements (faces) are skipped.

use std::path::Path;

use super::{out_fields, write_rows, Column, Field, PointFields, RawCloud, Scalar, WriteOptions};
use crate::error::{Error, Result};

enum Prop {
    Scalar(String, Scalar),
    List(Scalar, Scalar),
}

struct Element {
    name: String,
    count: usize,
    props: Vec<Prop>,
}

fn scalar(name: &str) -> Option<Scalar> {
    Some(match name {
        "char" | "int8" => Scalar::I8,
        "uchar" | "uint8" => Scalar::U8,
        "short" | "int16" => Scalar::I16,
        "ushort" | "uint16" => Scalar::U16,
        "int" | "int32" => Scalar::I32,
        "uint" | "uint32" => Scalar::U32,
        "float" | "float32" => Scalar::F32,
        "double" | "float64" => Scalar::F64,
        _ => return None,
    })
}

fn type_name(s: Scalar) -> Option<&'static str> {
    Some(match s {
        Scalar::I8 => "char",
        Scalar::U8 => "uchar",
        Scalar::I16 => "short",
        Scalar::U16 => "ushort",
        Scalar::I32 => "int",
        Scalar::U32 => "uint",
        Scalar::F32 => "float",
        Scalar::F64 => "double",
        Scalar::I64 | Scalar::U64 => return None,
    })
}

#[derive(PartialEq)]
enum Encoding {
    Ascii,
    Little,
    Big,
}

/// Parses the bytes of a `.ply` file; `path` names it in errors.
pub fn parse_ply(bytes: &[u8], path: &Path) -> Result<RawCloud> {
    parse_ply_fields(bytes, path)?.to_raw(path)
}

/// Parses the scalar vertex properties of a `.ply` file.
pub(crate) fn parse_ply_fields(bytes: &[u8], path: &Path) -> Result<PointFields> {
    let mut pos = 0usize;
    let mut line_no = 0usize;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        let Some(end) = bytes[pos..].iter().position(|&b| b == b'\n') else {
            return Err(Error::parse(path, Some(line_no + 1), "PLY header ends before end_header"));
        };
        line_no += 1;
        let line = std::str::from_utf8(&bytes[pos..pos + end])
            .map_err(|_| Error::parse(path, Some(line_no), "PLY header line is not text"))?
            .trim();
        pos += end + 1;
        let bad = |m: String| Error::parse(path, Some(line_no), m);
        if line_no == 1 {
            if line != "ply" {
                return Err(bad("not a PLY file (the first line must be \"ply\")".into()));
            }
            continue;
        }
        let toks: Vec<&str> = line.split_whitespace().collect();
        match toks.first().copied() {
            None | Some("comment") | Some("obj_info") => {}
            Some("format") => {
                encoding = Some(match toks.get(1).copied() {
                    Some("ascii") => Encoding::Ascii,
                    Some("binary_little_endian") => Encoding::Little,
                    Some("binary_big_endian") => Encoding::Big,
                    _ => return Err(bad(format!("unknown PLY format line {line:?}"))),
                })
            }
            Some("element") => {
                let (Some(name), Some(count)) = (toks.get(1), toks.get(2).and_then(|c| c.parse().ok())) else {
                    return Err(bad(format!("bad PLY element line {line:?}")));
                };
                elements.push(Element { name: name.to_string(), count, props: Vec::new() });
            }
            Some("property") => {
                let el = elements.last_mut().ok_or_else(|| bad("PLY property before any element".into()))?;
                let prop = if toks.get(1) == Some(&"list") {
                    match (toks.get(2).and_then(|t| scalar(t)), toks.get(3).and_then(|t| scalar(t)), toks.get(4)) {
                        (Some(c), Some(v), Some(_)) if !c.is_float() => Prop::List(c, v),
                        _ => return Err(bad(format!("bad PLY list property {line:?}"))),
                    }
                } else {
                    match (toks.get(1).and_then(|t| scalar(t)), toks.get(2)) {
                        (Some(s), Some(name)) => Prop::Scalar(name.to_ascii_lowercase(), s),
                        _ => return Err(bad(format!("bad PLY property {line:?}"))),
                    }
                };
                el.props.push(prop);
            }
            Some("end_header") => break,
            Some(other) => return Err(bad(format!("unknown PLY header keyword {other:?}"))),
        }
    }
    let header_err = |m: String| Error::parse(path, None, m);
    let encoding = encoding.ok_or_else(|| header_err("PLY header has no format line".into()))?;
    let vi = elements
        .iter()
        .position(|e| e.name == "vertex")
        .ok_or_else(|| header_err("PLY file has no vertex element".into()))?;
    let vertex = &elements[vi];
    let names: Vec<&str> = vertex
        .props
        .iter()
        .filter_map(|p| match p {
            Prop::Scalar(n, _) => Some(n.as_str()),
            Prop::List(..) => None,
        })
        .collect();
    for axis in ["x", "y", "z"] {
        if !names.contains(&axis) {
            return Err(header_err("PLY vertex element needs properties x, y and z".into()));
        }
    }
    for (k, n) in names.iter().enumerate() {
        if names[..k].contains(n) {
            return Err(header_err(format!("PLY vertex property {n:?} is listed twice")));
        }
    }
    let body = &bytes[pos..];
    let n = vertex.count;
    // Every vertex takes at least 2 bytes per property in ascii and its
    // scalars' sizes in binary: a count past that is a lie, caught before
    // anything is reserved for it.
    let min_row = if encoding == Encoding::Ascii {
        2 * vertex.props.len()
    } else {
        vertex.props.iter().map(|p| if let Prop::Scalar(_, s) = p { s.size() } else { 1 }).sum()
    };
    if n > 0 && n > (body.len() + 1) / min_row.max(1) {
        return Err(header_err(format!(
            "truncated: element \"vertex\" promises {n} rows, {} bytes of data cannot hold them",
            body.len()
        )));
    }
    let mut cols: Vec<Column> = vertex
        .props
        .iter()
        .filter_map(|p| match p {
            Prop::Scalar(_, s) => Some(Column::with_capacity(*s, n, path)),
            Prop::List(..) => None,
        })
        .collect::<Result<_>>()?;
    if encoding == Encoding::Ascii {
        let text = std::str::from_utf8(body).map_err(|_| header_err("PLY ascii data is not text".into()))?;
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
        for (e, el) in elements.iter().enumerate() {
            if el.props.is_empty() {
                continue;
            }
            for row in 0..el.count {
                let Some((k, line)) = lines.next() else {
                    return Err(header_err(format!(
                        "truncated: element {:?} promises {} rows, found {row}",
                        el.name, el.count
                    )));
                };
                if e != vi {
                    continue;
                }
                let at = |m: String| Error::parse(path, Some(line_no + k + 1), m);
                let mut toks = line.split_whitespace();
                let mut c = 0usize;
                for p in &el.props {
                    match p {
                        Prop::Scalar(name, _) => {
                            let tok = toks.next().ok_or_else(|| at(format!("no value for property {name}")))?;
                            cols[c].push_text(tok).map_err(|m| at(format!("property {name}: {m}")))?;
                            c += 1;
                        }
                        Prop::List(..) => {
                            let tok = toks.next().unwrap_or("");
                            let len: usize = tok.parse().map_err(|_| at(format!("bad list length {tok:?}")))?;
                            for _ in 0..len {
                                toks.next().ok_or_else(|| at("list shorter than its length".into()))?;
                            }
                        }
                    }
                }
            }
            if e == vi {
                break;
            }
        }
    } else {
        let little = encoding == Encoding::Little;
        let mut at = 0usize;
        let truncated = |el: &Element, row: usize| {
            header_err(format!(
                "truncated: element {:?} promises {} rows, the data ends in row {row}",
                el.name, el.count
            ))
        };
        for (e, el) in elements.iter().enumerate() {
            let fixed: Option<usize> = el
                .props
                .iter()
                .map(|p| match p {
                    Prop::Scalar(_, s) => Some(s.size()),
                    Prop::List(..) => None,
                })
                .sum();
            if e != vi {
                // Rows of scalars only are skipped at once (a count of
                // 10^18 empty rows must not loop); rows with lists one by
                // one, each at least a byte long, so the data bounds the loop.
                if let Some(size) = fixed {
                    let skip = size.checked_mul(el.count).filter(|s| at + s <= body.len());
                    at += skip.ok_or_else(|| truncated(el, body.len().saturating_sub(at) / size.max(1)))?;
                    continue;
                }
            }
            for row in 0..el.count {
                let mut c = 0usize;
                for p in &el.props {
                    match p {
                        Prop::Scalar(_, s) => {
                            let end = at + s.size();
                            let slice = body.get(at..end).ok_or_else(|| truncated(el, row))?;
                            if e == vi {
                                cols[c].push_bytes(slice, little);
                                c += 1;
                            }
                            at = end;
                        }
                        Prop::List(lc, v) => {
                            let slice = body.get(at..at + lc.size()).ok_or_else(|| truncated(el, row))?;
                            let len = lc.read(slice, little);
                            if !(0.0..=1e12).contains(&len) {
                                return Err(header_err(format!("bad list length {len} in element {:?}", el.name)));
                            }
                            at += lc.size() + len as usize * v.size();
                            if at > body.len() {
                                return Err(truncated(el, row));
                            }
                        }
                    }
                }
            }
            if e == vi {
                break;
            }
        }
    }
    let fields = names.iter().zip(cols).map(|(name, values)| Field::new(*name, values)).collect();
    Ok(PointFields { len: n, shape: None, fields })
}

/// The bytes of a PLY file with one `vertex` element `x y z [intensity]`.
pub fn ply_bytes(cloud: &RawCloud, options: WriteOptions) -> Vec<u8> {
    // Without extra fields nothing can fail.
    encode(cloud, &[], options).unwrap_or_default()
}

/// The bytes of a PLY file with one `vertex` element `x y z [intensity]`
/// and `extra` (one value per point each; PLY has no 64-bit integers).
pub(crate) fn encode(cloud: &RawCloud, extra: &[Field], options: WriteOptions) -> Result<Vec<u8>> {
    let fields = out_fields(cloud, extra, options, false);
    let mut header = format!(
        "ply\nformat {} 1.0\ncomment written by ptseg-rs\nelement vertex {}\n",
        if options.binary { "binary_little_endian" } else { "ascii" },
        cloud.len()
    );
    for f in &fields {
        let t = type_name(f.scalar).ok_or_else(|| {
            Error::invalid(
                "fields",
                format!("field {:?}: PLY has no 64-bit integer type; convert it to int32 or float64", f.name),
            )
        })?;
        if f.count != 1 {
            return Err(Error::invalid(
                "fields",
                format!("field {:?}: PLY properties hold one value per point", f.name),
            ));
        }
        header.push_str(&format!("property {t} {}\n", f.name));
    }
    header.push_str("end_header\n");
    let mut out = header.into_bytes();
    write_rows(cloud, &fields, options.binary, &mut out);
    Ok(out)
}

/// Writes `cloud` as PLY (atomically).
pub fn write_ply(path: impl AsRef<Path>, cloud: &RawCloud, options: WriteOptions) -> Result<()> {
    if !options.double {
        cloud.check_fits_f32(true, "write with double=True to keep it")?;
    }
    crate::io::atomic::write_atomic(path.as_ref(), &ply_bytes(cloud, options))
}
