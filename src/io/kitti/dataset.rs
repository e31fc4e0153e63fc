//! Folder readers: the object-detection layout and the tracking layout.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::bin::read_bin;
use super::calib::{read_calib, Calib};
use super::label::{read_labels, read_text, read_tracking_labels, Label};
use crate::cloud::PointCloud;
use crate::error::{Error, Result};

/// One frame: the scan, its labels (when the folder has them) and calib.
#[derive(Debug, Clone)]
pub struct Frame {
    /// The frame id, e.g. `000001` (zero-padded as in the file names).
    pub id: String,
    /// The velodyne scan.
    pub points: PointCloud,
    /// The labels; `None` in folders without labels (KITTI `testing/`).
    /// Tracking labels carry their [`Label::track_id`].
    pub labels: Option<Vec<Label>>,
    /// The calibration.
    pub calib: Calib,
}

/// An object-detection folder (`training/` or `testing/`):
/// `velodyne/NNNNNN.bin`, `calib/NNNNNN.txt` and, when labelled,
/// `label_2/NNNNNN.txt`.
///
/// Opening it lists the frames only; each frame is read when asked for, so
/// iterating a split never holds more than one scan.
#[derive(Debug, Clone)]
pub struct KittiDataset {
    root: PathBuf,
    ids: Vec<String>,
    labelled: bool,
}

impl KittiDataset {
    /// All frames with a `velodyne/*.bin`, sorted by id.
    pub fn open(root: impl Into<PathBuf>) -> Result<Self> {
        let root = root.into();
        let mut ids = stems(&root.join("velodyne"), "bin")?;
        ids.sort();
        Ok(Self::new(root, ids))
    }

    /// The frames listed in a split file (one id per line, e.g. KITTI's
    /// `val.txt`), in the file's order. An id without a scan is an error
    /// naming the split file and line, found here rather than mid-run.
    pub fn with_split(root: impl Into<PathBuf>, split: impl AsRef<Path>) -> Result<Self> {
        let root = root.into();
        let split = split.as_ref();
        let text = read_text(split)?;
        let mut ids = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let id = line.trim();
            if id.is_empty() {
                continue;
            }
            check_id(id).map_err(|m| Error::parse(split, Some(i + 1), m))?;
            let bin = root.join("velodyne").join(format!("{id}.bin"));
            if !bin.is_file() {
                return Err(Error::parse(split, Some(i + 1), format!("frame {id}: no scan at {}", bin.display())));
            }
            ids.push(id.to_string());
        }
        Ok(Self::new(root, ids))
    }

    /// The frames `ids`, in that order; an id without a scan is an error.
    pub fn with_ids(root: impl Into<PathBuf>, ids: Vec<String>) -> Result<Self> {
        let root = root.into();
        for id in &ids {
            check_id(id).map_err(|m| Error::invalid("ids", m))?;
            let bin = root.join("velodyne").join(format!("{id}.bin"));
            if !bin.is_file() {
                return Err(Error::invalid("ids", format!("frame {id}: no scan at {}", bin.display())));
            }
        }
        Ok(Self::new(root, ids))
    }

    fn new(root: PathBuf, ids: Vec<String>) -> Self {
        let labelled = root.join("label_2").is_dir();
        KittiDataset { root, ids, labelled }
    }

    /// The folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The frame ids, in iteration order.
    pub fn ids(&self) -> &[String] {
        &self.ids
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// True when the dataset has no frame.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// True when the folder has a `label_2/` folder.
    pub fn is_labelled(&self) -> bool {
        self.labelled
    }

    /// The scan of frame `id`.
    pub fn points(&self, id: &str) -> Result<PointCloud> {
        read_bin(self.file(id, "velodyne", "bin")?)
    }

    /// The labels of frame `id`; `None` when the folder has no `label_2/`.
    pub fn labels(&self, id: &str) -> Result<Option<Vec<Label>>> {
        if !self.labelled {
            return Ok(None);
        }
        read_labels(self.file(id, "label_2", "txt")?).map(Some)
    }

    /// The calib of frame `id`.
    pub fn calib(&self, id: &str) -> Result<Calib> {
        read_calib(self.file(id, "calib", "txt")?)
    }

    /// Frame `id` (any id with files, listed or not).
    pub fn frame(&self, id: &str) -> Result<Frame> {
        Ok(Frame { id: id.to_string(), points: self.points(id)?, labels: self.labels(id)?, calib: self.calib(id)? })
    }

    /// The listed frames in order, each read when the iterator reaches it.
    pub fn iter(&self) -> impl Iterator<Item = Result<Frame>> + '_ {
        self.ids.iter().map(|id| self.frame(id))
    }

    fn file(&self, id: &str, dir: &str, ext: &str) -> Result<PathBuf> {
        check_id(id).map_err(|m| Error::invalid("id", m))?;
        Ok(self.root.join(dir).join(format!("{id}.{ext}")))
    }
}

