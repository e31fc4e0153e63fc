//! The paper's pipeline on a cloud without background: the clustering
//! hierarchy and its tree, the preprocessing and scoring of candidate
//! segments, and the tree searches.
//!
//! Dependencies point one way: `cluster` and `hierarchy` (with `bases`,
//! ground-level points that link only through raised ones) build a `tree`;
//! `features` and `sampling` prepare its nodes for a `score`r; `search` cuts
//! the tree; `pipeline` runs them in order and returns a `segmentation`.

pub(crate) mod bases;
pub(crate) mod cluster;
pub(crate) mod features;
pub(crate) mod hierarchy;
pub(crate) mod pipeline;
pub(crate) mod sampling;
pub(crate) mod score;
pub(crate) mod search;
pub(crate) mod segmentation;
pub(crate) mod tree;
