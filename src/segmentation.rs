//! The result of a search: labels, segments, scores and statistics.
