//! The defaults every entry point shares, defined once. The Python package
//! reads them from the extension module instead of restating them.

/// Hierarchy thresholds (metres, strictly descending): the paper's four
/// Euclidean-clustering levels.
pub const DEFAULT_EPS: [f32; 4] = [2.0, 1.0, 0.5, 0.25];

/// Nodes with fewer points are not scored: the paper drops segments under
/// 10 points from training, so a model has never seen them and its score
/// means nothing.
pub const DEFAULT_MIN_POINTS: usize = 10;

/// Points per preprocessed segment when the scorer does not say (the
/// paper's 1024).
pub const DEFAULT_NUM_POINTS: usize = 1024;
