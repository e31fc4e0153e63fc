//! An ONNX objectness model as a scorer, run by ONNX Runtime (feature
//! `onnx`): the Rust twin of the Python package's `OnnxScorer`, with the
//! same checks at load, the same chunking and the same sampling indices,
//! so that both give the same scores on the same batches.
//!
//! The two models the wheel ships are embedded in the library
//! ([`EmbeddedModel`]). ONNX Runtime itself is a shared library opened at
//! run time (see [`onnxruntime_candidates`]); nothing is downloaded or
//! linked at build time. `tract-onnx`, a pure-Rust runtime, was measured
//! too and left out: on these graphs it ran about ten times slower (the
//! README's "Rust" section has the figures).

mod runtime;
mod signature;

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use ort::session::{Session, SessionInputValue};
use ort::value::{Tensor, TensorElementType, ValueType};

pub use runtime::{onnxruntime_candidates, ORT_DYLIB_ENV};

use crate::error::{Error, Result};
use crate::parallel::NUM_THREADS_ENV;
use crate::segment::features::Features;
use crate::segment::sampling::{sample_batch, SamplingConfig};
use crate::segment::score::Objectness;
use signature::{Elem, Port, Signature, SAMPLING_KEY, SMALL_SCORE_KEY};

/// Segments per ONNX Runtime call for a model with a dynamic batch (the
/// Python scorer's default too): the network's per-batch intermediates
/// then stay in cache.
pub const DEFAULT_CHUNK: usize = 64;

/// The objectness models embedded in the library, the files the Python
/// wheel ships in `ptseg_rs/models/` (see `MODEL_CARD.md` there).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EmbeddedModel {
    /// `default.onnx`: segment clouds without background (the paper's
    /// protocol), what Python's `segment` uses; 128 points per segment.
    Foreground,
    /// `sweep.onnx`: ground-removed whole sweeps, what Python's
    /// `segment_scan` uses; 64 points per segment.
    Sweep,
}

impl EmbeddedModel {
    /// The model's file name in the Python package.
    pub fn file_name(self) -> &'static str {
        match self {
            EmbeddedModel::Foreground => "default.onnx",
            EmbeddedModel::Sweep => "sweep.onnx",
        }
    }

    /// The model's ONNX bytes.
    pub fn bytes(self) -> &'static [u8] {
        match self {
            EmbeddedModel::Foreground => {
                include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/python/ptseg_rs/models/default.onnx"))
            }
            EmbeddedModel::Sweep => {
                include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/python/ptseg_rs/models/sweep.onnx"))
            }
        }
    }
}

/// How an [`OnnxScorer`] runs its model.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OnnxOptions {
    /// ONNX Runtime's intra-op threads; `None` takes `PTSEG_NUM_THREADS`
    /// when set (the crate's thread count), else ONNX Runtime's default
    /// (one per physical core).
    pub threads: Option<usize>,
    /// Let idle intra-op threads busy-wait for work. Off by default: they
    /// would compete with the clustering and preprocessing for the cores.
    pub spin: bool,
    /// For a model with a dynamic batch, the most segments per call
    /// (`None`: the whole batch at once). Scores do not depend on it beyond
    /// float rounding.
    pub chunk_size: Option<usize>,
    /// The ONNX Runtime library; `None` looks in the usual places
    /// ([`onnxruntime_candidates`]). The first scorer of a process loads
    /// it; later ones must name the same library or none.
    pub library: Option<PathBuf>,
}

impl Default for OnnxOptions {
    fn default() -> Self {
        OnnxOptions { threads: None, spin: false, chunk_size: Some(DEFAULT_CHUNK), library: None }
    }
}

/// An objectness model in ONNX, scoring preprocessed batches.
///
/// The model must have one float32 input of shape `(batch, P, 3)` (batch
/// dynamic or fixed, `P` fixed) and one float32 output of shape `(batch,)`
/// or `(batch, 1)`. A PointNet++ model may also declare the
/// farthest-point-sampling and ball-query indices it needs as int64 inputs
/// (`fps{l}`, `group{l}_{k}`, see [`SamplingConfig::outputs`]), described by
/// its metadata `ptseg.sampling` (JSON `[[centres, radii, samples], ...]`);
/// the float input is then named `points`, and the scorer computes the
/// indices with [`sample_batch`] for each chunk. Loading checks all this and
/// fails with [`Error::Model`] saying what was expected and what was found.
///
/// A model with a fixed batch size `b` is fed chunks of `b` segments, the
/// last one padded by repeating its first item.
///
/// ```no_run
/// use ptseg_rs::{read_points, segment_scan, GroundConfig, OnnxScorer, ScanOptions, SegmentOptions};
///
/// let mut scorer = OnnxScorer::embedded_sweep()?;
/// let mut options = SegmentOptions::default();
/// options.features.num_points = scorer.num_points();
/// let scan = ScanOptions { ground: Some(GroundConfig::default()), ..ScanOptions::default() };
/// let seg = segment_scan(&read_points("000001.bin")?, &mut scorer, &scan, &options)?;
/// println!("{} segments", seg.len());
/// # Ok::<(), ptseg_rs::Error>(())
/// ```
#[derive(Debug)]
pub struct OnnxScorer {
    session: Session,
    signature: Signature,
    chunk_size: Option<usize>,
    name: String,
    small_score: Option<f32>,
}

