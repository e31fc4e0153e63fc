//! The objectness scorer interface and score validation; the scorers
//! themselves: [`GeometricScorer`] (no model) and, with the `onnx` feature,
//! `OnnxScorer` (an ONNX model run by ONNX Runtime).

mod geometric;
#[cfg(feature = "onnx")]
mod onnx;

pub use geometric::{GeometricScorer, SizeTemplate};
#[cfg(feature = "onnx")]
pub use onnx::{onnxruntime_candidates, EmbeddedModel, OnnxOptions, OnnxScorer, DEFAULT_CHUNK, ORT_DYLIB_ENV};

use crate::error::{Error, Result};
use crate::segment::features::Features;

/// An objectness function `f(C) in [0, 1]`, applied to a batch of
/// preprocessed segments.
///
/// The pipeline calls [`Objectness::score`] with as many segments at once as
/// the search allows, and checks the answer: one finite score in `[0, 1]` per
/// item (see [`check_scores`]). `Send` because the Python binding runs the
/// whole search, scorer included, with the interpreter lock released.
pub trait Objectness: Send {
    /// One score per item of `batch` (`batch.num_items()`: every vote of every
    /// segment; the pipeline averages the votes).
    fn score(&mut self, batch: &Features) -> Result<Vec<f32>>;

    /// The number of points per item the scorer needs, if it is fixed (an
    /// ONNX model's input shape); the pipeline checks it against its own.
    fn num_points(&self) -> Option<usize> {
        None
    }
}

impl<F> Objectness for F
where
    F: FnMut(&Features) -> Result<Vec<f32>> + Send,
{
    fn score(&mut self, batch: &Features) -> Result<Vec<f32>> {
        self(batch)
    }
}

/// Checks a scorer's answer: exactly `expected` values, none NaN, all in
/// `[0, 1]`; with `clip`, values outside `[0, 1]` (infinities included) are
/// clipped instead of rejected. NaN is always an error: it carries no
/// ordering that clipping could repair.
pub fn check_scores(scores: &mut [f32], expected: usize, clip: bool) -> Result<()> {
    if scores.len() != expected {
        return Err(Error::Scorer(format!("expected {expected} scores (one per segment), got {}", scores.len())));
    }
    for (i, s) in scores.iter_mut().enumerate() {
        if s.is_nan() {
            return Err(Error::Scorer(format!("score {i} is NaN")));
        }
        if !(0.0..=1.0).contains(s) {
            if clip {
                *s = s.clamp(0.0, 1.0);
            } else {
                return Err(Error::Scorer(format!("score {i} is {s}, outside [0, 1] (pass clip_scores=True to clip)")));
            }
        }
    }
    Ok(())
}
