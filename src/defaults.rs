//! The defaults every entry point shares, defined once. The Python package
//! reads them from the extension module instead of restating them.
//!
//! Two sets: the paper's, for [`crate::segment`] on foreground clouds (its
//! protocol and its figures), and the sweep defaults of
//! [`crate::segment_scan`] (a whole sweep after ground removal), which
//! [`crate::SegmentOptions::sweep`] and [`crate::ScanOptions::default`]
//! hold. Why each sweep default has its value, and what it was measured
//! on, is in `benches/README.md` ("Sweep defaults").

use crate::segment::search::Objective;

/// Hierarchy thresholds (metres, strictly descending): the paper's four
/// Euclidean-clustering levels.
pub const DEFAULT_EPS: [f32; 4] = [2.0, 1.0, 0.5, 0.25];

/// The factor on z of the hierarchy's connectivity: 1, plain Euclidean
/// distance (the paper's).
pub const DEFAULT_Z_SCALE: f32 = 1.0;

/// Nodes with fewer points are not scored: the paper drops segments under
/// 10 points from training, so a model has never seen them and its score
/// means nothing.
pub const DEFAULT_MIN_POINTS: usize = 10;

/// Points per preprocessed segment when the scorer does not say (the
/// paper's 1024).
pub const DEFAULT_NUM_POINTS: usize = 1024;

/// Sweep hierarchy thresholds (metres, on the z-scaled coordinates of
/// [`SWEEP_Z_SCALE`]): a 3 m top keeps objects with a stray point or a gap
/// whole, 1.5 m sits between 2 and 1. Every one is an integer multiple of
/// the finest, so all levels share one sort of the points.
pub const SWEEP_EPS: [f32; 6] = [3.0, 2.0, 1.5, 1.0, 0.5, 0.25];

/// Sweep connectivity on `(x, y, 0.5 z)`: single linkage of
/// `sqrt(dx² + dy² + (0.5 dz)²)`, so vertical gaps count half. Objects
/// standing side by side are split by their horizontal gap, while a tall
/// object's own vertical gaps (a car's windows, a cyclist's frame) keep it
/// whole.
pub const SWEEP_Z_SCALE: f32 = 0.5;

/// The sweep objective: the sum of scores less [`SWEEP_SEGMENT_COST`] per
/// segment (exact DP). The mean's optimum drops with the sweep's
/// background (walls and bushes score near 0), and so does what it charges
/// a merge; a fixed cost does not (`benches/README.md`, "Re-attachment's floor rule, the
/// sweep objective's segment cost, fragments").
pub const SWEEP_OBJECTIVE: Objective = Objective::Sum;

/// The sweep objective's cost per segment: chosen on validation sweeps
/// (KITTI tracking 0001 and simulated seed 4000) among 0.05-0.2 by a rule
/// written before the runs.
pub const SWEEP_SEGMENT_COST: f32 = 0.08;

/// Sweep fragments (m): after the search, a segment under
/// [`SWEEP_MIN_POINTS`] points joins the segment of its nearest point
/// within this distance that belongs to a larger segment: a few of an
/// object's points cut off with the structure beside it. Chosen on
/// validation sweeps among 0.5-1.5 by a rule written before the runs.
pub const SWEEP_FRAGMENT_RADIUS: f32 = 1.5;

/// The sweep hierarchy's bases (m): a kept point less than this above the
/// ground model's plane links only through higher points
/// ([`crate::SegmentOptions::base_height`]; chosen on validation sweeps,
/// `benches/README.md`). 0 turns bases off.
pub const SWEEP_BASE_HEIGHT: f32 = 0.0;

/// How far (m) a base looks for the raised point it follows
/// ([`crate::SegmentOptions::base_radius`]).
pub const SWEEP_BASE_RADIUS: f32 = 0.0;

/// How near (m) a raised point must be for a base to join its component
/// too ([`crate::SegmentOptions::base_glue`]).
pub const SWEEP_BASE_GLUE: f32 = 0.0;

/// Sweep size gate (m): a node whose horizontal extent (the diagonal of its
/// axis-aligned xy box) exceeds this is no object; it gets score 0 without
/// being shown to the model.
pub const SWEEP_MAX_EXTENT: f32 = 25.0;

/// Sweep size gate (m): a node taller than this (its z extent) is no
/// object; it gets score 0 without being shown to the model.
pub const SWEEP_MAX_HEIGHT: f32 = 4.5;

/// Sweep score sharing: a node holding at least this share of the points
/// of the nearest ancestor the model scored takes that ancestor's score.
pub const SWEEP_SHARE_RATIO: f32 = 0.9;

/// Sweep nodes with fewer points are not scored (see
/// [`DEFAULT_MIN_POINTS`]).
pub const SWEEP_MIN_POINTS: usize = 12;

/// Settling (m): after the search, the points of a background segment
/// less than this above the local ground surface are ground (see
/// [`crate::Settle`]). 0 disables settling.
pub const SWEEP_SETTLE_HEIGHT: f32 = 0.2;

/// Settling: a segment scoring below this is background.
pub const SWEEP_SETTLE_SCORE: f32 = 0.03;

/// Settling (m): a segment whose xy box has a longer diagonal is
/// background whatever its score (longer than any car or van; a truck or a
/// bus beyond it loses its lowest 0.2 m, within the floor trim).
pub const SWEEP_SETTLE_EXTENT: f32 = 10.0;

/// Ground re-attachment (m): a ground point higher than this above the
/// plane that judged it is a candidate to go back to the objects.
pub const REATTACH_HEIGHT: f32 = 0.1;

/// Ground re-attachment (m): a candidate within this distance (3-D) of a
/// non-ground point goes back to non-ground. 0 disables re-attachment.
pub const REATTACH_RADIUS: f32 = 0.7;

/// Ground re-attachment, the floor rule (m): a ground point higher than
/// this above the local floor (the lowest ground of the cells around it,
/// [`crate::FLOOR_CELL`]) is a candidate to go back to the objects.
pub const REATTACH_FLOOR_HEIGHT: f32 = 0.25;

/// Ground re-attachment, the floor rule (m): such a candidate within this
/// distance (3-D) of a non-ground point goes back to non-ground. 0
/// disables the rule.
pub const REATTACH_FLOOR_RADIUS: f32 = 0.35;