impl OnnxScorer {
    /// Loads a model from its ONNX bytes with the default options.
    pub fn from_bytes(bytes: &[u8]) -> Result<OnnxScorer> {
        OnnxScorer::from_bytes_with(bytes, &OnnxOptions::default())
    }

    /// Loads a model from its ONNX bytes; `<bytes>` stands for it in
    /// messages.
    pub fn from_bytes_with(bytes: &[u8], options: &OnnxOptions) -> Result<OnnxScorer> {
        OnnxScorer::load("<bytes>".into(), options, |b| b.commit_from_memory(bytes))
    }

    /// Loads a model file with the default options.
    pub fn from_file(path: impl AsRef<Path>) -> Result<OnnxScorer> {
        OnnxScorer::from_file_with(path, &OnnxOptions::default())
    }

    /// Loads a model file.
    pub fn from_file_with(path: impl AsRef<Path>, options: &OnnxOptions) -> Result<OnnxScorer> {
        let path = path.as_ref();
        // Read here, so that a missing file is an `Error::Io` like
        // everywhere else in the crate.
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        OnnxScorer::load(path.display().to_string(), options, |b| b.commit_from_memory(&bytes))
    }

    /// One of the embedded models with the default options.
    pub fn embedded(model: EmbeddedModel) -> Result<OnnxScorer> {
        OnnxScorer::embedded_with(model, &OnnxOptions::default())
    }

    /// One of the embedded models.
    pub fn embedded_with(model: EmbeddedModel, options: &OnnxOptions) -> Result<OnnxScorer> {
        OnnxScorer::load(model.file_name().into(), options, |b| b.commit_from_memory(model.bytes()))
    }

    /// The embedded foreground model, `default.onnx` ([`EmbeddedModel::Foreground`]).
    pub fn embedded_foreground() -> Result<OnnxScorer> {
        OnnxScorer::embedded(EmbeddedModel::Foreground)
    }

    /// The embedded sweep model, `sweep.onnx` ([`EmbeddedModel::Sweep`]).
    pub fn embedded_sweep() -> Result<OnnxScorer> {
        OnnxScorer::embedded(EmbeddedModel::Sweep)
    }

    fn load(
        name: String,
        options: &OnnxOptions,
        commit: impl FnOnce(&mut ort::session::builder::SessionBuilder) -> ort::Result<Session>,
    ) -> Result<OnnxScorer> {
        if options.chunk_size == Some(0) {
            return Err(Error::invalid("chunk_size", "expected at least 1 segment per call"));
        }
        if options.threads == Some(0) {
            return Err(Error::invalid("threads", "expected at least 1 thread"));
        }
        let env = runtime::ensure_loaded(options.library.as_deref())?;
        let fail = |e: String| Error::Model(format!("cannot load ONNX model {name}: {e}"));
        let threads = options.threads.or_else(|| {
            // Read as the rest of the crate reads it: a value that is not a
            // positive integer is ignored.
            std::env::var(NUM_THREADS_ENV).ok().and_then(|v| v.trim().parse::<usize>().ok()).filter(|&n| n > 0)
        });
        let mut builder = Session::builder(&env).map_err(|e| fail(e.to_string()))?;
        if let Some(n) = threads {
            builder = builder.with_intra_threads(n).map_err(|e| fail(e.to_string()))?;
        }
        builder = builder
            .with_config_entry("session.intra_op.allow_spinning", if options.spin { "1" } else { "0" })
            .map_err(|e| fail(e.to_string()))?;
        let session = commit(&mut builder).map_err(|e| fail(e.to_string()))?;
        let inputs: Vec<Port> = session.inputs().iter().map(|o| port(o.name(), o.dtype())).collect();
        let outputs: Vec<Port> = session.outputs().iter().map(|o| port(o.name(), o.dtype())).collect();
        let (sampling, small_score) = {
            let metadata = session.metadata().map_err(|e| fail(e.to_string()))?;
            (metadata.custom(SAMPLING_KEY), metadata.custom(SMALL_SCORE_KEY))
        };
        let small_score = signature::small_score(&name, small_score.as_deref())?;
        let signature = signature::check(&name, &inputs, &outputs, sampling.as_deref())?;
        Ok(OnnxScorer { session, signature, chunk_size: options.chunk_size, name, small_score })
    }

