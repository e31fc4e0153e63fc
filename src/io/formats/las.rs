//! LAS and LAZ through the `las` crate (feature `las`, on by default).
//! Coordinates come back scaled to metres in `f64`; intensity is LAS's raw
//! 16-bit value as `f32` (0..65535), not rescaled: its meaning varies by
//! sensor. Writing uses point format 0, millimetre scale, and an offset at
//! the cloud's rounded minimum so far-away coordinates keep their precision;
//! `.laz` is compressed.

use std::path::Path;

use super::{Builder, RawCloud, WriteOptions};
use crate::error::{Error, Result};

fn las_err(path: &Path, e: las::Error) -> Error {
    match e {
        las::Error::Io(io) => Error::io(path, io),
        other => Error::parse(path, None, other.to_string()),
    }
}

/// Reads a `.las` or `.laz` file.
pub fn read_las(path: &Path) -> Result<RawCloud> {
    // Open first so a missing file is an I/O error, not a parse error.
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut reader = las::Reader::new(std::io::BufReader::new(file)).map_err(|e| las_err(path, e))?;
    let n = reader.header().number_of_points();
    let data = reader.read_all().map_err(|e| las_err(path, e))?;
    if (data.len() as u64) < n {
        return Err(Error::parse(
            path,
            None,
            format!("truncated: the header promises {n} points, the file holds {}", data.len()),
        ));
    }
    let mut b = Builder::new(data.len(), true);
    for p in data.points() {
        let p = p.map_err(|e| las_err(path, e))?;
        b.push([p.x, p.y, p.z], p.intensity as f64);
    }
    Ok(b.finish())
}

/// Writes `cloud` as `.las` (or compressed `.laz`, by extension).
pub fn write_las(path: &Path, cloud: &RawCloud, options: WriteOptions) -> Result<()> {
    let mut lo = [0.0f64; 3];
    if !cloud.is_empty() {
        lo = [f64::MAX; 3];
        for p in &cloud.xyz {
            for (a, v) in p.iter().enumerate() {
                lo[a] = lo[a].min(*v);
            }
        }
    }
    let t = |offset: f64| las::Transform { scale: 0.001, offset: offset.floor() };
    let mut builder = las::Builder::from((1, 2));
    builder.point_format = las::point::Format::new(0).map_err(|e| las_err(path, e))?;
    builder.transforms = las::Vector { x: t(lo[0]), y: t(lo[1]), z: t(lo[2]) };
    builder.generating_software = "ptseg-rs".into();
    let header = builder.into_header().map_err(|e| las_err(path, e))?;
    let mut writer = las::Writer::from_path(path, header).map_err(|e| las_err(path, e))?;
    for (k, p) in cloud.xyz.iter().enumerate() {
        let intensity = match (&cloud.intensity, options.intensity) {
            (Some(v), true) => v[k].round().clamp(0.0, u16::MAX as f32) as u16,
            _ => 0,
        };
        let point = las::Point { x: p[0], y: p[1], z: p[2], intensity, ..Default::default() };
        writer.write_point(point).map_err(|e| las_err(path, e))?;
    }
    writer.close().map_err(|e| las_err(path, e))
}
