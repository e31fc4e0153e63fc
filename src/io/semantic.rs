//! Per-point labels in the SemanticKITTI layout: `labels/NNNNNN.label`
//! beside `velodyne/NNNNNN.bin`, one little-endian `u32` per point of the
//! scan, the semantic class in the lower 16 bits and the instance id in the
//! upper 16.
//!
//! Class ids are SemanticKITTI's raw ids (`semantic-kitti.yaml`, `labels:`),
//! not the 20-class training ids. The "things", whose instances are
//! objects, are the classes the official learning map sends to car,
//! bicycle, motorcycle, truck, other-vehicle, person, bicyclist and
//! motorcyclist: raw 10, 11, 13 (bus), 15, 16 (on-rails), 18, 20, 30, 31, 32
//! and the moving variants 252-259. Every other known id is "stuff".
//!
//! ```
//! use ptseg_rs::{pack_semantic, semantic_class_name, thing_class, unpack_semantic};
//!
//! let v = pack_semantic(252, 7); // a moving car, instance 7
//! assert_eq!(unpack_semantic(v), (252, 7));
//! assert_eq!(semantic_class_name(252), Some("moving-car"));
//! assert_eq!(thing_class(252), Some("car"));
//! assert_eq!(thing_class(40), None); // road is stuff
//! ```

use std::path::Path;

use crate::error::{Error, Result};

/// Bytes per point of a `.label` file: one `u32`.
pub const SEMANTIC_LABEL_BYTES: usize = 4;

/// SemanticKITTI's raw class ids and names (`semantic-kitti.yaml`,
/// `labels:`), ascending.
pub const SEMANTIC_KITTI_CLASSES: [(u16, &str); 34] = [
    (0, "unlabeled"),
    (1, "outlier"),
    (10, "car"),
    (11, "bicycle"),
    (13, "bus"),
    (15, "motorcycle"),
    (16, "on-rails"),
    (18, "truck"),
    (20, "other-vehicle"),
    (30, "person"),
    (31, "bicyclist"),
    (32, "motorcyclist"),
    (40, "road"),
    (44, "parking"),
    (48, "sidewalk"),
    (49, "other-ground"),
    (50, "building"),
    (51, "fence"),
    (52, "other-structure"),
    (60, "lane-marking"),
    (70, "vegetation"),
    (71, "trunk"),
    (72, "terrain"),
    (80, "pole"),
    (81, "traffic-sign"),
    (99, "other-object"),
    (252, "moving-car"),
    (253, "moving-bicyclist"),
    (254, "moving-person"),
    (255, "moving-motorcyclist"),
    (256, "moving-on-rails"),
    (257, "moving-bus"),
    (258, "moving-truck"),
    (259, "moving-other-vehicle"),
];

/// The thing classes of the official learning map, in its order (training
/// ids 1 to 8).
pub const THING_CLASSES: [&str; 8] =
    ["car", "bicycle", "motorcycle", "truck", "other-vehicle", "person", "bicyclist", "motorcyclist"];

/// The name of a raw SemanticKITTI class id; `None` for an unknown id.
pub fn semantic_class_name(id: u16) -> Option<&'static str> {
    SEMANTIC_KITTI_CLASSES.binary_search_by_key(&id, |c| c.0).ok().map(|k| SEMANTIC_KITTI_CLASSES[k].1)
}

/// The thing class (learning-map name, one of [`THING_CLASSES`]) of a raw
/// class id, `None` for stuff and unknown ids. Follows the official
/// learning map: bus and on-rails are other-vehicle, every moving variant
/// its static class.
pub fn thing_class(id: u16) -> Option<&'static str> {
    let k = match id {
        10 | 252 => 0,
        11 => 1,
        15 => 2,
        18 | 258 => 3,
        13 | 16 | 20 | 256 | 257 | 259 => 4,
        30 | 254 => 5,
        31 | 253 => 6,
        32 | 255 => 7,
        _ => return None,
    };
    Some(THING_CLASSES[k])
}

/// One packed label: `class | instance << 16`.
pub fn pack_semantic(class: u16, instance: u16) -> u32 {
    class as u32 | (instance as u32) << 16
}

/// A packed label's `(class, instance)`.
pub fn unpack_semantic(label: u32) -> (u16, u16) {
    ((label & 0xFFFF) as u16, (label >> 16) as u16)
}

/// Reads `path`, a SemanticKITTI `.label` file, for a scan of `num_points`
/// points.
///
/// # Errors
/// [`Error::Io`] when the file cannot be read (a missing file is
/// `NotFound`); [`Error::Parse`] when its size is not `4 * num_points`
/// bytes, or when it holds class ids SemanticKITTI does not define (the
/// message lists them, where the first is, and the known ids).
pub fn read_semantic_labels(path: impl AsRef<Path>, num_points: usize) -> Result<Vec<u32>> {
    let path = path.as_ref();
    let size = std::fs::metadata(path).map_err(|e| Error::io(path, e))?.len();
    let expected = num_points as u64 * SEMANTIC_LABEL_BYTES as u64;
    if size != expected {
        return Err(size_error(path, size, num_points));
    }
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse_semantic_labels(&bytes, num_points, path)
}

