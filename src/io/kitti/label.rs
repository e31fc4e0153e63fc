//! `label_2` object labels and `label_02` tracking labels.

use std::path::Path;

use super::numfmt::{fixed, int_or_fixed};
use crate::error::{Error, Result};
use crate::io::atomic::write_atomic;

/// The class name KITTI gives regions that are not annotated.
pub const DONTCARE: &str = "DontCare";

/// One object of a KITTI label file.
///
/// Geometry is in rectified camera coordinates (x right, y down, z forward),
/// as KITTI stores it. Values are `f64` so that what a file holds (up to the
/// tracking files' 9 significant digits) round-trips exactly.
#[derive(Debug, Clone, PartialEq)]
pub struct Label {
    /// Class name: `Car`, `Van`, `Truck`, `Pedestrian`, `Person_sitting`,
    /// `Cyclist`, `Tram`, `Misc` or `DontCare` (any word is accepted).
    pub class: String,
    /// Truncation in [0, 1] (object files) or level 0/1/2 (tracking files);
    /// -1 for DontCare.
    pub truncated: f64,
    /// Occlusion level 0..3 (fully visible .. unknown); -1 for DontCare.
    pub occluded: i32,
    /// Observation angle in [-pi, pi].
    pub alpha: f64,
    /// 2D box in the left colour image: left, top, right, bottom (pixels).
    pub bbox: [f64; 4],
    /// 3D box size: height, width, length (metres).
    pub dimensions: [f64; 3],
    /// Bottom centre of the 3D box in camera coordinates (metres).
    pub location: [f64; 3],
    /// Rotation about the camera y axis, in [-pi, pi].
    pub rotation_y: f64,
    /// Detection confidence (the 16th field of result files).
    pub score: Option<f64>,
    /// Track id (tracking labels only; -1 for DontCare there).
    pub track_id: Option<i64>,
}

impl Label {
    /// True for `DontCare` regions: they carry no 3D box and are not objects.
    pub fn is_dontcare(&self) -> bool {
        self.class == DONTCARE
    }

    /// Height, width and length.
    pub fn hwl(&self) -> (f64, f64, f64) {
        (self.dimensions[0], self.dimensions[1], self.dimensions[2])
    }
}

const FIELD_NAMES: [&str; 16] = [
    "type",
    "truncated",
    "occluded",
    "alpha",
    "bbox left",
    "bbox top",
    "bbox right",
    "bbox bottom",
    "height",
    "width",
    "length",
    "location x",
    "location y",
    "location z",
    "rotation_y",
    "score",
];

/// Parses the text of a `label_2` file (15 fields a line, 16 with a score).
/// `path` only names the source in errors. Blank lines are skipped.
pub fn parse_labels(text: &str, path: &Path) -> Result<Vec<Label>> {
    parse_lines(text, path, |fields, at| {
        if fields.len() != 15 && fields.len() != 16 {
            return Err(at.error(format!("expected 15 fields (16 with a score), got {}", fields.len())));
        }
        object_fields(fields, at)
    })
}

/// Applies `parse` to the whitespace-split fields of every non-blank line,
/// with the line's position for errors.
fn parse_lines<T>(text: &str, path: &Path, mut parse: impl FnMut(&[&str], Field<'_>) -> Result<T>) -> Result<Vec<T>> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let fields: Vec<&str> = line.split_whitespace().collect();
        if !fields.is_empty() {
            out.push(parse(&fields, Field { path, line: i + 1, offset: 0 })?);
        }
    }
    Ok(out)
}

