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
use crate::segment::sampling::{sample_batch_on, SamplingConfig};
use crate::segment::score::Objectness;
use signature::{Elem, Port, Signature, MIN_POINTS_KEY, SAMPLING_KEY, SMALL_SCORE_KEY};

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
    /// ONNX Runtime's intra-op threads per chunk; `None`: one when chunks
    /// run side by side (`workers` above one), else `PTSEG_NUM_THREADS`
    /// when set (the crate's thread count), else ONNX Runtime's default
    /// (one per physical core).
    pub threads: Option<usize>,
    /// Chunks scored at once, each by its own thread with its own session;
    /// `None`: [`crate::num_threads`] when `threads` is not given, else 1.
    /// The embedded models' layers are too small to split well across
    /// intra-op threads: on 2 cores, side-by-side chunks scored a sweep's
    /// nodes about 1.7x as fast (`benches/README.md`). A dynamic batch is
    /// cut into chunks of at most `chunk_size`, as even as they come and a
    /// multiple of the workers in number, so each worker gets the same
    /// share (a batch of one chunk or less is split too). Scores do not
    /// depend on it beyond float rounding.
    pub workers: Option<usize>,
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
        OnnxOptions { threads: None, workers: None, spin: false, chunk_size: Some(DEFAULT_CHUNK), library: None }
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
/// indices with [`sample_batch`](crate::sample_batch) for each chunk. Loading checks all this and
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
    /// One per worker: a run needs its session to itself.
    sessions: Vec<Session>,
    signature: Signature,
    chunk_size: Option<usize>,
    name: String,
    small_score: Option<f32>,
    min_points: Option<usize>,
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
        commit: impl Fn(&mut ort::session::builder::SessionBuilder) -> ort::Result<Session>,
    ) -> Result<OnnxScorer> {
        if options.chunk_size == Some(0) {
            return Err(Error::invalid("chunk_size", "expected at least 1 segment per call"));
        }
        if options.threads == Some(0) {
            return Err(Error::invalid("threads", "expected at least 1 thread"));
        }
        if options.workers == Some(0) {
            return Err(Error::invalid("workers", "expected at least 1 worker"));
        }
        let env = runtime::ensure_loaded(options.library.as_deref())?;
        let fail = |e: String| Error::Model(format!("cannot load ONNX model {name}: {e}"));
        let workers = options.workers.unwrap_or(if options.threads.is_none() { crate::num_threads() } else { 1 });
        let threads = options.threads.or_else(|| {
            if workers > 1 {
                return Some(1);
            }
            // Read as the rest of the crate reads it: a value that is not a
            // positive integer is ignored.
            std::env::var(NUM_THREADS_ENV).ok().and_then(|v| v.trim().parse::<usize>().ok()).filter(|&n| n > 0)
        });
        let mut sessions = Vec::with_capacity(workers);
        for _ in 0..workers {
            let mut builder = Session::builder(&env).map_err(|e| fail(e.to_string()))?;
            if let Some(n) = threads {
                builder = builder.with_intra_threads(n).map_err(|e| fail(e.to_string()))?;
            }
            builder = builder
                .with_config_entry("session.intra_op.allow_spinning", if options.spin { "1" } else { "0" })
                .map_err(|e| fail(e.to_string()))?;
            sessions.push(commit(&mut builder).map_err(|e| fail(e.to_string()))?);
        }
        let session = &sessions[0];
        let inputs: Vec<Port> = session.inputs().iter().map(|o| port(o.name(), o.dtype())).collect();
        let outputs: Vec<Port> = session.outputs().iter().map(|o| port(o.name(), o.dtype())).collect();
        let (sampling, small_score, min_points) = {
            let metadata = session.metadata().map_err(|e| fail(e.to_string()))?;
            (metadata.custom(SAMPLING_KEY), metadata.custom(SMALL_SCORE_KEY), metadata.custom(MIN_POINTS_KEY))
        };
        let small_score = signature::small_score(&name, small_score.as_deref())?;
        let min_points = signature::min_points(&name, min_points.as_deref())?;
        let signature = signature::check(&name, &inputs, &outputs, sampling.as_deref())?;
        Ok(OnnxScorer { sessions, signature, chunk_size: options.chunk_size, name, small_score, min_points })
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

    /// The smallest node the model declares it scores (metadata
    /// `ptseg.min_points`: it was trained on nodes of that many points or
    /// more), which Python's `segment` uses when not told otherwise: set
    /// [`SegmentOptions::min_points`](crate::SegmentOptions::min_points) to it
    /// to segment as Python does.
    pub fn min_points(&self) -> Option<usize> {
        self.min_points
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

    /// How many chunks run at once.
    pub fn workers(&self) -> usize {
        self.sessions.len()
    }
}

/// Scores `items` preprocessed segments (row-major `(items, P, 3)`) in one
/// call of the model; pads a short chunk of a fixed-batch model, and
/// returns the chunk's own `items` scores.
fn run_chunk(session: &mut Session, sig: &Signature, name: &str, chunk: &[f32], items: usize) -> Result<Vec<f32>> {
    let p = sig.num_points;
    let w = p * 3;
    let (points, fed) = match sig.batch_size {
        Some(b) if items < b => {
            let mut padded = chunk.to_vec();
            for _ in items..b {
                padded.extend_from_slice(&chunk[..w]);
            }
            (Cow::Owned(padded), b)
        }
        _ => (Cow::Borrowed(chunk), items),
    };
    let fail = |e: ort::Error| Error::Scorer(format!("{name}: {e}"));
    let mut inputs: Vec<(Cow<'_, str>, SessionInputValue<'_>)> = Vec::new();
    let tensor = Tensor::from_array(([fed, p, 3], points.to_vec())).map_err(fail)?;
    inputs.push((Cow::Borrowed(sig.points.as_str()), tensor.into()));
    if let Some(config) = &sig.sampling {
        // One chunk per thread already: the chunk's indices on this one.
        let batch = sample_batch_on(&points, p, config, false)?;
        for (name, shape, idx) in batch.arrays {
            let mut full = vec![fed];
            full.extend(shape);
            let data: Vec<i64> = idx.into_iter().map(i64::from).collect();
            inputs.push((Cow::Owned(name), Tensor::from_array((full, data)).map_err(fail)?.into()));
        }
    }
    let outputs = session.run(inputs).map_err(fail)?;
    let (_, scores) = outputs[sig.output.as_str()].try_extract_tensor::<f32>().map_err(fail)?;
    if scores.len() < items {
        return Err(Error::Scorer(format!("{name}: expected {items} scores from the model, got {}", scores.len())));
    }
    let keep = if sig.batch_size.is_some() { items } else { scores.len() };
    Ok(scores[..keep].to_vec())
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
        let w = p * 3;
        let chunks = match self.signature.batch_size {
            // A fixed batch is fed whole chunks (the last one padded).
            Some(b) => (0..items).step_by(b).map(|s| (s, b.min(items - s))).collect(),
            None => crate::parallel::balanced_chunks(items, self.chunk_size.unwrap_or(items), self.sessions.len()),
        };
        let (sig, name) = (&self.signature, self.name.as_str());
        let workers = self.sessions.len().min(chunks.len());
        if workers <= 1 {
            let session = &mut self.sessions[0];
            let mut out = Vec::with_capacity(items);
            for &(s, n) in &chunks {
                out.extend(run_chunk(session, sig, name, &batch.points[s * w..(s + n) * w], n)?);
            }
            return Ok(out);
        }
        // Worker k scores chunks k, k + workers, ...; the scores are put
        // back in chunk order.
        let per: Vec<Result<Vec<Vec<f32>>>> = std::thread::scope(|scope| {
            let handles: Vec<_> = self.sessions[..workers]
                .iter_mut()
                .enumerate()
                .map(|(k, session)| {
                    let chunks = &chunks;
                    let points = &batch.points;
                    scope.spawn(move || {
                        chunks
                            .iter()
                            .skip(k)
                            .step_by(workers)
                            .map(|&(s, n)| run_chunk(session, sig, name, &points[s * w..(s + n) * w], n))
                            .collect::<Result<Vec<_>>>()
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|_| Err(Error::Scorer(format!("{name}: a scoring thread panicked")))))
                .collect()
        });
        let per = per.into_iter().collect::<Result<Vec<_>>>()?;
        let mut out = Vec::with_capacity(items);
        for c in 0..chunks.len() {
            out.extend_from_slice(&per[c % workers][c / workers]);
        }
        Ok(out)
    }

    fn num_points(&self) -> Option<usize> {
        Some(self.signature.num_points)
    }
}