/// Parses the bytes of a `.label` file (see [`read_semantic_labels`]);
/// `path` names it in errors.
pub fn parse_semantic_labels(bytes: &[u8], num_points: usize, path: &Path) -> Result<Vec<u32>> {
    if bytes.len() as u64 != num_points as u64 * SEMANTIC_LABEL_BYTES as u64 {
        return Err(size_error(path, bytes.len() as u64, num_points));
    }
    let labels: Vec<u32> = bytes.as_chunks::<4>().0.iter().map(|b| u32::from_le_bytes(*b)).collect();
    check_classes(&labels, path)?;
    Ok(labels)
}

fn size_error(path: &Path, size: u64, num_points: usize) -> Error {
    let found = if size.is_multiple_of(SEMANTIC_LABEL_BYTES as u64) {
        format!("{} labels ({size} bytes)", size / SEMANTIC_LABEL_BYTES as u64)
    } else {
        format!("{size} bytes, not a whole number of labels")
    };
    Error::parse(
        path,
        None,
        format!(
            "expected one uint32 label per point of the scan, {num_points} labels ({} bytes), got {found}",
            num_points as u64 * SEMANTIC_LABEL_BYTES as u64
        ),
    )
}

/// Fails on a class id SemanticKITTI does not define, naming every
/// unknown id found, where the first is, and the known ids.
pub fn check_classes(labels: &[u32], path: &Path) -> Result<()> {
    match unknown_classes(labels) {
        None => Ok(()),
        Some(message) => Err(Error::parse(path, None, message)),
    }
}

/// The message for the unknown class ids of `labels`, `None` when every id
/// is known.
pub(crate) fn unknown_classes(labels: &[u32]) -> Option<String> {
    let first = labels.iter().position(|&l| semantic_class_name(unpack_semantic(l).0).is_none())?;
    let mut unknown: Vec<u16> =
        labels[first..].iter().map(|&l| unpack_semantic(l).0).filter(|&c| semantic_class_name(c).is_none()).collect();
    unknown.sort_unstable();
    unknown.dedup();
    let shown: Vec<String> = unknown.iter().take(20).map(|c| c.to_string()).collect();
    let more = if unknown.len() > 20 { format!(" and {} more", unknown.len() - 20) } else { String::new() };
    let known: Vec<String> = SEMANTIC_KITTI_CLASSES.iter().map(|c| c.0.to_string()).collect();
    Some(format!(
        "unknown SemanticKITTI class id(s) {}{more} (the lower 16 bits; the first at point {first}); known ids: {}",
        shown.join(", "),
        known.join(", ")
    ))
}

/// The bytes of a `.label` file: what [`write_semantic_labels`] writes.
pub fn semantic_label_bytes(labels: &[u32]) -> Vec<u8> {
    labels.iter().flat_map(|l| l.to_le_bytes()).collect()
}

/// Writes `labels` as a SemanticKITTI `.label` file, atomically.
pub fn write_semantic_labels(path: impl AsRef<Path>, labels: &[u32]) -> Result<()> {
    crate::io::atomic::write_atomic(path.as_ref(), &semantic_label_bytes(labels))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes_are_sorted_and_things_follow_the_learning_map() {
        assert!(SEMANTIC_KITTI_CLASSES.windows(2).all(|w| w[0].0 < w[1].0));
        let things: Vec<u16> =
            SEMANTIC_KITTI_CLASSES.iter().map(|c| c.0).filter(|&c| thing_class(c).is_some()).collect();
        assert_eq!(things, [10, 11, 13, 15, 16, 18, 20, 30, 31, 32, 252, 253, 254, 255, 256, 257, 258, 259]);
        assert_eq!(thing_class(13), Some("other-vehicle"));
        assert_eq!(thing_class(253), Some("bicyclist"));
        assert_eq!(thing_class(99), None);
        assert_eq!(thing_class(3), None);
        assert_eq!(semantic_class_name(3), None);
        assert_eq!(semantic_class_name(81), Some("traffic-sign"));
    }

    #[test]
    fn round_trip_and_errors() {
        let dir = std::env::temp_dir().join(format!("ptseg-semantic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("000000.label");
        let labels = [pack_semantic(40, 0), pack_semantic(10, 3), pack_semantic(254, 65535)];
        write_semantic_labels(&path, &labels).unwrap();
        assert_eq!(read_semantic_labels(&path, 3).unwrap(), labels);
        let err = read_semantic_labels(&path, 4).unwrap_err().to_string();
        assert!(err.contains("000000.label") && err.contains("4 labels (16 bytes), got 3 labels (12 bytes)"), "{err}");
        let err = parse_semantic_labels(&[0; 5], 1, &path).unwrap_err().to_string();
        assert!(err.contains("5 bytes, not a whole number"), "{err}");
        let bad = semantic_label_bytes(&[pack_semantic(40, 0), pack_semantic(17, 1), pack_semantic(3, 0)]);
        let err = parse_semantic_labels(&bad, 3, &path).unwrap_err().to_string();
        assert!(err.contains("class id(s) 3, 17") && err.contains("first at point 1"), "{err}");
        assert!(err.contains("known ids: 0, 1, 10,") && err.contains("259"), "{err}");
        let missing = read_semantic_labels(dir.join("missing.label"), 3).unwrap_err();
        assert!(matches!(&missing, Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