/// Parses the text of a tracking `label_02/SSSS.txt` file: `frame track_id`
/// then the 15 object fields (16 with a score). Returns `(frame, label)` in
/// file order, with [`Label::track_id`] set.
pub fn parse_tracking_labels(text: &str, path: &Path) -> Result<Vec<(u32, Label)>> {
    parse_lines(text, path, |fields, at| {
        if fields.len() != 17 && fields.len() != 18 {
            return Err(at.error(format!(
                "expected 17 fields (frame, track id and the 15 object fields; 18 with a score), got {}",
                fields.len()
            )));
        }
        let frame: u32 =
            fields[0].parse().map_err(|_| at.error(format!("frame: expected an integer, got {:?}", fields[0])))?;
        let track: i64 =
            fields[1].parse().map_err(|_| at.error(format!("track id: expected an integer, got {:?}", fields[1])))?;
        let mut label = object_fields(&fields[2..], Field { offset: 2, ..at })?;
        label.track_id = Some(track);
        Ok((frame, label))
    })
}

/// Reads a `label_2` file.
pub fn read_labels(path: impl AsRef<Path>) -> Result<Vec<Label>> {
    let path = path.as_ref();
    parse_labels(&read_text(path)?, path)
}

/// Reads a tracking `label_02/SSSS.txt` file (see [`parse_tracking_labels`]).
pub fn read_tracking_labels(path: impl AsRef<Path>) -> Result<Vec<(u32, Label)>> {
    let path = path.as_ref();
    parse_tracking_labels(&read_text(path)?, path)
}

/// One line of a `label_2` file, without the newline, in KITTI's formatting
/// (`%.2f`; DontCare placeholders as integers).
pub fn format_label(label: &Label) -> String {
    let dc = label.is_dontcare();
    // KITTI prints DontCare's placeholder values (-1, -10, -1000) as integers
    // and every value of a real object with two decimals.
    let num = |v: f64| if dc { int_or_fixed(v, 2) } else { fixed(v, 2) };
    let mut parts = vec![label.class.clone(), num(label.truncated), label.occluded.to_string(), num(label.alpha)];
    parts.extend(label.bbox.iter().map(|&v| fixed(v, 2)));
    parts.extend(label.dimensions.iter().chain(&label.location).map(|&v| num(v)));
    parts.push(num(label.rotation_y));
    if let Some(s) = label.score {
        parts.push(fixed(s, 2));
    }
    parts.join(" ")
}

/// One line of a tracking label file, in KITTI's formatting (`%f`;
/// truncation as an integer level).
pub fn format_tracking_label(frame: u32, label: &Label) -> String {
    let mut parts = vec![
        frame.to_string(),
        label.track_id.unwrap_or(-1).to_string(),
        label.class.clone(),
        int_or_fixed(label.truncated, 6),
        label.occluded.to_string(),
        fixed(label.alpha, 6),
    ];
    parts.extend(label.bbox.iter().chain(&label.dimensions).chain(&label.location).map(|&v| fixed(v, 6)));
    parts.push(fixed(label.rotation_y, 6));
    if let Some(s) = label.score {
        parts.push(fixed(s, 6));
    }
    parts.join(" ")
}

/// The text of a `label_2` file: one line per label, each ending in `\n`.
pub fn format_labels(labels: &[Label]) -> String {
    labels.iter().map(|l| format_label(l) + "\n").collect()
}

/// The text of a tracking label file.
pub fn format_tracking_labels(labels: &[(u32, Label)]) -> String {
    labels.iter().map(|(f, l)| format_tracking_label(*f, l) + "\n").collect()
}

/// Writes a `label_2` file atomically; reading it back gives `labels` again.
pub fn write_labels(path: impl AsRef<Path>, labels: &[Label]) -> Result<()> {
    write_atomic(path.as_ref(), format_labels(labels).as_bytes())
}

/// Writes a tracking label file atomically.
pub fn write_tracking_labels(path: impl AsRef<Path>, labels: &[(u32, Label)]) -> Result<()> {
    write_atomic(path.as_ref(), format_tracking_labels(labels).as_bytes())
}

pub(crate) fn read_text(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    String::from_utf8(bytes).map_err(|e| Error::parse(path, None, format!("not UTF-8 text ({e})")))
}

