//! PLY: `ascii 1.0`, `binary_little_endian 1.0` and `binary_big_endian
//! 1.0`. The `vertex` element must have `x y z`; an intensity property (see
//! `INTENSITY_NAMES`) is optional; other properties and elements (faces,
//! with list properties) are skipped.

use std::path::Path;

use super::{push_row, Builder, RawCloud, Scalar, WriteOptions, INTENSITY_NAMES};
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

#[derive(PartialEq)]
enum Encoding {
    Ascii,
    Little,
    Big,
}

/// Parses the bytes of a `.ply` file; `path` names it in errors.
pub fn parse_ply(bytes: &[u8], path: &Path) -> Result<RawCloud> {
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
                        (Some(c), Some(v), Some(_)) => Prop::List(c, v),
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
    let find = |name: &str| vertex.props.iter().position(|p| matches!(p, Prop::Scalar(n, _) if n == name));
    let (Some(px), Some(py), Some(pz)) = (find("x"), find("y"), find("z")) else {
        return Err(header_err("PLY vertex element needs properties x, y and z".into()));
    };
    let pi = INTENSITY_NAMES.iter().find_map(|n| find(n));
    let mut b = Builder::new(vertex.count, pi.is_some());
    let body = &bytes[pos..];
    let mut vals = vec![0.0f64; vertex.props.len()];
    if encoding == Encoding::Ascii {
        let text = std::str::from_utf8(body).map_err(|_| header_err("PLY ascii data is not text".into()))?;
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
        for (e, el) in elements.iter().enumerate() {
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
                let mut toks = line.split_whitespace();
                for (j, p) in el.props.iter().enumerate() {
                    let Prop::Scalar(_, sc) = p else {
                        return Err(header_err("PLY list properties on vertices are not supported".into()));
                    };
                    let tok = toks.next().unwrap_or("");
                    vals[j] = tok.parse().map_err(|_| {
                        Error::parse(path, Some(line_no + k + 1), format!("expected a number, got {tok:?}"))
                    })?;
                    if *sc == Scalar::F32 {
                        vals[j] = vals[j] as f32 as f64;
                    }
                }
                b.push([vals[px], vals[py], vals[pz]], pi.map_or(0.0, |p| vals[p]));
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
            for row in 0..el.count {
                for (j, p) in el.props.iter().enumerate() {
                    match p {
                        Prop::Scalar(_, s) => {
                            let end = at + s.size();
                            let slice = body.get(at..end).ok_or_else(|| truncated(el, row))?;
                            if e == vi {
                                vals[j] = s.read(slice, little);
                            }
                            at = end;
                        }
                        Prop::List(c, v) => {
                            let slice = body.get(at..at + c.size()).ok_or_else(|| truncated(el, row))?;
                            let len = c.read(slice, little);
                            if !(0.0..=1e9).contains(&len) {
                                return Err(header_err(format!("bad list length {len} in element {:?}", el.name)));
                            }
                            at += c.size() + len as usize * v.size();
                            if at > body.len() {
                                return Err(truncated(el, row));
                            }
                        }
                    }
                }
                if e == vi {
                    b.push([vals[px], vals[py], vals[pz]], pi.map_or(0.0, |p| vals[p]));
                }
            }
            if e == vi {
                break;
            }
        }
    }
    Ok(b.finish())
}

/// The bytes of a PLY file with one `vertex` element `x y z [intensity]`.
pub fn ply_bytes(cloud: &RawCloud, options: WriteOptions) -> Vec<u8> {
    let with_i = options.intensity && cloud.intensity.is_some();
    let t = if options.double { "double" } else { "float" };
    let mut header = format!(
        "ply\nformat {} 1.0\ncomment written by ptseg-rs\nelement vertex {}\nproperty {t} x\nproperty {t} y\nproperty {t} z\n",
        if options.binary { "binary_little_endian" } else { "ascii" },
        cloud.len()
    );
    if with_i {
        header.push_str("property float intensity\n");
    }
    header.push_str("end_header\n");
    let mut out = header.into_bytes();
    for (k, p) in cloud.xyz.iter().enumerate() {
        let i = cloud.intensity.as_ref().map_or(0.0, |v| v[k]);
        push_row(&mut out, p, with_i.then_some(i), options, false);
    }
    out
}

/// Writes `cloud` as PLY (atomically).
pub fn write_ply(path: impl AsRef<Path>, cloud: &RawCloud, options: WriteOptions) -> Result<()> {
    crate::io::atomic::write_atomic(path.as_ref(), &ply_bytes(cloud, options))
}