    /// `P`, the points per segment the model takes: set
    /// [`FeatureConfig::num_points`](crate::FeatureConfig::num_points) to it.
    pub fn num_points(&self) -> usize {
        self.signature.num_points
    }

    /// The score the model declares for nodes under `min_points` (metadata
    /// `ptseg.small_score`), which Python's `segment` uses when not told
    /// otherwise: set [`SegmentOptions::small_score`](crate::SegmentOptions::small_score)
    /// to it to segment as Python does.
    pub fn small_score(&self) -> Option<f32> {
        self.small_score
    }

    /// The model's fixed batch size, or `None` when dynamic.
    pub fn batch_size(&self) -> Option<usize> {
        self.signature.batch_size
    }

    /// The model's sampling configuration (`ptseg.sampling`), or `None` for
    /// a model with one input.
    pub fn sampling(&self) -> Option<&SamplingConfig> {
        self.signature.sampling.as_ref()
    }

    /// What the model was loaded from: a path, an embedded model's file
    /// name, or `<bytes>`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Scores `items` preprocessed segments (row-major `(items, P, 3)`) in
    /// one call of the model.
    fn run(&mut self, points: &[f32], items: usize) -> Result<Vec<f32>> {
        let p = self.signature.num_points;
        let fail = |e: ort::Error| Error::Scorer(format!("{}: {e}", self.name));
        let mut inputs: Vec<(Cow<'_, str>, SessionInputValue<'_>)> = Vec::new();
        let tensor = Tensor::from_array(([items, p, 3], points.to_vec())).map_err(fail)?;
        inputs.push((Cow::Borrowed(self.signature.points.as_str()), tensor.into()));
        if let Some(config) = &self.signature.sampling {
            let batch = sample_batch(points, p, config)?;
            for (name, shape, idx) in batch.arrays {
                let mut full = vec![items];
                full.extend(shape);
                let data: Vec<i64> = idx.into_iter().map(i64::from).collect();
                inputs.push((Cow::Owned(name), Tensor::from_array((full, data)).map_err(fail)?.into()));
            }
        }
        let outputs = self.session.run(inputs).map_err(fail)?;
        let (_, scores) = outputs[self.signature.output.as_str()].try_extract_tensor::<f32>().map_err(fail)?;
        Ok(scores.to_vec())
    }
}

/// An input or output as the load checks see it.
fn port(name: &str, dtype: &ValueType) -> Port {
    match dtype {
        ValueType::Tensor { ty, shape, .. } => Port {
            name: name.to_string(),
            elem: match ty {
                TensorElementType::Float32 => Elem::F32,
                TensorElementType::Int64 => Elem::I64,
                other => Elem::Other(format!("{other:?}").to_lowercase()),
            },
            dims: shape.iter().map(|&d| (d >= 0).then_some(d)).collect(),
        },
        other => Port { name: name.to_string(), elem: Elem::Other(format!("{other:?}")), dims: Vec::new() },
    }
}

impl Objectness for OnnxScorer {
    fn score(&mut self, batch: &Features) -> Result<Vec<f32>> {
        let p = self.signature.num_points;
        if batch.num_points != p {
            return Err(Error::Scorer(format!(
                "{}: the model takes {p} points per segment, got a batch of {}",
                self.name, batch.num_points
            )));
        }
        let items = batch.num_items();
        if items == 0 {
            return Ok(Vec::new());
        }
        let fixed = self.signature.batch_size;
        let size = fixed.or(self.chunk_size).unwrap_or(items);
        let w = p * 3;
        let mut out = Vec::with_capacity(items);
        for start in (0..items).step_by(size) {
            let n = size.min(items - start);
            let chunk = &batch.points[start * w..(start + n) * w];
            let scores = match fixed {
                Some(b) if n < b => {
                    let mut padded = chunk.to_vec();
                    for _ in n..b {
                        padded.extend_from_slice(&chunk[..w]);
                    }
                    self.run(&padded, b)?
                }
                _ => self.run(chunk, n)?,
            };
            if scores.len() < n {
                return Err(Error::Scorer(format!(
                    "{}: expected {n} scores from the model, got {}",
                    self.name,
                    scores.len()
                )));
            }
            let keep = if fixed.is_some() { n } else { scores.len() };
            out.extend_from_slice(&scores[..keep]);
        }
        Ok(out)
    }

    fn num_points(&self) -> Option<usize> {
        Some(self.signature.num_points)
    }
}