/// Where a field sits, for error messages.
#[derive(Clone, Copy)]
struct Field<'a> {
    path: &'a Path,
    line: usize,
    /// Fields in front of the object fields (2 in tracking files).
    offset: usize,
}

impl Field<'_> {
    fn error(&self, message: String) -> Error {
        Error::parse(self.path, Some(self.line), message)
    }

    fn num(&self, fields: &[&str], k: usize) -> Result<f64> {
        let s = fields[k];
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.error(format!(
                "field {} ({}): expected a finite number, got {s:?}",
                k + 1 + self.offset,
                FIELD_NAMES[k]
            ))),
        }
    }
}

/// The 15 or 16 object fields of a line.
fn object_fields(f: &[&str], at: Field<'_>) -> Result<Label> {
    let occluded = f[2]
        .parse::<i32>()
        .map_err(|_| at.error(format!("field {} (occluded): expected an integer, got {:?}", 3 + at.offset, f[2])))?;
    let n = |k| at.num(f, k);
    Ok(Label {
        class: f[0].to_string(),
        truncated: n(1)?,
        occluded,
        alpha: n(3)?,
        bbox: [n(4)?, n(5)?, n(6)?, n(7)?],
        dimensions: [n(8)?, n(9)?, n(10)?],
        location: [n(11)?, n(12)?, n(13)?],
        rotation_y: n(14)?,
        score: if f.len() > 15 { Some(n(15)?) } else { None },
        track_id: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const CAR: &str = "Car 0.00 0 1.85 387.63 181.54 423.81 203.12 1.67 1.87 3.69 -16.53 2.39 58.49 1.57";
    const DC: &str = "DontCare -1 -1 -10 503.89 169.71 590.61 190.13 -1 -1 -1 -1000 -1000 -1000 -10";

    #[test]
    fn parses_and_formats_like_kitti() {
        let text = format!("{CAR}\n{DC}\n");
        let labels = parse_labels(&text, Path::new("x.txt")).unwrap();
        assert_eq!(labels.len(), 2);
        assert_eq!(labels[0].location, [-16.53, 2.39, 58.49]);
        assert!(!labels[0].is_dontcare() && labels[1].is_dontcare());
        assert_eq!(format_labels(&labels), text);
    }

    #[test]
    fn tracking_line_round_trips() {
        let line = "0 -1 DontCare -1 -1 -10.000000 356.400000 195.810000 374.100000 216.650000 -1000.000000 \
                    -1000.000000 -1000.000000 -10.000000 -1.000000 -1.000000 -1.000000";
        let labels = parse_tracking_labels(line, Path::new("t.txt")).unwrap();
        assert_eq!(labels[0].1.track_id, Some(-1));
        assert_eq!(format_tracking_labels(&labels), format!("{line}\n"));
    }

    #[test]
    fn errors_name_file_line_and_field() {
        let short = CAR.rsplit_once(' ').unwrap().0;
        let err = parse_labels(&format!("{CAR}\n{short}\n"), Path::new("l.txt")).unwrap_err();
        assert!(err.to_string().starts_with("l.txt:2: expected 15 fields"), "{err}");
        let bad = CAR.replace("387.63", "abc");
        let err = parse_labels(&bad, Path::new("l.txt")).unwrap_err();
        assert!(err.to_string().contains("l.txt:1: field 5 (bbox left)"), "{err}");
        let err = parse_labels(&CAR.replace("58.49", "nan"), Path::new("l.txt")).unwrap_err();
        assert!(matches!(err, Error::Parse { line: Some(1), .. }), "{err}");
    }

    #[test]
    fn value_safe_for_precise_scores() {
        let mut l = parse_labels(CAR, Path::new("x")).unwrap().remove(0);
        l.score = Some(0.98765);
        l.alpha = 1.0 / 3.0;
        let back = parse_labels(&format_label(&l), Path::new("x")).unwrap().remove(0);
        assert_eq!(back, l);
    }
}