/// One sequence of a tracking folder: `velodyne/SSSS/NNNNNN.bin`,
/// `label_02/SSSS.txt` (optional) and `calib/SSSS.txt`.
///
/// The calib and the labels (one small file each) are read when the
/// sequence is opened; scans are read per frame.
#[derive(Debug, Clone)]
pub struct KittiTrackingDataset {
    root: PathBuf,
    sequence: String,
    frames: Vec<u32>,
    width: usize,
    calib: Calib,
    labels: Option<BTreeMap<u32, Vec<Label>>>,
}

impl KittiTrackingDataset {
    /// Opens sequence `sequence` (e.g. `0001`) of a tracking `training/` or
    /// `testing/` folder.
    pub fn open(root: impl Into<PathBuf>, sequence: &str) -> Result<Self> {
        let root = root.into();
        check_id(sequence).map_err(|m| Error::invalid("sequence", m))?;
        let dir = root.join("velodyne").join(sequence);
        let names = stems(&dir, "bin")?;
        let mut frames = Vec::with_capacity(names.len());
        for name in &names {
            let frame = name
                .parse::<u32>()
                .map_err(|_| Error::parse(dir.join(format!("{name}.bin")), None, "scan name is not a frame number"))?;
            frames.push(frame);
        }
        frames.sort_unstable();
        let width = names.iter().map(|n| n.len()).max().unwrap_or(6);
        let calib = read_calib(root.join("calib").join(format!("{sequence}.txt")))?;
        let label_path = root.join("label_02").join(format!("{sequence}.txt"));
        let labels = if label_path.is_file() {
            let mut by_frame: BTreeMap<u32, Vec<Label>> = BTreeMap::new();
            for (frame, label) in read_tracking_labels(&label_path)? {
                by_frame.entry(frame).or_default().push(label);
            }
            Some(by_frame)
        } else {
            None
        };
        Ok(KittiTrackingDataset { root, sequence: sequence.to_string(), frames, width, calib, labels })
    }

    /// The folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The sequence id.
    pub fn sequence(&self) -> &str {
        &self.sequence
    }

    /// The frame numbers with a scan, ascending.
    pub fn frames(&self) -> &[u32] {
        &self.frames
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// True when the sequence has no scan.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// The sequence's calib (tracking layout).
    pub fn calib(&self) -> &Calib {
        &self.calib
    }

    /// True when the sequence has a label file.
    pub fn is_labelled(&self) -> bool {
        self.labels.is_some()
    }

    /// The labels of `frame` (empty for a frame without objects); `None`
    /// without a label file.
    pub fn labels(&self, frame: u32) -> Option<Vec<Label>> {
        self.labels.as_ref().map(|m| m.get(&frame).cloned().unwrap_or_default())
    }

    /// Every label of the sequence as `(frame, label)`, by frame.
    pub fn all_labels(&self) -> Vec<(u32, Label)> {
        let Some(m) = &self.labels else { return Vec::new() };
        m.iter().flat_map(|(&f, ls)| ls.iter().map(move |l| (f, l.clone()))).collect()
    }

    /// The scan of `frame`.
    pub fn points(&self, frame: u32) -> Result<PointCloud> {
        read_bin(self.root.join("velodyne").join(&self.sequence).join(format!("{}.bin", self.frame_id(frame))))
    }

    /// Frame `frame`, read now.
    pub fn frame(&self, frame: u32) -> Result<Frame> {
        Ok(Frame {
            id: self.frame_id(frame),
            points: self.points(frame)?,
            labels: self.labels(frame),
            calib: self.calib.clone(),
        })
    }

    /// The frames in order, each read when the iterator reaches it.
    pub fn iter(&self) -> impl Iterator<Item = Result<Frame>> + '_ {
        self.frames.iter().map(|&f| self.frame(f))
    }

    fn frame_id(&self, frame: u32) -> String {
        format!("{frame:0width$}", width = self.width)
    }
}

/// Ids become file names: keep them to one path component.
fn check_id(id: &str) -> std::result::Result<(), String> {
    if id.is_empty() || id.contains(['/', '\\']) || id == "." || id == ".." {
        Err(format!("{id:?} is not a frame id"))
    } else {
        Ok(())
    }
}

/// File stems in `dir` with extension `ext`, unsorted.
fn stems(dir: &Path, ext: &str) -> Result<Vec<String>> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let path = entry.map_err(|e| Error::io(dir, e))?.path();
        if path.extension().is_some_and(|e| e == ext) && path.is_file() {
            if let Some(stem) = path.file_stem().and_then(|s| s.to_str()) {
                out.push(stem.to_string());
            }
        }
    }
    Ok(out)
}
